//! One coupled case of any model composition: run from an initial condition, recorded
//! ([`RunRecorder`]), checkpointed and resumed bitwise, and written out (`cmax.csv`,
//! `probes.csv`, pictures, VTK, `summary.json`).
//!
//! [`Case`] takes a built [`CoupledStepper`] — any [`IonicModel`], [`StrainEnergy`],
//! [`ActivationLaw`] and stretch-activated current — and the [`CaseSettings`] that say
//! how long it runs and what it records; [`run_case_with`] is the whole of
//! `cardiomech run` for it. The paper's case is one instance ([`super::run_case`]).

use std::path::Path;
use std::time::Instant;

use serde::{Deserialize, Serialize};

use crate::analysis::{AnalysisConfig, AnalysisSummary};
use crate::constitutive::StrainEnergy;
use crate::coupled::{CoupledState, CoupledStepper, Observer, Sample, Timings};
use crate::electrics::tissue::TissueState;
use crate::error::{Error, Result};
use crate::grid::Grid;
use crate::host::Cpu;
use crate::io::{self, Checkpoint, FolderLock, Metadata};
use crate::ionic::{IonicModel, Kernel};
use crate::kinematics::ActivationLaw;
use crate::real::Real;

use super::measurements::{ActivationSummary, Measurements, TipsSummary};
use super::models::IonicChoice;
use super::outputs::{create_dir, VtkSeries};
use super::{Config, Output, RunRecorder, Simulation};

/// Name of the restart checkpoint of a run in its output directory.
pub const RUN_CHECKPOINT: &str = "checkpoint.chk";

/// What a coupled case records and writes besides its models: the length of the run,
/// the analysis, the outputs, the labels of its summary, and the text that identifies
/// it in its checkpoints.
#[derive(Clone, Debug, PartialEq)]
pub struct CaseSettings {
    /// Length of the coupled run after the initial condition (time units; rounded to
    /// whole mechanics intervals).
    pub t_end: f64,
    /// End the run early once the activity has stayed extinct this long
    /// (`f64::INFINITY`: never; see [`super::Coupling::stop_after_extinction`]).
    pub stop_after_extinction: f64,
    /// The correlation analysis of `Cmax(t)`.
    pub analysis: AnalysisConfig,
    /// Probes, picture options and the checkpoint interval.
    pub output: Output,
    /// Contraction ratio reported in the summary and the `Cmax` plot's title.
    pub beta: f64,
    /// SAC conductance reported likewise.
    pub gs: f64,
    /// Identifies the case's configuration in its checkpoints: a checkpoint is resumed
    /// only by a case with the same identity (and the same initial condition and ionic
    /// model name). For a case of your own models, put their parameters in it.
    pub identity: String,
    /// The Aliev–Panfilov kernel variant reported in the summary (`None` for other
    /// models).
    pub kernel: Option<Kernel>,
}

impl CaseSettings {
    /// The settings of the paper's case of `config`: `[coupling]` `t_end`,
    /// `stop_after_extinction`, `beta` and `gs`, `[analysis]`, `[output]`, the resolved
    /// configuration's TOML as identity ([`Config::resolved`]) and its resolved kernel.
    pub fn from_config(config: &Config) -> Self {
        let coupling = &config.coupling;
        Self {
            t_end: coupling.t_end,
            stop_after_extinction: coupling.stop_after_extinction,
            analysis: config.analysis,
            output: config.output.clone(),
            beta: config.beta(),
            gs: config.gs(),
            identity: config.resolved().to_toml(),
            kernel: matches!(config.ionic, IonicChoice::AlievPanfilov(_))
                .then(|| config.tissue.kernel.resolve()),
        }
    }

