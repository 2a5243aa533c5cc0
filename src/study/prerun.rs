//! The cached rigid initial condition (`cardiomech init`): the pre-run of `[prerun]`,
//! the spiral it leaves measured, and one cache per configuration.

use std::path::Path;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::coupled::state_arrays;
use crate::electrics::observables::{wavelengths, PhaseSingularities, UpstrokeDetector};
use crate::electrics::tissue::{NoSource, NodeTrace, TissueState};
use crate::error::{Error, Result};
use crate::grid::Grid;
use crate::host::{self, Cpu};
use crate::io::{self, Checkpoint, Metadata};
use crate::ionic::{IonicModel, Kernel};
use crate::real::{Precision, Real};

use super::models::{ionic_state_names, with_ionic_model, IonicChoice, IonicVisitor};
use super::outputs::{
    create_dir, field_png, nearest_node, write_checkpoint, write_json, write_state_npy,
};
use super::Config;
use crate::io::FolderLock;

/// What `init` measures on the rigid spiral (`summary.json`).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct InitSummary {
    /// Time of the state (the pre-run's end).
    pub t: f64,
    /// Rotation period: mean interval between upstrokes (`v` crossing 0.5) at the probe
    /// over a further window after the state (`None` if fewer than two).
    pub period: Option<f64>,
    /// Mean distance between wave fronts along X (length units).
    pub wavelength_x: Option<f64>,
    /// Mean distance between wave fronts along Y.
    pub wavelength_y: Option<f64>,
    /// [`InitSummary::wavelength_x`] averaged over the samples (one per time unit) of
    /// the period's window: the wavelength of one map depends on the spirals' phase
    /// (by 15 % on the paper's grid), its mean over several rotations does not
    /// (`docs/convergence.md`). `None` if no sample has one.
    #[serde(default)]
    pub wavelength_x_mean: Option<f64>,
    /// The same along Y.
    #[serde(default)]
    pub wavelength_y_mean: Option<f64>,
    /// Phase singularities `[X, Y]` of the `(v, w)` map, `w` the model's recovery
    /// state, about `[output] tip_reference`.
    pub tips: Vec<[f64; 2]>,
    /// Their topological charges.
    pub tip_charges: Vec<i32>,
    /// Probe used for the period.
    pub probe: [f64; 2],
    /// Wall time of the pre-run (seconds).
    pub seconds: f64,
    /// The Aliev–Panfilov kernel variant that ran (absent for other models).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kernel: Option<Kernel>,
    /// The CPU it ran on (brand string).
    #[serde(default)]
    pub cpu: String,
}

/// Memory estimate of the rigid pre-run per electrical node (bytes), checked against the
/// available memory before anything is allocated ([`host::ensure_memory`]): measured
/// 115 bytes per node at 200² (peak resident set of `cardiomech init`, 10.4 MB, minus
/// the 5.8 MB of a process that allocates nothing) and 64 at 400², doubled.
pub const INIT_BYTES_PER_NODE: u64 = 256;

/// Name of the initial-condition checkpoint in an `init` directory.
pub const INIT_STATE: &str = "state.chk";
/// Window after the pre-run over which the rotation period and the mean wavelengths are
/// measured.
const PERIOD_WINDOW: f64 = 150.0;

/// Runs the rigid pre-run of `config.prerun` on `config.tissue`, measures the spiral, and writes into
/// `out`: `state.chk` (checkpoint), `summary.json`, `v.npy` and one NPY per ionic state
/// (`w.npy` for Aliev–Panfilov; shape `(ny, nx)`), `v.png`, `w.png`.
///
/// # Errors
/// Invalid configuration, numerical errors of the pre-run, or I/O errors.
pub fn run_init(config: &Config, out: &Path) -> Result<(TissueState, InitSummary)> {
    config.validate()?;
    let _lock = FolderLock::try_acquire(out)?;
    run_init_locked(config, out)
}

/// [`run_init`] for a caller that holds the lock of `out` (or of a folder above it).
fn run_init_locked(config: &Config, out: &Path) -> Result<(TissueState, InitSummary)> {
    config.validate()?;
    let nodes = config.tissue.grid.len() as u64;
    host::ensure_memory("init: [tissue.grid] nx x ny", nodes, INIT_BYTES_PER_NODE)?;
    create_dir(out)?;
    let start = Instant::now();
    let state = prerun_state(config)?;
    let seconds = start.elapsed().as_secs_f64();
    let grid = config.tissue.grid;
    let summary = measure_spiral(config, &state, seconds)?;
    let w = state.state_field(0);
    write_checkpoint(
        &out.join(INIT_STATE),
        Metadata::new(config.ionic.name(), grid, state.t(), 0).with_config(config.init_key()),
        &state,
        None,
    )?;
    write_json(&out.join("summary.json"), &summary)?;
    write_state_npy(out, &grid, &ionic_state_names(config)?, &state)?;
    field_png(
        &out.join("v.png"),
        &grid,
        state.v(),
        &format!("v at t = {}", state.t()),
    )?;
    field_png(
        &out.join("w.png"),
        &grid,
        &w,
        &format!("w at t = {}", state.t()),
    )?;
    Ok((state, summary))
}

