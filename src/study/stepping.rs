//! A coupled case of a [`Config`] advanced by its caller: [`SteppedCase`].

use std::path::Path;

use crate::constitutive::StrainEnergy;
use crate::coupled::{CoupledState, CoupledStepper, Observer, Timings};
use crate::electrics::tissue::TissueState;
use crate::error::{Error, Result};
use crate::grid::Grid;
use crate::io::{self, Checkpoint, Metadata};
use crate::ionic::IonicModel;
use crate::kinematics::ActivationLaw;
use crate::real::Real;
use crate::transfer::Deformation;

use super::models::{with_stepper, StepperVisitor};
use super::{ensure_run_fits, CaseSettings, Config, RunRecorder};

/// The coupled case of a [`Config`], of whatever models it chooses, behind one
/// type-erased handle, advanced by the caller some mechanics intervals at a time, with
/// its fields readable in between and its state and recording checkpointed to and
/// restored from a file. `Send` and `Sync`, so that it can be stepped on another thread
/// than the one that built it, and held by objects shared between threads.
///
/// It records exactly what [`super::Case`] records (a [`RunRecorder`] fed after every
/// interval), through the same [`CoupledStepper::run`], so its `Cmax` series and states
/// are bitwise those of `cardiomech run` of the same configuration, however the
/// intervals are split into calls; unlike a run it has no end (`[coupling] t_end` only
/// sizes the recording) and does not stop when the activity dies out.
pub struct SteppedCase {
    inner: Box<dyn Steppable + Send + Sync>,
}

impl std::fmt::Debug for SteppedCase {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SteppedCase")
            .field("t", &self.state().tissue.t())
            .field("intervals", &self.state().intervals)
            .finish_non_exhaustive()
    }
}

impl SteppedCase {
    /// The case of `config` from the electrical state `init` (its time is reset to 0;
    /// the tissue at rest mechanically), after the checks of a run ([`Config::validate`],
    /// [`ensure_run_fits`]).
    ///
    /// # Errors
    /// An invalid configuration; an `init` that does not fit its grid or ionic model;
    /// the errors of building the stepper ([`crate::coupled::CoupledStepper::try_new`]).
    pub fn new(config: &Config, init: TissueState) -> Result<Self> {
        config.validate()?;
        ensure_run_fits(config)?;
        let settings = CaseSettings {
            stop_after_extinction: f64::INFINITY,
            ..CaseSettings::from_config(config)
        };
        let inner = with_stepper(config, Build { settings, init })?;
        Ok(Self { inner })
    }

    /// Advances `intervals` more mechanics intervals (`[coupling] mechanics_interval`
    /// electrical steps each), recording every one and calling the `observers` after
    /// the recorder; the mechanics of the next interval is solved while they run, as in
    /// [`CoupledStepper::run`].
    ///
    /// # Errors
    /// The stepper's numerical errors (blow-up, non-convergence, inverted elements) and
    /// the observers' errors: the case then holds the state of the last completed
    /// interval.
    pub fn advance(&mut self, intervals: u64, observers: &mut [&mut dyn Observer]) -> Result<()> {
        self.inner.advance(intervals, observers)
    }

    /// The current state (time, `v`, ionic states, displacement, intervals done).
    pub fn state(&self) -> &CoupledState {
        self.inner.parts().state
    }

    /// The deformation of the last interval at the electrical nodes (`J`, `Ic`; the
    /// identity before the first interval).
    pub fn deformation(&self) -> &Deformation {
        self.inner.parts().deformation
    }

    /// The recording so far: `Cmax(t)` from `t = 0`, probes, `|J - 1|` and Newton
    /// statistics.
    pub fn recorder(&self) -> &RunRecorder {
        self.inner.parts().recorder
    }

    /// The electrical grid.
    pub fn grid(&self) -> &Grid {
        self.inner.parts().grid
    }

    /// The mechanics grid.
    pub fn mechanics_grid(&self) -> &Grid {
        self.inner.parts().mechanics_grid
    }

    /// The time of one mechanics interval, `[coupling] mechanics_interval x
    /// [electrics] dt`.
    pub fn mechanics_dt(&self) -> f64 {
        self.inner.parts().mechanics_dt
    }

    /// Writes the state and the recording to `path` (atomically), in the format and
    /// with the identity of the restart checkpoint of `cardiomech run`
    /// (`docs/outputs.md`).
    ///
    /// # Errors
    /// I/O errors.
    pub fn write_checkpoint(&self, path: &Path) -> Result<()> {
        self.inner.write_checkpoint(path)
    }

    /// Continues from the checkpoint at `path`, written by [`SteppedCase::write_checkpoint`]
    /// or by `cardiomech run` for the same configuration and initial condition: the
    /// state, the recording and the time spent are those of the checkpoint, and further
    /// intervals are bitwise those of the case that wrote it.
    ///
    /// # Errors
    /// [`Error::Format`] for a checkpoint of another configuration, initial condition
    /// or ionic model, or an unreadable or inconsistent one; the case is then unchanged.
    pub fn restore(&mut self, path: &Path) -> Result<()> {
        self.inner.restore(path)
    }
}

/// Borrowed views of a stepped case.
struct Parts<'a> {
    state: &'a CoupledState,
    deformation: &'a Deformation,
    recorder: &'a RunRecorder,
    grid: &'a Grid,
    mechanics_grid: &'a Grid,
    mechanics_dt: f64,
}

