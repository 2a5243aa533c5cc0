//! `cardiomech.Simulation`: the library's [`SteppedCase`], advanced from Python.

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::PyDict;

use cardiomech::study::SteppedCase;

use crate::arrays::{cmax_columns, json, scalar_field, vector_field};
use crate::config::{effective, PyConfig};
use crate::errors::{guarded, lib, ParameterError};
use crate::run::initial_state;
use crate::watch::Watch;

/// A coupled case stepped from Python: `advance` it, read its fields, checkpoint it to
/// and restore it from a file. Its numbers are bitwise those of `cardiomech run` of
/// the same configuration, however the run is split into `advance` calls.
#[pyclass(name = "Simulation", module = "cardiomech")]
pub struct PySimulation {
    case: SteppedCase,
}

#[pymethods]
impl PySimulation {
    /// The case of `config` (defaults if `None`) with `beta` and `gs` applied, from the
    /// initial condition `init` (a directory of cached ones, a `cardiomech.Init`, or
    /// `None`: computed in memory), at `t = 0`.
    #[new]
    #[pyo3(signature = (config = None, *, beta = None, gs = None, init = None))]
    fn new(
        py: Python<'_>,
        config: Option<PyRef<'_, PyConfig>>,
        beta: Option<f64>,
        gs: Option<f64>,
        init: Option<&Bound<'_, PyAny>>,
    ) -> PyResult<Self> {
        let config = effective(config.as_deref(), beta, gs, None)?;
        lib(config.validate())?;
        let state = initial_state(py, &config, init)?;
        let case = guarded(py, || lib(SteppedCase::new(&config, state)))?;
        Ok(Self { case })
    }

    /// Advances by `duration` time units (rounded to whole mechanics intervals, at
    /// least one) with the GIL released; `progress(done, total)` is called after every
    /// interval; Ctrl-C raises `KeyboardInterrupt` after the interval under way, the
    /// simulation then holding the state of that interval. Returns the new time.
    #[pyo3(signature = (duration, *, progress = None))]
    fn advance(
        &mut self,
        py: Python<'_>,
        duration: f64,
        progress: Option<Py<PyAny>>,
    ) -> PyResult<f64> {
        let intervals = (duration / self.case.mechanics_dt()).round();
        if !(duration.is_finite() && intervals >= 1.0) {
            return Err(ParameterError::new_err(format!(
                "invalid parameter `duration` = {duration}: must be finite and at least half a mechanics interval ({})",
                self.case.mechanics_dt()
            )));
        }
        let mut watch = Watch::new(progress, self.case.state().intervals, intervals as u64);
        let case = &mut self.case;
        let advanced = guarded(
            py,
            || lib(case.advance(intervals as u64, &mut [&mut watch])),
        );
        advanced.map_err(|e| watch.error_of(e))?;
        Ok(self.t())
    }

    /// The time.
    #[getter]
    fn t(&self) -> f64 {
        self.case.state().tissue.t()
    }

    /// Mechanics intervals done.
    #[getter]
    fn intervals(&self) -> u64 {
        self.case.state().intervals
    }

    /// The potential, shape `(ny, nx)` (a copy of the state's).
    #[getter]
    fn v<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        scalar_field(py, self.case.grid(), self.case.state().tissue.v().to_vec())
    }

    /// The first ionic state (`w` for Aliev–Panfilov), shape `(ny, nx)`.
    #[getter]
    fn w<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        scalar_field(
            py,
            self.case.grid(),
            self.case.state().tissue.state_field(0),
        )
    }

    /// Every ionic state, shape `(ny, nx, n_states)`.
    #[getter]
    fn states<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let tissue = &self.case.state().tissue;
        vector_field(
            py,
            self.case.grid(),
            tissue.n_states(),
            tissue.states().to_vec(),
        )
    }

    /// The displacement on the mechanics grid, shape `(nym, nxm, 2)` (`u_X`, `u_Y`).
    #[getter]
    fn displacement<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let u = self.case.state().displacement.clone();
        vector_field(py, self.case.mechanics_grid(), 2, u)
    }

    /// `J = det F` of the last interval at the electrical nodes, shape `(ny, nx)`.
    #[getter]
    #[allow(non_snake_case)]
    fn J<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let j = self.case.deformation().jacobian().to_vec();
        scalar_field(py, self.case.grid(), j)
    }

    /// The `Cmax(t)` series so far (`t`, `cmax`, `shift_x`, `shift_y`,
    /// `relative_amplitude`), from `t = 0`.
    #[getter]
    fn cmax<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyDict>> {
        cmax_columns(py, self.case.recorder().trace())
    }

    /// The analysis of the series so far (correlation, indicators, classification), as
    /// in `summary.json`.
    fn analysis<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        json(py, &lib(self.case.recorder().trace().summary())?)
    }

    /// Writes the state and the recording to `path` (the format of `cardiomech run`'s
    /// `checkpoint.chk`, atomically).
    fn checkpoint(&self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let case = &self.case;
        guarded(py, || lib(case.write_checkpoint(&path)))
    }

    /// Continues from the checkpoint at `path`, written by `checkpoint` or by
    /// `cardiomech run` for the same configuration and initial condition; raises
    /// `FormatError` (the simulation unchanged) otherwise.
    fn restore(&mut self, py: Python<'_>, path: PathBuf) -> PyResult<()> {
        let case = &mut self.case;
        guarded(py, || lib(case.restore(&path)))
    }

    fn __repr__(&self) -> String {
        format!(
            "<cardiomech.Simulation t = {}, {} intervals>",
            self.t(),
            self.intervals()
        )
    }
}
