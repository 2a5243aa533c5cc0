//! The paper's study as library calls: one configuration for everything, the cached
//! rigid initial condition (`cardiomech init`), and one coupled case with its standard
//! outputs (`cardiomech run`). The CLI is a thin layer over these functions, so a Rust
//! program (or the sweep) gets exactly the same results.

use std::io::Write;
use std::path::Path;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::analysis::{AnalysisConfig, CmaxTrace, CorrelationPeak, Sample as CmaxSample};
use crate::conduction::Conductivity;
use crate::constitutive::{PaperMaterial, Vec2};
use crate::coupled::{
    CoupledSetup, CoupledState, CoupledStepper, Observer, SacForm, Sample, Stepping,
    StretchActivatedCurrent, Timings,
};
use crate::electrics::observables::{wavelengths, PhaseSingularities, UpstrokeDetector};
use crate::electrics::protocol::Prerun;
use crate::electrics::tissue::{TissueState, TissueStepper};
use crate::error::{Error, Result};
use crate::fd::ConstantDiagonal;
use crate::fibres::FibreField;
use crate::grid::Grid;
use crate::host::{self, Cpu};
use crate::io::{self, Checkpoint, HeatMapStyle, Lattice, Metadata};
use crate::ionic::{AlievPanfilov, IonicModel, Kernel};
use crate::kinematics::LinearActivation;
use crate::mechanics::MechanicsConfig;
use crate::real::{Precision, Real};
use crate::transfer::Deformation;

/// The whole configuration of a study (TOML; `cardiomech config --print-default`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// The electrical tissue and the rigid pre-run that makes the initial condition.
    pub electrics: Prerun,
    /// The coupled run.
    pub coupling: Coupling,
    /// The mechanics.
    pub mechanics: MechanicsConfig,
    /// The correlation analysis.
    pub analysis: AnalysisConfig,
    /// What is written.
    pub output: Output,
}

/// Parameters of the coupled run (the `[coupling]` table).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Coupling {
    /// Contraction ratio `beta` of `gamma = -beta v` (paper: 0.05 ... 0.45).
    pub beta: f64,
    /// SAC conductance `Gs` (paper: 0 ... 0.5).
    pub gs: f64,
    /// SAC strain measure.
    pub sac: SacForm,
    /// Electrical steps per mechanics solve (paper: 50).
    pub mechanics_interval: usize,
    /// Length of the coupled run after the initial condition (paper: 600).
    pub t_end: f64,
    /// Conductivity in the deformed configuration (default: the paper's fixed
    /// `D = diag(2, 1)`; `kind = "fibre-aligned"` for `D` following the fibres).
    pub conductivity: Conductivity,
    /// Uniform fibre direction (paper: `[1, 0]`).
    pub fibre: [f64; 2],
    /// End the run early once the activity has stayed extinct (relative amplitude
    /// below `[analysis.thresholds] vanish_amplitude`) for this long (time units;
    /// default 50, about 1.5 rotation periods; `inf`: always run to `t_end`). The
    /// indicators do not change (see `docs/analysis.md`, "Ending a run early").
    pub stop_after_extinction: f64,
    /// Float type of the electrical fields during the coupled run (`"f64"` default, or
    /// `"f32"`: about twice as fast; the mechanics, transfer and analysis stay `f64`,
    /// see `docs/coupling.md`). Left out of a serialised configuration when `f64`.
    #[serde(skip_serializing_if = "Precision::is_f64")]
    pub precision: Precision,
}

impl Coupling {
    fn validate(&self) -> Result<()> {
        crate::error::ensure_finite("beta", self.beta)?;
        crate::error::ensure_positive("t_end", self.t_end)?;
        if self.stop_after_extinction.is_nan() || self.stop_after_extinction < 0.0 {
            return Err(Error::InvalidParameter {
                name: "stop_after_extinction",
                value: self.stop_after_extinction,
                reason: "must be >= 0 (inf: never stop early)",
            });
        }
        Ok(())
    }
}

impl Default for Coupling {
    fn default() -> Self {
        Self {
            beta: 0.15,
            gs: 0.15,
            sac: SacForm::Invariant,
            mechanics_interval: 50,
            t_end: 600.0,
            conductivity: Conductivity::default(),
            fibre: [1.0, 0.0],
            stop_after_extinction: 50.0,
            precision: Precision::F64,
        }
    }
}

/// Output options (the `[output]` table).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Output {
    /// Probe positions `[X, Y]` (material coordinates; nearest node).
    pub probes: Vec<[f64; 2]>,
    /// Displacement amplification of the deformed-grid picture (paper: 5).
    pub amplify: f64,
    /// Write a restart checkpoint every this many mechanics intervals (0: never).
    pub checkpoint_every: u64,
}

impl Output {
    /// Every probe finite and inside the electrical domain `grid` (`[x0, x0 + nx h) x
    /// [y0, y0 + ny h)`): a probe outside is a typo, not a periodic image.
    fn validate(&self, grid: &Grid) -> Result<()> {
        let ([x0, y0], [lx, ly]) = (grid.origin(), grid.extent());
        for &[x, y] in &self.probes {
            for (value, low, length) in [(x, x0, lx), (y, y0, ly)] {
                if !(value >= low && value < low + length) {
                    return Err(Error::InvalidParameter {
                        name: "[output] probes",
                        value,
                        reason: "a probe coordinate must be finite and inside the electrical grid",
                    });
                }
            }
        }
        Ok(())
    }
}

impl Default for Output {
    fn default() -> Self {
        Self {
            probes: vec![[0.0, 0.0], [50.0, 50.0]],
            amplify: 5.0,
            checkpoint_every: 100,
        }
    }
}

