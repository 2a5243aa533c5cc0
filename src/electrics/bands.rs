//! The band-parallel region of the tissue stepper: `n` steps in one fork-join.
//!
//! The grid is cut into bands of whole rows. Every band owns, for the whole region, its
//! rows of the potential buffers (state `s` of the region in buffer `s % buffers`: the
//! band reads the old potential from one and writes the new one into the next), its
//! rows of the ionic states and a scratch of a few rows ([`scratch_rows`]). The only
//! data a band needs from another is the row just below its first row and the row just
//! above its last (the 3-row stencil of [`DiffusionOperator::apply_row`]): after each
//! step a band publishes its new first and last rows into its two *edge* slots of the
//! step's parity, and at the next step its neighbours copy them into their *halo* rows.
//! The slots alternate by parity; a band is never more than one step ahead of its
//! neighbours (below), so it never overwrites an edge that a neighbour still has to read.
//!
//! # Scheduling
//!
//! One region serves `steps` steps. The calling thread and up to `threads - 1` helpers
//! (rayon tasks) *participate*: each passes over the bands, its own contiguous share
//! first (so in the steady state each band stays on one core and in its cache), and
//! computes a band's next step `s` when it is *ready* ([`Region::ready`]): the band's two
//! neighbours have done step `s - 1` (their edges of state `s` are published; a count of
//! steps done per band, [`Progress`], says so) and no band is more than `buffers - 2`
//! steps behind it. There is no step barrier: with [`BUFFERS`] = 3 buffers a band may run
//! one step ahead of the slowest band, so a participant that the host deschedules for
//! less than about a step (the gaps of this project's VMs, `docs/electrics.md` §10) does
//! not stop the others. A participant takes a band outside its share only when that band
//! has done fewer steps than every band of its own share (its owner is late or
//! descheduled); taking other bands whenever ready moves bands between the cores'
//! caches. A band's step is claimed by exactly one participant: the claim is taking the
//! band's lock without waiting (`try_lock`), and the band's step counter says whether
//! the step is still to do, so no work is lost or repeated; the caller alone can do
//! all of it, so a helper that starts late (its rayon worker busy elsewhere) or never
//! only costs speed, never a deadlock. A participant that finds nothing ready spins for
//! [`SPIN_BUDGET`] and then yields its core. Compared to a rayon fork-join per step, the
//! region saves the wake-up of the helper thread at every step (about 10 µs on this
//! virtual machine, a fifth of a 200 x 200 step on 2 cores).
//!
//! With one participant the region uses 2 buffers (no band runs ahead, and the buffer
//! written is the one read the step before, still in cache).
//!
//! Every new value is a function of old values only, computed by the same instructions
//! whichever participant computes its band, so the result is bitwise independent of the
//! thread count, of the band layout and of the schedule.
//!
//! # Errors and panics
//!
//! A band that meets an out-of-bounds value at step `s` stops after that kernel call,
//! records the first offending node and lowers the region's end to `s + 1`
//! (`blown_at`, the earliest such step): no band starts a later step, and the buffers
//! still hold every band's state `s`, the last valid potential (a band writes state `t`
//! over state `t - buffers` only once every band has computed state `t + 1 - buffers`).
//! The ionic states, updated in place, may be up to `buffers - 1` steps further. A
//! panic in a participant (a user's model, say) raises another flag that makes the
//! others return at once, so the panic reaches the caller instead of leaving a
//! participant spinning.

use std::sync::atomic::{AtomicBool, AtomicUsize, Ordering};
use std::sync::{Mutex, MutexGuard, PoisonError};
use std::time::{Duration, Instant};

use crate::fd::StencilRows;
use crate::real::Real;

/// How long a participant that finds no band ready spins (`spin_loop` hints) before
/// it starts yielding its core to the scheduler: about one band of the paper's 200²
/// grid on two cores (a step there takes 40–60 µs), so that a participant whose partner
/// was descheduled gives its core away within a fraction of a step. (A count of spins
/// would not do: a `spin_loop` hint takes 27 ns on AMD Zen 4, about 70 ns on Intel's
/// recent server cores, where the earlier 16384 spins cost 10–25 steps.)
const SPIN_BUDGET: Duration = Duration::from_micros(5);

