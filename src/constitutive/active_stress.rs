//! The paper's active-stress counter-example (Appendix B, eq. (B.3); SPEC §6.4).
//!
//! An active-stress model adds an active term to the passive stress instead of
//! factorising the deformation. The paper's example is the isotropic active tension
//!
//! ```text
//! P = P_passive(F) + T F^-T          (eq. (B.1) with P_a = mu2 F^-T, eq. (B.3))
//! ```
//!
//! (`T` is the paper's `mu2`, renamed to keep it apart from the ionic `mu2`). Since
//! `d(ln J)/dF = F^-T`, it is hyperelastic, with energy `Psi = Psi_passive(F) + T ln J`,
//! and its tangent adds `d(F^-T)_ij / dF_kl = -F^-1_jk F^-1_li`:
//!
//! ```text
//! A_ijkl = A_passive_ijkl - T F^-1_jk F^-1_li
//! ```
//!
//! On a rank-one `H = a ⊗ b` the active part contributes `-T (b · F^-1 a)^2 <= 0`
//! (eq. (B.4)), so for `T` large enough against the passive stiffness — or for any
//! `T > 0` under a strong enough compression — the Legendre–Hadamard condition fails
//! (see [`super::rank_one`] and `docs/constitutive.md`). It is shipped as a test case for
//! that statement, not as a model of cardiac contraction.

use super::{Mat2, MaterialPoint, Response, StrainEnergy, Tangent};
use crate::error::{ensure_non_negative, Result};

/// `Psi(F) = Psi_passive(F) + T ln J`, i.e. `P = P_passive + T F^-T` (eq. (B.3)).
///
/// Defined for `J > 0` only: for `J <= 0` the energy is not finite (the mechanics
/// assembler rejects inverted elements before evaluating any law).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ActiveStress<S> {
    passive: S,
    tension: f64,
}

impl<S: StrainEnergy> ActiveStress<S> {
    /// The passive law `passive` plus the active tension `tension` (`T = mu2` of
    /// eq. (B.3), in the stress unit of `passive`).
    ///
    /// The passive law is evaluated at the same [`MaterialPoint`] as this one; for a pure
    /// active-stress model give it points with `Fo = I` ([`MaterialPoint::passive`]).
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] unless `tension` is finite and `>= 0`.
    pub fn try_new(passive: S, tension: f64) -> Result<Self> {
        Ok(Self {
            passive,
            tension: ensure_non_negative("tension", tension)?,
        })
    }

    /// The passive part.
    pub fn passive(&self) -> &S {
        &self.passive
    }

    /// The active tension `T` (the paper's `mu2`).
    pub fn tension(&self) -> f64 {
        self.tension
    }
}

impl<S: StrainEnergy> StrainEnergy for ActiveStress<S> {
    fn evaluate(&self, f: &Mat2, at: &MaterialPoint) -> Response {
        let mut response = self.passive.evaluate(f, at);
        let j = f.determinant();
        // F^-1 = adj(F) / J for 2x2: finite whenever J != 0, and the energy flags J <= 0.
        let f_inv = Mat2::new(f[(1, 1)], -f[(0, 1)], -f[(1, 0)], f[(0, 0)]) / j;
        response.energy += self.tension * j.ln();
        response.stress += self.tension * f_inv.transpose();
        response.tangent -= Tangent::from_fn(|r, c| {
            let ((i, j), (k, l)) = ((r / 2, r % 2), (c / 2, c % 2));
            self.tension * f_inv[(j, k)] * f_inv[(l, i)]
        });
        response
    }
}