    /// Checks the settings for a run on the electrical `grid` with mechanics solves
    /// every `mechanics_dt`: `t_end` positive and at least one interval long (rounded),
    /// `stop_after_extinction >= 0`, the probes inside the grid.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the key.
    pub fn validate(&self, grid: &Grid, mechanics_dt: f64) -> Result<()> {
        crate::error::ensure_positive("t_end", self.t_end)?;
        if self.stop_after_extinction.is_nan() || self.stop_after_extinction < 0.0 {
            return Err(Error::InvalidParameter {
                name: "stop_after_extinction",
                value: self.stop_after_extinction,
                reason: "must be >= 0 (inf: never stop early)",
            });
        }
        if self.intervals(mechanics_dt) < 1 {
            return Err(Error::InvalidParameter {
                name: "t_end",
                value: self.t_end,
                reason: "shorter than half a mechanics interval ([coupling] mechanics_interval x [tissue] dt): the run would simulate nothing",
            });
        }
        let delay = self.output.tip_delay_intervals(mechanics_dt)?;
        crate::host::ensure_memory(
            "[output] tip_delay: the delayed potential maps",
            (delay as u64).saturating_mul(grid.len() as u64),
            8,
        )?;
        self.output.validate(grid)
    }

    /// Mechanics intervals of the run: `t_end / mechanics_dt`, rounded.
    pub fn intervals(&self, mechanics_dt: f64) -> u64 {
        (self.t_end / mechanics_dt).round() as u64
    }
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
    pub analysis: AnalysisSummary,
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
    pub timings: Timings,
    /// Total wall time (seconds).
    pub seconds: f64,
    /// The Aliev–Panfilov kernel variant that ran (absent for other models).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kernel: Option<Kernel>,
    /// The CPU the run (or its last part, after a resume) ran on (brand string).
    #[serde(default)]
    pub cpu: String,
    /// The configured length of the run (`[coupling] t_end`, time units).
    #[serde(default)]
    pub t_end: f64,
    /// Version of cardiomech that wrote the summary.
    #[serde(default)]
    pub version: String,
    /// The spiral tips (absent when `[output] tips = false`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tips: Option<TipsSummary>,
    /// The activation and conduction velocity (absent when `[output] activation =
    /// false`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub activation: Option<ActivationSummary>,
}

/// How [`run_case_with`] treats a checkpoint left in its output directory by an
/// earlier, interrupted run of the same case.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Restart {
    /// Continue from `checkpoint.chk` if it was written for the same configuration and
    /// initial condition and reads back intact; otherwise start over.
    #[default]
    Resume,
    /// Start from the initial condition even if `checkpoint.chk` holds an interrupted
    /// run of the same case.
    Fresh,
    /// Start from the initial condition and replace whatever the folder holds, the
    /// results of another case included (which the other two refuse to overwrite).
    Replace,
}

/// Where [`run_case_with`] started from.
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

/// What [`run_case_with`] reports while it runs.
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

