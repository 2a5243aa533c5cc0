//! Finite-difference operators on a periodic [`Grid`].
//!
//! All operators are centred and second order. The diffusion operators implement
//! [`DiffusionOperator`], the conservative discretisation of `Div(K Grad v)` used by the
//! electrical stepper (SPEC §3: conservative, symmetric negative semi-definite, second
//! order, and equal to the 5-point anisotropic Laplacian when `K = diag(Dxx, Dyy)`).
//!
//! See `docs/discretisation.md` for the stencils.

use crate::error::{ensure_positive, Result};
use crate::grid::Grid;

/// A linear operator `v -> Div(K Grad v)` on a periodic grid, applied one row at a time
/// so that a stepper can fuse it with the reaction update and parallelise over rows.
pub trait DiffusionOperator: Sync {
    /// The grid the operator acts on.
    fn grid(&self) -> &Grid;

    /// Writes `(Div K Grad v)(i, j)` for every `i` of row `j` into `out` (length `nx`).
    /// `v` is the whole field (layout of [`crate::grid`]).
    fn apply_row(&self, v: &[f64], j: usize, out: &mut [f64]);

    /// An upper bound on the spectral radius of the operator (Gershgorin), in 1/time.
    /// Explicit Euler on `dv/dt = L v` is stable for `dt <= 2 / spectral_radius_bound()`.
    fn spectral_radius_bound(&self) -> f64;

    /// Largest stable explicit time step, `2 / spectral_radius_bound()`.
    fn stable_dt(&self) -> f64 {
        2.0 / self.spectral_radius_bound()
    }

    /// Applies the operator to the whole field (serial, row by row).
    fn apply(&self, v: &[f64], out: &mut [f64]) {
        let nx = self.grid().nx();
        for (j, row) in out.chunks_exact_mut(nx).enumerate() {
            self.apply_row(v, j, row);
        }
    }
}

/// `Div(D Grad v)` for a constant diagonal `D = diag(dxx, dyy)`: the 5-point anisotropic
/// Laplacian
///
/// `L v_ij = dxx (v_{i+1,j} - 2 v_ij + v_{i-1,j}) / h^2 + dyy (v_{i,j+1} - 2 v_ij + v_{i,j-1}) / h^2`.
///
/// This is the fast path of the rigid tissue (paper eq. (9) with `F = I`).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConstantDiagonal {
    grid: Grid,
    dxx: f64,
    dyy: f64,
}

impl ConstantDiagonal {
    /// The operator for conductivities `dxx`, `dyy` (length^2 / time).
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] if a conductivity is not finite and positive.
    pub fn try_new(grid: Grid, dxx: f64, dyy: f64) -> Result<Self> {
        ensure_positive("dxx", dxx)?;
        ensure_positive("dyy", dyy)?;
        Ok(Self { grid, dxx, dyy })
    }

    /// Stencil weights `(cx, cy) = (dxx / h^2, dyy / h^2)`.
    #[inline]
    pub fn weights(&self) -> (f64, f64) {
        let h2 = self.grid.h() * self.grid.h();
        (self.dxx / h2, self.dyy / h2)
    }

    /// Conductivities `(dxx, dyy)`.
    pub fn conductivities(&self) -> (f64, f64) {
        (self.dxx, self.dyy)
    }
}

impl DiffusionOperator for ConstantDiagonal {
    fn grid(&self) -> &Grid {
        &self.grid
    }

    fn apply_row(&self, v: &[f64], j: usize, out: &mut [f64]) {
        let nx = self.grid.nx();
        let (jm, jp) = self.grid.neighbours_y(j);
        let (cx, cy) = self.weights();
        let c0 = -2.0 * (cx + cy);
        let row = &v[j * nx..(j + 1) * nx];
        let below = &v[jm * nx..(jm + 1) * nx];
        let above = &v[jp * nx..(jp + 1) * nx];
        let out = &mut out[..nx];
        // periodic ends
        out[0] = c0 * row[0] + cx * (row[nx - 1] + row[1]) + cy * (below[0] + above[0]);
        out[nx - 1] =
            c0 * row[nx - 1] + cx * (row[nx - 2] + row[0]) + cy * (below[nx - 1] + above[nx - 1]);
        // branch-free interior (vectorises)
        for i in 1..nx - 1 {
            out[i] = c0 * row[i] + cx * (row[i - 1] + row[i + 1]) + cy * (below[i] + above[i]);
        }
    }

    fn spectral_radius_bound(&self) -> f64 {
        let (cx, cy) = self.weights();
        4.0 * (cx + cy)
    }
}
