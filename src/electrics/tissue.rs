//! The electrical tissue stepper: monodomain reaction–diffusion on a periodic grid.
//!
//! One step advances `dv/dt = L v + f_v(v, s) + source`, `ds/dt = g(v, s)` from `t` to
//! `t + dt`, with `L` a [`DiffusionOperator`] applied explicitly to the old `v` (paper
//! eq. (29): `Div_d(J F^-1 D F^-T Grad_d v^n)`), the reaction advanced by the
//! [`IonicModel`]'s batched [`IonicModel::step`] with the chosen [`Scheme`], and a
//! per-cell [`Source`] (stretch-activated current, stimuli) evaluated at the old `v`.
//!
//! # Parallel design
//!
//! The grid is cut into bands of whole rows, [`BANDS_PER_THREAD`] per thread of the
//! current rayon pool and each of at least [`MIN_BAND_CELLS`] cells. A call to
//! [`TissueStepper::run`] (or [`TissueStepper::step_with`], a run of one step) is one
//! parallel region: each thread keeps its bands for all the steps of the call, and a
//! band computes its next step as soon as its two neighbours have published the rows it
//! reads (and it is at most one step ahead of the slowest band: three potential
//! buffers), with no step barrier and no fork and join at every step (the private
//! `bands` module). The stepper takes the rows of a band a few
//! at a time (about 800 cells; one row of a wide grid): for each row it writes `L v`
//! into the band's scratch and adds the source, then it calls the model's batched
//! kernel once on those rows, which reads the old `v` and writes the new `v` into the
//! next buffer and the states in place (the rows of a band are contiguous; a call
//! of 800 cells pays the kernel's set-up a quarter as often as one per 200-cell row).
//! Where the operator is the 5-point stencil ([`DiffusionOperator::five_point`], the
//! rigid tissue), the terms of a call's rows are written during the previous call,
//! inside the kernel's loop ([`IonicModel::step_bounded_interleaved`]): the band's rows
//! whose rows below and above are the band's own are one flat span of the old `v`
//! ([`crate::fd::FivePoint::interior`], the row ends fixed after), and their loads and
//! multiply–adds fill the ports that the kernel's divides and roots leave idle (the
//! first call's rows and the band's first and last row are computed row by row, as
//! are the terms of every other operator). The same operations per cell either way.
//! Every cell's new value is a function of old values only, computed by the same
//! instructions whatever thread runs it, so the result is bitwise independent of the
//! thread count and of the band size. All buffers are allocated at construction; a
//! step allocates nothing (a call allocates a few bytes of bookkeeping per band).
//!
//! # Blow-up detection
//!
//! Each kernel call, [`IonicModel::step_bounded`], also says whether every new
//! value is within [`BLOW_UP_BOUND`](crate::ionic::BLOW_UP_BOUND) (a NaN fails the
//! check): the Aliev–Panfilov kernel checks in registers as it writes, other models by
//! default check the rows after their `step`, still in L1 cache. On failure the stepper
//! returns [`Error::BlowUp`] with the time of the step and the node of the first
//! offending value (smallest flat index, so the report is deterministic too).
//!
//! # Precision
//!
//! The stepper, the state and the [`Source`] are generic over the float type
//! `T: Real` of the fields (`f64` by default): `TissueStepper<M, D, f32>` runs a model
//! implementing `IonicModel<f32>` (e.g. `AlievPanfilov<f32>`) with an operator
//! implementing `DiffusionOperator<f32>` (e.g. `ConstantDiagonal<f32>`), on
//! `TissueState<f32>`. Time and `dt` stay `f64` (the kernels get `dt` rounded to `T`;
//! the time of step `k` is still `t0 + k dt` in `f64`). The coupled path runs it with
//! `TensorDiffusion<T>` and `SacSource<T>` (see [`crate::coupled::CoupledStepper`]).

use std::ops::Range;
use std::sync::atomic::{AtomicU64, Ordering};

use super::bands::{
    rows_per_band, BandRows, BandStep, Offender, OldBand, Outcome, Region, RegionBuffers, BUFFERS,
};

use crate::error::{ensure_counts, ensure_finite, ensure_positive, Error, Result};
use crate::fd::DiffusionOperator;
use crate::grid::Grid;
use crate::ionic::{is_blow_up, IonicModel, Scheme};
use crate::real::Real;

