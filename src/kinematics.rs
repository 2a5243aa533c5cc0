//! Active-strain kinematics (paper §1, eqs. (2), (4), (15), (17)).
//!
//! `F = Fe Fo` with the active part `Fo = I + gamma(v) n ⊗ n` along the unit fibre
//! direction `n(X)`, `Jo = det Fo = 1 + gamma`. The stretch invariant that drives the
//! stretch-activated current is `Ic = |F n|^2` (eq. (17)).

use crate::constitutive::{Mat2, Vec2};

/// `Fo = I + gamma n ⊗ n` (eq. (4)). `n` must be a unit vector.
#[inline]
pub fn active_deformation(gamma: f64, n: &Vec2) -> Mat2 {
    Mat2::identity() + gamma * n * n.transpose()
}

/// `Fo^-1 = I - gamma / (1 + gamma) n ⊗ n` for unit `n` (Sherman–Morrison), valid for
/// `gamma > -1`.
#[inline]
pub fn active_deformation_inverse(gamma: f64, n: &Vec2) -> Mat2 {
    Mat2::identity() - (gamma / (1.0 + gamma)) * n * n.transpose()
}

/// Elastic part `Fe = F Fo^-1` (eq. (2)).
#[inline]
pub fn elastic_part(f: &Mat2, gamma: f64, n: &Vec2) -> Mat2 {
    f * active_deformation_inverse(gamma, n)
}

/// `J = det F`.
#[inline]
pub fn jacobian(f: &Mat2) -> f64 {
    f.determinant()
}

/// `Jo = det Fo = 1 + gamma`.
#[inline]
pub fn active_jacobian(gamma: f64) -> f64 {
    1.0 + gamma
}

/// Fibre stretch invariant `Ic = |F n|^2` (eq. (17)); `Ic - 1 ~ 2 (lambda - 1)` for a
/// small fibre stretch `lambda = |F n|`.
#[inline]
pub fn fibre_invariant(f: &Mat2, n: &Vec2) -> f64 {
    (f * n).norm_squared()
}

/// The activation law `gamma(v)`: how much the fibres shorten at potential `v`
/// (`gamma < 0` is contraction, `gamma > -1` always).
pub trait ActivationLaw: Send + Sync {
    /// `gamma(v)`.
    fn gamma(&self, v: f64) -> f64;
}

/// The paper's linear law `gamma = -beta v` (eq. (15)).
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct LinearActivation {
    /// Contraction ratio `beta` (paper: 0.05 ... 0.45).
    pub beta: f64,
}

impl ActivationLaw for LinearActivation {
    #[inline]
    fn gamma(&self, v: f64) -> f64 {
        -self.beta * v
    }
}