/// What a band computes: one step of its rows.
pub(super) trait BandStep<T>: Sync {
    /// Advances the rows `j0..` of the band (as many as `rows.v_new` holds) by step
    /// `step` (0-based within the region), reading the old potential of the band and the
    /// rows just outside it from `rows.old`; returns the first out-of-bounds value, if
    /// any (the band's rows after those of the kernel call that met it are then left as
    /// they are).
    fn step_band(&self, step: usize, j0: usize, rows: BandRows<'_, T>) -> Option<Offender>;
}

/// The buffers of one band for one step.
pub(super) struct BandRows<'a, T> {
    /// The old potential around the band.
    pub old: OldBand<'a, T>,
    /// The band's rows of the new potential.
    pub v_new: &'a mut [T],
    /// The band's rows of the ionic states (updated in place).
    pub states: &'a mut [T],
    /// Twice [`scratch_rows`] rows of scratch: the terms of a kernel call and those of
    /// the next one, written while the first runs.
    pub scratch: &'a mut [T],
}

/// The old potential of a band and the rows just outside it.
#[derive(Clone, Copy)]
pub(super) struct OldBand<'a, T> {
    /// The band's rows.
    pub v: &'a [T],
    /// The row below the band's first row.
    pub below: &'a [T],
    /// The row above the band's last row.
    pub above: &'a [T],
}

impl<'a, T> OldBand<'a, T> {
    /// The three rows around row `r` of the band (`nx` columns).
    pub fn around(&self, r: usize, nx: usize) -> StencilRows<'a, T> {
        let rows = self.v.len() / nx;
        let row = |k: usize| &self.v[k * nx..(k + 1) * nx];
        StencilRows {
            below: if r == 0 { self.below } else { row(r - 1) },
            here: row(r),
            above: if r + 1 == rows {
                self.above
            } else {
                row(r + 1)
            },
        }
    }
}

/// A non-finite or exploding value: flat node index, field, value.
#[derive(Clone, Debug)]
pub(super) struct Offender {
    /// Flat index of the node.
    pub index: usize,
    /// Field name.
    pub field: &'static str,
    /// The value (widened).
    pub value: f64,
}

/// How a region ended.
pub(super) enum Outcome {
    /// All steps done.
    Completed,
    /// Values left the bounds at step `step` (0-based; the steps before it are valid);
    /// `offender` is the first of them (smallest node index).
    BlownUp { step: usize, offender: Offender },
}

/// Potential buffers of a region with several participants: a band may run up to
/// `BUFFERS - 2` steps ahead of the slowest band ([`Region::ready`]).
pub(super) const BUFFERS: usize = 3;

/// Storage a region borrows: the potential buffers, the states, and per band twice
/// [`scratch_rows`] scratch rows, two halo rows and four edge rows (first and last row,
/// two parities).
pub(super) struct RegionBuffers<'a, T> {
    /// The potential buffers, the first holding the start (state 0): state `s` of the
    /// region is in buffer `s % n`, with `n` = 2 for one participant and [`BUFFERS`]
    /// for more.
    pub v: [&'a mut [T]; BUFFERS],
    pub states: &'a mut [T],
    /// At least [`rows_per_band`] rows per band.
    pub rows: &'a mut [T],
}

/// Cells of a band's scratch: the rows whose diffusion terms the stepper writes before
/// one call of the ionic kernel over all of them. A 200-cell row is short for a kernel
/// call (its loop set-up, remainder and bound reduction are paid per call); 800 cells
/// of the four arrays a kernel streams take 25.6 KiB in `f64`, inside a 32 KiB L1.
/// (On AMD Zen 5, `rigid` 200² on two threads against 800 cells: 200 cells 6–14 % and
/// 400 cells 2–8 % slower, 1 200–2 400 cells within -5 to +2 %; `docs/electrics.md` §10.)
const SCRATCH_CELLS: usize = 800;

/// Rows of a band's scratch on a grid of `nx` columns: `SCRATCH_CELLS / nx`, at least 1.
pub(super) fn scratch_rows(nx: usize) -> usize {
    (SCRATCH_CELLS / nx).max(1)
}

/// Rows of storage a region needs per band on a grid of `nx` columns (the two scratches,
/// 2 halos, 4 edges).
pub(super) fn rows_per_band(nx: usize) -> usize {
    2 * scratch_rows(nx) + 6
}

/// One band's data, owned by whichever participant claimed its current step.
struct Band<'a, T> {
    /// Steps of the region the band has done.
    step: usize,
    j0: usize,
    /// The band's rows of the potential buffers: state `s` in `v[s % Region::buffers]`.
    v: Vec<&'a mut [T]>,
    states: &'a mut [T],
    scratch: &'a mut [T],
    below: &'a mut [T],
    above: &'a mut [T],
    /// The step at which the band met an out-of-bounds value, and the first one.
    offender: Option<(usize, Offender)>,
}

