//! Conduction in the deformed tissue: the diffusion tensor pulled back to the reference
//! configuration (SPEC §1, paper eq. (29)),
//!
//! `K = J F^-1 D F^-T`,
//!
//! where `D` is the conductivity in the spatial frame (length^2 / time). Two choices of
//! `D` ([`Conductivity`]):
//! - [`Conductivity::Fixed`]: `D = diag(dxx, dyy)` fixed in space, the paper's default;
//! - [`Conductivity::FibreAligned`]: `D(F) = d_t I + (d_f - d_t) (F n ⊗ F n) / |F n|^2`,
//!   the conduction follows the fibres `n(X)` ([`FibreField`]) as they deform.
//!
//! With `adj F = J F^-1` the pull-back is `K = adj(F) D adj(F)^T / J`, one formula for
//! both; for the fibre-aligned tensor it simplifies to
//! `K = d_t J C^-1 + (d_f - d_t) J (n ⊗ n) / Ic` with `C = F^T F`, `Ic = |F n|^2`. `K` is
//! symmetric positive definite whenever `D` is and `J > 0`.
//!
//! [`DeformedConduction`] fills a [`TensorDiffusion`] from the nodal deformation
//! prolonged by [`crate::transfer::Transfer`], in place and without allocating.

use rayon::prelude::*;
use serde::{Deserialize, Serialize};

use crate::constitutive::{Mat2, Vec2};
use crate::error::{ensure_positive, Error, Result};
use crate::fd::{SymmetricTensor, TensorDiffusion, TensorRowMut};
use crate::grid::{any_value, Grid};
use crate::real::Real;
use crate::transfer::Deformation;

pub use crate::fibres::FibreField;

/// The conductivity `D` of the spatial frame (length^2 / time).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(tag = "kind", rename_all = "kebab-case", deny_unknown_fields)]
pub enum Conductivity {
    /// `D = diag(dxx, dyy)`, fixed in space (the paper; `dxx = 2`, `dyy = 1`).
    Fixed {
        /// Conductivity along X.
        dxx: f64,
        /// Conductivity along Y.
        dyy: f64,
    },
    /// `D(F) = d_t I + (d_f - d_t) (F n ⊗ F n) / |F n|^2`: along the deformed fibre
    /// `F n`, `d_f`; across it, `d_t`.
    FibreAligned {
        /// Conductivity along the fibre, `d_f`.
        fibre: f64,
        /// Conductivity across the fibre, `d_t`.
        transverse: f64,
    },
}

impl Default for Conductivity {
    /// The paper's `D = diag(2, 1)`.
    fn default() -> Self {
        Conductivity::Fixed { dxx: 2.0, dyy: 1.0 }
    }
}

impl Conductivity {
    /// Checks that the conductivities are finite and positive.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the offending conductivity.
    pub fn validate(&self) -> Result<()> {
        match *self {
            Conductivity::Fixed { dxx, dyy } => {
                ensure_positive("dxx", dxx)?;
                ensure_positive("dyy", dyy)?;
            }
            Conductivity::FibreAligned { fibre, transverse } => {
                ensure_positive("fibre conductivity", fibre)?;
                ensure_positive("transverse conductivity", transverse)?;
            }
        }
        Ok(())
    }

    /// The spatial conductivity `D` at deformation `f` with reference fibre `n` (unit).
    #[inline]
    pub fn spatial(&self, f: &Mat2, n: &Vec2) -> SymmetricTensor {
        match *self {
            Conductivity::Fixed { dxx, dyy } => SymmetricTensor::diagonal(dxx, dyy),
            Conductivity::FibreAligned { fibre, transverse } => {
                let m = f * n;
                let s = (fibre - transverse) / m.norm_squared();
                SymmetricTensor {
                    xx: transverse + s * m.x * m.x,
                    yy: transverse + s * m.y * m.y,
                    xy: s * m.x * m.y,
                }
            }
        }
    }

    /// The reference-configuration tensor `K = J F^-1 D F^-T = adj(F) D adj(F)^T / J`
    /// (paper eq. (29)) for `J = det F > 0`.
    #[inline]
    pub fn pulled_back(&self, f: &Mat2, n: &Vec2) -> SymmetricTensor {
        pull_back(f, &self.spatial(f, n))
    }
}

