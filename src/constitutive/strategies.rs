//! [`proptest`](mod@proptest) strategies for constitutive laws: deformation gradients,
//! rotations, unit fibre vectors, activations and material points (feature
//! `proptest-strategies`).
//!
//! They let a user property-test their own [`super::StrainEnergy`] the way the crate tests
//! its laws (`tests/constitutive_props.rs`):
//!
//! ```
//! use cardiomech::constitutive::strategies::{material_point, rotation, safe_deformation_gradient};
//! use cardiomech::constitutive::{PaperMaterial, StrainEnergy};
//! use proptest::prelude::*;
//!
//! proptest! {
//!     // in a test file, put `#[test]` on the function instead of calling it
//!     fn frame_indifferent(
//!         f in safe_deformation_gradient(),
//!         at in material_point(),
//!         q in rotation(),
//!     ) {
//!         let law = PaperMaterial::paper(); // your law here
//!         let (psi, psi_q) = (law.energy(&f, &at), law.energy(&(q * f), &at));
//!         prop_assert!((psi - psi_q).abs() <= 1e-10 * psi.abs().max(1.0));
//!     }
//! }
//! frame_indifferent();
//! ```

use std::f64::consts::{PI, TAU};
use std::ops::Range;

use proptest::prelude::*;

use super::{Mat2, MaterialPoint, Vec2};
use crate::kinematics::active_deformation;

/// The rotation by `angle` (radians, counter-clockwise).
pub fn rotation_by(angle: f64) -> Mat2 {
    let (s, c) = angle.sin_cos();
    Mat2::new(c, -s, s, c)
}

/// Proper rotations `Q` (`Q^T Q = I`, `det Q = 1`), angle uniform in `[0, 2 pi)`.
pub fn rotation() -> impl Strategy<Value = Mat2> {
    (0.0..TAU).prop_map(rotation_by)
}

/// Unit vectors (fibre directions, rank-one directions), angle uniform in `[0, 2 pi)`.
pub fn unit_vector() -> impl Strategy<Value = Vec2> {
    (0.0..TAU).prop_map(|t| Vec2::new(t.cos(), t.sin()))
}

/// Contractile activations `gamma` in `(-0.5, 0)` (so `Jo = 1 + gamma` in `(0.5, 1)`).
pub fn activation() -> impl Strategy<Value = f64> {
    (-0.5..0.0).prop_filter("gamma must be > -0.5", |g: &f64| *g > -0.5)
}

/// Deformation gradients `F = R(theta) Q(phi) diag(l1, J / l1) Q(phi)^T` (polar and
/// spectral decomposition), with rotation angle `theta` and principal axis `phi`
/// uniform, first principal stretch `l1` uniform in `stretch` and `J = det F` uniform
/// in `jacobian`. Every `F` with `det F > 0` is of this form.
///
/// # Panics
/// If a range is empty or `stretch` is not positive (proptest's range strategies panic).
pub fn deformation_gradient(
    stretch: Range<f64>,
    jacobian: Range<f64>,
) -> impl Strategy<Value = Mat2> {
    assert!(stretch.start > 0.0, "stretches must be positive");
    (0.0..TAU, 0.0..PI, stretch, jacobian).prop_map(|(theta, phi, l1, j)| {
        let axes = rotation_by(phi);
        rotation_by(theta) * axes * Mat2::new(l1, 0.0, 0.0, j / l1) * axes.transpose()
    })
}

/// [`deformation_gradient`] in a range where every shipped law is well conditioned:
/// principal stretch in `[0.75, 1.35)`, `J` in `[0.8, 1.25)`.
pub fn safe_deformation_gradient() -> impl Strategy<Value = Mat2> {
    deformation_gradient(0.75..1.35, 0.8..1.25)
}

/// Active material points: fibre `n` from [`unit_vector`], `Fo = I + gamma n ⊗ n` with
/// `gamma` from [`activation`].
pub fn material_point() -> impl Strategy<Value = MaterialPoint> {
    (unit_vector(), activation()).prop_map(|(fibre, gamma)| MaterialPoint {
        fo: active_deformation(gamma, &fibre),
        fibre,
    })
}

/// Passive material points (`Fo = I`) with a fibre from [`unit_vector`].
pub fn passive_point() -> impl Strategy<Value = MaterialPoint> {
    unit_vector().prop_map(MaterialPoint::passive)
}