/// What [`SteppedCase`] does with its concrete models.
trait Steppable {
    fn advance(&mut self, intervals: u64, observers: &mut [&mut dyn Observer]) -> Result<()>;
    fn parts(&self) -> Parts<'_>;
    fn write_checkpoint(&self, path: &Path) -> Result<()>;
    fn restore(&mut self, path: &Path) -> Result<()>;
}

/// A case of concrete models: the stepper, its state, the recorder, and what its
/// checkpoints are identified by.
struct Stepped<M, E, A, T: Real> {
    stepper: CoupledStepper<M, E, A, T>,
    state: CoupledState,
    recorder: RunRecorder,
    meta: Metadata,
    /// Time spent before a restore.
    earlier: Timings,
}

/// Builds the [`Stepped`] case of the configured models, boxed.
struct Build {
    settings: CaseSettings,
    init: TissueState,
}

impl StepperVisitor for Build {
    type Output = Box<dyn Steppable + Send + Sync>;

    fn visit<T, M, E, A>(
        self,
        build: &mut dyn FnMut() -> Result<CoupledStepper<M, E, A, T>>,
    ) -> Result<Self::Output>
    where
        T: Real,
        M: IonicModel<T> + 'static,
        E: StrainEnergy + 'static,
        A: ActivationLaw + 'static,
    {
        let stepper = build()?;
        let (settings, init) = (self.settings, self.init);
        let (nodes, n_states) = (stepper.grid().len(), stepper.ionic().n_states());
        crate::error::ensure_counts([
            ("the initial condition's v", nodes, init.v().len()),
            (
                "the initial condition's ionic states",
                nodes * n_states,
                init.states().len(),
            ),
        ])?;
        let meta = checkpoint_metadata(stepper.ionic().name(), stepper.grid(), &settings, &init);
        let mut init = init;
        init.set_t(0.0);
        let state = stepper.state_from(init);
        let intervals = settings.intervals(stepper.stepping().mechanics_dt());
        let recorder = RunRecorder::new(
            stepper.grid(),
            state.tissue.v(),
            &settings,
            intervals,
            false,
        )?;
        Ok(Box::new(Stepped {
            stepper,
            state,
            recorder,
            meta,
            earlier: Timings::default(),
        }))
    }
}

/// The metadata of the checkpoints of a case of the ionic model `model` on `grid` from
/// `init` (time and step are set by the state): the case's identity as `config` and
/// the fingerprints of the initial condition as `extra`, as `cardiomech run` writes them
/// (`docs/outputs.md`).
fn checkpoint_metadata(
    model: &str,
    grid: &Grid,
    settings: &CaseSettings,
    init: &TissueState,
) -> Metadata {
    let fingerprint = |values: &[f64]| format!("{:016x}", io::checkpoint::fingerprint(values));
    Metadata::new(model, *grid, 0.0, 0)
        .with_config(settings.identity.clone())
        .with_extra(serde_json::json!({ "initial_condition": {
            "v": fingerprint(init.v()),
            "states": fingerprint(init.states()),
        }}))
}

impl<T, M, E, A> Steppable for Stepped<M, E, A, T>
where
    T: Real,
    M: IonicModel<T>,
    E: StrainEnergy,
    A: ActivationLaw,
{
    fn advance(&mut self, intervals: u64, observers: &mut [&mut dyn Observer]) -> Result<()> {
        let target = self.state.intervals.saturating_add(intervals);
        let mut all: Vec<&mut dyn Observer> = vec![&mut self.recorder];
        for observer in observers.iter_mut() {
            all.push(&mut **observer);
        }
        self.stepper.run(&mut self.state, target, &mut all)?;
        Ok(())
    }

    fn parts(&self) -> Parts<'_> {
        Parts {
            state: &self.state,
            deformation: self.stepper.deformation(),
            recorder: &self.recorder,
            grid: self.stepper.grid(),
            mechanics_grid: self.stepper.mechanics_grid(),
            mechanics_dt: self.stepper.stepping().mechanics_dt(),
        }
    }

    fn write_checkpoint(&self, path: &Path) -> Result<()> {
        let mut timings = self.earlier;
        timings += *self.stepper.timings();
        self.recorder
            .save(self.state.to_checkpoint(self.meta.clone()), &timings)
            .write(path)
    }

    fn restore(&mut self, path: &Path) -> Result<()> {
        let chk = Checkpoint::read(path)?;
        ensure_same_case(&chk, &self.meta, path)?;
        let state = CoupledState::from_checkpoint(
            &chk,
            self.stepper.grid(),
            self.stepper.mechanics_grid(),
            self.stepper.ionic(),
        )?;
        self.stepper.resume(&state)?;
        match self.recorder.restore(&chk, path, &state) {
            Ok(earlier) => {
                self.earlier = earlier;
                self.state = state;
                Ok(())
            }
            Err(e) => {
                // back to the deformation of the state kept
                self.stepper.resume(&self.state)?;
                Err(e)
            }
        }
    }
}

/// Checks that the checkpoint `chk` (read from `path`) was written by the case whose
/// checkpoints carry `expected`: same configuration, initial condition and ionic model.
///
/// # Errors
/// [`Error::Format`] saying which differs.
fn ensure_same_case(chk: &Checkpoint, expected: &Metadata, path: &Path) -> Result<()> {
    let reason = if chk.meta.config != expected.config {
        "it was written for another configuration".to_string()
    } else if chk.meta.extra != expected.extra {
        "it was written from another initial condition".to_string()
    } else if chk.meta.model != expected.model {
        format!(
            "it was written for the ionic model {}, not {}",
            chk.meta.model, expected.model
        )
    } else {
        return Ok(());
    };
    Err(Error::format(path, reason))
}