/// Fewest cells per band (see the module docs).
pub const MIN_BAND_CELLS: usize = 4096;

/// Bands per rayon thread by default (see the module docs and
/// [`TissueStepper::with_bands_per_thread`]). One: without a step barrier a band may run
/// a step ahead of the slowest, which evens out the vCPUs' drifts that several bands per
/// thread (taken over by a thread done early) used to, and each band costs fixed work
/// per step (its halos and edges, its first kernel call's terms). On AMD EPYC Zen 5,
/// `rigid` 200² against 4 per thread: +4 % (`f64`) and +8 % (`f32`) on two threads,
/// +9 % (`f64`) on one (`docs/electrics.md` §10, session 25).
pub const BANDS_PER_THREAD: usize = 1;

/// A per-cell term added to `dv/dt`, evaluated row by row at the start of a step, on
/// fields of `T` (`f64` by default).
///
/// Implementations must be pure functions of their inputs (and of `self`) so that the
/// stepper's results stay independent of the thread count.
pub trait Source<T: Real = f64>: Sync {
    /// Adds the source of row `j` at time `t` to `out` (length `nx`), given the row's
    /// current potential `v_row` (length `nx`).
    fn add_row(&self, t: f64, j: usize, v_row: &[T], out: &mut [T]);
}

/// The source that adds nothing.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub struct NoSource;

impl<T: Real> Source<T> for NoSource {
    #[inline]
    fn add_row(&self, _t: f64, _j: usize, _v_row: &[T], _out: &mut [T]) {}
}

/// A [`Source`] that adds `inner`'s terms and records the potential of one node at the
/// start of every step of a run: the trace of a probe through
/// [`TissueStepper::run`]'s parallel region, without a region per step. Step `k` of a
/// run from `t0` reads the potential after `k` steps, so the samples are the node's
/// potential after `0, 1, ..., steps - 1` steps (the last step's result is in the
/// state). Each sample is written once, by whichever thread computes the node's row,
/// so the trace is independent of the thread count.
#[derive(Debug)]
pub struct NodeTrace<'a, S: ?Sized = NoSource> {
    inner: &'a S,
    row: usize,
    col: usize,
    t0: f64,
    dt: f64,
    /// `f64` bits of the samples, NaN for steps not run.
    samples: Vec<AtomicU64>,
}

impl<'a, S: ?Sized> NodeTrace<'a, S> {
    /// The trace of `node` (flat index) over `steps` steps of length `dt` of a run
    /// starting at time `t0` (the state's time), with the terms of `inner`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if `node` is not a node of `grid`, `dt` not positive
    /// or `t0` not finite.
    pub fn new(
        grid: &Grid,
        node: usize,
        t0: f64,
        dt: f64,
        steps: usize,
        inner: &'a S,
    ) -> Result<Self> {
        if node >= grid.len() {
            return Err(Error::InvalidParameter {
                name: "node",
                value: node as f64,
                reason: "not a node of the grid",
            });
        }
        ensure_positive("dt", dt)?;
        ensure_finite("t0", t0)?;
        let (col, row) = grid.ij(node);
        Ok(Self {
            inner,
            row,
            col,
            t0,
            dt,
            samples: (0..steps)
                .map(|_| AtomicU64::new(f64::NAN.to_bits()))
                .collect(),
        })
    }

    /// The samples in step order (NaN for the steps not run).
    pub fn samples(&self) -> impl Iterator<Item = f64> + '_ {
        self.samples
            .iter()
            .map(|s| f64::from_bits(s.load(Ordering::Relaxed)))
    }
}

impl<T: Real, S: Source<T> + ?Sized> Source<T> for NodeTrace<'_, S> {
    fn add_row(&self, t: f64, j: usize, v_row: &[T], out: &mut [T]) {
        if j == self.row {
            let k = ((t - self.t0) / self.dt).round();
            if k >= 0.0 {
                if let Some(slot) = self.samples.get(k as usize) {
                    slot.store(v_row[self.col].widen().to_bits(), Ordering::Relaxed);
                }
            }
        }
        self.inner.add_row(t, j, v_row, out);
    }
}

