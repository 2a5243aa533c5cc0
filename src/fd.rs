//! Finite-difference operators on a periodic [`Grid`].
//!
//! All operators are centred and second order:
//! - [`gradient`] and [`divergence`]: centred differences `(f_{i+1} - f_{i-1}) / (2h)`;
//! - [`DiffusionOperator`]: the conservative discretisation of `Div(K Grad v)` used by the
//!   electrical stepper (SPEC §3: conservative, symmetric negative semi-definite, second
//!   order, and equal to the 5-point anisotropic Laplacian when `K = diag(Dxx, Dyy)`),
//!   with two implementations: [`ConstantDiagonal`] (rigid tissue, paper eq. (9) with
//!   `F = I`) and [`TensorDiffusion`] (a spatially varying symmetric tensor, the
//!   pulled-back conductivity `J F^-1 D F^-T` of paper eq. (29)).
//!
//!
//! [`DiffusionOperator<T>`], [`ConstantDiagonal<T>`] and [`TensorDiffusion<T>`] are
//! generic over the float type `T: Real` of the fields (`f64` by default; `f32` for the
//! single-precision paths); the gradient and the divergence are `f64` only.
//!
//! See `docs/discretisation.md` for the stencils and the proofs.

use std::ops::Range;

use crate::error::{ensure_positive, Error, Result};
use crate::grid::Grid;
use crate::real::Real;

mod lanes;
mod refill;

pub use refill::TensorRowMut;
use refill::{BlockScratch, EdgeWeights};

/// A linear operator `v -> Div(K Grad v)` on a periodic grid, applied one row at a time
/// so that a stepper can fuse it with the reaction update and parallelise over rows, on
/// fields of the float type `T` (`f64` by default).
pub trait DiffusionOperator<T: Real = f64>: Sync {
    /// The grid the operator acts on.
    fn grid(&self) -> &Grid;

    /// Writes `(Div K Grad v)(i, j)` for every `i` of row `j` into `out` (length `nx`),
    /// given the rows `j - 1`, `j`, `j + 1` of `v` (periodic): the operators are 3-row
    /// (at most 9-point) stencils, which lets the tissue stepper hand each thread its own
    /// band of rows (see [`crate::electrics::tissue`]).
    ///
    /// # Panics
    /// The crate's operators panic if `out` or a row of `rows` has fewer than `nx`
    /// values, and [`TensorDiffusion`] also if `j >= ny`.
    fn apply_row(&self, j: usize, rows: StencilRows<'_, T>, out: &mut [T]);

    /// An upper bound on the spectral radius of the operator (Gershgorin), in 1/time
    /// (computed in `f64` whatever `T`).
    /// Explicit Euler on `dv/dt = L v` is stable for `dt <= 2 / spectral_radius_bound()`.
    fn spectral_radius_bound(&self) -> f64;

    /// Largest stable explicit time step, `2 / spectral_radius_bound()`.
    fn stable_dt(&self) -> f64 {
        2.0 / self.spectral_radius_bound()
    }

    /// The weights of the operator if it is the 5-point stencil with constant weights
    /// ([`ConstantDiagonal`]), `None` (the default) otherwise. A stepper may then compute
    /// the terms of several rows at once over their flat span ([`FivePoint::interior`]
    /// and [`FivePoint::row_ends`], the same bits as [`DiffusionOperator::apply_row`]);
    /// the tissue stepper interleaves them with the ionic kernel
    /// ([`crate::ionic::IonicModel::step_bounded_interleaved`]).
    fn five_point(&self) -> Option<FivePoint<T>> {
        None
    }

    /// Applies the operator to the whole field `v` (layout of [`crate::grid`]; serial,
    /// row by row).
    ///
    /// # Panics
    /// If `v` has fewer values than the grid has nodes (and `out` holds a row), or `out`
    /// holds more whole rows of `nx` values than `v`.
    fn apply(&self, v: &[T], out: &mut [T]) {
        let grid = *self.grid();
        for (j, row) in out.chunks_exact_mut(grid.nx()).enumerate() {
            self.apply_row(j, StencilRows::of(&grid, v, j), row);
        }
    }
}

/// The rows `j - 1`, `j`, `j + 1` (periodic) of a field that a 3-row stencil reads to
/// compute row `j` ([`DiffusionOperator::apply_row`]), each of length `nx`.
#[derive(Clone, Copy, Debug)]
pub struct StencilRows<'a, T> {
    /// Row `j - 1` (row `ny - 1` for `j = 0`).
    pub below: &'a [T],
    /// Row `j`.
    pub here: &'a [T],
    /// Row `j + 1` (row `0` for `j = ny - 1`).
    pub above: &'a [T],
}