impl Config {
    /// Reads a TOML configuration; missing keys take their defaults.
    ///
    /// # Errors
    /// [`Error::Io`] if unreadable, [`Error::Config`] for a malformed file or an unknown key.
    pub fn from_toml_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let config: Config = toml::from_str(&text)
            .map_err(|e| Error::Config(format!("{}: {}", path.display(), e.message())))?;
        config
            .validate()
            .map_err(|e| Error::Config(format!("{}: {e}", path.display())))?;
        Ok(config)
    }

    /// Checks the values that the tables' own deserialisation cannot: `[coupling]`
    /// (`beta` finite, `t_end` positive and at least one mechanics interval long, ...)
    /// and the probes of `[output]` against the electrical grid. Done when a file is
    /// read, and again by [`run_init`], every coupled case and the sweep, after the
    /// command line has changed keys.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the key.
    pub fn validate(&self) -> Result<()> {
        self.coupling.validate()?;
        let interval = self.coupling.mechanics_interval as f64 * self.electrics.dt;
        if (self.coupling.t_end / interval).round() < 1.0 {
            return Err(Error::InvalidParameter {
                name: "t_end",
                value: self.coupling.t_end,
                reason: "shorter than half a mechanics interval ([coupling] mechanics_interval x [electrics] dt): the run would simulate nothing",
            });
        }
        self.output.validate(&self.electrics.grid)
    }

    /// The configuration as TOML text.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("the configuration serialises to TOML")
    }

    /// As [`Config::to_toml`], with every key written, also those a serialised
    /// configuration leaves out at their default (the two `precision` keys and
    /// `[electrics] kernel`), for `cardiomech config --print-default`. Parses back to
    /// the same configuration.
    pub fn to_toml_complete(&self) -> String {
        let implied = |header: &'static str, key: &str, value: &str, left_out: bool| {
            left_out.then(|| (header, format!("{header}{key} = \"{value}\"\n")))
        };
        let (electrics, coupling) = ("[electrics]\n", "[coupling]\n");
        let keys = [
            implied(
                electrics,
                "kernel",
                self.electrics.kernel.name(),
                self.electrics.kernel.is_auto(),
            ),
            implied(
                electrics,
                "precision",
                self.electrics.precision.name(),
                self.electrics.precision.is_f64(),
            ),
            implied(
                coupling,
                "precision",
                self.coupling.precision.name(),
                self.coupling.precision.is_f64(),
            ),
        ];
        keys.into_iter()
            .flatten()
            .fold(self.to_toml(), |text, (header, with_key)| {
                text.replacen(header, &with_key, 1)
            })
    }

    /// This configuration with `[electrics] kernel = "auto"` replaced by the host CPU's
    /// kernel: the form whose text identifies results (the cached initial condition,
    /// the run checkpoints, the sweep's plan and records), so that results of one
    /// kernel are never continued or reused with another.
    pub fn resolved(&self) -> Config {
        let mut config = self.clone();
        config.electrics.kernel = config.electrics.kernel.resolve();
        config
    }

    /// The text that identifies the initial condition: the `[electrics]` table, with
    /// the kernel resolved.
    fn init_key(&self) -> String {
        toml::to_string(&self.resolved().electrics).expect("the pre-run serialises to TOML")
    }
}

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
    /// Phase singularities `[X, Y]` of the `(v, w)` map.
    pub tips: Vec<[f64; 2]>,
    /// Their topological charges.
    pub tip_charges: Vec<i32>,
    /// Probe used for the period.
    pub probe: [f64; 2],
    /// Wall time of the pre-run (seconds).
    pub seconds: f64,
    /// The Aliev–Panfilov kernel variant that ran.
    #[serde(default)]
    pub kernel: Kernel,
    /// The CPU it ran on (brand string).
    #[serde(default)]
    pub cpu: String,
}

/// Memory estimate of the rigid pre-run per electrical node (bytes), checked against the
/// available memory before anything is allocated ([`host::ensure_memory`]): measured
/// 115 bytes per node at 200² (peak resident set of `cardiomech init`, 10.4 MB, minus
/// the 5.8 MB of a process that allocates nothing) and 64 at 400², doubled.
pub const INIT_BYTES_PER_NODE: u64 = 256;

/// Memory estimate of one coupled run per electrical node (bytes; mechanics, transfer,
/// analysis and the maps kept at the `Cmax` peaks included), checked like
/// [`INIT_BYTES_PER_NODE`]: measured 900 bytes per node at 200² (peak resident set of
/// `cardiomech run`, 42 MB), doubled.
pub const RUN_BYTES_PER_NODE: u64 = 2048;

/// Refuses a coupled run of `config` whose memory estimate ([`RUN_BYTES_PER_NODE`] per
/// electrical node) exceeds the available memory; callers check it before they compute
/// the initial condition, so that a run that cannot fit fails at once.
///
/// # Errors
/// As [`host::ensure_memory`].
pub fn ensure_run_fits(config: &Config) -> Result<()> {
    let nodes = config.electrics.grid.len() as u64;
    host::ensure_memory("run: [electrics.grid] nx x ny", nodes, RUN_BYTES_PER_NODE)
}

/// Name of the initial-condition checkpoint in an `init` directory.
pub const INIT_STATE: &str = "state.chk";
/// Window after the pre-run used to measure the rotation period.
const PERIOD_WINDOW: f64 = 150.0;

