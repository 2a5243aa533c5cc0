//! Constitutive laws: 2D hyperelastic strain energies and the active-strain composition.
//!
//! Conventions (used by every law and by the mechanics assembler):
//! - `F` is the 2x2 deformation gradient, `F_ij = d x_i / d X_j`;
//! - energies are per unit *reference* area;
//! - `P = dPsi/dF` is the first Piola–Kirchhoff stress, `P_ij = dPsi / dF_ij`;
//! - the tangent `A = dP/dF` is stored as a [`Tangent`] (4x4) acting on the row-major
//!   flattening `vec(F) = [F11, F12, F21, F22]`: `A[(2i + j, 2k + l)] = dP_ij / dF_kl`.
//!
//! The assembler in [`crate::mechanics`] only sees [`StrainEnergy`]; the active-strain
//! composition [`ActiveStrain`] turns any passive law [`PassiveEnergy`] plus a
//! volumetric penalty [`VolumetricEnergy`] into one (SPEC §1, paper eq. (26)–(27)).

use nalgebra::{Matrix2, Matrix4, Vector2};

pub mod active_strain;
pub mod active_stress;
pub mod batch;
pub mod holzapfel_ogden;
pub mod neo_hookean;
pub mod rank_one;
#[cfg(feature = "proptest-strategies")]
pub mod strategies;

pub use active_strain::{ActiveStrain, PaperMaterial};
pub use active_stress::ActiveStress;
pub use batch::{
    ActiveBatch, EnergyStressBatch, MatLanes, PointBatch, ResponseBatch, VecLanes, LANES,
};
pub use holzapfel_ogden::HolzapfelOgden;
pub use neo_hookean::{NeoHookean, QuadraticPenalty};

/// A 2x2 real matrix (deformation gradients, stresses).
pub type Mat2 = Matrix2<f64>;
/// A 2-vector (fibre directions, displacements).
pub type Vec2 = Vector2<f64>;
/// The tangent `dP/dF` on the row-major flattening of 2x2 matrices (see module docs).
pub type Tangent = Matrix4<f64>;

/// Row-major flat index of entry `(i, j)` of a 2x2 matrix: `2 i + j`.
#[inline]
pub const fn flat(i: usize, j: usize) -> usize {
    2 * i + j
}

/// What a strain energy knows about the material point besides `F`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct MaterialPoint {
    /// Active (micro) deformation `Fo` (identity when passive).
    pub fo: Mat2,
    /// Unit fibre direction `n` in the reference configuration.
    pub fibre: Vec2,
}

impl MaterialPoint {
    /// A passive point (`Fo = I`) with fibres along `fibre`.
    pub fn passive(fibre: Vec2) -> Self {
        Self {
            fo: Mat2::identity(),
            fibre,
        }
    }
}

/// Energy, stress and tangent of a strain energy at one `F`, computed together.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Response {
    /// `Psi(F)` per unit reference area.
    pub energy: f64,
    /// First Piola–Kirchhoff stress `P = dPsi/dF`.
    pub stress: Mat2,
    /// Tangent `A = dP/dF` (see module docs for the index convention).
    pub tangent: Tangent,
}

/// A strain energy `Psi(F; point)` of the tissue, the only thing the mechanics
/// assembler needs to know about the material.
///
/// Implementors provide [`StrainEnergy::evaluate`]; the parts are derived from it but
/// may be overridden when cheaper.
pub trait StrainEnergy: Send + Sync {
    /// Energy, stress and tangent at `f`.
    fn evaluate(&self, f: &Mat2, at: &MaterialPoint) -> Response;

    /// `Psi(F)`.
    fn energy(&self, f: &Mat2, at: &MaterialPoint) -> f64 {
        self.energy_and_stress(f, at).0
    }

    /// `P = dPsi/dF`.
    fn stress(&self, f: &Mat2, at: &MaterialPoint) -> Mat2 {
        self.energy_and_stress(f, at).1
    }

    /// `(Psi(F), P)` without the tangent: what a residual-only evaluation needs.
    /// Override it when the tangent is the expensive part.
    fn energy_and_stress(&self, f: &Mat2, at: &MaterialPoint) -> (f64, Mat2) {
        let r = self.evaluate(f, at);
        (r.energy, r.stress)
    }

    /// `dP/dF`.
    fn tangent(&self, f: &Mat2, at: &MaterialPoint) -> Tangent {
        self.evaluate(f, at).tangent
    }