impl<'a, T> StencilRows<'a, T> {
    /// The rows around row `j` of the whole field `v` on `grid`.
    ///
    /// # Panics
    /// If a row `j - 1`, `j` or `j + 1` (periodic) is not in `v`: `v` shorter than
    /// `grid.len()`, or `j >= grid.ny()` for a `v` of `grid.len()` values.
    pub fn of(grid: &Grid, v: &'a [T], j: usize) -> Self {
        let nx = grid.nx();
        let (jm, jp) = grid.neighbours_y(j);
        Self {
            below: &v[jm * nx..(jm + 1) * nx],
            here: &v[j * nx..(j + 1) * nx],
            above: &v[jp * nx..(jp + 1) * nx],
        }
    }
}

/// `Div(D Grad v)` for a constant diagonal `D = diag(dxx, dyy)`: the 5-point anisotropic
/// Laplacian
///
/// `L v_ij = dxx (v_{i+1,j} - 2 v_ij + v_{i-1,j}) / h^2 + dyy (v_{i,j+1} - 2 v_ij + v_{i,j-1}) / h^2`.
///
/// This is the fast path of the rigid tissue (paper eq. (9) with `F = I`), applied to
/// fields of `T` (`f64` by default); the conductivities are `f64` and the stencil
/// weights are computed in `f64` and rounded to `T` once, at construction.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct ConstantDiagonal<T: Real = f64> {
    grid: Grid,
    dxx: f64,
    dyy: f64,
    /// The weights of [`ConstantDiagonal::weights`] rounded to `T`.
    stencil: FivePoint<T>,
}

impl ConstantDiagonal {
    /// The operator on `f64` fields for conductivities `dxx`, `dyy` (length^2 / time);
    /// other precisions: [`ConstantDiagonal::to_precision`].
    ///
    /// # Errors
    /// [`crate::Error::InvalidParameter`] if a conductivity is not finite and positive.
    pub fn try_new(grid: Grid, dxx: f64, dyy: f64) -> Result<Self> {
        ensure_positive("dxx", dxx)?;
        ensure_positive("dyy", dyy)?;
        Ok(ConstantDiagonal::with_stencil(grid, dxx, dyy))
    }
}

impl<T: Real> ConstantDiagonal<T> {
    /// The operator for validated conductivities, its stencil rounded to `T`.
    fn with_stencil(grid: Grid, dxx: f64, dyy: f64) -> Self {
        let (cx, cy) = stencil_weights(&grid, dxx, dyy);
        let stencil = FivePoint {
            c0: T::narrow(-2.0 * (cx + cy)),
            cx: T::narrow(cx),
            cy: T::narrow(cy),
        };
        Self {
            grid,
            dxx,
            dyy,
            stencil,
        }
    }

    /// The same operator on fields of `U`.
    pub fn to_precision<U: Real>(&self) -> ConstantDiagonal<U> {
        ConstantDiagonal::with_stencil(self.grid, self.dxx, self.dyy)
    }

    /// Stencil weights `(cx, cy) = (dxx / h^2, dyy / h^2)`.
    #[inline]
    pub fn weights(&self) -> (f64, f64) {
        stencil_weights(&self.grid, self.dxx, self.dyy)
    }

    /// Conductivities `(dxx, dyy)`.
    pub fn conductivities(&self) -> (f64, f64) {
        (self.dxx, self.dyy)
    }
}

impl<T: Real> DiffusionOperator<T> for ConstantDiagonal<T> {
    fn grid(&self) -> &Grid {
        &self.grid
    }

    fn apply_row(&self, _j: usize, rows: StencilRows<'_, T>, out: &mut [T]) {
        let nx = self.grid.nx();
        five_point_row(
            &self.stencil,
            rows.here,
            rows.below,
            rows.above,
            &mut out[..nx],
        );
    }

