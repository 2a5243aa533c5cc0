//! The coupled electromechanical stepper (paper §4.2; `docs/coupling.md`).
//!
//! [`CoupledStepper`] composes, each swappable without touching the stepper:
//! an [`IonicModel`] (the electrics), a [`StrainEnergy`] (the tissue), an
//! [`ActivationLaw`] (`gamma(v)`), and a [`StretchActivatedCurrent`]. One call of
//! [`CoupledStepper::advance_interval`] is one mechanics interval: restrict `v`, solve the
//! quasi-static mechanics (warm-started), prolongate `F`, refresh the conduction tensor
//! `J F^-1 D F^-T` and the SAC conductance, then run the electrical steps of the interval.
//! [`CoupledStepper::run`] repeats it and hands every sample to [`Observer`]s, solving
//! the next interval's mechanics meanwhile (bitwise the same results).
//!
//! The full state is [`CoupledState`] (time, `v`, ionic states, the last two
//! displacements, intervals done): the mechanics solve is a deterministic function of
//! the activation and its initial guess (extrapolated from the last two displacements),
//! and the conduction tensor and SAC conductance are recomputed from the
//! solve at the start of every interval, so a run continued from a saved
//! [`CoupledState`] (through [`CoupledState::to_checkpoint`] /
//! [`CoupledState::from_checkpoint`] and [`CoupledStepper::resume`]) is bitwise
//! identical to one that never stopped (`tests/restart.rs`).

mod observe;
pub mod sac;
mod state;

use std::any::Any;
use std::time::{Duration, Instant};

use serde::{Deserialize, Serialize};

pub use observe::{IntervalReport, Observer, Sample, Timings};
pub use sac::{SacForm, SacSource, StretchActivatedCurrent};
pub use state::{state_arrays, CoupledState};

use crate::conduction::{Conductivity, DeformedConduction};
use crate::constitutive::StrainEnergy;
use crate::electrics::tissue::{TissueState, TissueStepper};
use crate::error::{ensure_counts, Error, Result};
use crate::fd::TensorDiffusion;
use crate::fibres::FibreField;
use crate::grid::Grid;
use crate::ionic::{IonicModel, Scheme};
use crate::kinematics::ActivationLaw;
use crate::mechanics::{NewtonOptions, NewtonReport, QuasiStatic};
use crate::real::Real;
use crate::transfer::{Deformation, Transfer};

/// Time stepping of the coupled problem: the `[coupling]` table of the configuration.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Stepping {
    /// Electrical time step (paper: 0.02).
    pub dt: f64,
    /// Electrical steps per mechanics solve (paper: 50, a mechanical step of 1).
    pub mechanics_interval: usize,
    /// Reaction scheme.
    pub scheme: Scheme,
}

impl Default for Stepping {
    fn default() -> Self {
        Self {
            dt: 0.02,
            mechanics_interval: 50,
            scheme: Scheme::SemiImplicit,
        }
    }
}

impl Stepping {
    /// Time between two mechanics solves, `dt * mechanics_interval`.
    pub fn mechanics_dt(&self) -> f64 {
        self.dt * self.mechanics_interval as f64
    }

    fn validate(&self) -> Result<()> {
        crate::error::ensure_positive("dt", self.dt)?;
        if self.mechanics_interval == 0 {
            return Err(Error::InvalidParameter {
                name: "mechanics_interval",
                value: 0.0,
                reason: "must be >= 1 electrical step",
            });
        }
        Ok(())
    }
}

/// The parts of a coupled problem that are not the swappable models.
#[derive(Clone, Debug)]
pub struct CoupledSetup {
    /// Electrical grid.
    pub grid: Grid,
    /// Mechanics nodes every `spacing` electrical nodes.
    pub spacing: usize,
    /// Conductivity model (fixed `D` or following the fibres).
    pub conductivity: Conductivity,
    /// Fibre field on the electrical grid: uniform (the paper: `(1, 0)`) or one
    /// direction per electrical node; the mechanics grid takes the directions at its
    /// own nodes (every `spacing`-th electrical node).
    pub fibres: FibreField,
    /// Time stepping.
    pub stepping: Stepping,
    /// Newton options of the mechanics.
    pub newton: NewtonOptions,
}