    /// [`StrainEnergy::evaluate`] at the [`LANES`] points of a batch (one Gauss point of
    /// four elements in the mechanics assembler), structure of arrays. Default: the per-point evaluation, lane by
    /// lane; override it with a lane-wise closed form that vectorises (it must agree
    /// with `evaluate` to round-off).
    #[inline(always)]
    fn evaluate_batch(&self, f: &MatLanes, at: &PointBatch) -> ResponseBatch {
        ResponseBatch::from_points(|k| self.evaluate(&batch::mat_at(f, k), &at.point(k)))
    }

    /// [`StrainEnergy::energy_and_stress`] at the points of a batch (see
    /// [`StrainEnergy::evaluate_batch`]).
    #[inline(always)]
    fn energy_and_stress_batch(&self, f: &MatLanes, at: &PointBatch) -> EnergyStressBatch {
        EnergyStressBatch::from_points(|k| {
            self.energy_and_stress(&batch::mat_at(f, k), &at.point(k))
        })
    }
}

/// A passive strain energy `W(Fe; n)` of the elastic part of the deformation
/// (intermediate configuration), e.g. neo-Hookean or an exponential fibre law.
pub trait PassiveEnergy: Send + Sync {
    /// `W(Fe)`, its stress `dW/dFe` and tangent `d^2 W / dFe^2`, with fibre direction
    /// `fibre` (unit, as seen by the intermediate configuration).
    fn evaluate(&self, fe: &Mat2, fibre: &Vec2) -> Response;

    /// `(W(Fe), dW/dFe)` without the tangent; override it when that is cheaper.
    fn energy_and_stress(&self, fe: &Mat2, fibre: &Vec2) -> (f64, Mat2) {
        let r = self.evaluate(fe, fibre);
        (r.energy, r.stress)
    }

    /// [`PassiveEnergy::evaluate`] at the [`LANES`] points of a batch, structure of
    /// arrays (`fibre` per point). Default: per point, lane by lane; override it with a
    /// lane-wise closed form that vectorises (equal to `evaluate` to round-off).
    #[inline(always)]
    fn evaluate_batch(&self, fe: &MatLanes, fibre: &VecLanes) -> ResponseBatch {
        ResponseBatch::from_points(|k| {
            self.evaluate(&batch::mat_at(fe, k), &Vec2::new(fibre[0][k], fibre[1][k]))
        })
    }

    /// [`PassiveEnergy::energy_and_stress`] at the points of a batch.
    #[inline(always)]
    fn energy_and_stress_batch(&self, fe: &MatLanes, fibre: &VecLanes) -> EnergyStressBatch {
        EnergyStressBatch::from_points(|k| {
            self.energy_and_stress(&batch::mat_at(fe, k), &Vec2::new(fibre[0][k], fibre[1][k]))
        })
    }

    /// The passive part of the active-strain energy as a function of `F`, at the points
    /// of a batch: `Jo W(F G)`, its stress `Jo S G^T` and tangent `Jo M^T C M`
    /// ([`ActiveStrain`], paper eq. (27)). Default: [`PassiveEnergy::evaluate_batch`]
    /// at `Fe = F G` and the pull-back; override it when the pulled-back form is
    /// cheaper (the neo-Hookean `mu Jo (I ⊗ G G^T)`).
    #[inline(always)]
    fn pulled_back_batch(&self, f: &MatLanes, active: &ActiveBatch) -> ResponseBatch {
        let fe = batch::mat_mul(f, &active.fo_inverse);
        let r = self.evaluate_batch(&fe, &active.fibre);
        ResponseBatch {
            energy: batch::lanes(|k| active.jo[k] * r.energy[k]),
            stress: batch::pull_back_stress(&r.stress, active),
            tangent: batch::pull_back_tangent(&r.tangent, active),
        }
    }

    /// `Jo W(F G)` and `Jo S G^T` at the points of a batch (see
    /// [`PassiveEnergy::pulled_back_batch`]).
    #[inline(always)]
    fn pulled_back_energy_and_stress_batch(
        &self,
        f: &MatLanes,
        active: &ActiveBatch,
    ) -> EnergyStressBatch {
        let fe = batch::mat_mul(f, &active.fo_inverse);
        let r = self.energy_and_stress_batch(&fe, &active.fibre);
        EnergyStressBatch {
            energy: batch::lanes(|k| active.jo[k] * r.energy[k]),
            stress: batch::pull_back_stress(&r.stress, active),
        }
    }
}

/// A volumetric energy `U(J)` penalising area change, `J = det F`.
pub trait VolumetricEnergy: Send + Sync {
    /// `(U(J), U'(J), U''(J))`.
    fn evaluate(&self, j: f64) -> (f64, f64, f64);
}