    fn spectral_radius_bound(&self) -> f64 {
        let (cx, cy) = self.weights();
        4.0 * (cx + cy)
    }

    fn five_point(&self) -> Option<FivePoint<T>> {
        Some(self.stencil)
    }
}

/// `(dxx / h^2, dyy / h^2)` on `grid` (1 / time).
fn stencil_weights(grid: &Grid, dxx: f64, dyy: f64) -> (f64, f64) {
    let h2 = grid.h() * grid.h();
    (dxx / h2, dyy / h2)
}

/// The weights of the 5-point stencil of [`ConstantDiagonal`] rounded to `T`: centre
/// `c0 = -2 (cx + cy)`, `cx = dxx / h^2`, `cy = dyy / h^2` (1 / time), and the one home
/// of its formula ([`DiffusionOperator::five_point`]).
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct FivePoint<T> {
    c0: T,
    cx: T,
    cy: T,
}

impl<T: Real> FivePoint<T> {
    /// `c0 v + cx (v_W + v_E) + cy (v_S + v_N)` from the centre and the two neighbour sums.
    #[inline(always)]
    fn node(self, centre: T, west_east: T, south_north: T) -> T {
        self.cx
            .mul_add(west_east, self.cy.mul_add(south_north, self.c0 * centre))
    }

    /// The stencil at the nodes `span` of `v`, whole rows of `nx` values each, in order
    /// and lazily (each value computed as it is pulled; the iterator of slices zipped
    /// vectorises inside the loop that consumes it): the neighbours of node `k` are
    /// `v[k - 1]`, `v[k + 1]`, `v[k - nx]` and `v[k + nx]`. That is the stencil of
    /// [`DiffusionOperator::apply_row`] bit for bit at every node but the first and
    /// the last of a row, whose west or east neighbour wraps around the row
    /// (periodic): [`FivePoint::row_ends`] writes those.
    ///
    /// # Panics
    /// If `span.start < nx` or `span.end + nx > v.len()` (a node without its row below
    /// or above in `v`).
    #[inline(always)]
    pub fn interior<'a>(
        self,
        v: &'a [T],
        span: Range<usize>,
        nx: usize,
    ) -> impl ExactSizeIterator<Item = T> + 'a {
        assert!(
            span.start >= nx && span.end + nx <= v.len(),
            "FivePoint::interior: the nodes {span:?} need the rows below and above them in v"
        );
        let (a, b) = (span.start, span.end);
        let centre = &v[a..b];
        let (west, east) = (&v[a - 1..b - 1], &v[a + 1..b + 1]);
        let (south, north) = (&v[a - nx..b - nx], &v[a + nx..b + nx]);
        centre
            .iter()
            .zip(west.iter().zip(east))
            .zip(south.iter().zip(north))
            .map(move |((&c, (&w, &e)), (&s, &n))| self.node(c, w + e, s + n))
    }

    /// The stencil at the first and the last node (the periodic ends) of every row of
    /// `v` in `rows`, whole rows of `nx` values with their rows below and above in `v`,
    /// into the first and last value of the corresponding row of `out` (`out` holds
    /// the rows `rows`; its other values are left as they are): what
    /// [`FivePoint::interior`] leaves to do.
    ///
    /// # Panics
    /// If `nx < 2`, `rows.start == 0`, `v` does not hold row `rows.end`, or `out` has
    /// fewer than `rows.len() * nx` values.
    pub fn row_ends(self, v: &[T], rows: Range<usize>, nx: usize, out: &mut [T]) {
        assert!(
            nx >= 2 && rows.start >= 1 && (rows.end + 1) * nx <= v.len(),
            "FivePoint::row_ends: rows {rows:?} of {nx} nodes and the rows around them are not all in v"
        );
        let field = &v[(rows.start - 1) * nx..(rows.end + 1) * nx];
        five_point_ends(self, field, nx, &mut out[..rows.len() * nx]);
    }

    /// The periodic ends of the row `rows.here` into `out[0]` and `out[nx - 1]`,
    /// `nx = out.len()`.
    #[inline(always)]
    fn ends_of_row(self, rows: StencilRows<'_, T>, out: &mut [T]) {
        let (row, below, above, nx) = (rows.here, rows.below, rows.above, out.len());
        out[0] = self.node(row[0], row[nx - 1] + row[1], below[0] + above[0]);
        out[nx - 1] = self.node(
            row[nx - 1],
            row[nx - 2] + row[0],
            below[nx - 1] + above[nx - 1],
        );
    }
}

