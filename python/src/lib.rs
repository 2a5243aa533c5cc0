//! The native module `cardiomech._native` of the Python package `cardiomech`: the
//! library's own calls (configuration, `init`, `run`, the stepped case, `analyze`,
//! `cell`, `mech`, `sweep`) on numpy arrays, with the GIL released while they compute.
//! The Python package (`python/cardiomech/`) re-exports it; its type stubs are
//! `python/cardiomech/__init__.pyi`.

mod arrays;
mod config;
mod errors;
mod run;
mod simulation;
mod tools;
mod watch;

use pyo3::prelude::*;

/// The fields on cache-line boundaries, as in the `cardiomech` program (the same bits,
/// faster kernels: `cardiomech::host::CacheLineAligned`).
#[global_allocator]
static ALLOCATOR: cardiomech::host::CacheLineAligned = cardiomech::host::CacheLineAligned;

/// The native module.
#[pymodule]
fn _native(m: &Bound<'_, PyModule>) -> PyResult<()> {
    errors::register(m)?;
    m.add_class::<config::PyConfig>()?;
    m.add_class::<config::Table>()?;
    m.add_class::<run::PyInit>()?;
    m.add_class::<run::RunResult>()?;
    m.add_class::<simulation::PySimulation>()?;
    m.add_class::<tools::AnalysisResult>()?;
    m.add_function(wrap_pyfunction!(run::init, m)?)?;
    m.add_function(wrap_pyfunction!(run::run, m)?)?;
    m.add_function(wrap_pyfunction!(tools::analyze, m)?)?;
    m.add_function(wrap_pyfunction!(tools::cell, m)?)?;
    m.add_function(wrap_pyfunction!(tools::mech, m)?)?;
    m.add_function(wrap_pyfunction!(tools::sweep, m)?)?;
    m.add("__version__", env!("CARGO_PKG_VERSION"))?;
    Ok(())
}
