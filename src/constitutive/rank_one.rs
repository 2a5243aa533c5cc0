//! Rank-one convexity (Legendre–Hadamard / strong ellipticity) of a tangent
//! (paper Appendix B, eq. (B.2); SPEC §6.4).
//!
//! A tangent `A = dP/dF` satisfies the strict Legendre–Hadamard condition at `F` when
//!
//! ```text
//! (a ⊗ b) : A : (a ⊗ b) = sum_ijkl a_i b_j A_ijkl a_k b_l > 0    for all a, b != 0.
//! ```
//!
//! It is what keeps the equilibrium equations elliptic (real wave speeds, no
//! discontinuous strain localisation); its failure is the paper's objection to the
//! active-stress example of Appendix B.
//!
//! For a fixed material direction `b`, the form is the quadratic form in `a` of the
//! *acoustic tensor* `Q(b)_ik = sum_jl A_ijkl b_j b_l`, whose minimum over unit `a` is the
//! smallest eigenvalue of `sym Q(b)`. [`min_legendre_hadamard`] therefore samples only
//! `b` (on a grid of angles) and minimises over `a` exactly.

use super::{flat, Mat2, Tangent, Vec2};
use crate::error::{Error, Result};

/// `(a ⊗ b) : A : (a ⊗ b)` for the tangent `A` in the crate's flat convention
/// (`A[(2i + j, 2k + l)] = dP_ij / dF_kl`).
pub fn legendre_hadamard(tangent: &Tangent, a: &Vec2, b: &Vec2) -> f64 {
    acoustic_tensor(tangent, b).dot(&(a * a.transpose()))
}

/// The acoustic tensor `Q(b)_ik = sum_jl A_ijkl b_j b_l`, so that
/// `(a ⊗ b) : A : (a ⊗ b) = a · Q(b) a`.
pub fn acoustic_tensor(tangent: &Tangent, b: &Vec2) -> Mat2 {
    Mat2::from_fn(|i, k| {
        let mut q = 0.0;
        for j in 0..2 {
            for l in 0..2 {
                q += tangent[(flat(i, j), flat(k, l))] * b[j] * b[l];
            }
        }
        q
    })
}

/// The smallest value of the Legendre–Hadamard form found by [`min_legendre_hadamard`],
/// with the unit directions that attain it.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct RankOneMinimum {
    /// `min (a ⊗ b) : A : (a ⊗ b)` over the sampled unit directions.
    pub value: f64,
    /// The minimising spatial direction `a` (unit).
    pub a: Vec2,
    /// The minimising material direction `b` (unit).
    pub b: Vec2,
}

/// Minimum of `(a ⊗ b) : A : (a ⊗ b)` over unit `a` and unit `b`: `b` runs over
/// `samples` equally spaced angles in `[0, pi)` (the form is even in `b`), and for each
/// `b` the minimum over `a` is computed exactly as the smallest eigenvalue of the
/// symmetrised acoustic tensor. The sampling error in the value is
/// `O((pi / samples)^2)` relative to the spread of the form over `b`.
///
/// # Errors
/// [`Error::InvalidParameter`] if `samples == 0`.
pub fn min_legendre_hadamard(tangent: &Tangent, samples: usize) -> Result<RankOneMinimum> {
    let candidates = (0..samples).map(|s| {
        let angle = std::f64::consts::PI * s as f64 / samples as f64;
        let b = Vec2::new(angle.cos(), angle.sin());
        let (value, a) = smallest_eigenpair(&acoustic_tensor(tangent, &b));
        RankOneMinimum { value, a, b }
    });
    candidates
        .reduce(|x, y| {
            if y.value.total_cmp(&x.value).is_lt() {
                y
            } else {
                x
            }
        })
        .ok_or(Error::InvalidParameter {
            name: "samples",
            value: 0.0,
            reason: "must be at least 1",
        })
}

/// Smallest eigenvalue of `sym q` and a unit eigenvector.
fn smallest_eigenpair(q: &Mat2) -> (f64, Vec2) {
    let (p, r, s) = (q[(0, 0)], q[(1, 1)], 0.5 * (q[(0, 1)] + q[(1, 0)]));
    let half_gap = (0.5 * (p - r)).hypot(s);
    let lambda = 0.5 * (p + r) - half_gap;
    // Rows of (sym q - lambda I) are orthogonal to the eigenvector: take the longer one.
    let (u, v) = (Vec2::new(s, lambda - p), Vec2::new(lambda - r, s));
    let w = if u.norm_squared() >= v.norm_squared() {
        u
    } else {
        v
    };
    let norm = w.norm();
    let vector = if norm > 0.0 { w / norm } else { Vec2::x() };
    (lambda, vector)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The tangent of `W = 1/2 F : C F` for `C = diag(c)` on the flat index.
    fn diagonal_tangent(c: [f64; 4]) -> Tangent {
        Tangent::from_diagonal(&c.into())
    }

    #[test]
    fn form_is_the_contraction_with_a_tensor_b() {
        let tangent = Tangent::from_fn(|r, c| (1 + r + 3 * c) as f64 * 0.1);
        let (a, b) = (Vec2::new(0.3, -1.2), Vec2::new(0.7, 0.4));
        let h = a * b.transpose();
        let h_flat = [h[(0, 0)], h[(0, 1)], h[(1, 0)], h[(1, 1)]];
        let mut expected = 0.0;
        for r in 0..4 {
            for c in 0..4 {
                expected += h_flat[r] * tangent[(r, c)] * h_flat[c];
            }
        }
        assert!((legendre_hadamard(&tangent, &a, &b) - expected).abs() < 1e-14);
    }

    #[test]
    fn minimum_of_a_diagonal_tangent_is_its_smallest_entry() {
        // (a ⊗ b) : diag(c) : (a ⊗ b) = sum_ij c_ij a_i^2 b_j^2, minimised at the smallest
        // c_ij with a = e_i, b = e_j — on the sampling grid (angle 0 and pi/2).
        let tangent = diagonal_tangent([3.0, 2.0, -0.5, 4.0]);
        let min = min_legendre_hadamard(&tangent, 8).unwrap();
        assert!((min.value + 0.5).abs() < 1e-14);
        assert!((min.a.abs() - Vec2::y()).norm() < 1e-14);
        assert!((min.b.abs() - Vec2::x()).norm() < 1e-14);
        assert!((legendre_hadamard(&tangent, &min.a, &min.b) - min.value).abs() < 1e-14);
    }

    #[test]
    fn zero_samples_is_an_error() {
        assert!(min_legendre_hadamard(&Tangent::identity(), 0).is_err());
    }
}