/// Runs the rigid pre-run of `config.electrics`, measures the spiral, and writes into
/// `out`: `state.chk` (checkpoint), `summary.json`, `v.png`, `w.png`.
///
/// # Errors
/// Invalid configuration, numerical errors of the pre-run, or I/O errors.
pub fn run_init(config: &Config, out: &Path) -> Result<(TissueState, InitSummary)> {
    config.validate()?;
    let nodes = config.electrics.grid.len() as u64;
    host::ensure_memory("init: [electrics.grid] nx x ny", nodes, INIT_BYTES_PER_NODE)?;
    create_dir(out)?;
    let start = Instant::now();
    let prerun = &config.electrics;
    let state = prerun.run()?;
    let seconds = start.elapsed().as_secs_f64();
    let grid = prerun.grid;
    let summary = measure_spiral(config, &state, seconds)?;
    let w = state.state_field(0);
    write_checkpoint(
        &out.join(INIT_STATE),
        Metadata::new(prerun.model.name(), grid, state.t(), 0).with_config(config.init_key()),
        &state,
        None,
    )?;
    write_json(&out.join("summary.json"), &summary)?;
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

/// Folder of an `init` directory that holds the caches of other configurations, one
/// subfolder per configuration named by the digest of its identity text.
pub const OTHER_CONFIGURATIONS: &str = "by-config";

/// The cached initial condition of `config` in `dir`, computed if missing, and never
/// written over a cache of another configuration:
///
/// * `dir/state.chk` if it was made with the same `[electrics]` configuration (the
///   kernel resolved, [`Config::resolved`]);
/// * else `dir/by-config/<digest>/state.chk` ([`OTHER_CONFIGURATIONS`]; `<digest>` the 16
///   hex digits of [`crate::io::checkpoint::digest`] of that configuration) if present;
/// * else a fresh [`run_init`]: into `dir` if it holds no cache yet, otherwise into
///   `dir/by-config/<digest>/`, so that the cache `dir` holds stays as it is.
///
/// # Errors
/// As [`run_init`]; a corrupt cache file is an error (delete it to recompute).
pub fn load_or_run_init(config: &Config, dir: &Path) -> Result<TissueState> {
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
    run_init(config, target).map(|(state, _)| state)
}

/// The initial condition in the checkpoint at `path` if it exists and was made with the
/// identity text `key`.
fn read_init_cache(config: &Config, path: &Path, key: &str) -> Result<Option<TissueState>> {
    if !path.exists() {
        return Ok(None);
    }
    let chk = Checkpoint::read(path)?;
    if chk.meta.config != key {
        return Ok(None);
    }
    let grid = config.electrics.grid;
    let v = chk.array_of_len("v", grid.len())?.to_vec();
    let states = chk.array("states")?.to_vec();
    let model = &config.electrics.model;
    TissueState::from_fields(&grid, model, chk.meta.time, v, states).map(Some)
}

fn measure_spiral(config: &Config, state: &TissueState, seconds: f64) -> Result<InitSummary> {
    let grid = config.electrics.grid;
    let probe = config.output.probes.first().copied().unwrap_or([0.0, 0.0]);
    let node = nearest_node(&grid, probe);
    let prerun = &config.electrics;
    let period = match prerun.precision {
        Precision::F64 => probe_period(prerun.stepper_in::<f64>()?, state.clone(), node)?,
        Precision::F32 => probe_period(prerun.stepper_in::<f32>()?, state.to_precision()?, node)?,
    };
    let lambda = wavelengths(&grid, state.v(), 0.5)?;
    let mut singularities =
        PhaseSingularities::try_new(grid, PhaseSingularities::DEFAULT_REFERENCE)?;
    let tips = singularities
        .detect(state.v(), &state.state_field(0))?
        .to_vec();
    Ok(InitSummary {
        t: state.t(),
        period,
        wavelength_x: lambda.x,
        wavelength_y: lambda.y,
        tips: tips.iter().map(|t| t.position).collect(),
        tip_charges: tips.iter().map(|t| t.charge).collect(),
        probe,
        seconds,
        kernel: prerun.kernel.resolve(),
        cpu: Cpu::host().model_name.clone(),
    })
}

/// The rotation period at `node` over [`PERIOD_WINDOW`] after `window`, stepped in the
/// pre-run's precision `T`.
fn probe_period<T: Real>(
    mut stepper: TissueStepper<AlievPanfilov<T>, ConstantDiagonal<T>, T>,
    mut window: TissueState<T>,
    node: usize,
) -> Result<Option<f64>> {
    let mut upstrokes = UpstrokeDetector::try_new(0.5)?;
    upstrokes.push(window.t(), window.v()[node].widen())?;
    let steps = (PERIOD_WINDOW / stepper.dt()).round() as usize;
    for _ in 0..steps {
        stepper.step(&mut window)?;
        upstrokes.push(window.t(), window.v()[node].widen())?;
    }
    Ok(upstrokes.period())
}

/// What `run` reports (`summary.json`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunSummary {
    /// `beta`.
    pub beta: f64,
    /// `Gs`.
    pub gs: f64,
    /// The analysis (correlation definition, indicators, classification).
    #[serde(flatten)]
    pub analysis: crate::analysis::AnalysisSummary,
    /// Largest `max |J - 1|` over the run.
    pub max_abs_j_minus_1: f64,
    /// Mean over the run of the spatial mean of `|J - 1|`.
    pub mean_abs_j_minus_1: f64,
    /// Mean Newton iterations per mechanics solve.
    pub newton_iterations_mean: f64,
    /// Mechanics intervals run.
    pub intervals: u64,
    /// Whether the run ended before `t_end` because the activity had stayed extinct
    /// for `[coupling] stop_after_extinction` (the `Cmax` series, the probes and the
    /// `|J - 1|` and Newton statistics then end there too).
    #[serde(default)]
    pub stopped_early: bool,
    /// Wall time per part (seconds).
    pub timings: crate::coupled::Timings,
    /// Total wall time (seconds).
    pub seconds: f64,
    /// The Aliev–Panfilov kernel variant that ran.
    #[serde(default)]
    pub kernel: Kernel,
    /// The CPU the run (or its last part, after a resume) ran on (brand string).
    #[serde(default)]
    pub cpu: String,
}

/// Records the run statistics and the probes, and keeps the frames at local maxima of
/// `Cmax` that may turn out peaks, for the pictures (if `peak_frames`).
struct Recorder {
    trace: CmaxTrace,
    /// `Cmax` of every sample of `trace` (for the prominence of candidate peaks).
    cmax: Vec<f64>,
    min_prominence: f64,
    /// `[coupling] stop_after_extinction`.
    stop_after_extinction: f64,
    probes: Vec<usize>,
    probe_rows: Vec<Vec<f64>>,
    max_j: f64,
    mean_j_sum: f64,
    newton_sum: f64,
    count: u64,
    peak_frames: bool,
    candidates: Vec<PeakFrame>,
    /// The map of the previous sample (the buffer is reused).
    previous_map: Vec<f64>,
    rising: bool,
}

/// A potential map at a local maximum of `Cmax`, and the index of its sample.
type PeakFrame = (usize, Vec<f64>);

impl Observer for Recorder {
    fn observe(&mut self, sample: &Sample<'_>) -> Result<()> {
        let tissue = &sample.state.tissue;
        let peak = self.trace.record(tissue.t(), tissue.v())?;
        self.cmax.push(peak.cmax);
        let ns = tissue.n_states();
        let mut row = vec![tissue.t()];
        for &p in &self.probes {
            row.push(tissue.v()[p]);
            row.push(tissue.states()[p * ns]);
        }
        self.probe_rows.push(row);
        self.max_j = self.max_j.max(sample.report.max_abs_j_minus_1);
        self.mean_j_sum += sample.report.mean_abs_j_minus_1;
        self.newton_sum += sample.report.newton.iterations as f64;
        self.count += 1;
        if self.peak_frames {
            self.keep_peak_frame(tissue.v());
        }
        Ok(())
    }
}

/// Names of the recorder's arrays in a run checkpoint (`docs/outputs.md`).
mod arrays {
    pub const CMAX_T: &str = "cmax_t";
    pub const CMAX: &str = "cmax";
    pub const SHIFT_X: &str = "cmax_shift_x";
    pub const SHIFT_Y: &str = "cmax_shift_y";
    pub const AMPLITUDE: &str = "cmax_relative_amplitude";
    pub const PROBES: &str = "probe_rows";
    pub const STATISTICS: &str = "run_statistics";
    pub const TIMINGS: &str = "timings";
    pub const PEAK_INDEX: &str = "peak_index";
    pub const PEAK_FRAMES: &str = "peak_frames";
}