/// The state at the end of the rigid pre-run of `config` (`[prerun]` on `[tissue]` with
/// the model of `[ionic]`, in `[prerun] precision`), in `f64`, without measuring or writing
/// anything (see [`run_init`]).
///
/// # Errors
/// Invalid model parameters; those of [`Prerun::run_with`](crate::electrics::Prerun::run_with).
pub fn prerun_state(config: &Config) -> Result<TissueState> {
    with_ionic_model(config, config.prerun.precision, PrerunOf(config))
}

/// Folder of an `init` directory that holds the caches of other configurations, one
/// subfolder per configuration named by the digest of its identity text.
pub const OTHER_CONFIGURATIONS: &str = "by-config";

/// The cached initial condition of `config` in `dir`, computed if missing, and never
/// written over a cache of another configuration:
///
/// * `dir/state.chk` if it was made with the same `[tissue]`, `[prerun]` and `[ionic]` (the
///   kernel resolved, [`Config::resolved`]);
/// * else `dir/by-config/<digest>/state.chk` ([`OTHER_CONFIGURATIONS`]; `<digest>` the 16
///   hex digits of [`crate::io::checkpoint::digest`] of that configuration) if present;
/// * else a fresh [`run_init`]: into `dir` if it holds no cache yet, otherwise into
///   `dir/by-config/<digest>/`, so that the cache `dir` holds stays as it is.
///
/// # Errors
/// As [`run_init`]; a corrupt cache file is an error (delete it to recompute).
pub fn load_or_run_init(config: &Config, dir: &Path) -> Result<TissueState> {
    // nothing is made for a configuration that is refused anyway
    config.validate()?;
    // waits while another process makes the cache, then finds what it made
    let _lock = FolderLock::acquire(dir)?;
    let key = config.init_key();
    let own = dir
        .join(OTHER_CONFIGURATIONS)
        .join(format!("{:016x}", io::checkpoint::digest(key.as_bytes())));
    for candidate in [dir, own.as_path()] {
        if let Some(state) = read_init_cache(config, &candidate.join(INIT_STATE), &key)? {
            return Ok(state);
        }
    }
    let target = if dir.join(INIT_STATE).exists() {
        own.as_path()
    } else {
        dir
    };
    run_init_locked(config, target).map(|(state, _)| state)
}

/// The initial condition in the checkpoint at `path` if it exists and was made with the
/// identity text `key`.
///
/// # Errors
/// A corrupt or impossible file, as [`Error::Format`] whose reason says how to recompute
/// (the cache is never overwritten silently).
fn read_init_cache(config: &Config, path: &Path, key: &str) -> Result<Option<TissueState>> {
    if !path.exists() {
        return Ok(None);
    }
    read_init_file(config, path, key).map_err(|e| {
        let reason = match e {
            Error::Format { reason, .. } => reason,
            other => other.to_string(),
        };
        Error::format(
            path,
            format!("{reason}; delete this cached initial condition to recompute it"),
        )
    })
}

fn read_init_file(config: &Config, path: &Path, key: &str) -> Result<Option<TissueState>> {
    let chk = Checkpoint::read(path)?;
    if chk.meta.config != key {
        return Ok(None);
    }
    let grid = config.tissue.grid;
    let v = chk.array_of_len(state_arrays::V, grid.len())?.to_vec();
    let states = chk.array(state_arrays::STATES)?.to_vec();
    let fields = FromFields {
        grid,
        t: chk.meta.time,
        v,
        states,
    };
    with_ionic_model(config, Precision::F64, fields).map(Some)
}

