//! The paper's study as library calls: one configuration for everything, the cached
//! rigid initial condition (`cardiomech init`), and one coupled case with its standard
//! outputs (`cardiomech run`). The CLI is a thin layer over these functions, so a Rust
//! program (or the sweep) gets exactly the same results.

use std::io::Write;
use std::path::{Path, PathBuf};
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

use crate::analysis::{AnalysisConfig, CmaxTrace};
use crate::conduction::Conductivity;
use crate::constitutive::{PaperMaterial, Vec2};
use crate::coupled::{
    CoupledSetup, CoupledState, CoupledStepper, Observer, SacForm, Sample, Stepping,
    StretchActivatedCurrent,
};
use crate::electrics::observables::{wavelengths, PhaseSingularities, UpstrokeDetector};
use crate::electrics::protocol::Prerun;
use crate::electrics::tissue::TissueState;
use crate::error::{Error, Result};
use crate::grid::Grid;
use crate::io::{self, Checkpoint, HeatMapStyle, Lattice, Metadata};
use crate::ionic::{AlievPanfilov, IonicModel};
use crate::kinematics::LinearActivation;
use crate::mechanics::MechanicsConfig;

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
        toml::from_str(&text)
            .map_err(|e| Error::Config(format!("{}: {}", path.display(), e.message())))
    }

    /// The configuration as TOML text.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("the configuration serialises to TOML")
    }

    /// The text that identifies the initial condition: the `[electrics]` table.
    fn init_key(&self) -> String {
        toml::to_string(&self.electrics).expect("the pre-run serialises to TOML")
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

/// The cached initial condition in `dir` if it was made with the same `[electrics]`
/// configuration, otherwise a fresh [`run_init`] into `dir`.
///
/// # Errors
/// As [`run_init`]; a corrupt cache file is an error (delete it to recompute).
pub fn load_or_run_init(config: &Config, dir: &Path) -> Result<TissueState> {
    let path = dir.join(INIT_STATE);
    if path.exists() {
        let chk = Checkpoint::read(&path)?;
        if chk.meta.config == config.init_key() {
            let grid = config.electrics.grid;
            let v = chk.array_of_len("v", grid.len())?.to_vec();
            let states = chk.array("states")?.to_vec();
            return TissueState::from_fields(
                &grid,
                &config.electrics.model,
                chk.meta.time,
                v,
                states,
            );
        }
    }
    run_init(config, dir).map(|(state, _)| state)
}

fn measure_spiral(config: &Config, state: &TissueState, seconds: f64) -> Result<InitSummary> {
    let grid = config.electrics.grid;
    let probe = config.output.probes.first().copied().unwrap_or([0.0, 0.0]);
    let node = nearest_node(&grid, probe);
    let mut upstrokes = UpstrokeDetector::try_new(0.5)?;
    let mut stepper = config.electrics.stepper()?;
    let mut window = state.clone();
    upstrokes.push(window.t(), window.v()[node])?;
    let steps = (PERIOD_WINDOW / stepper.dt()).round() as usize;
    for _ in 0..steps {
        stepper.step(&mut window)?;
        upstrokes.push(window.t(), window.v()[node])?;
    }
    let lambda = wavelengths(&grid, state.v(), 0.5)?;
    let mut singularities =
        PhaseSingularities::try_new(grid, PhaseSingularities::DEFAULT_REFERENCE)?;
    let tips = singularities
        .detect(state.v(), &state.state_field(0))?
        .to_vec();
    Ok(InitSummary {
        t: state.t(),
        period: upstrokes.period(),
        wavelength_x: lambda.x,
        wavelength_y: lambda.y,
        tips: tips.iter().map(|t| t.position).collect(),
        tip_charges: tips.iter().map(|t| t.charge).collect(),
        probe,
        seconds,
    })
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
    /// Wall time per part (seconds).
    #[serde(deserialize_with = "timings_from_seconds")]
    pub timings: crate::coupled::Timings,
    /// Total wall time (seconds).
    pub seconds: f64,
}

/// Reads [`crate::coupled::Timings`] back from the seconds it is serialised as.
fn timings_from_seconds<'de, D: serde::Deserializer<'de>>(
    deserializer: D,
) -> std::result::Result<crate::coupled::Timings, D::Error> {
    #[derive(Deserialize)]
    #[serde(deny_unknown_fields)]
    struct Seconds {
        electrics: f64,
        mechanics: f64,
        transfer: f64,
        analysis: f64,
    }
    let s = Seconds::deserialize(deserializer)?;
    let duration = |x: f64| Duration::try_from_secs_f64(x).map_err(serde::de::Error::custom);
    Ok(crate::coupled::Timings {
        electrics: duration(s.electrics)?,
        mechanics: duration(s.mechanics)?,
        transfer: duration(s.transfer)?,
        analysis: duration(s.analysis)?,
    })
}

/// Records the run statistics and the probes, and keeps the frames at local maxima of
/// `Cmax` for the pictures (if `peak_frames`).
struct Recorder {
    trace: CmaxTrace,
    probes: Vec<usize>,
    probe_rows: Vec<Vec<f64>>,
    max_j: f64,
    mean_j_sum: f64,
    newton_sum: f64,
    count: u64,
    peak_frames: bool,
    candidates: Vec<(f64, f64, Vec<f64>)>,
    /// Time, `Cmax` and map of the previous sample (the buffer is reused).
    previous: Option<(f64, f64)>,
    previous_map: Vec<f64>,
    rising: bool,
}

impl Observer for Recorder {
    fn observe(&mut self, sample: &Sample<'_>) -> Result<()> {
        let tissue = &sample.state.tissue;
        let peak = self.trace.record(tissue.t(), tissue.v())?;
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
            self.keep_peak_frame(tissue.t(), peak.cmax, tissue.v());
        }
        Ok(())
    }
}