impl Recorder {
    fn new(config: &Config, reference: &[f64], intervals: u64, peak_frames: bool) -> Result<Self> {
        let grid = config.electrics.grid;
        let mut trace = CmaxTrace::try_new(&grid, reference, &config.analysis)?;
        trace.reserve(intervals as usize + 1);
        let mut cmax = Vec::with_capacity(intervals as usize + 1);
        cmax.push(trace.record(0.0, reference)?.cmax);
        Ok(Self {
            trace,
            cmax,
            min_prominence: config.analysis.thresholds.prominence,
            stop_after_extinction: config.coupling.stop_after_extinction,
            probes: config
                .output
                .probes
                .iter()
                .map(|&p| nearest_node(&grid, p))
                .collect(),
            probe_rows: Vec::new(),
            max_j: 0.0,
            mean_j_sum: 0.0,
            newton_sum: 0.0,
            count: 0,
            peak_frames,
            candidates: Vec::new(),
            previous_map: Vec::with_capacity(grid.len()),
            rising: false,
        })
    }

    /// Keeps the frame of every local maximum of `Cmax` that is or may become a peak
    /// of the analysis: a maximum is confirmed one sample late, and frames are copied
    /// out of the reused buffer only then; a candidate is dropped as soon as its
    /// prominence can no longer reach the threshold (see [`may_become_peak`]), so only
    /// a few maps are held (and checkpointed).
    fn keep_peak_frame(&mut self, v: &[f64]) {
        let n = self.cmax.len();
        // the first observed sample (index 1) has no observed predecessor
        if n > 2 {
            let was_rising = self.rising;
            self.rising = self.cmax[n - 1] > self.cmax[n - 2];
            if was_rising && !self.rising {
                self.candidates.push((n - 2, self.previous_map.clone()));
                let (cmax, min) = (&self.cmax, self.min_prominence);
                self.candidates.retain(|c| may_become_peak(cmax, c.0, min));
            }
        }
        self.previous_map.clear();
        self.previous_map.extend_from_slice(v);
    }

    /// Whether the activity has stayed extinct for `[coupling] stop_after_extinction`
    /// (decided from the recorded series alone, so a resumed run stops where an
    /// uninterrupted one does).
    fn extinct_long_enough(&self) -> bool {
        self.trace
            .extinct_for()
            .is_some_and(|d| d >= self.stop_after_extinction)
    }

    /// The candidate peak frames: time, `Cmax`, map.
    fn peak_frames(&self) -> impl Iterator<Item = (f64, f64, &[f64])> {
        let samples = self.trace.samples();
        self.candidates
            .iter()
            .map(move |(k, frame)| (samples[*k].t, samples[*k].peak.cmax, frame.as_slice()))
    }

    /// Adds everything recorded so far to `chk` (arrays of [`arrays`]), with the time
    /// spent so far.
    fn save(&self, chk: Checkpoint, timings: &Timings) -> Checkpoint {
        let samples = self.trace.samples();
        let column = |f: fn(&CmaxSample) -> f64| samples.iter().map(f).collect::<Vec<_>>();
        let statistics = vec![
            self.max_j,
            self.mean_j_sum,
            self.newton_sum,
            self.count as f64,
            f64::from(u8::from(self.rising)),
        ];
        chk.with_array(arrays::CMAX_T, column(|s| s.t))
            .with_array(arrays::CMAX, self.cmax.clone())
            .with_array(arrays::SHIFT_X, column(|s| s.peak.shift_x as f64))
            .with_array(arrays::SHIFT_Y, column(|s| s.peak.shift_y as f64))
            .with_array(arrays::AMPLITUDE, column(|s| s.relative_amplitude))
            .with_array(arrays::PROBES, self.probe_rows.concat())
            .with_array(arrays::STATISTICS, statistics)
            .with_array(arrays::TIMINGS, timings.to_seconds().to_vec())
            .with_array(
                arrays::PEAK_INDEX,
                self.candidates.iter().map(|c| c.0 as f64).collect(),
            )
            .with_array(
                arrays::PEAK_FRAMES,
                self.candidates
                    .iter()
                    .flat_map(|c| c.1.iter().copied())
                    .collect(),
            )
    }

    /// Restores what [`Recorder::save`] stored, for the run continuing from `state`
    /// (the state of the same checkpoint, read from `path`); returns the time spent
    /// before it. Nothing is changed on error.
    fn restore(&mut self, chk: &Checkpoint, path: &Path, state: &CoupledState) -> Result<Timings> {
        let corrupt = |reason: String| Error::format(path, reason);
        let t = chk.array(arrays::CMAX_T)?;
        let n = t.len();
        let column = |name| chk.array_of_len(name, n);
        let (cmax, sx, sy, amplitude) = (
            column(arrays::CMAX)?,
            column(arrays::SHIFT_X)?,
            column(arrays::SHIFT_Y)?,
            column(arrays::AMPLITUDE)?,
        );
        let samples: Vec<CmaxSample> = (0..n)
            .map(|k| CmaxSample {
                t: t[k],
                peak: CorrelationPeak {
                    cmax: cmax[k],
                    shift_x: sx[k] as isize,
                    shift_y: sy[k] as isize,
                },
                relative_amplitude: amplitude[k],
            })
            .collect();
        let statistics = chk.array_of_len(arrays::STATISTICS, 5)?;
        let count = statistics[3] as u64;
        if t.last() != Some(&state.tissue.t()) || n as u64 != count + 1 || count != state.intervals
        {
            return Err(corrupt(format!(
                "{n} Cmax samples and {count} recorded intervals do not match the state at t = {} after {} intervals",
                state.tissue.t(),
                state.intervals
            )));
        }
        let width = 1 + 2 * self.probes.len();
        let probes = chk.array_of_len(arrays::PROBES, width * count as usize)?;
        let peak_index = chk.array(arrays::PEAK_INDEX)?;
        if peak_index.iter().any(|&k| !(k >= 1.0 && k < n as f64)) {
            return Err(corrupt("peak frame index outside the Cmax series".into()));
        }
        let frame_len = state.tissue.v().len();
        let frames = chk.array_of_len(arrays::PEAK_FRAMES, peak_index.len() * frame_len)?;
        let timings: [f64; 4] = chk
            .array_of_len(arrays::TIMINGS, 4)?
            .try_into()
            .expect("4 values");
        let timings = Timings::from_seconds(timings)?;
        self.trace.restore_samples(samples)?;
        self.cmax = cmax.to_vec();
        self.probe_rows = probes.chunks_exact(width).map(<[f64]>::to_vec).collect();
        self.max_j = statistics[0];
        self.mean_j_sum = statistics[1];
        self.newton_sum = statistics[2];
        self.count = count;
        self.rising = statistics[4] != 0.0;
        self.candidates = peak_index
            .iter()
            .zip(frames.chunks_exact(frame_len))
            .map(|(&k, frame)| (k as usize, frame.to_vec()))
            .collect();
        // the previous sample is the checkpoint's own state
        self.previous_map.clear();
        self.previous_map.extend_from_slice(state.tissue.v());
        Ok(timings)
    }
}