fn measure_spiral(config: &Config, state: &TissueState, seconds: f64) -> Result<InitSummary> {
    let grid = config.tissue.grid;
    let probe = config.output.probes.first().copied().unwrap_or([0.0, 0.0]);
    let node = nearest_node(&grid, probe);
    let window = with_ionic_model(
        config,
        config.prerun.precision,
        PeriodAt {
            config,
            state,
            node,
        },
    )?;
    let lambda = wavelengths(&grid, state.v(), 0.5)?;
    let mut singularities = PhaseSingularities::try_new(grid, config.output.tip_reference)?;
    let tips = singularities
        .detect(state.v(), &state.state_field(0))?
        .to_vec();
    Ok(InitSummary {
        t: state.t(),
        period: window.period,
        wavelength_x: lambda.x,
        wavelength_y: lambda.y,
        wavelength_x_mean: window.wavelength_x,
        wavelength_y_mean: window.wavelength_y,
        tips: tips.iter().map(|t| t.position).collect(),
        tip_charges: tips.iter().map(|t| t.charge).collect(),
        probe,
        seconds,
        kernel: matches!(config.ionic, IonicChoice::AlievPanfilov(_))
            .then(|| config.tissue.kernel.resolve()),
        cpu: Cpu::host().model_name.clone(),
    })
}

/// A state of the configured model from its fields ([`TissueState::from_fields`]).
struct FromFields {
    grid: Grid,
    t: f64,
    v: Vec<f64>,
    states: Vec<f64>,
}

impl IonicVisitor for FromFields {
    type Output = TissueState;

    fn visit<T: Real, M: IonicModel<T> + Clone>(self, model: M) -> Result<TissueState> {
        let state = TissueState::<T>::from_fields(
            &self.grid,
            &model,
            self.t,
            self.v.iter().map(|&x| T::narrow(x)).collect(),
            self.states.iter().map(|&x| T::narrow(x)).collect(),
        )?;
        state.to_precision()
    }
}

/// Runs the pre-run of a model in its precision, the state returned in `f64`.
struct PrerunOf<'a>(&'a Config);

impl IonicVisitor for PrerunOf<'_> {
    type Output = TissueState;

    fn visit<T: Real, M: IonicModel<T> + Clone>(self, model: M) -> Result<TissueState> {
        let config = self.0;
        config
            .prerun
            .run_with(&config.tissue, model)?
            .to_precision()
    }
}

/// What the window after the pre-run measures: the rotation period at the probe and
/// the wavelengths averaged over one sample per time unit.
struct Window {
    period: Option<f64>,
    wavelength_x: Option<f64>,
    wavelength_y: Option<f64>,
}

/// The mean of the `Some` values, `None` if there are none.
fn mean_of(values: &[Option<f64>]) -> Option<f64> {
    let some: Vec<f64> = values.iter().flatten().copied().collect();
    (!some.is_empty()).then(|| some.iter().sum::<f64>() / some.len() as f64)
}

/// The rotation period at `node` and the mean wavelengths over [`PERIOD_WINDOW`] after
/// `state`, stepped with the pre-run's model in its precision.
struct PeriodAt<'a> {
    config: &'a Config,
    state: &'a TissueState,
    node: usize,
}

impl IonicVisitor for PeriodAt<'_> {
    type Output = Window;

    fn visit<T: Real, M: IonicModel<T> + Clone>(self, model: M) -> Result<Window> {
        let grid = self.config.tissue.grid;
        let mut stepper = self.config.tissue.stepper_with(model)?;
        let mut window: TissueState<T> = self.state.to_precision()?;
        let mut upstrokes = UpstrokeDetector::try_new(0.5)?;
        // the probe's times as one step at a time gave them, a running sum
        let (mut t, dt) = (window.t(), stepper.dt());
        upstrokes.push(t, window.v()[self.node].widen())?;
        let steps = (PERIOD_WINDOW / dt).round() as usize;
        let every = (1.0 / dt).round().max(1.0) as usize;
        let (mut along_x, mut along_y) = (Vec::new(), Vec::new());
        let mut done = 0;
        while done < steps {
            // one parallel region per wavelength sample, the probe traced inside it
            let n = every.min(steps - done);
            let trace = NodeTrace::new(&grid, self.node, window.t(), dt, n, &NoSource)?;
            stepper.run(&mut window, n, &trace)?;
            let after_last = window.v()[self.node].widen();
            for v in trace.samples().skip(1).chain([after_last]) {
                t += dt;
                upstrokes.push(t, v)?;
            }
            done += n;
            if done % every == 0 {
                let v: Vec<f64> = window.v().iter().map(|x| x.widen()).collect();
                let lambda = wavelengths(&grid, &v, 0.5)?;
                along_x.push(lambda.x);
                along_y.push(lambda.y);
            }
        }
        Ok(Window {
            period: upstrokes.period(),
            wavelength_x: mean_of(&along_x),
            wavelength_y: mean_of(&along_y),
        })
    }
}