/// The electrical state of a tissue: time, potential, and the ionic model's other state
/// variables in the cell-major layout of [`crate::ionic`] (state `s` of node `c` at
/// `states[c * n_states + s]`; nodes in the layout of [`crate::grid`]), the fields in
/// `T` (`f64` by default), the time in `f64`.
#[derive(Clone, Debug, PartialEq)]
pub struct TissueState<T: Real = f64> {
    t: f64,
    v: Vec<T>,
    states: Vec<T>,
    n_states: usize,
}

impl<T: Real> TissueState<T> {
    /// Every node at the model's resting state, `t = 0`.
    pub fn resting<M: IonicModel<T> + ?Sized>(grid: &Grid, model: &M) -> Self {
        let (v_rest, s_rest) = model.resting_state();
        Self {
            t: 0.0,
            v: vec![v_rest; grid.len()],
            states: s_rest.repeat(grid.len()),
            n_states: model.n_states(),
        }
    }

    /// A state from given fields.
    ///
    /// # Errors
    /// [`Error::ShapeMismatch`] if `v` does not have one value per node or `states` not
    /// `n_states()` per node; [`Error::NonFinite`] if any value or `t` is not finite.
    pub fn from_fields<M: IonicModel<T> + ?Sized>(
        grid: &Grid,
        model: &M,
        t: f64,
        v: Vec<T>,
        states: Vec<T>,
    ) -> Result<Self> {
        grid.check_len("v", &v)?;
        let ns = model.n_states();
        if states.len() != grid.len() * ns {
            return Err(Error::ShapeMismatch {
                what: "ionic states",
                expected: format!("{} values ({} per node)", grid.len() * ns, ns),
                found: format!("{} values", states.len()),
            });
        }
        if !t.is_finite() {
            return Err(Error::NonFinite {
                what: "t",
                index: 0,
            });
        }
        check_finite("v", &v)?;
        check_finite("ionic states", &states)?;
        Ok(Self {
            t,
            v,
            states,
            n_states: ns,
        })
    }

    /// Simulation time.
    pub fn t(&self) -> f64 {
        self.t
    }

    /// Sets the simulation time.
    pub fn set_t(&mut self, t: f64) {
        self.t = t;
    }

    /// The potential field.
    pub fn v(&self) -> &[T] {
        &self.v
    }

    /// The potential field, mutable (for stimuli and protocol interventions).
    pub fn v_mut(&mut self) -> &mut [T] {
        &mut self.v
    }

    /// All other state variables, cell-major.
    pub fn states(&self) -> &[T] {
        &self.states
    }

    /// All other state variables, cell-major, mutable.
    pub fn states_mut(&mut self) -> &mut [T] {
        &mut self.states
    }

    /// Number of state variables per node besides `v`.
    pub fn n_states(&self) -> usize {
        self.n_states
    }

    /// State variable `s` as a field (copied out of the cell-major storage).
    ///
    /// # Panics
    /// If `s >= n_states()`.
    pub fn state_field(&self, s: usize) -> Vec<T> {
        assert!(s < self.n_states, "state index {s} out of range");
        self.states
            .iter()
            .skip(s)
            .step_by(self.n_states)
            .copied()
            .collect()
    }

    /// Mutable access to state variable `s` of every node, in node order.
    ///
    /// # Panics
    /// If `s >= n_states()`.
    pub fn state_iter_mut(&mut self, s: usize) -> impl Iterator<Item = &mut T> + '_ {
        assert!(s < self.n_states, "state index {s} out of range");
        self.states.iter_mut().skip(s).step_by(self.n_states)
    }

    /// Consumes the state into `(t, v, states)`.
    pub fn into_parts(self) -> (f64, Vec<T>, Vec<T>) {
        (self.t, self.v, self.states)
    }

    /// Overwrites this state with `other`, its fields rounded to `T` (exact when `T` is
    /// wider, or when `other`'s values came from `T`), without allocating.
    ///
    /// # Errors
    /// [`Error::ShapeMismatch`] if the two states differ in size; [`Error::NonFinite`]
    /// if a value overflows `T` (this state is then partly overwritten).
    pub fn assign_rounded<U: Real>(&mut self, other: &TissueState<U>) -> Result<()> {
        ensure_counts([
            ("potential", self.v.len(), other.v.len()),
            ("ionic states", self.states.len(), other.states.len()),
        ])?;
        let round = |dst: &mut [T], src: &[U]| {
            for (d, s) in dst.iter_mut().zip(src) {
                *d = T::narrow(s.widen());
            }
        };
        round(&mut self.v, &other.v);
        round(&mut self.states, &other.states);
        check_finite("v", &self.v)?;
        check_finite("ionic states", &self.states)?;
        self.t = other.t;
        Ok(())
    }

    /// The same state with its fields rounded to `U` (exact when `U` is wider).
    ///
    /// # Errors
    /// [`Error::NonFinite`] if a value overflows `U`.
    pub fn to_precision<U: Real>(&self) -> Result<TissueState<U>> {
        let convert = |f: &[T]| f.iter().map(|x| U::narrow(x.widen())).collect::<Vec<U>>();
        let (v, states) = (convert(&self.v), convert(&self.states));
        check_finite("v", &v)?;
        check_finite("ionic states", &states)?;
        Ok(TissueState {
            t: self.t,
            v,
            states,
            n_states: self.n_states,
        })
    }
}