/// Whether the local maximum `k` of the series `cmax` recorded so far may still have
/// a prominence of at least `min` (`analysis::indicators::prominence`) once the series
/// is complete: its left base is final, its right base only once a higher sample
/// follows (before, more samples can only lower it and raise the prominence).
fn may_become_peak(cmax: &[f64], k: usize, min: f64) -> bool {
    let height = cmax[k];
    let base = |side: &mut dyn Iterator<Item = &f64>| {
        side.take_while(|&&v| v <= height)
            .fold(height, |low, &v| low.min(v))
    };
    let left = base(&mut cmax[..k].iter().rev());
    let after = &cmax[k + 1..];
    let right = if after.iter().any(|&v| v > height) {
        base(&mut after.iter())
    } else {
        f64::NEG_INFINITY
    };
    height - left.max(right) >= min
}

/// Name of the restart checkpoint of a run in its output directory.
pub const RUN_CHECKPOINT: &str = "checkpoint.chk";

/// How [`run_case`] treats a checkpoint left in its output directory by an earlier,
/// interrupted run of the same case.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Restart {
    /// Continue from `checkpoint.chk` if it was written for the same configuration and
    /// initial condition and reads back intact; otherwise start over.
    #[default]
    Resume,
    /// Start from the initial condition whatever is there.
    Fresh,
}

/// Where [`run_case`] started from.
#[derive(Clone, Debug, PartialEq)]
pub enum Origin {
    /// From the initial condition: no checkpoint.
    Initial,
    /// From the checkpoint, at time `t` after `intervals` mechanics intervals.
    Resumed {
        /// Mechanics intervals already done.
        intervals: u64,
        /// Time of the checkpoint.
        t: f64,
    },
    /// From the initial condition: a checkpoint was there but not used, for the reason
    /// given (another configuration or initial condition, a corrupt file, or
    /// [`Restart::Fresh`]).
    Discarded(String),
}

/// What [`run_case`] reports while it runs.
#[derive(Clone, Copy, Debug)]
pub enum RunEvent<'a> {
    /// Before the first interval: where the run starts from.
    Started {
        /// The restart checkpoint.
        checkpoint: &'a Path,
        /// Whether it was used.
        origin: &'a Origin,
    },
    /// After each mechanics interval.
    Progress {
        /// Intervals done.
        done: u64,
        /// Intervals of the whole run.
        total: u64,
    },
}

/// Runs one coupled case from `init` (its time is reset to 0) and writes into `out`:
/// `cmax.csv`, `summary.json`, `probes.csv`, `cmax.png`, `v_peak_*.png`, `v_end.png`,
/// `w_end.png`, `deformed_grid.png`, `fields_end.vts`, and every
/// `[output] checkpoint_every` intervals the restart checkpoint `checkpoint.chk`
/// ([`RUN_CHECKPOINT`]).
///
/// With [`Restart::Resume`] a checkpoint of the same case (same configuration, same
/// initial condition) is continued from, and the outputs are bitwise those of an
/// uninterrupted run (wall times aside): the checkpoint holds the coupled state and
/// everything recorded so far (the `Cmax` series, the probe rows, the `|J - 1|` and
/// Newton statistics, the maps at the `Cmax` peaks, the time spent). `events` first
/// gets [`RunEvent::Started`], then a [`RunEvent::Progress`] per interval.
///
/// # Errors
/// Invalid configuration; numerical errors of the coupled stepper (blow-up,
/// non-convergence, inverted elements); I/O errors.
pub fn run_case(
    config: &Config,
    init: TissueState,
    out: &Path,
    restart: Restart,
    events: &mut dyn FnMut(RunEvent<'_>),
) -> Result<RunSummary> {
    match config.coupling.precision {
        Precision::F64 => run_case_in::<f64>(config, init, out, restart, events),
        Precision::F32 => run_case_in::<f32>(config, init, out, restart, events),
    }
}

/// [`run_case`] with the electrical fields in `T`.
fn run_case_in<T: Real>(
    config: &Config,
    init: TissueState,
    out: &Path,
    restart: Restart,
    events: &mut dyn FnMut(RunEvent<'_>),
) -> Result<RunSummary> {
    create_dir(out)?;
    let start = Instant::now();
    let checkpoint = out.join(RUN_CHECKPOINT);
    let (case, origin) = match (restart, checkpoint.exists()) {
        (_, false) => (Case::<T>::new(config, init, true)?, Origin::Initial),
        (Restart::Fresh, true) => (
            Case::new(config, init, true)?,
            Origin::Discarded("a fresh start was asked for".into()),
        ),
        (Restart::Resume, true) => {
            let mut case = Case::new(config, init.clone(), true)?;
            match case.resume(&checkpoint) {
                Ok(()) => {
                    let origin = Origin::Resumed {
                        intervals: case.state.intervals,
                        t: case.state.tissue.t(),
                    };
                    (case, origin)
                }
                Err(reason) => (Case::new(config, init, true)?, Origin::Discarded(reason)),
            }
        }
    };
    events(RunEvent::Started {
        checkpoint: &checkpoint,
        origin: &origin,
    });
    let simulation = case.run(Some(&checkpoint), &mut |done, total| {
        events(RunEvent::Progress { done, total })
    })?;
    simulation.write_cmax(out)?;
    simulation.write_probes(config, out)?;
    simulation.write_pictures(config, out)?;
    let mut summary = simulation.into_summary();
    summary.seconds = start.elapsed().as_secs_f64();
    write_json(&out.join("summary.json"), &summary)?;
    Ok(summary)
}

/// What [`simulate`] keeps or writes besides the summary and the `Cmax` trace.
#[derive(Clone, Copy, Debug, Default)]
pub struct SimulateOptions<'a> {
    /// Where the periodic restart checkpoint goes (every `[output] checkpoint_every`
    /// intervals); `None`: no checkpoints.
    pub checkpoint: Option<&'a Path>,
    /// Keep the potential maps at the local maxima of `Cmax`, which
    /// [`Simulation::write_pictures`] draws (`v_peak_*.png`).
    pub peak_frames: bool,
}

/// The paper's coupled stepper as a [`Config`] builds it, with the electrical fields in
/// `T` (`f64` by default).
pub type PaperStepper<T = f64> =
    CoupledStepper<AlievPanfilov<T>, PaperMaterial, LinearActivation, T>;

/// The coupled stepper of `config` in `f64` (whatever `[coupling] precision`; see
/// [`paper_stepper_in`]): Aliev–Panfilov on `[electrics]`, the paper's material of
/// `[mechanics]`, `gamma = -beta v` and the SAC of `[coupling]`.
///
/// # Errors
/// As [`CoupledStepper::try_new`]; invalid moduli or SAC parameters.
pub fn paper_stepper(config: &Config) -> Result<PaperStepper> {
    paper_stepper_in(config)
}

/// As [`paper_stepper`], with the electrical fields in `T`.
///
/// # Errors
/// As [`paper_stepper`].
pub fn paper_stepper_in<T: Real>(config: &Config) -> Result<PaperStepper<T>> {
    let cfg = &config.coupling;
    let setup = CoupledSetup {
        grid: config.electrics.grid,
        spacing: config.mechanics.spacing,
        conductivity: cfg.conductivity,
        fibres: FibreField::uniform(Vec2::new(cfg.fibre[0], cfg.fibre[1]))?,
        stepping: Stepping {
            dt: config.electrics.dt,
            mechanics_interval: cfg.mechanics_interval,
            scheme: config.electrics.scheme,
        },
        newton: config.mechanics.newton_options(),
    };
    CoupledStepper::try_new(
        &setup,
        config.electrics.model_in(),
        config.mechanics.material()?,
        LinearActivation { beta: cfg.beta },
        StretchActivatedCurrent::try_new(cfg.gs, cfg.sac)?,
    )
}

/// A finished coupled case: the final state and deformation, the recorded series and
/// the summary, before anything is written (see [`simulate`]).
pub struct Simulation {
    grid: Grid,
    mechanics_grid: Grid,
    /// The deformation of the last interval at the electrical nodes.
    deformation: Deformation,
    state: CoupledState,
    recorder: Recorder,
    summary: RunSummary,
}

/// Runs one coupled case from `init` (its time is reset to 0) to `[coupling] t_end`,
/// recording `Cmax(t)`, the probes and the area change; `progress(done, total)` is
/// called after every mechanics interval. Nothing is written except the checkpoints of
/// `options` (it never resumes from one: see [`run_case`]).
///
/// # Errors
/// As [`run_case`].
pub fn simulate(
    config: &Config,
    init: TissueState,
    options: SimulateOptions<'_>,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Simulation> {
    fn simulate_in<T: Real>(
        config: &Config,
        init: TissueState,
        options: SimulateOptions<'_>,
        progress: &mut dyn FnMut(u64, u64),
    ) -> Result<Simulation> {
        Case::<T>::new(config, init, options.peak_frames)?.run(options.checkpoint, progress)
    }
    match config.coupling.precision {
        Precision::F64 => simulate_in::<f64>(config, init, options, progress),
        Precision::F32 => simulate_in::<f32>(config, init, options, progress),
    }
}

/// A coupled case ready to run, with the electrical fields in `T`: from the initial
/// condition, or resumed.
struct Case<'a, T: Real> {
    config: &'a Config,
    stepper: PaperStepper<T>,
    state: CoupledState,
    recorder: Recorder,
    /// Intervals of the whole run.
    intervals: u64,
    /// Time spent before a resume.
    earlier: Timings,
    /// Identifies the initial condition in the checkpoints (`extra.initial_condition`).
    init_fingerprint: serde_json::Value,
    start: Instant,
}