/// The coupled electromechanical stepper, with the electrical fields in the float type
/// `T` (`f64` by default; `f32` halves the electrics' memory traffic).
///
/// The state a caller sees ([`CoupledState`]) is `f64` whatever `T`: for `T = f32` the
/// stepper rounds the potential and ionic states to `f32` at the start of each
/// interval's electrical steps and widens them back at the end (both exact after the
/// first interval, so a checkpoint and restart stay bitwise); the restriction, the
/// mechanics, the transfer and the observers work in `f64`.
pub struct CoupledStepper<M, E, A, T: Real = f64> {
    tissue: TissueStepper<M, TensorDiffusion<T>, T>,
    /// The electrical state in `T` during an interval's steps (unused for `f64`).
    working: Option<TissueState<T>>,
    solver: MechanicsSolver<E, A>,
    sac: SacSource<T>,
    transfer: Transfer,
    conduction: DeformedConduction,
    fibres: FibreField,
    deformation: Deformation,
    stepping: Stepping,
    ux: Vec<f64>,
    uy: Vec<f64>,
    timings: Timings,
}

impl<T: Real, M: IonicModel<T>, E: StrainEnergy, A: ActivationLaw> CoupledStepper<M, E, A, T> {
    /// Plans a coupled stepper.
    ///
    /// # Errors
    /// Invalid stepping or conductivity, a spacing that does not divide the grid, an
    /// unsupported scheme or an unstable `dt` ([`Error::UnstableTimeStep`]).
    pub fn try_new(
        setup: &CoupledSetup,
        ionic: M,
        energy: E,
        activation: A,
        sac: StretchActivatedCurrent,
    ) -> Result<Self> {
        setup.stepping.validate()?;
        let grid = setup.grid;
        let transfer = Transfer::with_defaults(grid, setup.spacing)?;
        let coarse = *transfer.coarse();
        let fibres = setup.fibres.clone();
        let conduction = DeformedConduction::try_new(grid, setup.conductivity, fibres.clone())?;
        let mechanics_fibres = fibres.restricted(&grid, &coarse, setup.spacing)?;
        let rigid = conduction.rigid_operator()?.to_precision();
        let tissue =
            TissueStepper::try_new(ionic, rigid, setup.stepping.scheme, setup.stepping.dt)?;
        let mechanics = QuasiStatic::try_new(coarse, energy, mechanics_fibres, setup.newton)?;
        Ok(Self {
            tissue,
            working: None,
            solver: MechanicsSolver {
                mechanics,
                activation,
                v_coarse: coarse.zeros(),
                gamma: coarse.zeros(),
            },
            sac: SacSource::new(sac, &grid),
            transfer,
            conduction,
            fibres,
            deformation: Deformation::identity(grid),
            stepping: setup.stepping,
            ux: coarse.zeros(),
            uy: coarse.zeros(),
            timings: Timings::default(),
        })
    }

    /// The electrical grid.
    pub fn grid(&self) -> &Grid {
        self.tissue.grid()
    }

    /// The mechanics grid.
    pub fn mechanics_grid(&self) -> &Grid {
        self.transfer.coarse()
    }

    /// The time stepping.
    pub fn stepping(&self) -> &Stepping {
        &self.stepping
    }

    /// The ionic model.
    pub fn ionic(&self) -> &M {
        self.tissue.model()
    }

    /// The conduction in the deformed tissue (its conductivity and fibres).
    pub fn conduction(&self) -> &DeformedConduction {
        &self.conduction
    }

    /// The deformation at the electrical nodes used by the current interval.
    pub fn deformation(&self) -> &Deformation {
        &self.deformation
    }