/// [`FivePoint::row_ends`] of the rows of `out`, `field` holding them with one row
/// before and one after; compiled like [`five_point_row`] (fused multiply–adds).
#[cardiomech_simd::dispatch]
fn five_point_ends<T: Real>(stencil: FivePoint<T>, field: &[T], nx: usize, out: &mut [T]) {
    let rows = field.windows(3 * nx).step_by(nx);
    for (around, row_out) in rows.zip(out.chunks_exact_mut(nx)) {
        let (below, rest) = around.split_at(nx);
        let (here, above) = rest.split_at(nx);
        stencil.ends_of_row(StencilRows { below, here, above }, row_out);
    }
}

/// The 5-point stencil on a whole row into `out` (length `nx`): the periodic ends, then
/// the interior on equal-length shifted slices (no bounds checks, vectorised). Compiled
/// for AVX-512, AVX2+FMA and NEON with runtime dispatch (the multiply–adds are fused
/// there; a CPU without FMA runs the generic build, with `mul_add` a slow library call).
#[cardiomech_simd::dispatch]
fn five_point_row<T: Real>(
    stencil: &FivePoint<T>,
    row: &[T],
    below: &[T],
    above: &[T],
    out: &mut [T],
) {
    let nx = out.len();
    stencil.ends_of_row(
        StencilRows {
            below,
            here: row,
            above,
        },
        out,
    );
    let out = &mut out[1..nx - 1];
    let n = out.len();
    let (west, centre, east) = (&row[..n], &row[1..n + 1], &row[2..n + 2]);
    let (south, north) = (&below[1..n + 1], &above[1..n + 1]);
    for (k, o) in out.iter_mut().enumerate() {
        *o = stencil.node(centre[k], west[k] + east[k], south[k] + north[k]);
    }
}

/// Centred periodic gradient: `gx_ij = (v_{i+1,j} - v_{i-1,j}) / (2h)`,
/// `gy_ij = (v_{i,j+1} - v_{i,j-1}) / (2h)`; second order, exact for constants.
///
/// # Errors
/// [`Error::ShapeMismatch`] if a field does not have one value per node of `grid`.
pub fn gradient(grid: &Grid, v: &[f64], gx: &mut [f64], gy: &mut [f64]) -> Result<()> {
    grid.check_len("gradient input", v)?;
    grid.check_len("gradient x output", gx)?;
    grid.check_len("gradient y output", gy)?;
    centred_x(grid, v, gx, |o, d| *o = d);
    centred_y(grid, v, gy, |o, d| *o = d);
    Ok(())
}

/// Centred periodic divergence of the vector field `(fx, fy)`:
/// `(fx_{i+1,j} - fx_{i-1,j}) / (2h) + (fy_{i,j+1} - fy_{i,j-1}) / (2h)`; second order.
/// It is minus the transpose of [`gradient`], so it sums to zero on the periodic grid.
///
/// # Errors
/// [`Error::ShapeMismatch`] if a field does not have one value per node of `grid`.
pub fn divergence(grid: &Grid, fx: &[f64], fy: &[f64], out: &mut [f64]) -> Result<()> {
    grid.check_len("divergence x input", fx)?;
    grid.check_len("divergence y input", fy)?;
    grid.check_len("divergence output", out)?;
    centred_x(grid, fx, out, |o, d| *o = d);
    centred_y(grid, fy, out, |o, d| *o += d);
    Ok(())
}

/// Stores `(f_{i+1,j} - f_{i-1,j}) / (2h)` into `out` through `store`.
fn centred_x(grid: &Grid, f: &[f64], out: &mut [f64], store: impl Fn(&mut f64, f64)) {
    let nx = grid.nx();
    let s = 0.5 / grid.h();
    for (row, out) in f.chunks_exact(nx).zip(out.chunks_exact_mut(nx)) {
        store(&mut out[0], s * (row[1] - row[nx - 1]));
        store(&mut out[nx - 1], s * (row[0] - row[nx - 2]));
        for ((o, e), w) in out[1..nx - 1].iter_mut().zip(&row[2..]).zip(&row[..nx - 2]) {
            store(o, s * (e - w));
        }
    }
}