impl<'a, T: Real> Case<'a, T> {
    fn new(config: &'a Config, init: TissueState, peak_frames: bool) -> Result<Self> {
        let start = Instant::now();
        config.validate()?;
        ensure_run_fits(config)?;
        let stepper = paper_stepper_in(config)?;
        let init_fingerprint = serde_json::json!({
            "v": format!("{:016x}", io::checkpoint::fingerprint(init.v())),
            "states": format!("{:016x}", io::checkpoint::fingerprint(init.states())),
        });
        let mut init = init;
        init.set_t(0.0);
        let state = stepper.state_from(init);
        let intervals = (config.coupling.t_end / stepper.stepping().mechanics_dt()).round() as u64;
        let recorder = Recorder::new(config, state.tissue.v(), intervals, peak_frames)?;
        Ok(Self {
            config,
            stepper,
            state,
            recorder,
            intervals,
            earlier: Timings::default(),
            init_fingerprint,
            start,
        })
    }

    /// The metadata of this case's checkpoints (time and step are the state's).
    fn metadata(&self) -> Metadata {
        Metadata::new(
            self.config.electrics.model.name(),
            self.config.electrics.grid,
            0.0,
            0,
        )
        .with_config(self.config.resolved().to_toml())
        .with_extra(serde_json::json!({ "initial_condition": self.init_fingerprint }))
    }

    /// Continues from the checkpoint at `path` if it belongs to this case; otherwise
    /// says why not (the case is then unusable: build a new one).
    fn resume(&mut self, path: &Path) -> std::result::Result<(), String> {
        let chk = Checkpoint::read(path).map_err(|e| e.to_string())?;
        let expected = self.metadata();
        if chk.meta.config != expected.config {
            return Err("it was written for another configuration".into());
        }
        if chk.meta.extra != expected.extra {
            return Err("it was written from another initial condition".into());
        }
        let decoded = CoupledState::from_checkpoint(
            &chk,
            &self.config.electrics.grid,
            self.stepper.mechanics_grid(),
            self.stepper.ionic(),
        )
        .and_then(|state| {
            if state.intervals > self.intervals {
                return Err(Error::format(
                    path,
                    format!(
                        "{} intervals done, more than the run's {}",
                        state.intervals, self.intervals
                    ),
                ));
            }
            self.stepper.resume(&state)?;
            self.earlier = self.recorder.restore(&chk, path, &state)?;
            Ok(state)
        });
        self.state = decoded.map_err(|e| e.to_string())?;
        Ok(())
    }

    /// Runs the remaining intervals, checkpointing to `checkpoint` if given.
    fn run(
        mut self,
        checkpoint: Option<&Path>,
        progress: &mut dyn FnMut(u64, u64),
    ) -> Result<Simulation> {
        let mut checkpoints = CheckpointObserver {
            meta: self.metadata(),
            recorder: &mut self.recorder,
            path: checkpoint,
            every: self.config.output.checkpoint_every,
            earlier: self.earlier,
        };
        let mut reporter = ProgressObserver {
            total: self.intervals,
            progress,
        };
        let stopped_early = self.stepper.run(
            &mut self.state,
            self.intervals,
            &mut [&mut checkpoints, &mut reporter],
        )?;
        let recorder = self.recorder;
        let count = recorder.count.max(1) as f64;
        let mut timings = self.earlier;
        timings += *self.stepper.timings();
        let cfg = &self.config.coupling;
        let summary = RunSummary {
            beta: cfg.beta,
            gs: cfg.gs,
            analysis: recorder.trace.summary()?,
            max_abs_j_minus_1: recorder.max_j,
            mean_abs_j_minus_1: recorder.mean_j_sum / count,
            newton_iterations_mean: recorder.newton_sum / count,
            intervals: self.state.intervals,
            stopped_early,
            timings,
            seconds: self.start.elapsed().as_secs_f64(),
            kernel: self.config.electrics.kernel.resolve(),
            cpu: Cpu::host().model_name.clone(),
        };
        Ok(Simulation {
            grid: *self.stepper.grid(),
            mechanics_grid: *self.stepper.mechanics_grid(),
            deformation: self.stepper.deformation().clone(),
            state: self.state,
            recorder,
            summary,
        })
    }
}

