//! `cardiomech.init` and `cardiomech.run`: the library's `run_init` /
//! `load_or_run_init` and `run_case` / `simulate`, the calls `cardiomech init` and
//! `cardiomech run` make.

use std::path::PathBuf;

use pyo3::prelude::*;
use pyo3::types::PyDict;

use cardiomech::electrics::tissue::TissueState;
use cardiomech::study::{
    self, CaseSettings, Config, Origin, Restart, RunEvent, SimulateOptions, Simulation,
    INIT_BYTES_PER_NODE,
};

use crate::arrays::{cmax_columns, json, scalar_field, vector_field};
use crate::config::{effective, PyConfig};
use crate::errors::{guarded, lib, ParameterError};
use crate::watch::Watch;

/// An initial condition: the state at the end of the rigid pre-run of a configuration
/// (`cardiomech.init`), with the `[tissue]`, `[prerun]` and `[ionic]` tables it was made with.
#[pyclass(name = "Init", module = "cardiomech", frozen)]
pub struct PyInit {
    state: TissueState,
    config: Config,
    summary: Option<Py<PyAny>>,
}

#[pymethods]
impl PyInit {
    /// The potential, shape `(ny, nx)`.
    #[getter]
    fn v<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        scalar_field(py, &self.config.tissue.grid, self.state.v().to_vec())
    }

    /// The first ionic state (`w` for Aliev–Panfilov), shape `(ny, nx)`.
    #[getter]
    fn w<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        scalar_field(py, &self.config.tissue.grid, self.state.state_field(0))
    }

    /// The time at the end of the pre-run.
    #[getter]
    fn t(&self) -> f64 {
        self.state.t()
    }

    /// What `cardiomech init` measures on the spiral (its `summary.json`: period,
    /// wavelengths, tips), or `None` for an initial condition computed without `out`.
    #[getter]
    fn summary(&self, py: Python<'_>) -> Option<Py<PyAny>> {
        self.summary.as_ref().map(|s| s.clone_ref(py))
    }
}

/// The rigid pre-run of `config` (`[tissue]`, `[prerun]`, `[ionic]`): with `out`, exactly
/// `cardiomech init --out OUT` (writes `state.chk`, `summary.json`, `v.png`, `w.png`;
/// the summary is returned too); without, computed in memory only.
#[pyfunction]
#[pyo3(signature = (config = None, *, out = None))]
pub fn init(
    py: Python<'_>,
    config: Option<PyRef<'_, PyConfig>>,
    out: Option<PathBuf>,
) -> PyResult<PyInit> {
    let config = effective(config.as_deref(), None, None, None)?;
    let (state, summary) = guarded(py, || {
        lib(match &out {
            Some(dir) => study::run_init(&config, dir).map(|(state, s)| (state, Some(s))),
            None => in_memory_init(&config).map(|state| (state, None)),
        })
    })?;
    let summary = summary
        .map(|s| json(py, &s).map(Bound::unbind))
        .transpose()?;
    Ok(PyInit {
        state,
        config,
        summary,
    })
}

/// The initial condition of `config` computed in memory, after the checks of
/// [`study::run_init`].
fn in_memory_init(config: &Config) -> cardiomech::Result<TissueState> {
    config.validate()?;
    let nodes = config.tissue.grid.len() as u64;
    cardiomech::host::ensure_memory("init: [tissue.grid] nx x ny", nodes, INIT_BYTES_PER_NODE)?;
    study::prerun_state(config)
}

/// The initial condition a call of `config` starts from: `init` a directory of cached
/// initial conditions (`load_or_run_init`, as `--init` of the CLI), an [`PyInit`] of
/// the same `[tissue]`, `[prerun]` and `[ionic]` (`Config::init_key`), or `None` (computed in memory).
pub fn initial_state(
    py: Python<'_>,
    config: &Config,
    init: Option<&Bound<'_, PyAny>>,
) -> PyResult<TissueState> {
    let Some(init) = init else {
        return guarded(py, || lib(in_memory_init(config)));
    };
    if let Ok(given) = init.cast::<PyInit>() {
        let given = given.get();
        if given.config.init_key() != config.init_key() {
            return Err(ParameterError::new_err(
                "init: this initial condition was computed for other [tissue], [prerun] or [ionic] tables than the configuration's",
            ));
        }
        return Ok(given.state.clone());
    }
    let dir: PathBuf = init.extract().map_err(|_| {
        ParameterError::new_err(
            "init: expected a directory (str or path), a cardiomech.Init or None",
        )
    })?;
    lib(study::ensure_run_fits(config))?;
    guarded(py, || lib(study::load_or_run_init(config, &dir)))
}

