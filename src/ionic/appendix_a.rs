//! Paper Appendix A (SPEC §6.2): when does a fixed stretch make a resting cell fire?
//!
//! With the SAC and `w = 0`, the right-hand side of (9) for a cell is
//!
//! ```text
//! -k v (v - a1)(v - 1) - Gs (Ic - 1)(v - 1) = -(v - 1) (k v^2 - k a1 v + Gs (Ic - 1)),
//! ```
//!
//! so besides `v = 1` its roots are (eq. (A.1), corrected: the paper prints `a1 k` where
//! the cubic gives `k a1^2`)
//!
//! ```text
//! v± = a1/2 (1 ± sqrt(1 - 4 Gs (Ic - 1) / (k a1^2))),
//! ```
//!
//! `v-` stable, `v+` the excitation threshold. They merge at (A.2, corrected)
//! `Ic - 1 = k a1^2 / (4 Gs)`, beyond which the resting state at `w = 0` is gone and
//! `v` runs up to 1.
//!
//! # Why the simulated threshold is higher
//!
//! The algebraic value freezes `w = 0`. A cell held at a fixed stretch slightly above
//! it moves up slowly through the bottleneck left where the roots merged (near
//! `v = a1/2`), and meanwhile `w` relaxes towards its nullcline
//! `w = -k v (v - a2 - 1) > 0`; the term `-v w` pulls `v` back, so the stretched resting
//! state survives (shifted to a positive `(v, w)` equilibrium) until a larger stretch.
//! [`simulated_threshold`] measures that larger value by bisection on `Ic - 1` with the
//! single-cell runner, `w` dynamics included.

use super::cell::{CellRun, HeldStretch, FIRING_AMPLITUDE};
use super::{AlievPanfilov, Scheme};
use crate::error::{ensure_positive, Error, Result};

/// The roots `(v-, v+)` of `k v^2 - k a1 v + Gs (Ic - 1)` (eq. (A.1), corrected), or
/// `None` past the critical stretch (complex roots). `Ic <= 1` means no SAC: the roots
/// are `(0, a1)`.
pub fn resting_roots(model: &AlievPanfilov, gs: f64, ic: f64) -> Option<(f64, f64)> {
    let (k, a1) = (model.k(), model.a1());
    let load = gs * (ic - 1.0).max(0.0);
    let disc = 1.0 - 4.0 * load / (k * a1 * a1);
    (disc >= 0.0).then(|| {
        let s = disc.sqrt();
        // v- by the cancellation-free form: v- v+ = load / k
        let v_plus = 0.5 * a1 * (1.0 + s);
        (load / (k * v_plus), v_plus)
    })
}

/// The critical stretch `Ic - 1 = k a1^2 / (4 Gs)` (eq. (A.2), corrected) at which `v±`
/// merge.
///
/// # Errors
/// [`Error::InvalidParameter`] unless `gs` is finite and positive.
pub fn critical_stretch(model: &AlievPanfilov, gs: f64) -> Result<f64> {
    ensure_positive("gs", gs)?;
    Ok(model.k() * model.a1() * model.a1() / (4.0 * gs))
}

/// How [`simulated_threshold`] runs and brackets.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ThresholdSearch {
    /// Time step of the cell runs.
    pub dt: f64,
    /// Length of each run (it must cover the slow passage near the threshold).
    pub t_end: f64,
    /// Scheme of the cell runs.
    pub scheme: Scheme,
    /// Bisection stops when the bracket on `Ic - 1` is narrower than this.
    pub tolerance: f64,
}

impl Default for ThresholdSearch {
    fn default() -> Self {
        Self {
            dt: 0.02,
            t_end: 2000.0,
            scheme: Scheme::SemiImplicit,
            tolerance: 1e-6,
        }
    }
}

/// The smallest `Ic - 1` for which a cell starting at rest (`v = w = 0`) and held at
/// that stretch fires within `search.t_end` (its `v` rises by [`FIRING_AMPLITUDE`]).
/// Bisection between `0` (never fires) and a bracket found by doubling from the
/// algebraic [`critical_stretch`].
///
/// # Errors
/// [`Error::InvalidParameter`] for a bad `gs` or search setting, or if no stretch up to
/// `2^20` times the critical one makes the cell fire; errors of [`CellRun::run`].
pub fn simulated_threshold(
    model: &AlievPanfilov,
    gs: f64,
    search: &ThresholdSearch,
) -> Result<f64> {
    ensure_positive("tolerance", search.tolerance)?;
    let critical = critical_stretch(model, gs)?;
    let fires = |load: f64| -> Result<bool> {
        let run = CellRun {
            dt: search.dt,
            t_end: search.t_end,
            scheme: search.scheme,
            stretch: HeldStretch { gs, ic: 1.0 + load },
        };
        let trace = run.run(model, 0.0, &[0.0])?;
        Ok(trace.v.iter().any(|&v| v >= FIRING_AMPLITUDE))
    };
    let mut hi = critical;
    let mut doublings = 0;
    while !fires(hi)? {
        hi *= 2.0;
        doublings += 1;
        if doublings > 20 {
            return Err(Error::InvalidParameter {
                name: "gs",
                value: gs,
                reason: "no stretch up to 2^20 x the critical one makes the cell fire",
            });
        }
    }
    let mut lo = if doublings == 0 { 0.0 } else { hi / 2.0 };
    while hi - lo > search.tolerance {
        let mid = 0.5 * (lo + hi);
        if fires(mid)? {
            hi = mid;
        } else {
            lo = mid;
        }
    }
    Ok(hi)
}
