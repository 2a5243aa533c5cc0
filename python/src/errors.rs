//! The exception hierarchy (`cardiomech.Error` and its subclasses), the one mapping of
//! the library's errors onto it, and the guard every long call runs under: the GIL
//! released, the work on a worker of rayon's pool (as the CLI runs its commands, so that
//! the steppers' parallel loops are cheap fork-joins), Ctrl-C watched from the calling
//! thread, a panic caught and raised as `InternalError`.

use std::panic::{catch_unwind, AssertUnwindSafe};
use std::sync::atomic::{AtomicU64, Ordering};
use std::sync::mpsc::{self, RecvTimeoutError};
use std::time::Duration;

use pyo3::create_exception;
use pyo3::exceptions::PyException;
use pyo3::prelude::*;

create_exception!(
    cardiomech,
    Error,
    PyException,
    "Base class of every error cardiomech raises; the message is the library's one-line error."
);
create_exception!(
    cardiomech,
    ConfigError,
    Error,
    "A configuration that cannot be read or is invalid (unknown key, malformed TOML, bad range)."
);
create_exception!(
    cardiomech,
    ParameterError,
    Error,
    "A parameter or array out of its admissible range or shape (names the parameter)."
);
create_exception!(
    cardiomech,
    NumericalError,
    Error,
    "The computation failed: blow-up, no Newton convergence, inverted element, solver failure."
);
create_exception!(
    cardiomech,
    FormatError,
    Error,
    "A file in the wrong format: not a checkpoint, corrupt, of another configuration."
);
create_exception!(
    cardiomech,
    FileError,
    Error,
    "An operating-system I/O error on a file (the message names it)."
);
create_exception!(
    cardiomech,
    InternalError,
    Error,
    "A bug in cardiomech (a Rust panic, caught): please report it with the message."
);

/// Adds the exception types to the module.
pub fn register(m: &Bound<'_, PyModule>) -> PyResult<()> {
    let py = m.py();
    m.add("Error", py.get_type::<Error>())?;
    m.add("ConfigError", py.get_type::<ConfigError>())?;
    m.add("ParameterError", py.get_type::<ParameterError>())?;
    m.add("NumericalError", py.get_type::<NumericalError>())?;
    m.add("FormatError", py.get_type::<FormatError>())?;
    m.add("FileError", py.get_type::<FileError>())?;
    m.add("InternalError", py.get_type::<InternalError>())?;
    Ok(())
}

/// The Python exception of a library error, with its message.
pub fn to_py(error: cardiomech::Error) -> PyErr {
    use cardiomech::Error as E;
    let message = error.to_string();
    match error {
        E::Config(_) | E::InvalidSpec { .. } => ConfigError::new_err(message),
        E::InvalidParameter { .. }
        | E::UnstableTimeStep { .. }
        | E::GridTooSmall { .. }
        | E::GridTooLarge { .. }
        | E::ShapeMismatch { .. }
        | E::NonFinite { .. }
        | E::NotPositiveSemiDefinite { .. }
        | E::UnsupportedScheme { .. } => ParameterError::new_err(message),
        E::BlowUp { .. }
        | E::NoConvergence { .. }
        | E::InvertedElement { .. }
        | E::NonFiniteResidual { .. }
        | E::LinearSolver(_) => NumericalError::new_err(message),
        E::Format { .. } => FormatError::new_err(message),
        E::Io { .. } | E::InUse { .. } => FileError::new_err(message),
        _ => Error::new_err(message),
    }
}

/// Signals (Ctrl-C) that interrupted a [`guarded`] call since the module was loaded. A
/// [`crate::watch::Watch`] stops its run after the interval under way once this count
/// has changed since the watch was made.
pub static INTERRUPTS: AtomicU64 = AtomicU64::new(0);

/// How often the calling thread looks for pending signals while the work runs.
const SIGNAL_POLL: Duration = Duration::from_millis(20);

/// Runs `f` with the GIL released on a worker of rayon's global pool while the calling
/// thread waits, running Python's signal handlers every [`SIGNAL_POLL`] (they run only
/// on the main thread; Ctrl-C's raises `KeyboardInterrupt`). An exception from a handler
/// counts in [`INTERRUPTS`] and is what the call raises once `f` has returned (a watched
/// run returns after the interval under way). A library error becomes its Python
/// exception ([`to_py`]), a panic an `InternalError` instead of unwinding into Python.
pub fn guarded<T, F>(py: Python<'_>, f: F) -> PyResult<T>
where
    T: Send,
    F: FnOnce() -> Result<T, PyErr> + Send,
{
    let (outcome, signal) = py.detach(|| {
        let (done, result) = mpsc::channel();
        let mut signal = None;
        let outcome = rayon::in_place_scope(|scope| {
            scope.spawn(move |_| {
                // the receiver waits for this message: it cannot be gone
                let _ = done.send(catch_unwind(AssertUnwindSafe(f)));
            });
            loop {
                match result.recv_timeout(SIGNAL_POLL) {
                    Ok(outcome) => break Some(outcome),
                    Err(RecvTimeoutError::Timeout) if signal.is_none() => {
                        if let Err(e) = Python::attach(|py| py.check_signals()) {
                            INTERRUPTS.fetch_add(1, Ordering::SeqCst);
                            signal = Some(e);
                        }
                    }
                    Err(RecvTimeoutError::Timeout) => {}
                    Err(RecvTimeoutError::Disconnected) => break None,
                }
            }
        });
        (outcome, signal)
    });
    if let Some(signal) = signal {
        return Err(signal);
    }
    match outcome {
        Some(Ok(result)) => result,
        Some(Err(panic)) => {
            let text = panic
                .downcast_ref::<String>()
                .map(String::as_str)
                .or_else(|| panic.downcast_ref::<&str>().copied())
                .unwrap_or("a panic without message");
            Err(InternalError::new_err(format!("internal error: {text}")))
        }
        None => Err(InternalError::new_err(
            "internal error: the worker ended without a result",
        )),
    }
}

/// [`to_py`] as a `map_err` argument for library results.
pub fn lib<T>(result: cardiomech::Result<T>) -> PyResult<T> {
    result.map_err(to_py)
}