/// `adj(F) D adj(F)^T / det F` for a symmetric `D`.
#[inline(always)]
fn pull_back(f: &Mat2, d: &SymmetricTensor) -> SymmetricTensor {
    let jac = f.determinant();
    // rows of adj(F) = J F^-1 = [[F22, -F12], [-F21, F11]]
    let (a, b) = (f[(1, 1)], -f[(0, 1)]);
    let (c, e) = (-f[(1, 0)], f[(0, 0)]);
    let quad =
        |p: f64, q: f64, r: f64, s: f64| p * r * d.xx + (p * s + q * r) * d.xy + q * s * d.yy;
    SymmetricTensor {
        xx: quad(a, b, a, b) / jac,
        yy: quad(c, e, c, e) / jac,
        xy: quad(a, b, c, e) / jac,
    }
}

/// Fills a [`TensorDiffusion`] with `K = J F^-1 D F^-T` from a nodal [`Deformation`]
/// (plan once; [`DeformedConduction::fill`] does not allocate: the nodal `K` is computed
/// row by row as the refill asks for it, never stored whole).
#[derive(Clone, Debug)]
pub struct DeformedConduction {
    grid: Grid,
    conductivity: Conductivity,
    fibres: FibreField,
}

impl DeformedConduction {
    /// A filler for fields on `grid` (the electrical grid).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a bad conductivity; [`Error::ShapeMismatch`] if
    /// the fibre field does not fit `grid`.
    pub fn try_new(grid: Grid, conductivity: Conductivity, fibres: FibreField) -> Result<Self> {
        conductivity.validate()?;
        fibres.check_grid(&grid)?;
        Ok(Self {
            grid,
            conductivity,
            fibres,
        })
    }

    /// The conductivity model.
    pub fn conductivity(&self) -> &Conductivity {
        &self.conductivity
    }

    /// The fibre field.
    pub fn fibres(&self) -> &FibreField {
        &self.fibres
    }

    /// The operator of the undeformed tissue (`F = I`, `K = D(I)`).
    ///
    /// # Errors
    /// None in practice (the conductivity was validated); kept for a uniform API.
    pub fn rigid_operator(&self) -> Result<TensorDiffusion> {
        self.operator(&Deformation::identity(self.grid))
    }

    /// A new operator for `deformation` (allocates; see [`DeformedConduction::fill`];
    /// other precisions: [`TensorDiffusion::to_precision`]).
    ///
    /// # Errors
    /// As [`DeformedConduction::fill`].
    pub fn operator(&self, deformation: &Deformation) -> Result<TensorDiffusion> {
        self.check_deformation(deformation)?;
        TensorDiffusion::from_nodal_rows(self.grid, |j, row| nodal_row(self, deformation, j, row))
    }

    /// Refills `op` (weights in any precision `T`) in place with the pulled-back tensor
    /// of `deformation` (nodal `K`, corner means; no allocation).
    ///
    /// # Errors
    /// [`Error::ShapeMismatch`] if `deformation` or `op` is on another grid;
    /// [`Error::InvalidParameter`] if `J <= 0` or `J` is not finite at some node (the
    /// first such node, smallest flat index).
    pub fn fill<T: Real>(
        &self,
        deformation: &Deformation,
        op: &mut TensorDiffusion<T>,
    ) -> Result<()> {
        use crate::fd::DiffusionOperator;
        self.check_same_grid("diffusion operator", DiffusionOperator::<T>::grid(op))?;
        self.check_deformation(deformation)?;
        op.update_from_nodal_rows(|j, row| nodal_row(self, deformation, j, row))
    }

    fn check_same_grid(&self, what: &'static str, grid: &Grid) -> Result<()> {
        if *grid == self.grid {
            Ok(())
        } else {
            Err(Error::ShapeMismatch {
                what,
                expected: format!("{:?}", self.grid),
                found: format!("{grid:?}"),
            })
        }
    }