/// Stores `(f_{i,j+1} - f_{i,j-1}) / (2h)` into `out` through `store`.
fn centred_y(grid: &Grid, f: &[f64], out: &mut [f64], store: impl Fn(&mut f64, f64)) {
    let nx = grid.nx();
    let s = 0.5 / grid.h();
    for (j, out) in out.chunks_exact_mut(nx).enumerate() {
        let (jm, jp) = grid.neighbours_y(j);
        let below = &f[jm * nx..(jm + 1) * nx];
        let above = &f[jp * nx..(jp + 1) * nx];
        for ((o, a), b) in out.iter_mut().zip(above).zip(below) {
            store(o, s * (a - b));
        }
    }
}

/// A symmetric 2x2 tensor `[[xx, xy], [xy, yy]]` (a diffusion tensor, length^2 / time).
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub struct SymmetricTensor {
    /// `K_xx`.
    pub xx: f64,
    /// `K_yy`.
    pub yy: f64,
    /// `K_xy = K_yx`.
    pub xy: f64,
}

impl SymmetricTensor {
    /// Relative tolerance on `det K >= 0` that absorbs round-off in a rank-deficient tensor.
    const DET_TOLERANCE: f64 = 1e-12;

    /// The diagonal tensor `diag(xx, yy)`.
    pub fn diagonal(xx: f64, yy: f64) -> Self {
        Self { xx, yy, xy: 0.0 }
    }

    /// Whether the tensor is finite and positive semi-definite (`xx, yy >= 0` and
    /// `xx yy - xy^2 >= -1e-12 (xx + yy)^2`).
    #[inline]
    pub fn is_finite_psd(&self) -> bool {
        let finite = self.xx.is_finite() & self.yy.is_finite() & self.xy.is_finite();
        let trace = self.xx + self.yy;
        finite
            & (self.xx >= 0.0)
            & (self.yy >= 0.0)
            & (self.xx * self.yy - self.xy * self.xy >= -Self::DET_TOLERANCE * trace * trace)
    }
}

/// `Div(K Grad v)` for a spatially varying symmetric positive semi-definite tensor field
/// `K(X)`: the conservative 9-point stencil of the pulled-back conductivity (paper
/// eq. (29), `K = J F^-1 D F^-T`).
///
/// # Construction
///
/// `K` lives on the dual grid: the corner `c = (i + 1/2, j + 1/2)` is stored at the flat
/// index of node `(i, j)`. The operator is `L = -(1/2) grad_v Q` of the discrete energy
///
/// `Q(v) = sum_xfaces Kxx_f (dx v)^2 + sum_yfaces Kyy_f (dy v)^2 + sum_c 2 Kxy_c gx_c gy_c`
///
/// (the quadrature weight `h^2` of the energy cancels against the nodal mass `h^2`),
/// where a face coefficient is the mean of the two corners at its ends, `dx v`, `dy v` the
/// one-sided differences across a face, and `gx_c, gy_c` the corner gradient from the
/// four surrounding nodes. Writing `gx_c gy_c = (p^2 - m^2) / (4 h^2)` with `p`, `m` the
/// differences along the two diagonals of the cell, `L v` is a sum over the 8 edges of a
/// node, `L v_n = sum_e w_e (v_e - v_n)`, with weights
///
/// - east/west `Kxx_face / h^2`, north/south `Kyy_face / h^2`,
/// - north-east/south-west `+Kxy_c / (2 h^2)`, north-west/south-east `-Kxy_c / (2 h^2)`.
///
/// Hence `L` is symmetric, annihilates constants and sums to zero (conservation), and for
/// constant `K = diag(dxx, dyy)` it is exactly the 5-point stencil of [`ConstantDiagonal`].
/// Its expansion is `Div(K Grad v) + O(h^2)` for smooth `K` and `v`.
///
/// # Negative semi-definiteness
///
/// `<v, L v> = -Q(v)`. Give half of each face term to each of its two corners; with `a, b`
/// the two X-differences of a cell (bottom and top edge), the X-part of `Q` is
/// `sum_c Kxx_c (a^2 + b^2) / (2 h^2) >= sum_c Kxx_c gx_c^2` because
/// `gx_c = (a + b) / (2h)` and `(a + b)^2 <= 2 (a^2 + b^2)` (Cauchy–Schwarz), if
/// `Kxx_c >= 0`; the same holds along Y. So `Q(v) >= sum_c g_c^T K_c g_c >= 0` when every
/// corner tensor is positive semi-definite, which the constructors check.
///
/// # Storage and cost
///
/// Three arrays of edge weights (X faces, Y faces, corners), refilled in place by
/// [`TensorDiffusion::update_from_nodal`], [`TensorDiffusion::update_from_nodal_rows`] /
/// [`TensorDiffusion::update_from_corners`] without allocation, in one pass over blocks
/// of rows (corner tensors, validation, face averages and Gershgorin bound row by row,
/// into a spare set of weights swapped in on success). [`DiffusionOperator::apply_row`]
/// reads three field rows and five weight rows and is branch-free in the interior of the
/// row.
///
/// # Precision
///
/// The weights are stored in the float type `T` of the fields (`f64` by default): they
/// are computed in `f64` and rounded to `T` once per refill. Rounding keeps the operator
/// exactly symmetric and conservative in exact arithmetic (each edge still has one
/// weight, shared by its two nodes); the Gershgorin bound is that of the rounded
/// weights. In `f32` the weights take half the memory, which keeps a 200 x 200 step's
/// working set inside a core's L2 cache (`docs/electrics.md` §9).
#[derive(Clone, Debug)]
pub struct TensorDiffusion<T: Real = f64> {
    grid: Grid,
    /// The edge weights the operator applies.
    weights: EdgeWeights<T>,
    /// Gershgorin bound of the spectral radius.
    radius: f64,
    /// Scratch of a refill, not part of the operator's value (ignored by `PartialEq`):
    /// the weights being refilled (swapped in on success, so that a failed refill
    /// leaves the operator unchanged) and the row scratch of each block.
    spare: EdgeWeights<T>,
    blocks: Vec<BlockScratch<T>>,
}

