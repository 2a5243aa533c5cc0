//! The stretch-activated current (paper eq. (16)–(17), SPEC §1).
//!
//! `I_sac = g(X) (v - 1)` with a conductance field `g >= 0` computed once per mechanics
//! interval from the fibre stretch invariant `Ic = |F n|^2` at every electrical node:
//!
//! - [`SacForm::Invariant`] (the paper): `g = Gs (Ic - 1)` where `Ic > 1`, else 0;
//! - [`SacForm::Stretch`] (Panfilov and co-workers): `g = Gs (lambda - 1)` where
//!   `lambda = sqrt(Ic) > 1`, else 0;
//! - [`SacForm::None`]: no current (`g = 0`), whatever `Gs`.
//!
//! Since `Ic - 1 ~ 2 (lambda - 1)`, the paper's `Gs` is about half the `Gs` of the
//! stretch form for the same current. The current enters the potential equation as
//! `dv/dt = ... - I_sac`, explicitly in `v^n` (eq. (29)).

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::electrics::tissue::Source;
use crate::error::{ensure_non_negative, Result};
use crate::real::Real;

/// Which strain measure drives the stretch-activated current.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum SacForm {
    /// `Gs (Ic - 1)(v - 1)` for `Ic > 1` (paper eq. (16)).
    #[default]
    Invariant,
    /// `Gs (lambda - 1)(v - 1)` for `lambda = |F n| > 1` (the SAC literature).
    Stretch,
    /// No stretch-activated current.
    None,
}

/// Parameters of the stretch-activated current.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct StretchActivatedCurrent {
    /// Conductance `Gs` (paper: 0 ... 0.5).
    pub gs: f64,
    /// Strain measure (`kind` in a configuration's `[sac]` table).
    #[serde(default, rename = "kind", alias = "form")]
    pub form: SacForm,
}

impl Default for StretchActivatedCurrent {
    /// The paper's form with the conductance of its Fig. 1 run, `Gs = 0.15`.
    fn default() -> Self {
        Self {
            gs: 0.15,
            form: SacForm::Invariant,
        }
    }
}

impl StretchActivatedCurrent {
    /// A SAC of conductance `gs` and the given form.
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] if `gs` is negative or not finite.
    pub fn try_new(gs: f64, form: SacForm) -> Result<Self> {
        ensure_non_negative("gs", gs)?;
        Ok(Self { gs, form })
    }

    /// The conductance `g(Ic) >= 0` such that `I_sac = g (v - 1)`.
    #[inline]
    pub fn conductance(&self, ic: f64) -> f64 {
        match self.form {
            SacForm::Invariant => self.gs * (ic - 1.0).max(0.0),
            SacForm::Stretch => self.gs * (ic.sqrt() - 1.0).max(0.0),
            SacForm::None => 0.0,
        }
    }

    /// The current `I_sac(v, Ic)`.
    #[inline]
    pub fn current(&self, v: f64, ic: f64) -> f64 {
        self.conductance(ic) * (v - 1.0)
    }
}

/// The SAC as a per-cell [`Source`] of the tissue stepper: holds the conductance field
/// `g` on the electrical grid, refilled from `Ic` every mechanics interval, for fields of
/// `T` (`f64` by default; `g` is computed in `f64` and rounded to `T`).
#[derive(Clone, Debug)]
pub struct SacSource<T: Real = f64> {
    sac: StretchActivatedCurrent,
    nx: usize,
    conductance: Vec<T>,
}

impl<T: Real> SacSource<T> {
    /// A source with zero conductance on a grid of `nx * ny` nodes.
    pub fn new(sac: StretchActivatedCurrent, nx: usize, ny: usize) -> Self {
        Self {
            sac,
            nx,
            conductance: vec![T::zero(); nx * ny],
        }
    }

    /// Refills the conductance field from the fibre invariant `Ic` at every node (rows
    /// in parallel).
    pub fn update(&mut self, ic: &[f64]) {
        let sac = self.sac;
        self.conductance
            .par_chunks_mut(self.nx)
            .zip(ic.par_chunks(self.nx))
            .for_each(|(g, ic)| {
                for (g, &c) in g.iter_mut().zip(ic) {
                    *g = T::narrow(sac.conductance(c));
                }
            });
    }

    /// The conductance field `g` (layout of [`crate::grid`]).
    pub fn conductance(&self) -> &[T] {
        &self.conductance
    }

    /// The SAC parameters.
    pub fn parameters(&self) -> &StretchActivatedCurrent {
        &self.sac
    }
}

impl<T: Real> Source<T> for SacSource<T> {
    fn add_row(&self, _t: f64, j: usize, v_row: &[T], out: &mut [T]) {
        subtract_current(
            &self.conductance[j * self.nx..(j + 1) * self.nx],
            v_row,
            out,
        );
    }
}

/// `out -= g (v - 1)` over a row, compiled for AVX-512, AVX2+FMA and NEON with runtime
/// dispatch (the loop is autovectorised, the multiply–add fused).
#[multiversion::multiversion(targets(
    "x86_64+avx512f+avx512vl+avx512dq+avx512bw+avx2+fma",
    "x86_64+avx2+fma",
    "aarch64+neon"
))]
fn subtract_current<T: Real>(g: &[T], v_row: &[T], out: &mut [T]) {
    for ((o, &v), &g) in out.iter_mut().zip(v_row).zip(g) {
        *o = (-g).mul_add(v - T::one(), *o);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn conductance_forms() {
        let p = StretchActivatedCurrent::try_new(0.3, SacForm::Invariant).unwrap();
        assert_eq!(p.conductance(0.9), 0.0);
        assert!((p.conductance(1.21) - 0.3 * 0.21).abs() < 1e-15);
        let s = StretchActivatedCurrent::try_new(0.3, SacForm::Stretch).unwrap();
        assert!((s.conductance(1.21) - 0.3 * 0.1).abs() < 1e-15);
        // small stretch: the invariant form is about twice the stretch form
        let ic = 1.0012f64;
        assert!((p.conductance(ic) / s.conductance(ic) - 2.0).abs() < 1e-3);
        assert!(StretchActivatedCurrent::try_new(-0.1, SacForm::Invariant).is_err());
        // no current at v = 1 whatever the stretch
        assert_eq!(p.current(1.0, 1.5), 0.0);
    }
}