impl Simulation {
    /// The summary (`seconds`: the wall time of the simulation).
    pub fn summary(&self) -> &RunSummary {
        &self.summary
    }

    /// The recorded `Cmax(t)` series.
    pub fn trace(&self) -> &CmaxTrace {
        &self.recorder.trace
    }

    /// The final state.
    pub fn state(&self) -> &CoupledState {
        &self.state
    }

    /// The summary, consuming the simulation.
    pub fn into_summary(self) -> RunSummary {
        self.summary
    }

    /// Writes `out/cmax.csv` (see [`CmaxTrace::write_csv`]).
    ///
    /// # Errors
    /// I/O errors.
    pub fn write_cmax(&self, out: &Path) -> Result<()> {
        self.recorder.trace.write_csv(out.join("cmax.csv"))
    }

    /// Writes `out/probes.csv`: `t` and `v`, `w` at each probe of `config`, per interval.
    ///
    /// # Errors
    /// I/O errors.
    pub fn write_probes(&self, config: &Config, out: &Path) -> Result<()> {
        write_probes(
            &out.join("probes.csv"),
            &config.output.probes,
            &self.recorder.probe_rows,
        )
    }

    /// Writes the pictures into `out`: `cmax.png`, `v_peak_*.png` (only if the peak
    /// frames were kept), `v_end.png`, `w_end.png`, `deformed_grid.png`,
    /// `fields_end.vts`.
    ///
    /// # Errors
    /// Drawing or I/O errors.
    pub fn write_pictures(&self, config: &Config, out: &Path) -> Result<()> {
        write_pictures(config, self, out)
    }
}

struct ProgressObserver<'a> {
    total: u64,
    progress: &'a mut dyn FnMut(u64, u64),
}

impl Observer for ProgressObserver<'_> {
    fn observe(&mut self, sample: &Sample<'_>) -> Result<()> {
        (self.progress)(sample.state.intervals, self.total);
        Ok(())
    }
}

/// Feeds the recorder, then every `every` intervals writes the state and what the
/// recorder holds to `path`.
struct CheckpointObserver<'a> {
    recorder: &'a mut Recorder,
    path: Option<&'a Path>,
    every: u64,
    meta: Metadata,
    /// Time spent before a resume.
    earlier: Timings,
}

impl Observer for CheckpointObserver<'_> {
    fn observe(&mut self, sample: &Sample<'_>) -> Result<()> {
        self.recorder.observe(sample)?;
        let state = sample.state;
        let Some(path) = self.path else {
            return Ok(());
        };
        if self.every == 0 || !state.intervals.is_multiple_of(self.every) {
            return Ok(());
        }
        let mut timings = self.earlier;
        timings += *sample.timings;
        self.recorder
            .save(state.to_checkpoint(self.meta.clone()), &timings)
            .write(path)
    }

    fn wants_stop(&self) -> bool {
        self.recorder.extinct_long_enough()
    }
}

/// Writes a coupled or electrical state as a checkpoint (arrays `v`, `states` and, for
/// a coupled state, `displacement`).
///
/// # Errors
/// I/O errors.
pub fn write_checkpoint(
    path: &Path,
    meta: Metadata,
    tissue: &TissueState,
    displacement: Option<&[f64]>,
) -> Result<()> {
    let mut chk = Checkpoint::new(meta)
        .with_array("v", tissue.v().to_vec())
        .with_array("states", tissue.states().to_vec());
    if let Some(u) = displacement {
        chk = chk.with_array("displacement", u.to_vec());
    }
    chk.write(path)
}

/// Reads a coupled state written by [`write_checkpoint`] or
/// [`CoupledState::to_checkpoint`] (e.g. the periodic `checkpoint.chk` of a run), for
/// a model `model` (in any precision `T`) on `grid`.
///
/// # Errors
/// [`Error::Format`] for a bad file, missing arrays or another grid,
/// [`Error::ShapeMismatch`] if it does not fit `model`.
pub fn read_coupled_state<T: Real, M: IonicModel<T> + ?Sized>(
    path: &Path,
    grid: &Grid,
    mechanics_grid: &Grid,
    model: &M,
) -> Result<CoupledState> {
    CoupledState::from_checkpoint(&Checkpoint::read(path)?, grid, mechanics_grid, model)
}

fn write_pictures(config: &Config, simulation: &Simulation, out: &Path) -> Result<()> {
    let (grid, state) = (&simulation.grid, &simulation.state);
    let (recorder, analysis) = (&simulation.recorder, &simulation.summary.analysis);
    let tissue = &state.tissue;
    let w = tissue.state_field(0);
    field_png(
        &out.join("v_end.png"),
        grid,
        tissue.v(),
        &format!("v at t = {:.0}", tissue.t()),
    )?;
    field_png(
        &out.join("w_end.png"),
        grid,
        &w,
        &format!("w at t = {:.0}", tissue.t()),
    )?;
    // the frames at the first, middle and last confirmed Cmax peaks (Figs. 2-6 B-D)
    let peaks: Vec<_> = analysis.indicators.peaks.iter().map(|p| p.0).collect();
    let chosen = pick_three(&peaks);
    for (k, t) in chosen.iter().enumerate() {
        if let Some((tc, c, frame)) = recorder
            .peak_frames()
            .find(|(tc, _, _)| (tc - t).abs() < 1e-9)
        {
            field_png(
                &out.join(format!("v_peak_{}.png", k + 1)),
                grid,
                frame,
                &format!("v at Cmax peak t = {tc:.0} (Cmax = {c:.3})"),
            )?;
        }
    }
    let title = format!(
        "Cmax(t), beta = {}, Gs = {}: {}",
        config.coupling.beta,
        config.coupling.gs,
        analysis.indicators.classification.label()
    );
    plot_cmax(&out.join("cmax.png"), &recorder.trace, analysis, &title)?;
    io::deformed_grid(
        out.join("deformed_grid.png"),
        &simulation.mechanics_grid,
        &state.displacement,
        &io::DeformedGridStyle {
            labels: io::Labels::titled(format!(
                "deformed (x{}) over relaxed, t = {:.0}",
                config.output.amplify,
                tissue.t()
            )),
            amplification: config.output.amplify,
            ..Default::default()
        },
    )?;
    let deformation = &simulation.deformation;
    let mut u_fine = vec![0.0; 2 * grid.len()];
    fine_displacement(
        grid,
        &simulation.mechanics_grid,
        &state.displacement,
        &mut u_fine,
    )?;
    io::VtkFrame::new(grid)
        .displaced(&u_fine)
        .at_time(tissue.t())
        .scalar("v", tissue.v())
        .scalar("w", &w)
        .scalar("J", deformation.jacobian())
        .scalar("Ic", deformation.fibre_invariant())
        .vector("u", &u_fine)
        .write(out.join("fields_end.vts"))
}