/// Two operators are equal if they act identically: same grid, weights and bound.
impl<T: Real> PartialEq for TensorDiffusion<T> {
    fn eq(&self, other: &Self) -> bool {
        self.grid == other.grid && self.weights == other.weights && self.radius == other.radius
    }
}

impl TensorDiffusion {
    /// The operator for corner values of `K` (corner `(i + 1/2, j + 1/2)` at the flat
    /// index of node `(i, j)`), in length^2 / time.
    ///
    /// # Errors
    /// [`Error::ShapeMismatch`] if a field does not have one value per node;
    /// [`Error::NotPositiveSemiDefinite`] if a corner tensor is not finite and PSD.
    pub fn from_corners(grid: Grid, kxx: &[f64], kyy: &[f64], kxy: &[f64]) -> Result<Self> {
        let mut op = Self::zero(grid);
        op.update_from_corners(kxx, kyy, kxy)?;
        Ok(op)
    }

    /// The operator for nodal values of `K`; a corner takes the mean of its four nodes
    /// (second order, and PSD nodes give PSD corners).
    ///
    /// # Errors
    /// As [`TensorDiffusion::from_corners`], for the corner means.
    pub fn from_nodal(grid: Grid, kxx: &[f64], kyy: &[f64], kxy: &[f64]) -> Result<Self> {
        let mut op = Self::zero(grid);
        op.update_from_nodal(kxx, kyy, kxy)?;
        Ok(op)
    }