/// Runs one coupled case of the stepper that `build` makes, from `init` (its time is
/// reset to 0), and writes into `out`: `cmax.csv`, `summary.json`, `probes.csv`,
/// `cmax.png`, `v_peak_*.png`, `v_end.png`, `w_end.png` (the first ionic state),
/// `deformed_grid.png`, `fields_end.vts`, and every `[output] checkpoint_every`
/// intervals the restart checkpoint `checkpoint.chk` ([`RUN_CHECKPOINT`]).
///
/// With [`Restart::Resume`] a checkpoint of the same case (same
/// [`CaseSettings::identity`], initial condition and ionic model) is continued from,
/// and the outputs are bitwise those of an uninterrupted run (wall times aside): the
/// checkpoint holds the coupled state and everything recorded so far (the `Cmax`
/// series, the probe rows, the `|J - 1|` and Newton statistics, the maps at the `Cmax`
/// peaks, the time spent). `build` is called once, or twice when a checkpoint is found
/// unusable. `events` first gets [`RunEvent::Started`], then a [`RunEvent::Progress`]
/// per interval.
///
/// # Errors
/// Invalid settings; errors of `build`; numerical errors of the coupled stepper
/// (blow-up, non-convergence, inverted elements); I/O errors.
pub fn run_case_with<T, M, E, A>(
    build: &mut dyn FnMut() -> Result<CoupledStepper<M, E, A, T>>,
    settings: &CaseSettings,
    init: TissueState,
    out: &Path,
    restart: Restart,
    events: &mut dyn FnMut(RunEvent<'_>),
) -> Result<RunSummary>
where
    T: Real,
    M: IonicModel<T>,
    E: StrainEnergy,
    A: ActivationLaw,
{
    run_case_observed_with(build, settings, init, out, restart, events, &mut [])
        .map(Simulation::into_summary)
}

/// [`run_case_with`], with the caller's `observers`
/// called after every interval as in [`Case::run_observed`] (an observer's error stops
/// the run, leaving the last periodic checkpoint in `out`); returns the finished
/// simulation, its outputs written.
///
/// # Errors
/// As [`run_case_with`], and the observers' errors.
pub fn run_case_observed_with<T, M, E, A>(
    build: &mut dyn FnMut() -> Result<CoupledStepper<M, E, A, T>>,
    settings: &CaseSettings,
    init: TissueState,
    out: &Path,
    restart: Restart,
    events: &mut dyn FnMut(RunEvent<'_>),
    observers: &mut [&mut dyn Observer],
) -> Result<Simulation>
where
    T: Real,
    M: IonicModel<T>,
    E: StrainEnergy,
    A: ActivationLaw,
{
    let _lock = FolderLock::try_acquire(out)?;
    run_case_locked(build, settings, init, out, restart, events, observers)
}

/// [`run_case_observed_with`] for a caller that holds the lock of `out`.
pub(super) fn run_case_locked<T, M, E, A>(
    build: &mut dyn FnMut() -> Result<CoupledStepper<M, E, A, T>>,
    settings: &CaseSettings,
    init: TissueState,
    out: &Path,
    restart: Restart,
    events: &mut dyn FnMut(RunEvent<'_>),
    observers: &mut [&mut dyn Observer],
) -> Result<Simulation>
where
    T: Real,
    M: IonicModel<T>,
    E: StrainEnergy,
    A: ActivationLaw,
{
    create_dir(out)?;
    let checkpoint = out.join(RUN_CHECKPOINT);
    if restart != Restart::Replace {
        ensure_not_another_case(&checkpoint, &settings.identity)?;
    }
    let mut fresh = |init| Case::new(build()?, init, settings.clone(), true);
    let (case, origin) = match (restart, checkpoint.exists()) {
        (_, false) => (fresh(init)?, Origin::Initial),
        (Restart::Fresh, true) => (
            fresh(init)?,
            Origin::Discarded("a fresh start was asked for".into()),
        ),
        (Restart::Replace, true) => (
            fresh(init)?,
            Origin::Discarded("replacing the folder's results was asked for".into()),
        ),
        (Restart::Resume, true) => {
            let mut case = fresh(init.clone())?;
            match case.resume(&checkpoint) {
                Ok(()) => {
                    let origin = Origin::Resumed {
                        intervals: case.state.intervals,
                        t: case.state.tissue.t(),
                    };
                    (case, origin)
                }
                Err(reason) => (fresh(init)?, Origin::Discarded(reason)),
            }
        }
    };
    events(RunEvent::Started {
        checkpoint: &checkpoint,
        origin: &origin,
    });
    let progress = &mut |done, total| events(RunEvent::Progress { done, total });
    let mut series = VtkSeries::new(
        out,
        settings.output.vtk_every,
        case.stepper.stepping().mechanics_dt(),
        case.stepper.ionic().state_names(),
        case.stepper.grid(),
        case.stepper.mechanics_grid(),
    )?;
    let mut all: Vec<&mut dyn Observer> = Vec::new();
    if let Some(series) = series.as_mut() {
        all.push(series);
    }
    for observer in observers.iter_mut() {
        all.push(&mut **observer);
    }
    let mut simulation = case.run_observed(Some(&checkpoint), progress, &mut all)?;
    simulation.write_all(out)?;
    Ok(simulation)
}

/// Refuses to run over the results of another case: a readable `checkpoint` written
/// for a case of another identity. (An unreadable one is not evidence of anything and
/// is discarded as before.)
///
/// # Errors
/// [`Error::Config`] naming the folder and the way out.
fn ensure_not_another_case(checkpoint: &Path, identity: &str) -> Result<()> {
    match checkpoint.exists().then(|| Checkpoint::read(checkpoint)) {
        Some(Ok(chk)) if !same_identity(&chk.meta.config, identity) => {
            Err(another_case(checkpoint))
        }
        _ => Ok(()),
    }
}

/// Whether two identities ([`CaseSettings::identity`]) are one case's: the same text,
/// or two configurations that read as the same ([`Config::from_toml_str`]), so that a
/// checkpoint written in an older layout of the configuration (`[electrics]`) resumes.
fn same_identity(a: &str, b: &str) -> bool {
    a == b
        || matches!(
            (Config::from_toml_str(a), Config::from_toml_str(b)),
            (Ok(x), Ok(y)) if x == y
        )
}

/// The error of a run whose folder holds the results of another case (`evidence`: the
/// file that says so).
pub(super) fn another_case(evidence: &Path) -> Error {
    let dir = evidence.parent().unwrap_or(evidence);
    Error::Config(format!(
        "{} holds the results of another case ({} differs from this run's configuration); give another --out, or --force to replace them",
        dir.display(),
        evidence.file_name().map_or("a file".into(), |n| n.to_string_lossy()),
    ))
}

/// A coupled case ready to run, with the electrical fields in `T`: a stepper of any
/// models, its state (from the initial condition, or resumed from a checkpoint), and
/// its [`RunRecorder`].
pub struct Case<M, E, A, T: Real = f64> {
    settings: CaseSettings,
    stepper: CoupledStepper<M, E, A, T>,
    state: CoupledState,
    recorder: RunRecorder,
    measurements: Measurements,
    /// Intervals of the whole run.
    intervals: u64,
    /// Time spent before a resume.
    earlier: Timings,
    /// Identifies the initial condition in the checkpoints (`extra.initial_condition`).
    init_fingerprint: serde_json::Value,
    start: Instant,
}

impl<T: Real, M: IonicModel<T>, E: StrainEnergy, A: ActivationLaw> Case<M, E, A, T> {
    /// A case of `stepper` from the electrical state `init` (its time is reset to 0;
    /// the tissue at rest mechanically), recorded as `settings` say, keeping the maps at
    /// the `Cmax` peaks for the pictures if `peak_frames`.
    ///
    /// # Errors
    /// Invalid settings ([`CaseSettings::validate`]); an `init` that does not fit the
    /// stepper's grid or model.
    pub fn new(
        stepper: CoupledStepper<M, E, A, T>,
        init: TissueState,
        settings: CaseSettings,
        peak_frames: bool,
    ) -> Result<Self> {
        let start = Instant::now();
        let mechanics_dt = stepper.stepping().mechanics_dt();
        settings.validate(stepper.grid(), mechanics_dt)?;
        let (nodes, n_states) = (stepper.grid().len(), stepper.ionic().n_states());
        crate::error::ensure_counts([
            ("the initial condition's v", nodes, init.v().len()),
            (
                "the initial condition's ionic states",
                nodes * n_states,
                init.states().len(),
            ),
        ])?;
        let init_fingerprint = serde_json::json!({
            "v": format!("{:016x}", io::checkpoint::fingerprint(init.v())),
            "states": format!("{:016x}", io::checkpoint::fingerprint(init.states())),
        });
        let mut init = init;
        init.set_t(0.0);
        let state = stepper.state_from(init);
        let intervals = settings.intervals(mechanics_dt);
        let recorder = RunRecorder::new(
            stepper.grid(),
            state.tissue.v(),
            &settings,
            intervals,
            peak_frames,
        )?;
        let mut measurements = Measurements::new(
            &settings.output,
            stepper.grid(),
            stepper.mechanics_grid(),
            stepper.ionic().recovery_state(),
            stepper.conduction(),
            mechanics_dt,
        )?;
        measurements.start(&state.tissue)?;
        Ok(Self {
            settings,
            stepper,
            state,
            recorder,
            measurements,
            intervals,
            earlier: Timings::default(),
            init_fingerprint,
            start,
        })
    }

    /// The state the case continues from.
    pub fn state(&self) -> &CoupledState {
        &self.state
    }

    /// The metadata of this case's checkpoints (time and step are the state's).
    fn metadata(&self) -> Metadata {
        Metadata::new(self.stepper.ionic().name(), *self.stepper.grid(), 0.0, 0)
            .with_config(self.settings.identity.clone())
            .with_extra(serde_json::json!({ "initial_condition": self.init_fingerprint }))
    }

    /// Continues from the checkpoint at `path` if it belongs to this case (same
    /// identity, initial condition and ionic model, and at most the run's intervals
    /// done); otherwise says why not, and the case is unchanged.
    ///
    /// # Errors
    /// The reason the checkpoint was not used, as a sentence.
    pub fn resume(&mut self, path: &Path) -> std::result::Result<(), String> {
        let chk = Checkpoint::read(path).map_err(|e| e.to_string())?;
        let expected = self.metadata();
        if !same_identity(&chk.meta.config, &expected.config) {
            return Err("it was written for another configuration".into());
        }
        if chk.meta.extra != expected.extra {
            return Err("it was written from another initial condition".into());
        }
        if chk.meta.model != expected.model {
            return Err(format!(
                "it was written for the ionic model {}, not {}",
                chk.meta.model, expected.model
            ));
        }
        self.resume_from(&chk, path).map_err(|e| e.to_string())
    }

    /// Decodes everything from `chk` first, then takes it: on error the case is
    /// unchanged (the stepper back at the case's own state).
    fn resume_from(&mut self, chk: &Checkpoint, path: &Path) -> Result<()> {
        let (stepper, intervals) = (&self.stepper, self.intervals);
        let state = CoupledState::from_checkpoint(
            chk,
            stepper.grid(),
            stepper.mechanics_grid(),
            stepper.ionic(),
        )?;
        if state.intervals > intervals {
            let reason = format!(
                "{} intervals done, more than the run's {intervals}",
                state.intervals
            );
            return Err(Error::format(path, reason));
        }
        let measurements = self.measurements.restored(chk, path)?;
        let earlier = self
            .stepper
            .resume(&state)
            .and_then(|()| self.recorder.restore(chk, path, &state));
        match earlier {
            Ok(earlier) => {
                (self.state, self.measurements, self.earlier) = (state, measurements, earlier);
                Ok(())
            }
            Err(e) => {
                self.stepper.resume(&self.state)?;
                Err(e)
            }
        }
    }

    /// Advances `intervals` more mechanics intervals, recording them (and past the
    /// run's `t_end` if asked: the recording grows), calling `observers` after the
    /// recording; returns whether the recorder asked to stop (the activity extinct for
    /// `stop_after_extinction`). For callers that step a case themselves
    /// (e.g. from Python); [`Case::run`] runs it to its end.
    ///
    /// # Errors
    /// Numerical errors of the stepper and the observers' errors: the case then holds
    /// the state of the last completed interval.
    pub fn advance(&mut self, intervals: u64, observers: &mut [&mut dyn Observer]) -> Result<bool> {
        let target = self.state.intervals.saturating_add(intervals);
        self.advance_to(target, None, &mut |_, _| {}, observers)
    }

    /// Writes the state and everything recorded (the restart checkpoint of
    /// `cardiomech run`, `docs/outputs.md`) to `path`, atomically.
    ///
    /// # Errors
    /// I/O errors.
    pub fn write_checkpoint(&self, path: &Path) -> Result<()> {
        let mut timings = self.earlier;
        timings += *self.stepper.timings();
        let meta = self.metadata();
        save_case(
            &self.recorder,
            &self.measurements,
            &self.state,
            meta,
            &timings,
        )
        .write(path)
    }

    /// The stepper (grids, models, the deformation of the last interval).
    pub fn stepper(&self) -> &CoupledStepper<M, E, A, T> {
        &self.stepper
    }

    /// The recording so far.
    pub fn recorder(&self) -> &RunRecorder {
        &self.recorder
    }

    /// The tips, ECG and activation so far.
    pub fn measurements(&self) -> &Measurements {
        &self.measurements
    }

    /// Runs to the interval `target`, checkpointing to `checkpoint` every `[output]
    /// checkpoint_every` intervals, `progress(done, total)` after every interval.
    fn advance_to(
        &mut self,
        target: u64,
        checkpoint: Option<&Path>,
        progress: &mut dyn FnMut(u64, u64),
        observers: &mut [&mut dyn Observer],
    ) -> Result<bool> {
        let mut reporter = ProgressObserver {
            total: self.intervals,
            progress,
        };
        let mut others: Vec<&mut dyn Observer> = vec![&mut reporter];
        for observer in observers.iter_mut() {
            others.push(&mut **observer);
        }
        let mut checkpoints = CheckpointObserver {
            meta: self.metadata(),
            recorder: &mut self.recorder,
            measurements: &mut self.measurements,
            others,
            path: checkpoint,
            every: self.settings.output.checkpoint_every,
            earlier: self.earlier,
        };
        self.stepper
            .run(&mut self.state, target, &mut [&mut checkpoints])
    }

    /// Runs the remaining intervals, checkpointing to `checkpoint` (if given) every
    /// `[output] checkpoint_every` intervals; `progress(done, total)` is called after
    /// every interval.
    ///
    /// # Errors
    /// Numerical errors of the stepper, I/O errors of the checkpoints.
    pub fn run(
        self,
        checkpoint: Option<&Path>,
        progress: &mut dyn FnMut(u64, u64),
    ) -> Result<Simulation> {
        self.run_observed(checkpoint, progress, &mut [])
    }

    /// [`Case::run`], with the caller's `observers` called after every interval too
    /// (after the recorder, before that interval's periodic checkpoint is written, so a
    /// run resumed after a kill has shown them every interval; they do not enter the
    /// checkpoints, so an observer that must survive a resume keeps its own state).
    ///
    /// # Errors
    /// As [`Case::run`], and the observers' errors.
    pub fn run_observed(
        mut self,
        checkpoint: Option<&Path>,
        progress: &mut dyn FnMut(u64, u64),
        observers: &mut [&mut dyn Observer],
    ) -> Result<Simulation> {
        let stopped_early = self.advance_to(self.intervals, checkpoint, progress, observers)?;
        let (recorder, measurements) = (self.recorder, self.measurements);
        let mut timings = self.earlier;
        timings += *self.stepper.timings();
        let summary = RunSummary {
            beta: self.settings.beta,
            gs: self.settings.gs,
            analysis: recorder.trace().summary()?,
            max_abs_j_minus_1: recorder.max_abs_j_minus_1(),
            mean_abs_j_minus_1: recorder.mean_abs_j_minus_1(),
            newton_iterations_mean: recorder.newton_iterations_mean(),
            intervals: self.state.intervals,
            stopped_early,
            timings,
            seconds: self.start.elapsed().as_secs_f64(),
            kernel: self.settings.kernel,
            cpu: Cpu::host().model_name.clone(),
            t_end: self.settings.t_end,
            version: env!("CARGO_PKG_VERSION").into(),
            tips: measurements.tips_summary(),
            activation: measurements.activation_summary()?,
        };
        Ok(Simulation {
            state_names: self.stepper.ionic().state_names().to_vec(),
            grid: *self.stepper.grid(),
            mechanics_grid: *self.stepper.mechanics_grid(),
            deformation: self.stepper.deformation().clone(),
            state: self.state,
            recorder,
            measurements,
            summary,
            settings: self.settings,
            start: self.start,
        })
    }
}

/// Calls `progress(done, total)` after every interval.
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

/// Feeds the recorder and the measurements, calls the `others`, then every `every`
/// intervals writes the state and what the recorder and measurements hold to `path`: an
/// interval is in a checkpoint only once every observer has seen it, so a run killed at
/// any moment and resumed has shown every interval to every observer.
struct CheckpointObserver<'a> {
    recorder: &'a mut RunRecorder,
    measurements: &'a mut Measurements,
    others: Vec<&'a mut dyn Observer>,
    path: Option<&'a Path>,
    every: u64,
    meta: Metadata,
    /// Time spent before a resume.
    earlier: Timings,
}

impl Observer for CheckpointObserver<'_> {
    /// The recorder, the measurements and the other observers see the interval, then
    /// the checkpoint is written if the interval is one of every `every`, or if an
    /// observer asked to stop ([`Error::Interrupted`]: the others still see the
    /// interval, so a resumed run has shown every observer every interval).
    fn observe(&mut self, sample: &Sample<'_>) -> Result<()> {
        self.recorder.observe(sample)?;
        self.measurements.observe(sample)?;
        let mut interrupted = None;
        for observer in &mut self.others {
            match observer.observe(sample) {
                Err(e @ Error::Interrupted { .. }) => {
                    interrupted.get_or_insert(e);
                }
                other => other?,
            }
        }
        let state = sample.state;
        let due = state.intervals.is_multiple_of(self.every.max(1)) || interrupted.is_some();
        if let (Some(path), true, true) = (self.path, self.every > 0, due) {
            let mut timings = self.earlier;
            timings += *sample.timings;
            save_case(
                self.recorder,
                self.measurements,
                state,
                self.meta.clone(),
                &timings,
            )
            .write(path)?;
        }
        interrupted.map_or(Ok(()), Err)
    }

    fn wants_stop(&self) -> bool {
        self.recorder.wants_stop() || self.others.iter().any(|o| o.wants_stop())
    }
}

/// The checkpoint of a case: its state with `meta`, then what the recorder and the
/// measurements hold, and the time spent.
fn save_case(
    recorder: &RunRecorder,
    measurements: &Measurements,
    state: &CoupledState,
    meta: Metadata,
    timings: &Timings,
) -> Checkpoint {
    measurements.save(recorder.save(state.to_checkpoint(meta), timings))
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The identity of the run β = Gs = 0.15 that the version before the split of
    /// `[electrics]` wrote in its checkpoint (on a CPU whose `auto` kernel is `divide`).
    const BEFORE_THE_SPLIT: &str =
        include_str!("../../tests/data/electrics_layout/run_identity.toml");

    #[test]
    fn a_checkpoint_of_the_electrics_layout_is_of_the_same_case() {
        let mut config = Config::default();
        config.tissue.kernel = Kernel::Divide;
        let identity = CaseSettings::from_config(&config).identity;
        assert_ne!(identity, BEFORE_THE_SPLIT);
        assert!(same_identity(BEFORE_THE_SPLIT, &identity));
        config.set_gs(0.2);
        let other = CaseSettings::from_config(&config).identity;
        assert!(!same_identity(BEFORE_THE_SPLIT, &other));
        // identities that are not configurations compare as text
        assert!(same_identity("my case", "my case"));
        assert!(!same_identity("my case", "my case 2"));
    }
}