/// Draws `Cmax(t)` of `trace` with its peaks (`analysis`) marked, titled `title`, into
/// the PNG `path` (the `cmax.png` of `run` and `analyze`; Figs. 2–6 A).
///
/// # Errors
/// Drawing or I/O errors.
pub fn plot_cmax(
    path: &Path,
    trace: &CmaxTrace,
    analysis: &crate::analysis::AnalysisSummary,
    title: &str,
) -> Result<()> {
    let samples = trace.samples();
    let t: Vec<f64> = samples.iter().map(|s| s.t).collect();
    let c: Vec<f64> = samples.iter().map(|s| s.peak.cmax).collect();
    let markers: Vec<[f64; 2]> = analysis
        .indicators
        .peaks
        .iter()
        .map(|p| [p.0, p.1])
        .collect();
    io::line_plot(
        path,
        &[io::Series::new("Cmax", &t, &c).with_markers(&markers)],
        &io::LinePlotStyle {
            labels: io::Labels::new(title, "t", "Cmax"),
            ..Default::default()
        },
    )
}

/// Prolongs the interleaved coarse displacement to the electrical grid (interleaved).
fn fine_displacement(
    grid: &Grid,
    mechanics_grid: &Grid,
    coarse: &[f64],
    fine: &mut [f64],
) -> Result<()> {
    let mut transfer =
        crate::transfer::Transfer::with_defaults(*grid, grid.nx() / mechanics_grid.nx())?;
    let mut component_fine = grid.zeros();
    for c in 0..2 {
        let component: Vec<f64> = coarse.iter().skip(c).step_by(2).copied().collect();
        transfer.prolong(&component, &mut component_fine)?;
        for (dst, &src) in fine.iter_mut().skip(c).step_by(2).zip(&component_fine) {
            *dst = src;
        }
    }
    Ok(())
}

fn pick_three(peaks: &[f64]) -> Vec<f64> {
    match peaks.len() {
        0 => vec![],
        n if n <= 3 => peaks.to_vec(),
        n => vec![peaks[0], peaks[n / 2], peaks[n - 1]],
    }
}

fn write_probes(path: &Path, probes: &[[f64; 2]], rows: &[Vec<f64>]) -> Result<()> {
    let mut text = String::from("t");
    for k in 0..probes.len() {
        text.push_str(&format!(",v{k},w{k}"));
    }
    text.push('\n');
    for row in rows {
        let line: Vec<String> = row.iter().map(|x| format!("{x}")).collect();
        text.push_str(&line.join(","));
        text.push('\n');
    }
    io::write_atomic(path, text.as_bytes())
}

/// Flat index of the node nearest to `p` (periodic).
pub fn nearest_node(grid: &Grid, p: [f64; 2]) -> usize {
    let [x0, y0] = grid.origin();
    let i = ((p[0] - x0) / grid.h()).round() as isize;
    let j = ((p[1] - y0) / grid.h()).round() as isize;
    grid.wrap(i, j)
}

fn field_png(path: &Path, grid: &Grid, values: &[f64], title: &str) -> Result<()> {
    io::heat_map(
        path,
        &Lattice::of_grid(grid),
        values,
        &HeatMapStyle::titled(title),
    )
}

fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    let mut text = serde_json::to_vec_pretty(value).map_err(|e| Error::Config(e.to_string()))?;
    text.write_all(b"\n").map_err(|e| Error::io(path, e))?;
    io::write_atomic(path, &text)
}

fn create_dir(dir: &Path) -> Result<()> {
    std::fs::create_dir_all(dir).map_err(|e| Error::io(dir, e))
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::analysis::indicators::local_maxima;

    /// Noisy oscillations of `Cmax` (period 23 samples, decaying, with secondary
    /// bumps and pseudo-random noise of amplitude `noise`).
    fn series(seed: u64, len: usize, noise: f64) -> Vec<f64> {
        let mut state = seed.wrapping_mul(6_364_136_223_846_793_005).wrapping_add(1);
        (0..len)
            .map(|k| {
                state = state
                    .wrapping_mul(6_364_136_223_846_793_005)
                    .wrapping_add(1_442_695_040_888_963_407);
                let r = (state >> 11) as f64 / (1u64 << 53) as f64 - 0.5;
                let x = k as f64 * std::f64::consts::TAU / 23.0;
                0.6 + 0.3 * x.cos() * (-(k as f64) / 400.0).exp()
                    + 0.05 * (3.0 * x).cos()
                    + noise * r
            })
            .collect()
    }

    #[test]
    fn pruned_candidates_keep_every_final_peak_and_drop_most_others() {
        let min = crate::analysis::Thresholds::default().prominence;
        for seed in 0..40 {
            let y = series(seed, 300, 0.05 * (seed % 4) as f64);
            let peaks = local_maxima(&y, min);
            // simulate the recorder: candidates confirmed one sample late, pruned
            let mut kept: Vec<usize> = Vec::new();
            let mut maxima = 0;
            for m in 3..=y.len() {
                let prefix = &y[..m];
                let (a, b, c) = (prefix[m - 3], prefix[m - 2], prefix[m - 1]);
                if b > a && c <= b {
                    maxima += 1;
                    kept.push(m - 2);
                    kept.retain(|&k| may_become_peak(prefix, k, min));
                }
                for p in &peaks {
                    if *p + 1 < m {
                        assert!(
                            may_become_peak(prefix, *p, min),
                            "seed {seed}: final peak {p} pruned at prefix {m}"
                        );
                    }
                }
            }
            for p in &peaks {
                assert!(kept.contains(p), "seed {seed}: peak {p} lost");
            }
            // the final maximum may be unconfirmable on the right: at most one extra
            assert!(
                kept.len() <= peaks.len() + 1,
                "seed {seed}: {kept:?} {peaks:?}"
            );
            if seed % 4 != 0 {
                assert!(maxima > kept.len(), "seed {seed}: nothing was pruned");
            }
        }
    }
}