/// A band's state `s` (read) and the buffer of state `s + 1` (written), of the first
/// `buffers` of its potential buffers `v` (state `s` in `v[s % buffers]`).
fn old_and_new<'b, T>(v: &'b mut [&mut [T]], s: usize, buffers: usize) -> (&'b [T], &'b mut [T]) {
    let (old, new) = (s % buffers, (s + 1) % buffers);
    if old < new {
        let (low, high) = v.split_at_mut(new);
        (&*low[old], &mut *high[0])
    } else {
        let (low, high) = v.split_at_mut(old);
        (&*high[0], &mut *low[new])
    }
}

/// A band's published first and last rows of one parity.
struct Edges<'a, T> {
    first: &'a mut [T],
    last: &'a mut [T],
}

impl<T: Copy> Edges<'_, T> {
    fn publish(&mut self, band: &[T], nx: usize) {
        self.first.copy_from_slice(&band[..nx]);
        self.last.copy_from_slice(&band[band.len() - nx..]);
    }
}

/// The order in which a participant claims the bands of a step: its own contiguous
/// share upwards, then the others downwards from the band below its share, so that a
/// participant done early takes the bands the others would reach last.
#[derive(Clone, Copy, Debug)]
struct ClaimOrder {
    first: usize,
    own: usize,
    n_bands: usize,
}

impl ClaimOrder {
    fn new(p: usize, participants: usize, n_bands: usize) -> Self {
        let first = p * n_bands / participants;
        let end = (p + 1) * n_bands / participants;
        Self {
            first,
            own: end - first,
            n_bands,
        }
    }

    fn bands(self) -> impl Iterator<Item = usize> {
        let Self {
            first,
            own,
            n_bands,
        } = self;
        let own_share = (0..own).map(move |i| first + i);
        let others = (1..=n_bands - own).map(move |k| (first + n_bands - k) % n_bands);
        own_share.chain(others)
    }
}

/// A band's count of steps done, alone on its cache line (each is written by the
/// participant that steps the band and read by those of its neighbours).
#[repr(align(128))]
struct Progress(AtomicUsize);

/// A region of `steps` steps over a set of bands.
pub(super) struct Region<'a, T, K> {
    kernel: &'a K,
    nx: usize,
    steps: usize,
    bands: Vec<Mutex<Band<'a, T>>>,
    /// `edges[2 * b + parity]`.
    edges: Vec<Mutex<Edges<'a, T>>>,
    /// Steps done per band, stored after the band's new edges are published.
    progress: Vec<Progress>,
    /// Potential buffers in use: [`BUFFERS`] with several participants (so that a band
    /// can run ahead of the slowest, see [`Region::ready`]), 2 with one (no band runs
    /// ahead; the buffer written is then the one read the step before, still cached).
    buffers: usize,
    /// The earliest step at which a band met an out-of-bounds value (`usize::MAX`:
    /// none); no band starts a later step.
    blown_at: AtomicUsize,
    panicked: AtomicBool,
}

/// Locks a mutex whether or not a panicking participant poisoned it (after a panic the
/// region only winds down).
fn lock<X>(m: &Mutex<X>) -> MutexGuard<'_, X> {
    m.lock().unwrap_or_else(PoisonError::into_inner)
}

/// Raises the region's panic flag if dropped during a panic.
struct PanicFlag<'a>(&'a AtomicBool);

impl Drop for PanicFlag<'_> {
    fn drop(&mut self) {
        if std::thread::panicking() {
            self.0.store(true, Ordering::Release);
        }
    }
}

/// What a participant found at one band.
#[derive(Clone, Copy, PartialEq, Eq)]
enum Claim {
    /// It computed the band's next step.
    Stepped,
    /// The band has done every step it will do.
    Finished,
    /// Not now: not ready, another participant's, or being computed.
    Later,
}

