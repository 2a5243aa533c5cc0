//! A coupled case of a [`Config`] advanced by its caller: [`SteppedCase`].

use std::path::Path;

use crate::constitutive::StrainEnergy;
use crate::coupled::{CoupledState, CoupledStepper, Observer};
use crate::electrics::tissue::TissueState;
use crate::error::{Error, Result};
use crate::grid::Grid;
use crate::ionic::IonicModel;
use crate::kinematics::ActivationLaw;
use crate::real::Real;
use crate::transfer::Deformation;

use super::models::{with_stepper, StepperVisitor};
use super::{ensure_run_fits, Case, CaseSettings, Config, RunRecorder};

/// The coupled case of a [`Config`], of whatever models it chooses, behind one
/// type-erased handle, advanced by the caller some mechanics intervals at a time, with
/// its fields readable in between and its state and recording checkpointed to and
/// restored from a file. `Send` and `Sync`, so that it can be stepped on another thread
/// than the one that built it, and held by objects shared between threads.
///
/// It is a [`Case`] of the configured models ([`Case::advance`],
/// [`Case::write_checkpoint`], [`Case::resume`]): it records what a run records (the
/// [`RunRecorder`] and the measurements, fed after every interval) through the same
/// [`CoupledStepper::run`], so its `Cmax` series and states are bitwise those of
/// `cardiomech run` of the same configuration, however the intervals are split into
/// calls; unlike a run it may go past `[coupling] t_end` (which sizes the recording)
/// and does not stop when the activity dies out. A checkpoint it wrote past `t_end` is
/// not restored (as a run's would not be).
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
    /// [tissue] dt`.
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

/// What [`SteppedCase`] does with its concrete models: a [`Case`] of them.
trait Steppable {
    fn advance(&mut self, intervals: u64, observers: &mut [&mut dyn Observer]) -> Result<()>;
    fn parts(&self) -> Parts<'_>;
    fn write_checkpoint(&self, path: &Path) -> Result<()>;
    fn restore(&mut self, path: &Path) -> Result<()>;
}

/// Builds the [`Case`] of the configured models, boxed.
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
        Ok(Box::new(Case::new(
            build()?,
            self.init,
            self.settings,
            false,
        )?))
    }
}

impl<T, M, E, A> Steppable for Case<M, E, A, T>
where
    T: Real,
    M: IonicModel<T>,
    E: StrainEnergy,
    A: ActivationLaw,
{
    fn advance(&mut self, intervals: u64, observers: &mut [&mut dyn Observer]) -> Result<()> {
        Case::advance(self, intervals, observers).map(drop)
    }

    fn parts(&self) -> Parts<'_> {
        let stepper = self.stepper();
        Parts {
            state: self.state(),
            deformation: stepper.deformation(),
            recorder: self.recorder(),
            grid: stepper.grid(),
            mechanics_grid: stepper.mechanics_grid(),
            mechanics_dt: stepper.stepping().mechanics_dt(),
        }
    }

    fn write_checkpoint(&self, path: &Path) -> Result<()> {
        Case::write_checkpoint(self, path)
    }

    fn restore(&mut self, path: &Path) -> Result<()> {
        self.resume(path)
            .map_err(|reason| Error::format(path, reason))
    }
}
