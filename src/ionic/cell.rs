//! Single-cell runner (openCARP's `bench`): one cell, optionally held at a fixed fibre
//! stretch, integrated with any [`IonicModel`] and [`Scheme`], and the action-potential
//! measures of its trace.
//!
//! The stretch-activated current of SPEC §1 (paper eq. (16)) enters as the per-cell
//! source `-I_sac = -Gs (Ic - 1)(v - 1)` when `Ic > 1` (zero otherwise), re-evaluated at
//! the old `v` of every step, exactly as the tissue stepper treats sources.
//!
//! ```
//! use cardiomech::ionic::{cell::{CellRun, HeldStretch}, AlievPanfilov, Scheme};
//! let run = CellRun { dt: 0.02, t_end: 100.0, scheme: Scheme::SemiImplicit, stretch: HeldStretch::NONE };
//! let trace = run.run(&AlievPanfilov::default(), 0.3, &[0.0]).unwrap();
//! let ap = trace.action_potential(0.0);
//! assert!(ap.peak > 0.9 && ap.apd90.is_some());
//! ```

use super::{is_blow_up, IonicModel, Scheme};
use crate::error::{ensure_finite, ensure_non_negative, Error, Result};
use crate::sac::{SacForm, StretchActivatedCurrent};

/// Contribution of the paper's stretch-activated current to `dv/dt` (eq. (16), SPEC
/// §1): `-Gs (Ic - 1)(v - 1)` if `Ic > 1`, else `0`, i.e.
/// [`StretchActivatedCurrent::source`] of the invariant form. `Ic = |F n|^2` is the
/// squared fibre stretch, so `Ic - 1 ~ 2 (lambda - 1)`: this `Gs` is about half the `Gs`
/// of SAC forms written with `lambda - 1`.
#[inline]
pub fn sac_source(gs: f64, ic: f64, v: f64) -> f64 {
    StretchActivatedCurrent {
        gs,
        form: SacForm::Invariant,
    }
    .source(v, ic)
}

/// A fixed stretch applied to a cell: SAC conductance `gs` and stretch measure `ic`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct HeldStretch {
    /// SAC conductance `Gs` (dimensionless rate).
    pub gs: f64,
    /// Squared fibre stretch `Ic = |F n|^2` (1 = unstretched).
    pub ic: f64,
}

impl HeldStretch {
    /// No stretch, no SAC.
    pub const NONE: Self = Self { gs: 0.0, ic: 1.0 };

    /// The source `-I_sac(v)` this stretch adds to `dv/dt` ([`sac_source`]).
    #[inline]
    pub fn source(&self, v: f64) -> f64 {
        sac_source(self.gs, self.ic, v)
    }
}

/// How to run a single cell.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct CellRun {
    /// Time step.
    pub dt: f64,
    /// End time: the run takes `ceil(t_end / dt)` steps (within a `1e-9` relative
    /// tolerance), so the last sample is at `n dt >= t_end`.
    pub t_end: f64,
    /// Integration scheme.
    pub scheme: Scheme,
    /// Fixed stretch (SAC) applied throughout.
    pub stretch: HeldStretch,
}

/// Samples of a single-cell run, one per step including `t = 0`.
#[derive(Clone, Debug, PartialEq)]
pub struct Trace {
    /// Times `k dt`.
    pub t: Vec<f64>,
    /// Potential at each time.
    pub v: Vec<f64>,
    /// Other state variables at each time, sample-major (`n_states` per sample).
    pub states: Vec<f64>,
    /// Number of state variables per sample.
    pub n_states: usize,
}

/// Action-potential measures of a [`Trace`].
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActionPotential {
    /// Largest `v` of the trace.
    pub peak: f64,
    /// Time of the peak.
    pub t_peak: f64,
    /// Action-potential duration at 90% repolarisation: time from the upward to the
    /// next downward crossing of `rest + 0.1 (peak - rest)` (linear interpolation), or
    /// `None` if the cell did not fire (`peak - rest < FIRING_AMPLITUDE`) or did not
    /// repolarise within the run.
    pub apd90: Option<f64>,
}

/// Smallest rise above rest that counts as an action potential (the upstroke of the
/// normalised models reaches about 1; sub-threshold responses stay below `a1` plus a
/// little).
pub const FIRING_AMPLITUDE: f64 = 0.5;

/// The most steps a single-cell run may take (guards against `t_end / dt` typos).
pub const MAX_CELL_STEPS: usize = 100_000_000;

impl CellRun {
    /// Number of steps the run takes.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if `t_end` is negative or not finite or the run would
    /// exceed [`MAX_CELL_STEPS`].
    pub fn n_steps(&self) -> Result<usize> {
        ensure_non_negative("t_end", self.t_end)?;
        let n = (self.t_end / self.dt * (1.0 - 1e-9)).ceil();
        if n > MAX_CELL_STEPS as f64 {
            return Err(Error::InvalidParameter {
                name: "t_end",
                value: self.t_end,
                reason: "t_end / dt exceeds the single-cell step limit of 1e8",
            });
        }
        Ok(n as usize)
    }