    /// The operator for nodal values of `K` computed row by row by `nodal(j, row)`
    /// (see [`TensorDiffusion::update_from_nodal_rows`]).
    ///
    /// # Errors
    /// As [`TensorDiffusion::from_corners`], for the corner means.
    pub fn from_nodal_rows(
        grid: Grid,
        nodal: impl Fn(usize, TensorRowMut<'_>) + Sync,
    ) -> Result<Self> {
        let mut op = Self::zero(grid);
        op.update_from_nodal_rows(nodal)?;
        Ok(op)
    }

    /// The operator for a tensor `k` constant in space.
    ///
    /// # Errors
    /// [`Error::NotPositiveSemiDefinite`] if `k` is not finite and PSD.
    pub fn uniform(grid: Grid, k: SymmetricTensor) -> Result<Self> {
        let mut op = Self::zero(grid);
        op.refill(&refill::UniformCorners(k))?;
        Ok(op)
    }

    /// The same operator with its weights rounded to `U` (the Gershgorin bound is that
    /// of the rounded weights).
    pub fn to_precision<U: Real>(&self) -> TensorDiffusion<U> {
        let weights = self.weights.to_precision();
        TensorDiffusion {
            grid: self.grid,
            radius: weights.gershgorin(&self.grid),
            weights,
            spare: EdgeWeights::zeros(&self.grid),
            blocks: BlockScratch::for_grid(&self.grid),
        }
    }
}

impl<T: Real> TensorDiffusion<T> {
    /// Refills the operator in place from corner values (no allocation). On error the
    /// operator is left unchanged.
    ///
    /// # Errors
    /// As [`TensorDiffusion::from_corners`].
    pub fn update_from_corners(&mut self, kxx: &[f64], kyy: &[f64], kxy: &[f64]) -> Result<()> {
        self.check_lengths(kxx, kyy, kxy)?;
        self.refill(&refill::GivenCorners([kxx, kyy, kxy]))
    }

    /// Refills the operator in place from nodal values (no allocation); a corner takes
    /// the mean of its four nodes. On error the operator is left unchanged.
    ///
    /// # Errors
    /// As [`TensorDiffusion::from_nodal`].
    pub fn update_from_nodal(&mut self, kxx: &[f64], kyy: &[f64], kxy: &[f64]) -> Result<()> {
        self.check_lengths(kxx, kyy, kxy)?;
        let nx = self.grid.nx();
        self.update_from_nodal_rows(|j, out| {
            for (o, field) in [out.xx, out.yy, out.xy].into_iter().zip([kxx, kyy, kxy]) {
                o.copy_from_slice(&field[j * nx..(j + 1) * nx]);
            }
        })
    }

    /// Refills the operator in place from nodal values of `K` that `nodal(j, row)`
    /// writes for row `j` into `row` (no allocation; a corner takes the mean of its four
    /// nodes). The rows are asked for in blocks, in parallel: `nodal` is called about
    /// once per row (13 % more at 200 rows: two more rows per block of 16), so the
    /// nodal field never needs to be stored whole, and must give the same row whenever
    /// called. On error the operator is left unchanged.
    ///
    /// # Errors
    /// [`Error::NotPositiveSemiDefinite`] if a corner mean is not finite and PSD.
    pub fn update_from_nodal_rows(
        &mut self,
        nodal: impl Fn(usize, TensorRowMut<'_>) + Sync,
    ) -> Result<()> {
        self.refill(&refill::NodalMeans(nodal))
    }

    /// An operator with all weights zero (to be refilled).
    fn zero(grid: Grid) -> Self {
        Self {
            grid,
            weights: EdgeWeights::zeros(&grid),
            radius: 0.0,
            spare: EdgeWeights::zeros(&grid),
            blocks: BlockScratch::for_grid(&grid),
        }
    }

    fn check_lengths(&self, kxx: &[f64], kyy: &[f64], kxy: &[f64]) -> Result<()> {
        self.grid.check_len("diffusion tensor Kxx", kxx)?;
        self.grid.check_len("diffusion tensor Kyy", kyy)?;
        self.grid.check_len("diffusion tensor Kxy", kxy)
    }

    /// Refills the spare weights from the corner tensors of `source` (validated; a face
    /// takes the mean of the corners at its ends) and swaps them in, with their
    /// Gershgorin bound; see [`refill`].
    fn refill(&mut self, source: &impl refill::CornerRows) -> Result<()> {
        match refill::refill(&self.grid, source, &mut self.blocks, &mut self.spare) {
            Ok(radius) => {
                std::mem::swap(&mut self.weights, &mut self.spare);
                self.radius = radius;
                Ok(())
            }
            Err((index, k)) => Err(Error::NotPositiveSemiDefinite {
                what: "diffusion tensor (corner value)",
                index,
                xx: k.xx,
                yy: k.yy,
                xy: k.xy,
            }),
        }
    }
}

/// `sum_e w_e (v_e - c)` over the 8 edges of a node (E, W, N, S, NE, SW, NW, SE).
#[inline(always)]
fn stencil<T: Real>(c: T, v: [T; 8], w: [T; 8]) -> T {
    let mut acc = w[0] * (v[0] - c);
    for k in 1..8 {
        acc = w[k].mul_add(v[k] - c, acc);
    }
    acc
}

impl<T: Real> DiffusionOperator<T> for TensorDiffusion<T> {
    fn grid(&self) -> &Grid {
        &self.grid
    }