/// [`Error::NonFinite`] at the first NaN or infinity of `field`.
fn check_finite<T: Real>(what: &'static str, field: &[T]) -> Result<()> {
    match field.iter().position(|x| !x.is_finite()) {
        None => Ok(()),
        Some(index) => Err(Error::NonFinite { what, index }),
    }
}

/// Explicit-diffusion, batched-reaction stepper on a periodic grid.
///
/// Generic over the ionic model `M`, the diffusion operator `D` and the float type `T`
/// of the fields (`f64` by default; see the module docs); the operator can be
/// replaced between steps ([`TissueStepper::set_diffusion`],
/// [`TissueStepper::update_diffusion`]), which is how the coupled stepper brings in the
/// deformed configuration's conductivity every mechanics interval.
#[derive(Debug)]
pub struct TissueStepper<M, D, T: Real = f64> {
    model: M,
    diffusion: D,
    scheme: Scheme,
    dt: f64,
    min_band_rows: usize,
    bands_per_thread: usize,
    /// The region's other potential buffers.
    spare: [Vec<T>; BUFFERS - 1],
    /// Scratch, halo and edge rows of a parallel region, for the most bands possible.
    region_rows: Vec<T>,
}

impl<T: Real, M: IonicModel<T>, D: DiffusionOperator<T>> TissueStepper<M, D, T> {
    /// A stepper advancing `model` with `scheme` and time step `dt` under `diffusion`.
    ///
    /// # Errors
    /// [`Error::UnsupportedScheme`] if the model does not implement `scheme`;
    /// [`Error::InvalidParameter`] if `dt` is not finite and positive (or the model
    /// rejects it); [`Error::UnstableTimeStep`] if `dt > diffusion.stable_dt()`.
    pub fn try_new(model: M, diffusion: D, scheme: Scheme, dt: f64) -> Result<Self> {
        model.check_step(scheme, dt)?;
        check_stability(&diffusion, dt)?;
        let grid = *diffusion.grid();
        let min_band_rows = MIN_BAND_CELLS.div_ceil(grid.nx()).min(grid.ny());
        let n_bands = grid.ny().div_ceil(min_band_rows);
        Ok(Self {
            model,
            diffusion,
            scheme,
            dt,
            min_band_rows,
            bands_per_thread: BANDS_PER_THREAD,
            spare: std::array::from_fn(|_| vec![T::zero(); grid.len()]),
            region_rows: vec![T::zero(); n_bands * rows_per_band(grid.nx()) * grid.nx()],
        })
    }

    /// The same stepper cutting the grid into `bands` bands per thread of the current
    /// rayon pool (default [`BANDS_PER_THREAD`]; bands still have at least
    /// [`MIN_BAND_CELLS`] cells). A speed setting only: the band layout never changes
    /// the result (see the module docs).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if `bands` is 0.
    pub fn with_bands_per_thread(mut self, bands: usize) -> Result<Self> {
        if bands == 0 {
            return Err(Error::InvalidParameter {
                name: "bands_per_thread",
                value: 0.0,
                reason: "must be at least 1",
            });
        }
        self.bands_per_thread = bands;
        Ok(self)
    }

    /// The grid.
    pub fn grid(&self) -> &Grid {
        self.diffusion.grid()
    }