    /// Integrates `model` from `(v0, states0)` and returns the trace.
    ///
    /// # Errors
    /// [`Error::UnsupportedScheme`] / [`Error::InvalidParameter`] for a bad scheme, `dt`,
    /// `t_end` or non-finite initial values or stretch; [`Error::ShapeMismatch`] if
    /// `states0` does not have `n_states()` entries; [`Error::BlowUp`] (node `(0, 0)`)
    /// if a value leaves `[-BLOW_UP_BOUND, BLOW_UP_BOUND]` or becomes NaN.
    pub fn run<M: IonicModel + ?Sized>(
        &self,
        model: &M,
        v0: f64,
        states0: &[f64],
    ) -> Result<Trace> {
        model.check_step(self.scheme, self.dt)?;
        let n = self.n_steps()?;
        ensure_finite("v0", v0)?;
        ensure_finite("gs", self.stretch.gs)?;
        ensure_finite("ic", self.stretch.ic)?;
        let ns = model.n_states();
        if states0.len() != ns {
            return Err(Error::ShapeMismatch {
                what: "initial cell states",
                expected: format!("{ns} values ({:?})", model.state_names()),
                found: format!("{} values", states0.len()),
            });
        }
        crate::grid::check_finite("initial cell states", states0)?;
        let mut trace = Trace {
            t: Vec::with_capacity(n + 1),
            v: Vec::with_capacity(n + 1),
            states: Vec::with_capacity((n + 1) * ns),
            n_states: ns,
        };
        let (mut v, mut s) = (v0, states0.to_vec());
        trace.push(0.0, v, &s);
        for step in 1..=n {
            let t = step as f64 * self.dt;
            let mut v_new = 0.0;
            let src = self.stretch.source(v);
            model.step(
                self.scheme,
                self.dt,
                std::slice::from_ref(&v),
                std::slice::from_ref(&src),
                &mut s,
                std::slice::from_mut(&mut v_new),
            );
            v = v_new;
            check_bounded(model, t, v, &s)?;
            trace.push(t, v, &s);
        }
        Ok(trace)
    }
}

fn check_bounded<M: IonicModel + ?Sized>(model: &M, t: f64, v: f64, s: &[f64]) -> Result<()> {
    let culprit = if is_blow_up(v) {
        Some(("v", v))
    } else {
        s.iter()
            .position(|&x| is_blow_up(x))
            .map(|k| (model.state_names()[k], s[k]))
    };
    match culprit {
        None => Ok(()),
        Some((field, value)) => Err(Error::BlowUp {
            field,
            time: t,
            i: 0,
            j: 0,
            value,
        }),
    }
}

impl Trace {
    fn push(&mut self, t: f64, v: f64, s: &[f64]) {
        self.t.push(t);
        self.v.push(v);
        self.states.extend_from_slice(s);
    }

    /// Number of samples.
    pub fn len(&self) -> usize {
        self.t.len()
    }

    /// Whether the trace has no samples (never, for a trace from [`CellRun::run`]).
    pub fn is_empty(&self) -> bool {
        self.t.is_empty()
    }

    /// State variable `s` at every sample.
    pub fn state(&self, s: usize) -> impl Iterator<Item = f64> + '_ {
        self.states
            .iter()
            .skip(s)
            .step_by(self.n_states.max(1))
            .copied()
    }

    /// Peak and APD90 of the trace relative to the resting potential `rest`.
    pub fn action_potential(&self, rest: f64) -> ActionPotential {
        let (k_peak, peak) =
            self.v
                .iter()
                .copied()
                .enumerate()
                .fold((0, f64::NEG_INFINITY), |best, (k, v)| {
                    if v > best.1 {
                        (k, v)
                    } else {
                        best
                    }
                });
        let t_peak = self.t.get(k_peak).copied().unwrap_or(0.0);
        let apd90 = (peak - rest >= FIRING_AMPLITUDE)
            .then(|| {
                let level = rest + 0.1 * (peak - rest);
                let up = self.crossing(level, 0..=k_peak, true)?;
                let down = self.crossing(level, k_peak..=self.len() - 1, false)?;
                Some(down - up)
            })
            .flatten();
        ActionPotential {
            peak,
            t_peak,
            apd90,
        }
    }

    /// First time in `range` at which `v` crosses `level` upwards (`rising`) or
    /// downwards, linearly interpolated. A trace that starts at or above `level`
    /// crosses upwards at its first sample.
    fn crossing(
        &self,
        level: f64,
        range: std::ops::RangeInclusive<usize>,
        rising: bool,
    ) -> Option<f64> {
        let start = *range.start();
        if rising && self.v[start] >= level {
            return Some(self.t[start]);
        }
        let above = |v: f64| if rising { v >= level } else { v < level };
        (start + 1..=*range.end())
            .find(|&k| above(self.v[k]))
            .map(|k| {
                let (v0, v1) = (self.v[k - 1], self.v[k]);
                let frac = (level - v0) / (v1 - v0);
                self.t[k - 1] + frac * (self.t[k] - self.t[k - 1])
            })
    }
}