impl Recorder {
    fn keep_peak_frame(&mut self, t: f64, cmax: f64, v: &[f64]) {
        // keep the frame of every local maximum of Cmax (a peak is confirmed one sample
        // late); only confirmed maxima are copied out of the reused buffer
        if let Some((t_prev, c_prev)) = self.previous {
            let was_rising = self.rising;
            self.rising = cmax > c_prev;
            if was_rising && !self.rising {
                self.candidates
                    .push((t_prev, c_prev, self.previous_map.clone()));
            }
        }
        self.previous = Some((t, cmax));
        self.previous_map.clear();
        self.previous_map.extend_from_slice(v);
    }
}

/// Runs one coupled case from `init` (its time is reset to 0) and writes into `out`:
/// `cmax.csv`, `summary.json`, `probes.csv`, `cmax.png`, `v_peak_*.png`, `v_end.png`,
/// `w_end.png`, `deformed_grid.png`, `fields_end.vts`.
///
/// # Errors
/// Invalid configuration; numerical errors of the coupled stepper (blow-up,
/// non-convergence, inverted elements); I/O errors.
pub fn run_case(
    config: &Config,
    init: TissueState,
    out: &Path,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<RunSummary> {
    create_dir(out)?;
    let start = Instant::now();
    let checkpoint = out.join("checkpoint.chk");
    let options = SimulateOptions {
        checkpoint: Some(&checkpoint),
        peak_frames: true,
    };
    let simulation = simulate(config, init, options, progress)?;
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

/// The paper's coupled stepper as a [`Config`] builds it.
type PaperStepper = CoupledStepper<AlievPanfilov, PaperMaterial, LinearActivation>;

/// A finished coupled case: the stepper, the final state, the recorded series and the
/// summary, before anything is written (see [`simulate`]).
pub struct Simulation {
    stepper: PaperStepper,
    state: CoupledState,
    recorder: Recorder,
    summary: RunSummary,
}

/// Runs one coupled case from `init` (its time is reset to 0) to `[coupling] t_end`,
/// recording `Cmax(t)`, the probes and the area change; `progress(done, total)` is
/// called after every mechanics interval. Nothing is written except the checkpoints of
/// `options`.
///
/// # Errors
/// As [`run_case`].
pub fn simulate(
    config: &Config,
    init: TissueState,
    options: SimulateOptions<'_>,
    progress: &mut dyn FnMut(u64, u64),
) -> Result<Simulation> {
    let start = Instant::now();
    let cfg = &config.coupling;
    let grid = config.electrics.grid;
    let setup = CoupledSetup {
        grid,
        spacing: config.mechanics.spacing,
        conductivity: cfg.conductivity,
        fibre: Vec2::new(cfg.fibre[0], cfg.fibre[1]),
        stepping: Stepping {
            dt: config.electrics.dt,
            mechanics_interval: cfg.mechanics_interval,
            scheme: config.electrics.scheme,
        },
        newton: config.mechanics.newton_options(),
    };
    let mut stepper = CoupledStepper::try_new(
        &setup,
        config.electrics.model,
        config.mechanics.material()?,
        LinearActivation { beta: cfg.beta },
        StretchActivatedCurrent::try_new(cfg.gs, cfg.sac)?,
    )?;
    let mut init = init;
    init.set_t(0.0);
    let mut state = stepper.state_from(init);
    let intervals = (cfg.t_end / setup.stepping.mechanics_dt()).round() as u64;
    let mut recorder = Recorder {
        trace: CmaxTrace::try_new(&grid, state.tissue.v(), &config.analysis)?,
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
        peak_frames: options.peak_frames,
        candidates: Vec::new(),
        previous: None,
        previous_map: Vec::with_capacity(grid.len()),
        rising: false,
    };
    recorder.trace.reserve(intervals as usize + 1);
    recorder.trace.record(0.0, state.tissue.v())?;
    let mut checkpoints = CheckpointObserver {
        path: options.checkpoint.map(Path::to_path_buf),
        every: config.output.checkpoint_every,
        model: config.electrics.model.name().to_string(),
        config: config.to_toml(),
    };
    let mut reporter = ProgressObserver {
        total: intervals,
        progress,
    };
    stepper.run(
        &mut state,
        intervals,
        &mut [&mut recorder, &mut checkpoints, &mut reporter],
    )?;
    let summary = RunSummary {
        beta: cfg.beta,
        gs: cfg.gs,
        analysis: recorder.trace.summary()?,
        max_abs_j_minus_1: recorder.max_j,
        mean_abs_j_minus_1: recorder.mean_j_sum / recorder.count.max(1) as f64,
        newton_iterations_mean: recorder.newton_sum / recorder.count.max(1) as f64,
        intervals: state.intervals,
        timings: *stepper.timings(),
        seconds: start.elapsed().as_secs_f64(),
    };
    Ok(Simulation {
        stepper,
        state,
        recorder,
        summary,
    })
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
        write_pictures(
            config,
            &self.stepper,
            &self.state,
            &self.recorder,
            &self.summary.analysis,
            out,
        )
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

struct CheckpointObserver {
    path: Option<PathBuf>,
    every: u64,
    model: String,
    config: String,
}

impl Observer for CheckpointObserver {
    fn observe(&mut self, sample: &Sample<'_>) -> Result<()> {
        let state = sample.state;
        let Some(path) = &self.path else {
            return Ok(());
        };
        if self.every == 0 || !state.intervals.is_multiple_of(self.every) {
            return Ok(());
        }
        let meta = Metadata::new(
            self.model.clone(),
            *sample.grid,
            state.tissue.t(),
            state.intervals,
        )
        .with_config(self.config.clone());
        write_checkpoint(path, meta, &state.tissue, Some(&state.displacement))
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

/// Reads a coupled state written by [`write_checkpoint`] (e.g. the periodic
/// `checkpoint.chk` of a run), for a model `model` on `grid`.
///
/// # Errors
/// [`Error::Format`] for a bad file or missing arrays, [`Error::ShapeMismatch`] if it
/// does not fit `grid` and `model`.
pub fn read_coupled_state<M: IonicModel + ?Sized>(
    path: &Path,
    grid: &Grid,
    mechanics_grid: &Grid,
    model: &M,
) -> Result<CoupledState> {
    let chk = Checkpoint::read(path)?;
    let v = chk.array_of_len("v", grid.len())?.to_vec();
    let states = chk.array("states")?.to_vec();
    let displacement = chk
        .array_of_len("displacement", 2 * mechanics_grid.len())?
        .to_vec();
    Ok(CoupledState {
        tissue: TissueState::from_fields(grid, model, chk.meta.time, v, states)?,
        displacement,
        intervals: chk.meta.step,
    })
}

fn write_pictures<M, E, A>(
    config: &Config,
    stepper: &CoupledStepper<M, E, A>,
    state: &CoupledState,
    recorder: &Recorder,
    analysis: &crate::analysis::AnalysisSummary,
    out: &Path,
) -> Result<()>
where
    M: IonicModel,
    E: crate::constitutive::StrainEnergy,
    A: crate::kinematics::ActivationLaw,
{
    let grid = stepper.grid();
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
            .candidates
            .iter()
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
    let samples = recorder.trace.samples();
    let t: Vec<f64> = samples.iter().map(|s| s.t).collect();
    let c: Vec<f64> = samples.iter().map(|s| s.peak.cmax).collect();
    let markers: Vec<[f64; 2]> = analysis
        .indicators
        .peaks
        .iter()
        .map(|p| [p.0, p.1])
        .collect();
    io::line_plot(
        out.join("cmax.png"),
        &[io::Series::new("Cmax", &t, &c).with_markers(&markers)],
        &io::LinePlotStyle {
            labels: io::Labels::new(
                format!(
                    "Cmax(t), beta = {}, Gs = {}: {}",
                    config.coupling.beta,
                    config.coupling.gs,
                    analysis.indicators.classification.label()
                ),
                "t",
                "Cmax",
            ),
            ..Default::default()
        },
    )?;
    io::deformed_grid(
        out.join("deformed_grid.png"),
        stepper.mechanics_grid(),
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
    let deformation = stepper.deformation();
    let mut u_fine = vec![0.0; 2 * grid.len()];
    fine_displacement(stepper, &state.displacement, &mut u_fine)?;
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

/// Prolongs the interleaved coarse displacement to the electrical grid (interleaved).
fn fine_displacement<M, E, A>(
    stepper: &CoupledStepper<M, E, A>,
    coarse: &[f64],
    fine: &mut [f64],
) -> Result<()>
where
    M: IonicModel,
    E: crate::constitutive::StrainEnergy,
    A: crate::kinematics::ActivationLaw,
{
    let mut transfer = crate::transfer::Transfer::with_defaults(
        *stepper.grid(),
        stepper.grid().nx() / stepper.mechanics_grid().nx(),
    )?;
    let mut component_fine = stepper.grid().zeros();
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