    /// Time spent so far in each part.
    pub fn timings(&self) -> &Timings {
        &self.timings
    }

    /// A state at `tissue` with the tissue at rest mechanically (`u = 0`).
    pub fn state_from(&self, tissue: TissueState) -> CoupledState {
        CoupledState {
            tissue,
            displacement: vec![0.0; 2 * self.mechanics_grid().len()],
            previous_displacement: None,
            intervals: 0,
        }
    }

    /// Solves the mechanics for the current potential and refreshes the conduction
    /// tensor and the SAC conductance (steps 1–3 of `docs/coupling.md`).
    ///
    /// # Errors
    /// Mechanics errors ([`Error::NoConvergence`], [`Error::InvertedElement`], ...), an
    /// inverted prolonged deformation, or an unstable explicit step for the new tensor.
    pub fn update_mechanics(&mut self, state: &mut CoupledState) -> Result<IntervalReport> {
        let solved = self.solver.solve(&mut self.transfer, state)?;
        self.commit(state, solved)
    }

    /// Commits `solved`, the mechanics solve of `state` by [`MechanicsSolver::solve`]:
    /// the solved displacement becomes the state's (after the first interval, the one it
    /// replaces becomes `previous_displacement`), then the deformation, conduction
    /// tensor and SAC conductance are refreshed from it (step 3 of `docs/coupling.md`).
    fn commit(&mut self, state: &mut CoupledState, solved: Solved) -> Result<IntervalReport> {
        let start = Instant::now();
        if state.intervals > 0 {
            // the displacement replaced is the equilibrium of the last interval
            let previous = state.previous_displacement.get_or_insert_with(Vec::new);
            previous.clone_from(&state.displacement);
        }
        state
            .displacement
            .copy_from_slice(self.solver.mechanics.displacement());
        self.refresh_deformation(&state.displacement)?;
        let (max_abs_j_minus_1, mean_abs_j_minus_1) = self.deformation.area_change();
        self.timings.transfer += solved.restriction + start.elapsed();
        self.timings.mechanics += solved.solve;
        Ok(IntervalReport {
            newton: solved.newton,
            max_abs_j_minus_1,
            mean_abs_j_minus_1,
        })
    }

    /// Prolongates the interleaved mechanics `displacement` to the deformation at the
    /// electrical nodes and refreshes from it the conduction tensor and the SAC
    /// conductance (step 3 of `docs/coupling.md`).
    fn refresh_deformation(&mut self, displacement: &[f64]) -> Result<()> {
        for ((ux, uy), u) in self
            .ux
            .iter_mut()
            .zip(self.uy.iter_mut())
            .zip(displacement.chunks_exact(2))
        {
            *ux = u[0];
            *uy = u[1];
        }
        self.transfer.prolong_displacement(
            &self.ux,
            &self.uy,
            &self.fibres,
            &mut self.deformation,
        )?;
        let (conduction, deformation) = (&mut self.conduction, &self.deformation);
        self.tissue
            .update_diffusion(|op| conduction.fill(deformation, op))?;
        self.sac.update(self.deformation.fibre_invariant());
        Ok(())
    }

    /// Prepares the stepper to continue from `state` (e.g. read back from a
    /// checkpoint): checks that the state fits the grids and the ionic model, and
    /// rebuilds from its displacement the deformation, conduction tensor and SAC
    /// conductance the stepper that produced it holds. Nothing else carries over
    /// between intervals (the mechanics solve starts from `state.displacement` and
    /// `state.previous_displacement` alone, CG starts from zero, the direct
    /// factorisation is recomputed every use), so continuing with `advance_interval` / `run` gives
    /// bitwise the same states, and [`CoupledStepper::deformation`] the same field,
    /// as the original stepper would have.
    ///
    /// # Errors
    /// [`Error::ShapeMismatch`] if `state` does not fit the grids or the model; an
    /// inverted prolonged deformation or an unstable step, as in
    /// [`CoupledStepper::update_mechanics`].
    pub fn resume(&mut self, state: &CoupledState) -> Result<()> {
        self.check_fits(state)?;
        self.refresh_deformation(&state.displacement)
    }