/// What `cardiomech.run` returns: the summary, the `Cmax(t)` series, the final fields.
#[pyclass(module = "cardiomech", frozen)]
#[allow(non_snake_case)] // `J`, the symbol of the field
pub struct RunResult {
    /// `summary.json` as a dict.
    #[pyo3(get)]
    summary: Py<PyAny>,
    /// The columns of `cmax.csv` (and the relative amplitude) as 1-D arrays.
    #[pyo3(get)]
    cmax: Py<PyDict>,
    /// The final potential, shape `(ny, nx)`.
    #[pyo3(get)]
    v: Py<PyAny>,
    /// The final first ionic state (`w`), shape `(ny, nx)`.
    #[pyo3(get)]
    w: Py<PyAny>,
    /// Every final ionic state, shape `(ny, nx, n_states)` (as `Simulation.states`).
    #[pyo3(get)]
    states: Py<PyAny>,
    /// `J = det F` of the last interval at the electrical nodes, shape `(ny, nx)` (what
    /// `J.npy` holds).
    #[pyo3(get)]
    J: Py<PyAny>,
    /// The final displacement on the mechanics grid, shape `(nym, nxm, 2)`.
    #[pyo3(get)]
    displacement: Py<PyAny>,
    /// The final time.
    #[pyo3(get)]
    t: f64,
    /// Where the outputs were written (`None`: nothing was written).
    #[pyo3(get)]
    out: Option<PathBuf>,
    /// Where the run started from: `"initial"`, `"resumed"` (from `out`'s checkpoint)
    /// or `"discarded: <reason>"` (a checkpoint was there but not used).
    #[pyo3(get)]
    origin: String,
}

#[pymethods]
impl RunResult {
    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        Ok(format!(
            "<cardiomech.RunResult t = {}, summary = {}>",
            self.t,
            self.summary.bind(py).repr()?
        ))
    }
}

/// One coupled case, the library's `run_case` (with `out`: every output of `cardiomech
/// run --out OUT`, resuming from a checkpoint there unless `fresh`; `force` replaces
/// the results of another case there) or `simulate` (without: nothing written).
#[pyfunction]
#[pyo3(signature = (config = None, *, beta = None, gs = None, t_end = None, out = None, init = None, fresh = false, force = false, progress = None))]
#[allow(clippy::too_many_arguments)]
pub fn run(
    py: Python<'_>,
    config: Option<PyRef<'_, PyConfig>>,
    beta: Option<f64>,
    gs: Option<f64>,
    t_end: Option<f64>,
    out: Option<PathBuf>,
    init: Option<&Bound<'_, PyAny>>,
    fresh: bool,
    force: bool,
    progress: Option<Py<PyAny>>,
) -> PyResult<RunResult> {
    let config = effective(config.as_deref(), beta, gs, t_end)?;
    lib(config.validate())?;
    let state = initial_state(py, &config, init)?;
    let total = CaseSettings::from_config(&config).intervals(config.mechanics_dt());
    let mut watch = Watch::new(progress, 0, total);
    let mut origin = String::from("initial");
    let simulated = guarded(py, || {
        let observers: &mut [&mut dyn cardiomech::coupled::Observer] = &mut [&mut watch];
        let result = match &out {
            None => study::simulate_observed(
                &config,
                state,
                SimulateOptions::default(),
                &mut |_, _| {},
                observers,
            ),
            Some(dir) => {
                let restart = match (force, fresh) {
                    (true, _) => Restart::Replace,
                    (false, true) => Restart::Fresh,
                    (false, false) => Restart::Resume,
                };
                let events = &mut |event: RunEvent<'_>| {
                    if let RunEvent::Started { origin: o, .. } = event {
                        origin = describe(o);
                    }
                };
                study::run_case_observed(&config, state, dir, restart, events, observers)
            }
        };
        lib(result)
    });
    let simulation = simulated.map_err(|e| watch.error_of(e))?;
    result(py, &config, &simulation, out, origin)
}

/// [`Origin`] in a word or two.
fn describe(origin: &Origin) -> String {
    match origin {
        Origin::Initial => "initial".into(),
        Origin::Resumed { .. } => "resumed".into(),
        Origin::Discarded(reason) => format!("discarded: {reason}"),
    }
}

/// The [`RunResult`] of a finished simulation of `config`.
fn result(
    py: Python<'_>,
    config: &Config,
    simulation: &Simulation,
    out: Option<PathBuf>,
    origin: String,
) -> PyResult<RunResult> {
    let grid = config.tissue.grid;
    let mechanics_grid = lib(config.mechanics.mechanics_grid(&grid))?;
    let state = simulation.state();
    let tissue = &state.tissue;
    Ok(RunResult {
        summary: json(py, simulation.summary())?.unbind(),
        cmax: cmax_columns(py, simulation.trace())?.unbind(),
        v: scalar_field(py, &grid, tissue.v().to_vec())?.unbind(),
        w: scalar_field(py, &grid, tissue.state_field(0))?.unbind(),
        states: vector_field(py, &grid, tissue.n_states(), tissue.states().to_vec())?.unbind(),
        J: scalar_field(py, &grid, simulation.deformation().jacobian().to_vec())?.unbind(),
        displacement: vector_field(py, &mechanics_grid, 2, state.displacement.clone())?.unbind(),
        t: tissue.t(),
        out,
        origin,
    })
}