    /// Checks that `deformation` is on the grid and `J > 0` (finite) at every node: the
    /// first offending node (smallest flat index) is reported, blocks scanned in
    /// parallel without branches.
    fn check_deformation(&self, deformation: &Deformation) -> Result<()> {
        self.check_same_grid("deformation", deformation.grid())?;
        let jacobian = deformation.jacobian();
        const BLOCK: usize = 4096;
        let Some(block) = jacobian
            .par_chunks(BLOCK)
            .position_first(|c| any_value(c, invalid_jacobian))
        else {
            return Ok(());
        };
        let idx = (block * BLOCK..jacobian.len())
            .find(|&idx| invalid_jacobian(jacobian[idx]))
            .expect("the block holds an invalid J");
        Err(Error::InvalidParameter {
            name: "J = det F (prolonged deformation)",
            value: jacobian[idx],
            reason: "must be finite and > 0 at every electrical node",
        })
    }
}

/// `J` is not finite and positive (NaN included).
#[inline(always)]
fn invalid_jacobian(j: f64) -> bool {
    !((j > 0.0) & (j < f64::INFINITY))
}

/// Writes the nodal `K` of row `j` of `deformation` under `conduction` into `out`.
/// Compiled for AVX-512, AVX2 and NEON with runtime dispatch (no operation is fused, so
/// every build gives the same bits).
#[cardiomech_simd::dispatch]
fn nodal_row<'a>(
    conduction: &DeformedConduction,
    deformation: &Deformation,
    j: usize,
    out: TensorRowMut<'a>,
) {
    let nx = conduction.grid.nx();
    let row = j * nx..(j + 1) * nx;
    match conduction.conductivity {
        // D does not depend on F: one tensor for the row, no fibre lookups
        Conductivity::Fixed { dxx, dyy } => {
            let d = SymmetricTensor::diagonal(dxx, dyy);
            for_each_node(deformation, row, out, |_, f| pull_back(f, &d));
        }
        Conductivity::FibreAligned { .. } => {
            let start = row.start;
            for_each_node(deformation, row, out, |i, f| {
                conduction
                    .conductivity
                    .pulled_back(f, &conduction.fibres.at(start + i))
            });
        }
    }
}

/// Writes `k(i, F)` into `out` for the nodes `row` (a range of flat indices) of
/// `deformation`, `i` counted from the start of the range, on zipped slices (no
/// per-node bounds checks).
#[inline(always)]
fn for_each_node(
    deformation: &Deformation,
    row: std::ops::Range<usize>,
    out: TensorRowMut<'_>,
    k: impl Fn(usize, &Mat2) -> SymmetricTensor,
) {
    let component = |r, c| &deformation.component(r, c)[row.clone()];
    let f = component(0, 0)
        .iter()
        .zip(component(0, 1))
        .zip(component(1, 0))
        .zip(component(1, 1));
    let out = out
        .xx
        .iter_mut()
        .zip(out.yy.iter_mut())
        .zip(out.xy.iter_mut());
    for (i, ((((&a, &b), &c), &d), ((xx, yy), xy))) in f.zip(out).enumerate() {
        let t = k(i, &Mat2::new(a, b, c, d));
        (*xx, *yy, *xy) = (t.xx, t.yy, t.xy);
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The vectorised scan ([`any_value`]) finds one invalid `J` anywhere in a slice
    /// (body and tail of every vector width), for every kind of invalid value, and
    /// passes the valid extremes.
    #[test]
    fn the_jacobian_scan_finds_every_invalid_value_anywhere() {
        let valid = [1.0, f64::MAX, f64::MIN_POSITIVE, 5e-324, 0.3];
        let invalid = [
            0.0,
            -0.0,
            -1e-300,
            -1.0,
            f64::INFINITY,
            f64::NEG_INFINITY,
            f64::NAN,
        ];
        for &j in &valid {
            assert!(!invalid_jacobian(j), "{j}");
        }
        for &j in &invalid {
            assert!(invalid_jacobian(j), "{j}");
        }
        for n in [1, 7, 37] {
            let base: Vec<f64> = (0..n).map(|k| valid[k % valid.len()]).collect();
            assert!(!any_value(&base, invalid_jacobian), "{n}");
            for at in 0..n {
                for &j in &invalid {
                    let mut field = base.clone();
                    field[at] = j;
                    assert!(any_value(&field, invalid_jacobian), "n {n}, at {at}, J {j}");
                }
            }
        }
        assert!(!any_value(&[], invalid_jacobian));
    }
}