impl<'a, T: Real, K: BandStep<T>> Region<'a, T, K> {
    /// A region of `steps` steps of `kernel` over bands of `band_rows` rows (the last
    /// band may be shorter) of a grid of `nx` columns; publishes the initial edges.
    pub fn new(
        kernel: &'a K,
        nx: usize,
        band_rows: usize,
        n_states: usize,
        steps: usize,
        buffers: RegionBuffers<'a, T>,
    ) -> Self {
        let band = band_rows * nx;
        let n_bands = buffers.v[0].len().div_ceil(band);
        // an internal invariant (the stepper sizes `rows` for its most bands): with fewer
        // scratch rows, the zip below would silently leave bands out
        assert!(
            buffers.rows.len() >= n_bands * rows_per_band(nx) * nx,
            "region scratch too small for {n_bands} bands"
        );
        let mut bands = Vec::with_capacity(n_bands);
        let mut edges = Vec::with_capacity(2 * n_bands);
        let band_storage = buffers.rows.chunks_exact_mut(rows_per_band(nx) * nx);
        let mut potentials = buffers.v.map(|v| v.chunks_mut(band));
        for (b, (states, rows)) in buffers
            .states
            .chunks_mut(band * n_states)
            .zip(band_storage)
            .enumerate()
        {
            let v: Vec<&mut [T]> = potentials
                .iter_mut()
                .map(|p| p.next().expect("every buffer has the grid's length"))
                .collect();
            let (scratch, rows) = rows.split_at_mut(2 * scratch_rows(nx) * nx);
            let mut rows = rows.chunks_exact_mut(nx);
            let mut next_row = || rows.next().expect("rows_per_band rows per band");
            let (below, above) = (next_row(), next_row());
            for _parity in 0..2 {
                edges.push(Mutex::new(Edges {
                    first: next_row(),
                    last: next_row(),
                }));
            }
            lock(&edges[2 * b]).publish(v[0], nx);
            bands.push(Mutex::new(Band {
                step: 0,
                j0: b * band_rows,
                v,
                states,
                scratch,
                below,
                above,
                offender: None,
            }));
        }
        Self {
            kernel,
            nx,
            steps,
            progress: (0..n_bands)
                .map(|_| Progress(AtomicUsize::new(0)))
                .collect(),
            bands,
            edges,
            blown_at: AtomicUsize::new(usize::MAX),
            panicked: AtomicBool::new(false),
            buffers: BUFFERS,
        }
    }

    /// Runs the region on the calling thread and `threads - 1` rayon helpers (no more
    /// participants than bands); returns how it ended and which buffer of
    /// [`RegionBuffers::v`] holds the potential of its last valid state.
    pub fn run(mut self, threads: usize) -> (Outcome, usize) {
        let participants = threads.clamp(1, self.bands.len());
        self.buffers = if participants > 1 { BUFFERS } else { 2 };
        rayon::in_place_scope(|scope| {
            for p in 1..participants {
                let region = &self;
                scope.spawn(move |_| region.participate(p, participants));
            }
            self.participate(0, participants);
        });
        let (buffers, steps) = (self.buffers, self.steps);
        let outcome = self.outcome();
        let valid = match &outcome {
            Outcome::Completed => steps,
            Outcome::BlownUp { step, .. } => *step,
        };
        (outcome, valid % buffers)
    }

    /// How the region ended, once every participant has returned.
    fn outcome(self) -> Outcome {
        let step = self.blown_at.load(Ordering::Acquire);
        if step == usize::MAX {
            return Outcome::Completed;
        }
        // bands that blew up at a later step, before `step` was known, do not count
        let offender = self
            .bands
            .into_iter()
            .filter_map(|b| {
                b.into_inner()
                    .unwrap_or_else(PoisonError::into_inner)
                    .offender
            })
            .filter(|(at, _)| *at == step)
            .map(|(_, o)| o)
            .min_by_key(|o| o.index)
            .expect("the band that set blown_at recorded its offender");
        Outcome::BlownUp { step, offender }
    }

    /// Steps the region does: all of them, or up to the earliest blown-up step.
    fn end(&self) -> usize {
        self.steps
            .min(self.blown_at.load(Ordering::Acquire).saturating_add(1))
    }

    fn progress(&self, b: usize) -> usize {
        self.progress[b].0.load(Ordering::Acquire)
    }

    /// Participant `p` of `participants`: passes over the bands, its own share first,
    /// computing each band's next step when it is ready, until every band is done, or a
    /// panic elsewhere. A band of another participant is taken only when it lags behind
    /// every band of this one's share (the owner is late or descheduled).
    fn participate(&self, p: usize, participants: usize) {
        let _flag = PanicFlag(&self.panicked);
        let order = ClaimOrder::new(p, participants, self.bands.len());
        let mut floor = 0;
        let mut idle_since = None;
        loop {
            if self.panicked.load(Ordering::Acquire) {
                return;
            }
            let own = order.bands().take(order.own);
            let own_min = own.map(|b| self.progress(b)).min().unwrap_or(usize::MAX);
            let (mut stepped, mut finished) = (false, true);
            for (i, b) in order.bands().enumerate() {
                let lag_below = (i >= order.own).then_some(own_min);
                let claim = self.try_step_band(b, lag_below, &mut floor);
                stepped |= claim == Claim::Stepped;
                finished &= claim == Claim::Finished;
            }
            if finished {
                return;
            }
            if stepped {
                idle_since = None;
            } else if idle_since.get_or_insert_with(Instant::now).elapsed() < SPIN_BUDGET {
                std::hint::spin_loop();
            } else {
                std::thread::yield_now();
            }
        }
    }

