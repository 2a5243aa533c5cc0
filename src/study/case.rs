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

use crate::constitutive::StrainEnergy;
use crate::coupled::{CoupledState, CoupledStepper, Observer, Sample, Timings};
use crate::electrics::tissue::TissueState;
use crate::error::{Error, Result};
use crate::host::Cpu;
use crate::io::{self, Checkpoint, Metadata};
use crate::ionic::IonicModel;
use crate::kinematics::ActivationLaw;
use crate::real::Real;

use super::measurements::Measurements;

use super::restart::same_identity;
use super::{CaseSettings, RunRecorder, RunSummary, Simulation};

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
