//! The bilinear (Q1) element of the mechanics lattice on a square of side `h`, 2x2
//! Gauss points, written in its corner-sum form (mean gradient + hourglass mode) on
//! blocks of [`LANES`] elements, one per SIMD lane: gradients, nodal forces, the
//! symmetric point tangents (stored as upper triangles) and the element matrices.
//! The element loops are [`super::kernels`]; the assembly is [`super::assembly`].

use crate::constitutive::batch::{array, lanes, Lanes, MatLanes, TangentLanes};
use crate::constitutive::{Tangent, LANES};

use super::lattice::{Lattice, ELEMENT_DOFS, GAUSS_POINTS};

/// Entries of the upper triangle of a symmetric 4x4 tangent.
pub(super) const SYMMETRIC_ENTRIES: usize = 10;

/// `(r, c)`, `r <= c`, of the stored entries of a symmetric tangent, row by row.
pub(super) const UPPER: [(usize, usize); SYMMETRIC_ENTRIES] = [
    (0, 0),
    (0, 1),
    (0, 2),
    (0, 3),
    (1, 1),
    (1, 2),
    (1, 3),
    (2, 2),
    (2, 3),
    (3, 3),
];

/// Position in [`UPPER`] of entry `(r, c)` of a symmetric tangent (either triangle).
pub(super) const fn upper_index(r: usize, c: usize) -> usize {
    let (r, c) = if r <= c { (r, c) } else { (c, r) };
    r * 4 - r * (r + 1) / 2 + c
}

/// The upper triangle of a symmetric tangent at the lanes of a block.
pub(super) type SymmetricLanes = [Lanes; SYMMETRIC_ENTRIES];

/// One value per local dof (`2 a + c`) at the lanes (elements) of a block.
pub(super) type DofLanes = [Lanes; ELEMENT_DOFS];

/// The bilinear element on a square of side `h` with 2x2 Gauss points at
/// `1/2 + t δ`, `t = ±1`, `δ = 1/(2√3)` (reference coordinates), written with the corner
/// sums of the element: per displacement component,
///
/// ```text
/// dx/dX(g) = m_X + t_η(g) k,   m_X = (x1 + x2 - x0 - x3) / (2h),
/// dx/dY(g) = m_Y + t_ξ(g) k,   m_Y = (x2 + x3 - x0 - x1) / (2h),
/// k = δ (x0 + x2 - x1 - x3) / h   (the hourglass mode),
/// ```
///
/// which is `sum_a x_a grad N_a(X_g)` in 40 instead of 112 operations per block; the
/// nodal forces `sum_g w P_g grad N_a(X_g)` are its transpose. Corners and points in
/// the order of [`super::lattice::CORNERS`] and [`super::lattice::gauss_points`].
#[derive(Clone, Copy, Debug)]
pub(super) struct Q1Square {
    /// `1 / (2h)`.
    pub(super) half_over_h: f64,
    /// `δ / h`.
    pub(super) delta_over_h: f64,
    /// `δ`.
    pub(super) delta: f64,
    /// `w / h`.
    pub(super) weight_over_h: f64,
}

/// `t_ξ` of the Gauss points (abscissa `1/2 + t_ξ δ`).
pub(super) const T_XI: [f64; GAUSS_POINTS] = [-1.0, 1.0, 1.0, -1.0];
/// `t_η` of the Gauss points.
pub(super) const T_ETA: [f64; GAUSS_POINTS] = [-1.0, -1.0, 1.0, 1.0];

/// The sums over the Gauss points of a stress-like field `P` that the nodal forces of
/// a [`Q1Square`] need: `plain[2c + j] = sum_g P[c j]`, `signed[2c + j] = sum_g t_j P[c j]`
/// with `t_X = t_η`, `t_Y = t_ξ`.
#[derive(Clone, Copy, Debug)]
pub(super) struct PointSums {
    pub(super) plain: MatLanes,
    pub(super) signed: MatLanes,
}

impl PointSums {
    pub(super) const ZERO: Self = Self {
        plain: [[0.0; LANES]; 4],
        signed: [[0.0; LANES]; 4],
    };

    /// Adds `P` at Gauss point `g`.
    #[inline(always)]
    pub(super) fn add(&mut self, p: &MatLanes, g: usize) {
        for (entry, pe) in p.iter().enumerate() {
            let t = if entry % 2 == 0 { T_ETA[g] } else { T_XI[g] };
            self.plain[entry] = lanes(|k| self.plain[entry][k] + pe[k]);
            self.signed[entry] = if t > 0.0 {
                lanes(|k| self.signed[entry][k] + pe[k])
            } else {
                lanes(|k| self.signed[entry][k] - pe[k])
            };
        }
    }
}