    /// The ionic model.
    pub fn model(&self) -> &M {
        &self.model
    }

    /// The diffusion operator.
    pub fn diffusion(&self) -> &D {
        &self.diffusion
    }

    /// The reaction scheme.
    pub fn scheme(&self) -> Scheme {
        self.scheme
    }

    /// The time step.
    pub fn dt(&self) -> f64 {
        self.dt
    }

    /// The resting state of the model on the stepper's grid.
    pub fn resting_state(&self) -> TissueState<T> {
        TissueState::resting(self.grid(), &self.model)
    }

    /// Replaces the diffusion operator.
    ///
    /// # Errors
    /// [`Error::ShapeMismatch`] if the new operator is on a grid of another size;
    /// [`Error::UnstableTimeStep`] if `dt` exceeds its stability limit. The stepper is
    /// unchanged on error.
    pub fn set_diffusion(&mut self, diffusion: D) -> Result<()> {
        check_same_grid(self.grid(), diffusion.grid())?;
        check_stability(&diffusion, self.dt)?;
        self.diffusion = diffusion;
        Ok(())
    }

    /// Updates the diffusion operator in place (e.g. refills a tensor field without
    /// reallocating) with a fallible `update`, then re-checks it.
    ///
    /// # Errors
    /// As [`TissueStepper::set_diffusion`]; on error the updated operator is kept, and
    /// further steps return the same error until a valid operator is set.
    pub fn update_diffusion(&mut self, update: impl FnOnce(&mut D) -> Result<()>) -> Result<()> {
        let grid = *self.grid();
        update(&mut self.diffusion)?;
        check_same_grid(&grid, self.diffusion.grid())?;
        check_stability(&self.diffusion, self.dt)
    }

    /// One step without sources.
    ///
    /// # Errors
    /// As [`TissueStepper::step_with`].
    pub fn step(&mut self, state: &mut TissueState<T>) -> Result<()> {
        self.step_with(state, &NoSource)
    }

    /// Advances `state` by `n` steps with `source`, in one parallel region (see the
    /// module docs). The time after step `k` is `t0 + k dt` (`t0` the time on entry),
    /// not a running sum of `dt`: a run of 30000 steps of 0.02 ends at `t0 + 600` to the
    /// last bit.
    ///
    /// # Errors
    /// As [`TissueStepper::step_with`]; the run stops at the first error, with `state`
    /// holding the potential and the time of the last valid step (its ionic states are
    /// those of a later step: they are updated in place, and some bands may have run a
    /// step or two further before the error was seen).
    pub fn run<S: Source<T> + ?Sized>(
        &mut self,
        state: &mut TissueState<T>,
        n: usize,
        source: &S,
    ) -> Result<()> {
        self.check_state(state)?;
        check_stability(&self.diffusion, self.dt)?;
        if n == 0 {
            return Ok(());
        }
        let (t0, dt, band_rows) = (state.t, self.dt, self.band_rows());
        let kernel = BandKernel {
            model: &self.model,
            diffusion: &self.diffusion,
            source,
            scheme: self.scheme,
            dt_t: T::narrow(dt),
            t0,
            dt,
            nx: self.grid().nx(),
            ns: self.model.n_states(),
        };
        let mut fields =
            std::iter::once(&mut state.v[..]).chain(self.spare.iter_mut().map(|b| &mut b[..]));
        let buffers = RegionBuffers {
            v: std::array::from_fn(|_| fields.next().expect("BUFFERS potential buffers")),
            states: &mut state.states,
            rows: &mut self.region_rows,
        };
        let region = Region::new(&kernel, kernel.nx, band_rows, kernel.ns, n, buffers);
        let (outcome, last) = region.run(rayon::current_num_threads());
        let (valid, offender) = match outcome {
            Outcome::Completed => (n, None),
            Outcome::BlownUp { step, offender } => (step, Some(offender)),
        };
        if last > 0 {
            std::mem::swap(&mut state.v, &mut self.spare[last - 1]);
        }
        state.t = t0 + valid as f64 * dt;
        match offender {
            None => Ok(()),
            Some(o) => {
                let (i, j) = self.grid().ij(o.index);
                Err(Error::BlowUp {
                    field: o.field,
                    time: t0 + (valid + 1) as f64 * dt,
                    i,
                    j,
                    value: o.value,
                })
            }
        }
    }

