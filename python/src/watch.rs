//! The observer that lets Python in between two mechanics intervals: pending signals
//! (Ctrl-C raises `KeyboardInterrupt`) and the caller's progress callback.

use cardiomech::coupled::{Observer, Sample};
use pyo3::prelude::*;

/// After every interval: takes the GIL, runs the pending signal handlers and calls
/// `progress(done, total)`; the first Python exception stops the run (kept in
/// [`Watch::take_error`], the run returning a library error that stands for it).
pub struct Watch {
    progress: Option<Py<PyAny>>,
    /// Intervals done before the call started (a stepped case counts from its own).
    offset: u64,
    total: u64,
    error: Option<PyErr>,
}

impl Watch {
    /// Reports `done - offset` of `total` intervals to `progress` (if any).
    pub fn new(progress: Option<Py<PyAny>>, offset: u64, total: u64) -> Self {
        Self {
            progress,
            offset,
            total,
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
        let done = sample.state.intervals.saturating_sub(self.offset);
        let (progress, total) = (&self.progress, self.total);
        Python::attach(|py| {
            py.check_signals()?;
            if let Some(callback) = progress {
                callback.call1(py, (done, total))?;
            }
            Ok(())
        })
        .map_err(|error: PyErr| {
            self.error = Some(error);
            cardiomech::Error::Config("stopped from Python".into())
        })
    }
}
