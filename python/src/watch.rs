//! The observer that lets Python in between two mechanics intervals: Ctrl-C (seen by
//! the waiting caller, [`crate::errors::guarded`]) stops the run, and the caller's
//! progress callback is called.

use std::sync::atomic::Ordering;

use cardiomech::coupled::{Observer, Sample};
use pyo3::prelude::*;

use crate::errors::INTERRUPTS;

/// After every interval: takes the GIL and calls `progress(done, total)` (every interval
/// done is reported), then stops the run if a signal interrupted the call since the
/// watch was made; an exception of the callback stops the run too (kept in
/// [`Watch::take_error`]). A stop
/// is [`cardiomech::Error::Interrupted`]: the interval is complete, and checkpointed
/// where the run writes checkpoints.
pub struct Watch {
    progress: Option<Py<PyAny>>,
    /// Intervals done before the call started (a stepped case counts from its own).
    offset: u64,
    total: u64,
    /// [`INTERRUPTS`] when the watch was made.
    interrupts: u64,
    error: Option<PyErr>,
}

impl Watch {
    /// Reports `done - offset` of `total` intervals to `progress` (if any).
    pub fn new(progress: Option<Py<PyAny>>, offset: u64, total: u64) -> Self {
        Self {
            progress,
            offset,
            total,
            interrupts: INTERRUPTS.load(Ordering::SeqCst),
            error: None,
        }
    }

    /// The Python exception that stopped the run, if one did.
    pub fn take_error(&mut self) -> Option<PyErr> {
        self.error.take()
    }

    /// The Python error of a run observed by this watch: its own exception if it stopped
    /// the run, otherwise the library's error.
    pub fn error_of(&mut self, error: PyErr) -> PyErr {
        self.take_error().unwrap_or(error)
    }
}

impl Observer for Watch {
    fn observe(&mut self, sample: &Sample<'_>) -> cardiomech::Result<()> {
        let interval = sample.state.intervals;
        let stop = |reason: &str| cardiomech::Error::Interrupted {
            interval,
            reason: reason.into(),
        };
        if let Some(callback) = &self.progress {
            let done = interval.saturating_sub(self.offset);
            let called = Python::attach(|py| callback.call1(py, (done, self.total)).map(drop));
            if let Err(error) = called {
                self.error = Some(error);
                return Err(stop("the progress callback raised"));
            }
        }
        if INTERRUPTS.load(Ordering::SeqCst) != self.interrupts {
            return Err(stop("a signal (Ctrl-C) in Python"));
        }
        Ok(())
    }
}