impl Q1Square {
    pub(super) fn of(lattice: &Lattice) -> Self {
        let h = lattice.grid().h();
        let delta = 0.5 / 3f64.sqrt();
        Self {
            half_over_h: 0.5 / h,
            delta_over_h: delta / h,
            delta,
            weight_over_h: lattice.weight() / h,
        }
    }

    /// The corner-sum form (`[m_X, m_Y, k]` per component) of the corner values `xe`.
    #[inline(always)]
    pub(super) fn modes(&self, xe: &DofLanes) -> [[Lanes; 3]; 2] {
        array2(|d| {
            let x = |a: usize| &xe[2 * a + d];
            [
                lanes(|k| self.half_over_h * ((x(1)[k] + x(2)[k]) - (x(0)[k] + x(3)[k]))),
                lanes(|k| self.half_over_h * ((x(2)[k] + x(3)[k]) - (x(0)[k] + x(1)[k]))),
                lanes(|k| self.delta_over_h * ((x(0)[k] + x(2)[k]) - (x(1)[k] + x(3)[k]))),
            ]
        })
    }

    /// `grad x` at Gauss point `g` from [`Q1Square::modes`].
    #[inline(always)]
    pub(super) fn gradient(modes: &[[Lanes; 3]; 2], g: usize) -> MatLanes {
        array(|entry| {
            let (d, j) = (entry / 2, entry % 2);
            let [mx, my, hourglass] = &modes[d];
            let (m, t) = if j == 0 {
                (mx, T_ETA[g])
            } else {
                (my, T_XI[g])
            };
            if t > 0.0 {
                lanes(|k| m[k] + hourglass[k])
            } else {
                lanes(|k| m[k] - hourglass[k])
            }
        })
    }

    /// `r_{a c} += sum_g w P_g[c j] dN_a/dX_j(X_g)` from the [`PointSums`] of `P`.
    #[inline(always)]
    pub(super) fn add_nodal_forces(&self, sums: &PointSums, r: &mut DofLanes) {
        for c in 0..2 {
            let (px, qx) = (&sums.plain[2 * c], &sums.signed[2 * c]);
            let (py, qy) = (&sums.plain[2 * c + 1], &sums.signed[2 * c + 1]);
            // sum_g P_cX (1 - η_g), sum_g P_cX η_g, sum_g P_cY (1 - ξ_g), sum_g P_cY ξ_g
            let bottom = lanes(|k| 0.5 * px[k] - self.delta * qx[k]);
            let top = lanes(|k| 0.5 * px[k] + self.delta * qx[k]);
            let left = lanes(|k| 0.5 * py[k] - self.delta * qy[k]);
            let right = lanes(|k| 0.5 * py[k] + self.delta * qy[k]);
            let s = self.weight_over_h;
            let forces = [
                lanes(|k| -(bottom[k] + left[k])),
                lanes(|k| bottom[k] - right[k]),
                lanes(|k| top[k] + right[k]),
                lanes(|k| left[k] - top[k]),
            ];
            for (a, f) in forces.iter().enumerate() {
                let rd = &mut r[2 * a + c];
                *rd = lanes(|k| rd[k] + s * f[k]);
            }
        }
    }
}

/// `[f(0), f(1)]`, always inlined.
#[inline(always)]
pub(super) fn array2<T>(f: impl Fn(usize) -> T) -> [T; 2] {
    [f(0), f(1)]
}

/// The corner values `x[2 p + c]` of the elements of a block, `[2 a + c][lane]`.
#[inline(always)]
pub(super) fn gather(x: &[f64], nodes: &[Lanes<usize>; 4]) -> DofLanes {
    let (pairs, _) = x.as_chunks::<2>();
    let mut xe = [[0.0; LANES]; ELEMENT_DOFS];
    for (a, corner) in nodes.iter().enumerate() {
        for (k, &p) in corner.iter().enumerate() {
            [xe[2 * a][k], xe[2 * a + 1][k]] = pairs[p];
        }
    }
    xe
}

/// Stores the upper triangle (see [`UPPER`]) of a batch of tangents in `upper` and adds
/// it to `sum`.
#[inline(always)]
pub(super) fn store_upper_triangle(
    a: &TangentLanes,
    upper: &mut SymmetricLanes,
    sum: &mut SymmetricLanes,
) {
    for ((&(r, c), u), s) in UPPER.iter().zip(upper).zip(sum) {
        *u = a[4 * r + c];
        *s = lanes(|k| s[k] + u[k]);
    }
}