    fn apply_row(&self, j: usize, field: StencilRows<'_, T>, out: &mut [T]) {
        let nx = self.grid.nx();
        let jm = self.grid.neighbours_y(j).0;
        let w = &self.weights;
        let rows = Rows {
            below: field.below,
            here: field.here,
            above: field.above,
            x_face: &w.x_face[j * nx..(j + 1) * nx],
            y_face: &w.y_face[j * nx..(j + 1) * nx],
            y_face_below: &w.y_face[jm * nx..(jm + 1) * nx],
            corner: &w.corner[j * nx..(j + 1) * nx],
            corner_below: &w.corner[jm * nx..(jm + 1) * nx],
        };
        let out = &mut out[..nx];
        if !lanes::tensor_row(&rows, out) {
            tensor_row(&rows, out);
        }
    }

    fn spectral_radius_bound(&self) -> f64 {
        self.radius
    }
}

/// The field and weight rows that [`TensorDiffusion::apply_row`] reads for row `j`.
struct Rows<'a, T> {
    below: &'a [T],
    here: &'a [T],
    above: &'a [T],
    x_face: &'a [T],
    y_face: &'a [T],
    y_face_below: &'a [T],
    corner: &'a [T],
    corner_below: &'a [T],
}

impl<T: Real> Rows<'_, T> {
    /// `(L v)` at column `i` with periodic neighbours `im`, `ip`.
    #[inline(always)]
    fn node(&self, im: usize, i: usize, ip: usize) -> T {
        stencil(
            self.here[i],
            [
                self.here[ip],
                self.here[im],
                self.above[i],
                self.below[i],
                self.above[ip],
                self.below[im],
                self.above[im],
                self.below[ip],
            ],
            [
                self.x_face[i],
                self.x_face[im],
                self.y_face[i],
                self.y_face_below[i],
                self.corner[i],
                self.corner_below[im],
                -self.corner[im],
                -self.corner_below[i],
            ],
        )
    }
}

/// `f[start..start + n]`.
#[inline(always)]
fn shifted<T>(f: &[T], start: usize, n: usize) -> &[T] {
    &f[start..start + n]
}

/// `(L v)` on a whole row into `out` (length `nx`): the periodic ends by [`Rows::node`],
/// the interior by the same arithmetic on equal-length shifted slices so that the loop
/// has no bounds checks and vectorises; dispatched like [`five_point_row`].
#[cardiomech_simd::dispatch]
fn tensor_row<'a, T: Real>(rows: &Rows<'a, T>, out: &mut [T]) {
    let nx = out.len();
    out[0] = rows.node(nx - 1, 0, 1);
    out[nx - 1] = rows.node(nx - 2, nx - 1, 0);
    let out = &mut out[1..nx - 1];
    let n = out.len();
    let centre = |f| shifted(f, 1, n);
    let east = |f| shifted(f, 2, n);
    let west = |f| shifted(f, 0, n);
    let (c, e, w) = (centre(rows.here), east(rows.here), west(rows.here));
    let (no, ne, nw) = (centre(rows.above), east(rows.above), west(rows.above));
    let (so, se, sw) = (centre(rows.below), east(rows.below), west(rows.below));
    let (wx_e, wx_w) = (centre(rows.x_face), west(rows.x_face));
    let (wy_n, wy_s) = (centre(rows.y_face), centre(rows.y_face_below));
    let (wd_ne, wd_nw) = (centre(rows.corner), west(rows.corner));
    let (wd_sw, wd_se) = (west(rows.corner_below), centre(rows.corner_below));
    for k in 0..n {
        out[k] = stencil(
            c[k],
            [e[k], w[k], no[k], so[k], ne[k], sw[k], nw[k], se[k]],
            [
                wx_e[k], wx_w[k], wy_n[k], wy_s[k], wd_ne[k], wd_sw[k], -wd_nw[k], -wd_se[k],
            ],
        );
    }
}