    fn check_fits(&self, state: &CoupledState) -> Result<()> {
        let tissue = &state.tissue;
        let ns = self.ionic().n_states();
        ensure_counts([
            ("potential", self.grid().len(), tissue.v().len()),
            (
                "ionic states",
                self.grid().len() * ns,
                tissue.states().len(),
            ),
            (
                "displacement",
                2 * self.mechanics_grid().len(),
                state.displacement.len(),
            ),
            (
                "previous displacement",
                2 * self.mechanics_grid().len(),
                state
                    .previous_displacement
                    .as_ref()
                    .map_or(2 * self.mechanics_grid().len(), Vec::len),
            ),
        ])
    }

    /// One mechanics interval: [`CoupledStepper::update_mechanics`], then
    /// `mechanics_interval` electrical steps with the SAC.
    ///
    /// # Errors
    /// As [`CoupledStepper::update_mechanics`], and [`Error::BlowUp`] from the electrics.
    pub fn advance_interval(&mut self, state: &mut CoupledState) -> Result<IntervalReport> {
        let report = self.update_mechanics(state)?;
        self.step_electrics(state)?;
        Ok(report)
    }

    /// The electrical steps of one interval (after its mechanics update).
    ///
    /// # Errors
    /// [`Error::BlowUp`] from the electrics.
    fn step_electrics(&mut self, state: &mut CoupledState) -> Result<()> {
        let start = Instant::now();
        let (tissue, sac, steps) = (
            &mut self.tissue,
            &self.sac,
            self.stepping.mechanics_interval,
        );
        in_precision(&mut state.tissue, &mut self.working, |fields| {
            tissue.run(fields, steps, sac)
        })?;
        self.timings.electrics += start.elapsed();
        state.intervals += 1;
        Ok(())
    }

    /// Advances until `state` has completed `intervals` mechanics intervals, calling
    /// every observer after each one, or until an observer
    /// [wants to stop](Observer::wants_stop) (checked before every interval, so a run
    /// resumed from a state at which an observer stopped does not advance); returns
    /// whether it ended early.
    ///
    /// The same states and samples as [`CoupledStepper::advance_interval`] followed by
    /// the observers, interval after interval, bit for bit; but while the observers of
    /// an interval run on the calling thread, the mechanics of the next interval
    /// (restriction, `gamma(v)`, Newton) is solved from the same state as a rayon task
    /// (in the current pool, the global one outside any), on the other core if there is
    /// one. That solve writes only the stepper's scratch; it is committed to the state at
    /// the start of the next interval, and discarded if the run ends first (an observer
    /// wants to stop or fails). The observers need not be `Send`.
    ///
    /// # Errors
    /// The first error of a step or an observer: an observer's error is returned even if
    /// the solve meanwhile failed too (the state is then that of the interval the
    /// observer saw); a failed solve alone is returned at the start of the next
    /// interval, after the stop check, as the sequential
    /// [`CoupledStepper::update_mechanics`] would return it.
    pub fn run(
        &mut self,
        state: &mut CoupledState,
        intervals: u64,
        observers: &mut [&mut dyn Observer],
    ) -> Result<bool> {
        let stop = |observers: &[&mut dyn Observer]| observers.iter().any(|o| o.wants_stop());
        let mut next: Option<Result<Solved>> = None;
        while state.intervals < intervals {
            if stop(observers) {
                return Ok(true);
            }
            let report = match next.take() {
                Some(solved) => self.commit(state, solved?)?,
                None => self.update_mechanics(state)?,
            };
            self.step_electrics(state)?;
            let solve_next = state.intervals < intervals;
            next = self.observe_while_solving(state, &report, observers, solve_next)?;
        }
        Ok(false)
    }