    /// Whether band `b` may compute step `s`: its neighbours have done step `s - 1`
    /// (their edges of state `s` are published) and every band has done step
    /// `s + 1 - buffers` (so that no band can still blow up at a step whose state `b`
    /// would overwrite: the buffers keep the states from `s + 2 - buffers` to `s + 1`).
    /// `floor` is a lower bound of every band's progress, raised here when needed.
    fn ready(&self, b: usize, s: usize, floor: &mut usize) -> bool {
        let n_bands = self.bands.len();
        let (below, above) = ((b + n_bands - 1) % n_bands, (b + 1) % n_bands);
        if self.progress(below) < s || self.progress(above) < s {
            return false;
        }
        let ahead = self.buffers - 2;
        if *floor + ahead < s {
            *floor = (0..n_bands).map(|c| self.progress(c)).min().unwrap_or(0);
        }
        *floor + ahead >= s
    }

    /// Band `b`'s next step, if it is ready and free, and (with `lag_below`) only if
    /// the band has done fewer steps than that: halos from the neighbours' edges, the
    /// kernel, publish the new edges, count the step. The band's lock is the claim
    /// (`try_lock`), its step counter says whether the step is still to do.
    fn try_step_band(&self, b: usize, lag_below: Option<usize>, floor: &mut usize) -> Claim {
        let s = self.progress(b);
        // the neighbours' progress before `end`: a band that blew up raised `blown_at`
        // before it counted its step
        if s >= self.end() {
            return Claim::Finished;
        }
        let lagging = lag_below.is_none_or(|own_min| s < own_min);
        if !lagging || !self.ready(b, s, floor) || s >= self.end() {
            return Claim::Later;
        }
        let Ok(mut guard) = self.bands[b].try_lock() else {
            return Claim::Later; // being computed by another participant (or poisoned)
        };
        let band = &mut *guard;
        if band.step != s {
            return Claim::Later;
        }
        let n_bands = self.bands.len();
        let parity = s % 2;
        let (below, above) = ((b + n_bands - 1) % n_bands, (b + 1) % n_bands);
        band.below
            .copy_from_slice(&lock(&self.edges[2 * below + parity]).last[..]);
        band.above
            .copy_from_slice(&lock(&self.edges[2 * above + parity]).first[..]);
        let (old, new) = old_and_new(&mut band.v, s, self.buffers);
        let rows = BandRows {
            old: OldBand {
                v: old,
                below: &*band.below,
                above: &*band.above,
            },
            v_new: new,
            states: &mut *band.states,
            scratch: &mut *band.scratch,
        };
        if let Some(offender) = self.kernel.step_band(s, band.j0, rows) {
            band.offender = Some((s, offender));
            self.blown_at.fetch_min(s, Ordering::AcqRel);
        }
        let (_, new) = old_and_new(&mut band.v, s, self.buffers);
        lock(&self.edges[2 * b + 1 - parity]).publish(new, self.nx);
        band.step += 1;
        drop(guard);
        self.progress[b].0.store(s + 1, Ordering::Release);
        Claim::Stepped
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_participant_claims_every_band_once_its_own_share_first() {
        for n_bands in 1..=9 {
            for participants in 1..=n_bands {
                let mut owners = vec![0; n_bands];
                for p in 0..participants {
                    let order: Vec<usize> =
                        ClaimOrder::new(p, participants, n_bands).bands().collect();
                    let mut sorted = order.clone();
                    sorted.sort_unstable();
                    assert_eq!(sorted, (0..n_bands).collect::<Vec<_>>());
                    let share = ClaimOrder::new(p, participants, n_bands);
                    for &b in &order[..share.own] {
                        owners[b] += 1;
                    }
                    // after its own share, the band just below it comes first
                    if share.own < n_bands {
                        assert_eq!(order[share.own], (share.first + n_bands - 1) % n_bands);
                    }
                }
                assert!(owners.iter().all(|&o| o == 1), "shares partition the bands");
            }
        }
    }
}
