//! Fields out to numpy: each a `Vec` handed to numpy without a further copy (numpy
//! owns the buffer), viewed in the layout of `docs/outputs.md` (`(ny, nx)` for a
//! scalar field, `(ny, nx, k)` for `k` interleaved components).

use numpy::{IntoPyArray, PyArrayMethods};
use pyo3::prelude::*;
use pyo3::types::PyDict;

use cardiomech::analysis::CmaxTrace;
use cardiomech::Grid;

/// `values`, one per node of `grid`, as an array of shape `(ny, nx)`.
pub fn scalar_field<'py>(
    py: Python<'py>,
    grid: &Grid,
    values: Vec<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    Ok(values
        .into_pyarray(py)
        .reshape([grid.ny(), grid.nx()])?
        .into_any())
}

/// `values`, `components` per node of `grid` (interleaved), as an array of shape
/// `(ny, nx, components)`.
pub fn vector_field<'py>(
    py: Python<'py>,
    grid: &Grid,
    components: usize,
    values: Vec<f64>,
) -> PyResult<Bound<'py, PyAny>> {
    let shape = [grid.ny(), grid.nx(), components];
    Ok(values.into_pyarray(py).reshape(shape)?.into_any())
}

/// The columns of `cmax.csv` (`t`, `cmax`, `shift_x`, `shift_y`) and the relative
/// amplitude of each sample, as a dict of 1-D arrays (`pandas.DataFrame(d)` takes it).
pub fn cmax_columns<'py>(py: Python<'py>, trace: &CmaxTrace) -> PyResult<Bound<'py, PyDict>> {
    let samples = trace.samples();
    let column = |f: fn(&cardiomech::analysis::Sample) -> f64| -> Vec<f64> {
        samples.iter().map(f).collect()
    };
    let shifts = |f: fn(&cardiomech::analysis::Sample) -> isize| -> Vec<i64> {
        samples.iter().map(|s| f(s) as i64).collect()
    };
    let d = PyDict::new(py);
    d.set_item("t", column(|s| s.t).into_pyarray(py))?;
    d.set_item("cmax", column(|s| s.peak.cmax).into_pyarray(py))?;
    d.set_item("shift_x", shifts(|s| s.peak.shift_x).into_pyarray(py))?;
    d.set_item("shift_y", shifts(|s| s.peak.shift_y).into_pyarray(py))?;
    d.set_item(
        "relative_amplitude",
        column(|s| s.relative_amplitude).into_pyarray(py),
    )?;
    Ok(d)
}

/// A serialisable value (a summary) as Python objects, through its JSON form (what
/// `summary.json` holds; a NaN or infinity is `None`).
pub fn json<'py, T: serde::Serialize>(py: Python<'py>, value: &T) -> PyResult<Bound<'py, PyAny>> {
    let text = serde_json::to_string(value)
        .map_err(|e| crate::errors::InternalError::new_err(e.to_string()))?;
    py.import("json")?.call_method1("loads", (text,))
}