    /// One step from `state.t` to `state.t + dt` with the per-cell `source` (a
    /// [`TissueStepper::run`] of one step).
    ///
    /// # Errors
    /// [`Error::ShapeMismatch`] if `state` does not belong to this grid and model;
    /// [`Error::UnstableTimeStep`] if an operator set by
    /// [`TissueStepper::update_diffusion`] is unstable; [`Error::BlowUp`] naming the
    /// new time and the first node (smallest flat index) whose `v` or state left
    /// `[-BLOW_UP_BOUND, BLOW_UP_BOUND]` or became NaN. After a blow-up the state's
    /// ionic variables are partly advanced and `v`, `t` are not: discard it.
    pub fn step_with<S: Source<T> + ?Sized>(
        &mut self,
        state: &mut TissueState<T>,
        source: &S,
    ) -> Result<()> {
        self.run(state, 1, source)
    }

    /// The band layout a run would use in the current rayon pool: `(rows per band,
    /// bands)` (the last band may be shorter). It never changes the result (see the
    /// module docs); tests use it to check that two thread counts really split the grid
    /// differently.
    pub fn band_layout(&self) -> (usize, usize) {
        let rows = self.band_rows();
        (rows, self.grid().ny().div_ceil(rows))
    }

    /// Rows per band: the rows shared out over the bands per thread
    /// ([`TissueStepper::with_bands_per_thread`]) of the current rayon pool, but at
    /// least [`MIN_BAND_CELLS`] cells. The band layout does not change the result (see
    /// the module docs).
    fn band_rows(&self) -> usize {
        let ny = self.grid().ny();
        let bands = rayon::current_num_threads().saturating_mul(self.bands_per_thread);
        ny.div_ceil(bands).max(self.min_band_rows)
    }

    fn check_state(&self, state: &TissueState<T>) -> Result<()> {
        let grid = self.grid();
        grid.check_len("v", &state.v)?;
        let ns = self.model.n_states();
        if state.n_states != ns || state.states.len() != grid.len() * ns {
            return Err(Error::ShapeMismatch {
                what: "ionic states",
                expected: format!("{} values ({} per node)", grid.len() * ns, ns),
                found: format!(
                    "{} values ({} per node)",
                    state.states.len(),
                    state.n_states
                ),
            });
        }
        Ok(())
    }
}

/// Everything one band of rows needs, shared read-only by all bands of a run.
struct BandKernel<'a, T, M: ?Sized, D: ?Sized, S: ?Sized> {
    model: &'a M,
    diffusion: &'a D,
    source: &'a S,
    scheme: Scheme,
    /// `dt` rounded to `T`.
    dt_t: T,
    t0: f64,
    dt: f64,
    nx: usize,
    ns: usize,
}

impl<T: Real, M: IonicModel<T>, D: DiffusionOperator<T>, S: Source<T> + ?Sized> BandStep<T>
    for BandKernel<'_, T, M, D, S>
{
    fn step_band(&self, step: usize, j0: usize, rows: BandRows<'_, T>) -> Option<Offender> {
        let (nx, ns) = (self.nx, self.ns);
        let t = self.t0 + step as f64 * self.dt;
        let (old, n_rows) = (rows.old, rows.v_new.len() / nx);
        let call_rows = rows.scratch.len() / (2 * nx);
        let (mut terms, mut next_terms) = rows.scratch.split_at_mut(call_rows * nx);
        let first = 0..call_rows.min(n_rows);
        self.add_terms(t, j0, old, first, 0..0, terms);
        for r0 in (0..n_rows).step_by(call_rows) {
            let r1 = (r0 + call_rows).min(n_rows);
            let call = Call {
                v_old: &old.v[r0 * nx..r1 * nx],
                terms: &terms[..(r1 - r0) * nx],
                states: &mut rows.states[r0 * nx * ns..r1 * nx * ns],
                v_new: &mut rows.v_new[r0 * nx..r1 * nx],
            };
            let next = r1..(r1 + call_rows).min(n_rows);
            let bounded = self.call_and_prepare(t, j0, old, call, next, next_terms);
            if !bounded {
                let v_new = &rows.v_new[r0 * nx..r1 * nx];
                let states = &rows.states[r0 * nx * ns..r1 * nx * ns];
                return self.locate(j0 + r0, v_new, states);
            }
            std::mem::swap(&mut terms, &mut next_terms);
        }
        None
    }
}