    /// Hands the sample of the interval just done (`state`, `report`) to the
    /// observers on the calling thread; meanwhile, if `solve_next`, solves the mechanics
    /// of the next interval from `state` as a spawned rayon task, and returns its
    /// result (uncommitted).
    ///
    /// # Errors
    /// The first observer error.
    fn observe_while_solving(
        &mut self,
        state: &CoupledState,
        report: &IntervalReport,
        observers: &mut [&mut dyn Observer],
        solve_next: bool,
    ) -> Result<Option<Result<Solved>>> {
        let mechanics_grid = *self.transfer.coarse();
        let sample = Sample {
            state,
            grid: self.tissue.grid(),
            mechanics_grid: &mechanics_grid,
            deformation: &self.deformation,
            report,
            timings: &self.timings,
        };
        let (solver, transfer) = (&mut self.solver, &mut self.transfer);
        let mut next = None;
        let (observed, analysis) = rayon::in_place_scope(|scope| {
            if solve_next {
                scope.spawn(|_| next = Some(solver.solve(transfer, state)));
            }
            let start = Instant::now();
            let observed = observers.iter_mut().try_for_each(|o| o.observe(&sample));
            (observed, start.elapsed())
        });
        self.timings.analysis += analysis;
        observed.map(|()| next)
    }
}

/// The part of a mechanics update that only reads the state: restriction of `v` to
/// the mechanics grid, `gamma(v)` there, and the warm-started Newton solve (step 1–2
/// of `docs/coupling.md`). It writes only its own scratch and solver, so
/// [`CoupledStepper::run`] runs it concurrently with the observers of the previous
/// interval.
struct MechanicsSolver<E, A> {
    mechanics: QuasiStatic<E>,
    activation: A,
    v_coarse: Vec<f64>,
    gamma: Vec<f64>,
}

/// A mechanics solve not yet committed to the state: the Newton report and the wall
/// time of the restriction (with `gamma(v)`) and of the solve.
struct Solved {
    newton: NewtonReport,
    restriction: Duration,
    solve: Duration,
}

impl<E: StrainEnergy, A: ActivationLaw> MechanicsSolver<E, A> {
    /// Solves the mechanics for the potential of `state`, from its displacement
    /// (extrapolated with its previous displacement, if any); the solution is then
    /// `self.mechanics.displacement()`.
    ///
    /// # Errors
    /// Mechanics errors ([`Error::NoConvergence`], [`Error::InvertedElement`], ...).
    fn solve(&mut self, transfer: &mut Transfer, state: &CoupledState) -> Result<Solved> {
        let start = Instant::now();
        transfer.restrict(state.tissue.v(), &mut self.v_coarse)?;
        self.activation.gamma_field(&self.v_coarse, &mut self.gamma);
        let restricted = Instant::now();
        self.mechanics.set_activation(&self.gamma)?;
        self.mechanics.set_displacement(&state.displacement)?;
        let newton = match &state.previous_displacement {
            Some(previous) => self.mechanics.solve_extrapolated(previous)?,
            None => self.mechanics.solve()?,
        }
        .clone();
        Ok(Solved {
            newton,
            restriction: restricted - start,
            solve: restricted.elapsed(),
        })
    }
}

/// Runs `steps` on `state` in the precision `T`: on `state` itself when `T` is `f64`;
/// otherwise on `working` (allocated once) rounded from `state`, widened back into
/// `state` when `steps` succeeds.
fn in_precision<T: Real>(
    state: &mut TissueState,
    working: &mut Option<TissueState<T>>,
    steps: impl FnOnce(&mut TissueState<T>) -> Result<()>,
) -> Result<()> {
    if let Some(native) = (state as &mut dyn Any).downcast_mut::<TissueState<T>>() {
        return steps(native);
    }
    let fields = match working {
        Some(fields) => {
            fields.assign_rounded(state)?;
            fields
        }
        None => working.insert(state.to_precision()?),
    };
    steps(fields)?;
    state.assign_rounded(fields)
}