/// The full tangent of lane `k` from its upper triangle.
pub(super) fn full_tangent(upper: &SymmetricLanes, k: usize) -> Tangent {
    Tangent::from_fn(|r, c| upper[upper_index(r, c)][k])
}

/// `dP = A dF` per lane, `A` symmetric given by its upper triangle.
#[inline(always)]
pub(super) fn symmetric_product(a: &SymmetricLanes, df: &MatLanes) -> MatLanes {
    array(|r| {
        lanes(|k| {
            a[upper_index(r, 0)][k] * df[0][k]
                + a[upper_index(r, 1)][k] * df[1][k]
                + a[upper_index(r, 2)][k] * df[2][k]
                + a[upper_index(r, 3)][k] * df[3][k]
        })
    })
}

/// `K_{(a c), (b d)} += w sum_{j l} dN_a/dX_j A[(2c + j), (2d + l)] dN_b/dX_l` into the
/// row-major element matrix `k`.
#[inline]
pub(super) fn add_stiffness(k: &mut [f64], a: &Tangent, dn: &[[f64; 2]; 4], w: f64) {
    for (ia, dna) in dn.iter().enumerate() {
        let dna = [w * dna[0], w * dna[1]];
        for c in 0..2 {
            // t[d][l] = w sum_j dN_a/dX_j A[(2c + j), (2d + l)]
            let t: [[f64; 2]; 2] = std::array::from_fn(|d| {
                std::array::from_fn(|l| {
                    dna[0] * a[(2 * c, 2 * d + l)] + dna[1] * a[(2 * c + 1, 2 * d + l)]
                })
            });
            let row = &mut k[(2 * ia + c) * ELEMENT_DOFS..(2 * ia + c + 1) * ELEMENT_DOFS];
            for (ib, dnb) in dn.iter().enumerate() {
                for d in 0..2 {
                    row[2 * ib + d] += t[d][0] * dnb[0] + t[d][1] * dnb[1];
                }
            }
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;
    use crate::constitutive::batch::mat_at;
    use crate::constitutive::Mat2;
    use crate::grid::Grid;

    /// Corner values and a stress field per lane, arbitrary but fixed.
    fn samples() -> (DofLanes, [MatLanes; GAUSS_POINTS]) {
        let value = |i: usize| ((i as f64) * 0.77).sin() + 0.1 * i as f64;
        let xe = array(|dof| lanes(|k| value(8 * k + dof)));
        let p = std::array::from_fn(|g| array(|e| lanes(|k| value(100 + 16 * g + 4 * e + k))));
        (xe, p)
    }

    /// The corner-sum form of the gradient and of the nodal forces is the
    /// shape-function form `sum_a x_a ⊗ grad N_a` / `sum_g w P_g grad N_a` of the lattice's
    /// tables (to round-off).
    #[test]
    fn corner_sum_form_is_the_shape_function_form() {
        let lattice = Lattice::new(Grid::try_new(8, 8, 2.5, [0.0, 0.0]).unwrap());
        let q1 = Q1Square::of(&lattice);
        let (xe, stress) = samples();
        let modes = q1.modes(&xe);
        let mut sums = PointSums::ZERO;
        for (g, p) in stress.iter().enumerate() {
            sums.add(p, g);
        }
        let mut forces = [[0.0; LANES]; ELEMENT_DOFS];
        q1.add_nodal_forces(&sums, &mut forces);
        for k in 0..LANES {
            let ue: [f64; ELEMENT_DOFS] = std::array::from_fn(|dof| xe[dof][k]);
            for g in 0..GAUSS_POINTS {
                let expected = lattice.deformation_gradient(&ue, g) - Mat2::identity();
                let found = mat_at(&Q1Square::gradient(&modes, g), k);
                assert!((found - expected).amax() <= 1e-14, "grad at point {g}");
            }
            for (dof, force) in forces.iter().enumerate() {
                let (a, c) = (dof / 2, dof % 2);
                let expected: f64 = (0..GAUSS_POINTS)
                    .map(|g| {
                        let (p, dn) = (mat_at(&stress[g], k), lattice.shape_gradients(g)[a]);
                        lattice.weight() * (p[(c, 0)] * dn.x + p[(c, 1)] * dn.y)
                    })
                    .sum();
                assert!((force[k] - expected).abs() <= 1e-13, "force {dof}");
            }
        }
    }

    #[test]
    fn upper_index_enumerates_the_upper_triangle() {
        for (i, &(r, c)) in UPPER.iter().enumerate() {
            assert_eq!(upper_index(r, c), i);
            assert_eq!(upper_index(c, r), i);
        }
    }
}