/// The arrays of one kernel call: cells of a band's rows, their terms ready.
struct Call<'a, T> {
    v_old: &'a [T],
    terms: &'a [T],
    states: &'a mut [T],
    v_new: &'a mut [T],
}

impl<T: Real, M: IonicModel<T>, D: DiffusionOperator<T>, S: Source<T> + ?Sized>
    BandKernel<'_, T, M, D, S>
{
    /// The kernel call `call`, and the terms of the band's rows `next` into `out` (the
    /// next call's): where the operator is the 5-point stencil, the rows whose
    /// neighbours are all in the band's own rows are computed inside the kernel's loop
    /// ([`IonicModel::step_bounded_interleaved`]), the others (and those of any other
    /// operator) row by row after it. Returns whether the call's values are bounded.
    fn call_and_prepare(
        &self,
        t: f64,
        j0: usize,
        old: OldBand<'_, T>,
        call: Call<'_, T>,
        next: Range<usize>,
        out: &mut [T],
    ) -> bool {
        let nx = self.nx;
        let n_rows = old.v.len() / nx;
        let out = &mut out[..next.len() * nx];
        let inner = next.start.max(1)..next.end.min(n_rows.saturating_sub(1));
        let (scheme, dt) = (self.scheme, self.dt_t);
        let Call {
            v_old,
            terms,
            states,
            v_new,
        } = call;
        let (bounded, diffused) = match self.diffusion.five_point() {
            Some(stencil) if !inner.is_empty() => {
                let span = inner.start * nx..inner.end * nx;
                let inner_out = &mut out[(inner.start - next.start) * nx..][..span.len()];
                let work = stencil.interior(old.v, span, nx);
                let bounded = self.model.step_bounded_interleaved(
                    scheme, dt, v_old, terms, states, v_new, work, inner_out,
                );
                stencil.row_ends(old.v, inner.clone(), nx, inner_out);
                (bounded, inner)
            }
            _ => (
                self.model
                    .step_bounded(scheme, dt, v_old, terms, states, v_new),
                0..0,
            ),
        };
        self.add_terms(t, j0, old, next, diffused, out);
        bounded
    }

    /// The terms of the band's rows `rows` into `out`: the diffusion of each row not in
    /// `diffused` (those already hold it), then the source of every row.
    fn add_terms(
        &self,
        t: f64,
        j0: usize,
        old: OldBand<'_, T>,
        rows: Range<usize>,
        diffused: Range<usize>,
        out: &mut [T],
    ) {
        for (r, row_out) in rows.zip(out.chunks_exact_mut(self.nx)) {
            let field = old.around(r, self.nx);
            if !diffused.contains(&r) {
                self.diffusion.apply_row(j0 + r, field, row_out);
            }
            self.source.add_row(t, j0 + r, field.here, row_out);
        }
    }
}

impl<T: Real, M: IonicModel<T>, D: ?Sized, S: ?Sized> BandKernel<'_, T, M, D, S> {
    /// The first out-of-bounds value of the rows from row `j` on (a cold path).
    fn locate(&self, j: usize, v_row: &[T], s_row: &[T]) -> Option<Offender> {
        let bad = |x: &T| is_blow_up(*x);
        let in_v = v_row.iter().position(bad).map(|i| (i, "v", v_row[i]));
        let in_s = s_row
            .iter()
            .position(bad)
            .map(|k| (k / self.ns, self.model.state_names()[k % self.ns], s_row[k]));
        let (i, field, value) = in_v.into_iter().chain(in_s).min_by_key(|c| c.0)?;
        Some(Offender {
            index: j * self.nx + i,
            field,
            value: value.widen(),
        })
    }
}

fn check_stability<T: Real, D: DiffusionOperator<T> + ?Sized>(
    diffusion: &D,
    dt: f64,
) -> Result<()> {
    let limit = diffusion.stable_dt();
    if dt <= limit {
        Ok(())
    } else {
        Err(Error::UnstableTimeStep { dt, limit })
    }
}

