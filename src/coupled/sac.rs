//! The stretch-activated current as a source of the tissue stepper (the formula:
//! [`crate::sac`]).
//!
//! `I_sac = g(X) (v - E_sac)` (`E_sac = 1` by default, [`StretchActivatedCurrent::reversal`]) with a conductance field `g >= 0` computed once per mechanics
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

use crate::electrics::tissue::Source;
use crate::grid::Grid;
use crate::real::Real;
pub use crate::sac::{SacForm, StretchActivatedCurrent};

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
    /// A source with zero conductance on the nodes of the electrical `grid`.
    pub fn new(sac: StretchActivatedCurrent, grid: &Grid) -> Self {
        Self {
            sac,
            nx: grid.nx(),
            conductance: vec![T::zero(); grid.len()],
        }
    }

    /// Refills the conductance field from the fibre invariant `Ic` at every node (rows
    /// in parallel).
    ///
    /// # Panics
    /// If `ic` does not have one value per node of the source's grid.
    pub fn update(&mut self, ic: &[f64]) {
        assert_eq!(
            ic.len(),
            self.conductance.len(),
            "SacSource::update: one Ic per node of the grid"
        );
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
            T::narrow(self.sac.reversal),
            v_row,
            out,
        );
    }
}

/// `out -= g (v - e)` over a row (`e = E_sac`, exactly 1 by default), compiled for
/// AVX-512, AVX2+FMA and NEON with runtime dispatch (the loop is autovectorised, the
/// multiply–add fused).
#[cardiomech_simd::dispatch]
fn subtract_current<T: Real>(g: &[T], e: T, v_row: &[T], out: &mut [T]) {
    for ((o, &v), &g) in out.iter_mut().zip(v_row).zip(g) {
        *o = (-g).mul_add(v - e, *o);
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
        // a dimensional model's reversal potential
        let mv = p.with_reversal(-10.0).unwrap();
        assert_eq!(mv.current(-10.0, 1.5), 0.0);
        assert!((mv.current(20.0, 1.21) - 0.3 * 0.21 * 30.0).abs() < 1e-12);
        assert!(p.with_reversal(f64::NAN).is_err());
    }

    /// The default reversal potential leaves the row source bit for bit `g (v - 1)`.
    #[test]
    fn the_default_reversal_is_the_papers_bit_for_bit() {
        let sac = StretchActivatedCurrent::try_new(0.2, SacForm::Invariant).unwrap();
        let mut source = SacSource::<f64>::new(sac, &Grid::try_new(4, 4, 1.0, [0.0, 0.0]).unwrap());
        source.update(&[[1.3, 1.0, 1.01, 2.0]; 4].concat());
        let v = [0.1, 0.5, 0.97, -0.2];
        let mut out = [0.25; 4];
        source.add_row(0.0, 0, &v, &mut out);
        for k in 0..4 {
            let g = source.conductance()[k];
            assert_eq!(out[k].to_bits(), (-g).mul_add(v[k] - 1.0, 0.25).to_bits());
        }
        // and a written configuration has no `reversal` key
        let text = toml::to_string(&sac).unwrap();
        assert!(!text.contains("reversal"), "{text}");
    }
}