fn check_same_grid(old: &Grid, new: &Grid) -> Result<()> {
    if (old.nx(), old.ny()) == (new.nx(), new.ny()) {
        Ok(())
    } else {
        Err(Error::ShapeMismatch {
            what: "diffusion operator grid",
            expected: format!("{} x {}", old.ny(), old.nx()),
            found: format!("{} x {}", new.ny(), new.nx()),
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::fd::ConstantDiagonal;
    use crate::ionic::AlievPanfilov;

    #[test]
    fn uniform_field_follows_the_single_cell() {
        let grid = Grid::try_new(8, 6, 1.0, [0.0; 2]).unwrap();
        let d = ConstantDiagonal::try_new(grid, 2.0, 1.0).unwrap();
        let m = AlievPanfilov::default();
        let mut st = TissueStepper::try_new(m, d, Scheme::SemiImplicit, 0.02).unwrap();
        let mut s = TissueState::from_fields(&grid, &m, 0.0, vec![0.3; 48], vec![0.0; 48]).unwrap();
        let (mut v, mut w) = (0.3, 0.0);
        for _ in 0..500 {
            st.step(&mut s).unwrap();
            (v, w) = m.semi_implicit_cell(0.02, v, w, 0.0);
        }
        assert!(s.v().iter().all(|&x| (x - v).abs() < 1e-12));
        assert!(s.states().iter().all(|&x| (x - w).abs() < 1e-12));
        assert!((s.t() - 10.0).abs() < 1e-12);
    }

    #[test]
    fn a_node_trace_is_the_node_stepped_one_step_at_a_time_on_any_thread_count() {
        let grid = Grid::try_new(64, 192, 1.0, [0.0; 2]).unwrap();
        let d = ConstantDiagonal::try_new(grid, 2.0, 1.0).unwrap();
        let m = AlievPanfilov::default();
        let mut st = TissueStepper::try_new(m, d, Scheme::SemiImplicit, 0.02).unwrap();
        // an excited corner, so that the traced nodes change at every step
        let v = (0..grid.len())
            .map(|c| if c % 64 < 8 && c / 64 < 8 { 1.0 } else { 0.0 })
            .collect();
        let start = TissueState::from_fields(&grid, &m, 3.0, v, vec![0.0; grid.len()]).unwrap();
        let steps = 40;
        // a node in the first band, one on the last row (a band's edge)
        for node in [9 * 64 + 9, grid.len() - 5] {
            let mut single = start.clone();
            let mut expected = Vec::new();
            for _ in 0..steps {
                expected.push(single.v()[node]);
                st.step(&mut single).unwrap();
            }
            for threads in [1, 2] {
                let pool = rayon::ThreadPoolBuilder::new()
                    .num_threads(threads)
                    .build()
                    .unwrap();
                let mut traced = start.clone();
                let trace =
                    NodeTrace::new(&grid, node, traced.t(), 0.02, steps, &NoSource).unwrap();
                pool.install(|| st.run(&mut traced, steps, &trace)).unwrap();
                assert_eq!(trace.samples().collect::<Vec<_>>(), expected);
                assert_eq!(traced.v(), single.v());
            }
        }
        // a trace longer than the run keeps NaN for the steps not run
        let trace = NodeTrace::new(&grid, 0, 3.0, 0.02, 3, &NoSource).unwrap();
        st.run(&mut start.clone(), 2, &trace).unwrap();
        assert!(trace.samples().nth(2).unwrap().is_nan());
        assert!(NodeTrace::new(&grid, grid.len(), 3.0, 0.02, 3, &NoSource).is_err());
    }

    #[test]
    fn run_counts_time_in_steps_not_in_a_running_sum() {
        let grid = Grid::try_new(8, 6, 1.0, [0.0; 2]).unwrap();
        let d = ConstantDiagonal::try_new(grid, 2.0, 1.0).unwrap();
        let m = AlievPanfilov::default();
        let mut st = TissueStepper::try_new(m, d, Scheme::SemiImplicit, 0.02).unwrap();
        let mut summed = st.resting_state();
        for _ in 0..3000 {
            st.step(&mut summed).unwrap();
        }
        assert_ne!(summed.t(), 60.0, "a running sum of 0.02 is not exact");
        let mut counted = st.resting_state();
        st.run(&mut counted, 3000, &NoSource).unwrap();
        assert_eq!(counted.t(), 60.0);
        assert_eq!(counted.v(), summed.v());
    }
}
