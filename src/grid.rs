//! Periodic 2D grids and the layout of fields stored on them.
//!
//! A [`Grid`] is a uniform, doubly periodic lattice of `nx * ny` nodes with spacing `h`
//! (the same along X and Y) and origin `(x0, y0)`: node `(i, j)` sits at
//! `X_i = x0 + i h`, `Y_j = y0 + j h`, and the domain is the torus
//! `[x0, x0 + nx h) x [y0, y0 + ny h)`.
//!
//! # Field layout
//!
//! A scalar field is a plain `&[f64]` (or `Vec<f64>`) of length `nx * ny`, row-major with
//! X fastest: the value at node `(i, j)` is at flat index `j * nx + i` ([`Grid::idx`]).
//! Read as a C-ordered array of shape `(ny, nx)` this is `V[j, i] = v(X_i, Y_j)`, the
//! layout of every NPY file the crate reads or writes. Rows (`j` fixed) are contiguous,
//! which is what the row-parallel stencils and the batched ionic kernels work on.

use serde::{Deserialize, Serialize};

use crate::error::{ensure_finite, ensure_positive, Error, Result};

/// A uniform periodic 2D grid.
///
/// Deserialisation goes through [`Grid::try_new`], so a configuration file cannot
/// produce an invalid grid.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "GridSpec", into = "GridSpec")]
pub struct Grid {
    nx: usize,
    ny: usize,
    h: f64,
    origin: [f64; 2],
}

/// The serde mirror of [`Grid`] (the `[grid]` table of a configuration): `nx`, `ny`
/// and `h` are required; a missing `origin` centres the domain on `(0, 0)` (the paper's
/// `[-100, 100)^2` for its 200 x 200 grid of spacing 1).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct GridSpec {
    nx: usize,
    ny: usize,
    h: f64,
    #[serde(default)]
    origin: Option<[f64; 2]>,
}

impl TryFrom<GridSpec> for Grid {
    type Error = Error;

    fn try_from(s: GridSpec) -> Result<Self> {
        let centred = [-0.5 * s.nx as f64 * s.h, -0.5 * s.ny as f64 * s.h];
        Grid::try_new(s.nx, s.ny, s.h, s.origin.unwrap_or(centred))
    }
}

impl From<Grid> for GridSpec {
    fn from(g: Grid) -> Self {
        GridSpec {
            nx: g.nx,
            ny: g.ny,
            h: g.h,
            origin: Some(g.origin),
        }
    }
}

impl Grid {
    /// Fewest nodes per side: every periodic stencil of the crate needs distinct
    /// neighbours two nodes apart.
    pub const MIN_NODES: usize = 4;

    /// A grid of `nx * ny` nodes with spacing `h` and first node at `origin`.
    ///
    /// # Errors
    /// [`Error::GridTooSmall`] if a side has fewer than [`Grid::MIN_NODES`] nodes;
    /// [`Error::GridTooLarge`] if `nx * ny` overflows `usize` (whether the fields of a
    /// job fit in memory is checked by the job, [`crate::host::ensure_memory`]);
    /// [`Error::InvalidParameter`] if `h` is not finite and positive or the origin is
    /// not finite.
    pub fn try_new(nx: usize, ny: usize, h: f64, origin: [f64; 2]) -> Result<Self> {
        if nx < Self::MIN_NODES || ny < Self::MIN_NODES {
            return Err(Error::GridTooSmall {
                nx,
                ny,
                min: Self::MIN_NODES,
            });
        }
        if nx.checked_mul(ny).is_none() {
            return Err(Error::GridTooLarge { nx, ny });
        }
        ensure_positive("h", h)?;
        ensure_finite("x0", origin[0])?;
        ensure_finite("y0", origin[1])?;
        Ok(Self { nx, ny, h, origin })
    }

    /// The paper's electrical grid: 200 x 200 nodes, `h = 1`, `X, Y in [-100, 100)`.
    pub fn paper_electrical() -> Self {
        Self {
            nx: 200,
            ny: 200,
            h: 1.0,
            origin: [-100.0, -100.0],
        }
    }

    /// The grid made of every `factor`-th node: node `(I, J)` of the result sits on node
    /// `(factor I, factor J)` of `self` (the paper's mechanics grid is
    /// `paper_electrical().coarsen(4)`: 50 x 50 nodes, spacing 4).
    ///
    /// # Errors
    /// [`Error::ShapeMismatch`] if `factor` is zero or does not divide both sides;
    /// [`Error::GridTooSmall`] if the result is too small.
    pub fn coarsen(&self, factor: usize) -> Result<Self> {
        if factor == 0 || !self.nx.is_multiple_of(factor) || !self.ny.is_multiple_of(factor) {
            return Err(Error::ShapeMismatch {
                what: "grid coarsening",
                expected: format!("a factor dividing {} and {}", self.nx, self.ny),
                found: factor.to_string(),
            });
        }
        Self::try_new(
            self.nx / factor,
            self.ny / factor,
            self.h * factor as f64,
            self.origin,
        )
    }

    /// Nodes along X.
    #[inline]
    pub fn nx(&self) -> usize {
        self.nx
    }

    /// Nodes along Y.
    #[inline]
    pub fn ny(&self) -> usize {
        self.ny
    }

    /// Node spacing (length units).
    #[inline]
    pub fn h(&self) -> f64 {
        self.h
    }

    /// Position `(x0, y0)` of node `(0, 0)`.
    #[inline]
    pub fn origin(&self) -> [f64; 2] {
        self.origin
    }

    /// Number of nodes, `nx * ny`.
    #[inline]
    pub fn len(&self) -> usize {
        self.nx * self.ny
    }

    /// Always `false`: a valid grid has at least `MIN_NODES^2` nodes.
    #[inline]
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Periods of the domain, `(nx h, ny h)`.
    #[inline]
    pub fn extent(&self) -> [f64; 2] {
        [self.nx as f64 * self.h, self.ny as f64 * self.h]
    }

    /// Area of one node's cell, `h^2` (the quadrature weight of a node).
    #[inline]
    pub fn cell_area(&self) -> f64 {
        self.h * self.h
    }

    /// Flat index of node `(i, j)`: `j * nx + i`.
    ///
    /// # Panics
    /// In debug builds, if `i >= nx` or `j >= ny` (release builds return `j * nx + i`
    /// unchecked).
    #[inline]
    pub fn idx(&self, i: usize, j: usize) -> usize {
        debug_assert!(i < self.nx && j < self.ny);
        j * self.nx + i
    }

    /// Flat index of the node `(i, j)` taken modulo the periods (any integers).
    #[inline]
    pub fn wrap(&self, i: isize, j: isize) -> usize {
        let i = i.rem_euclid(self.nx as isize) as usize;
        let j = j.rem_euclid(self.ny as isize) as usize;
        j * self.nx + i
    }

    /// Node indices `(i, j)` of a flat index.
    #[inline]
    pub fn ij(&self, idx: usize) -> (usize, usize) {
        (idx % self.nx, idx / self.nx)
    }

    /// Coordinates `(X_i, Y_j)` of node `(i, j)`.
    #[inline]
    pub fn coords(&self, i: usize, j: usize) -> [f64; 2] {
        [
            self.origin[0] + i as f64 * self.h,
            self.origin[1] + j as f64 * self.h,
        ]
    }

    /// Index of the previous and next node along X, periodic: `(i - 1, i + 1) mod nx`.
    #[inline]
    pub fn neighbours_x(&self, i: usize) -> (usize, usize) {
        (
            if i == 0 { self.nx - 1 } else { i - 1 },
            if i + 1 == self.nx { 0 } else { i + 1 },
        )
    }

    /// Index of the previous and next row along Y, periodic: `(j - 1, j + 1) mod ny`.
    #[inline]
    pub fn neighbours_y(&self, j: usize) -> (usize, usize) {
        (
            if j == 0 { self.ny - 1 } else { j - 1 },
            if j + 1 == self.ny { 0 } else { j + 1 },
        )
    }

    /// The shortest periodic image of the displacement `d = [dX, dY]` between two
    /// points: each component wrapped to `[-L/2, L/2)` of the grid's extent `L`.
    #[inline]
    pub fn minimal_image(&self, d: [f64; 2]) -> [f64; 2] {
        let [lx, ly] = self.extent();
        [
            d[0] - lx * (d[0] / lx).round(),
            d[1] - ly * (d[1] / ly).round(),
        ]
    }

    /// The point `p` moved by whole periods into `[x0, x0 + Lx) x [y0, y0 + Ly)`.
    #[inline]
    pub fn wrap_point(&self, p: [f64; 2]) -> [f64; 2] {
        let [lx, ly] = self.extent();
        let [x0, y0] = self.origin;
        [
            x0 + (p[0] - x0).rem_euclid(lx),
            y0 + (p[1] - y0).rem_euclid(ly),
        ]
    }

    /// The periodic bilinear interpolant at the point `p` of the nodal field whose value
    /// at the flat index `k` is `field(k)`: with `(i, j)` the cell of `p` and
    /// `(s, t)` in `[0, 1)` its offsets in units of `h`,
    /// `(1-s)(1-t) f_ij + s(1-t) f_i+1,j + (1-s)t f_i,j+1 + st f_i+1,j+1`.
    pub fn bilinear(&self, p: [f64; 2], field: impl Fn(usize) -> f64) -> f64 {
        let [x, y] = self.wrap_point(p);
        let (u, w) = ((x - self.origin[0]) / self.h, (y - self.origin[1]) / self.h);
        let (i, j) = (u.floor(), w.floor());
        let (s, t) = (u - i, w - j);
        let (i, j) = (i as isize, j as isize);
        let f = |di: isize, dj: isize| field(self.wrap(i + di, j + dj));
        (1.0 - t) * ((1.0 - s) * f(0, 0) + s * f(1, 0)) + t * ((1.0 - s) * f(0, 1) + s * f(1, 1))
    }

    /// A field of zeros on this grid.
    pub fn zeros(&self) -> Vec<f64> {
        vec![0.0; self.len()]
    }

    /// The field `f(X, Y)` sampled at the nodes.
    pub fn sample(&self, f: impl Fn(f64, f64) -> f64) -> Vec<f64> {
        let mut out = Vec::with_capacity(self.len());
        for j in 0..self.ny {
            for i in 0..self.nx {
                let [x, y] = self.coords(i, j);
                out.push(f(x, y));
            }
        }
        out
    }

    /// Checks that `field` (of any element type) has one value per node.
    ///
    /// # Errors
    /// [`Error::ShapeMismatch`] naming `what` otherwise.
    pub fn check_len<T>(&self, what: &'static str, field: &[T]) -> Result<()> {
        if field.len() == self.len() {
            Ok(())
        } else {
            Err(Error::ShapeMismatch {
                what,
                expected: format!("{} values ({} x {})", self.len(), self.ny, self.nx),
                found: format!("{} values", field.len()),
            })
        }
    }
}

/// Returns the first non-finite entry of `field` as an error naming `what`.
///
/// # Errors
/// [`Error::NonFinite`] if any entry is NaN or infinite.
pub fn check_finite(what: &'static str, field: &[f64]) -> Result<()> {
    let non_finite = |x: f64| !x.is_finite();
    if !any_value(field, non_finite) {
        return Ok(());
    }
    match field.iter().position(|&x| non_finite(x)) {
        None => Ok(()),
        Some(index) => Err(Error::NonFinite { what, index }),
    }
}

/// Whether `test` holds for any value of `field`: an integer OR of the tests over the
/// whole slice, without branches, compiled for AVX-512, AVX2 and NEON with runtime
/// dispatch (the checks of whole fields on every interval; a search that stops at the
/// first hit, or an OR of `bool`s, does not vectorise).
#[cardiomech_simd::dispatch]
pub(crate) fn any_value(field: &[f64], test: impl Fn(f64) -> bool) -> bool {
    field.iter().fold(0_u32, |hit, &x| hit | u32::from(test(x))) != 0
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The first non-finite value is reported wherever it is (body and tail of every
    /// vector width), finite extremes pass.
    #[test]
    fn check_finite_reports_the_first_non_finite_value() {
        let finite = [0.0, -0.0, f64::MAX, f64::MIN, 5e-324, -1.5];
        for n in [1, 7, 37] {
            let base: Vec<f64> = (0..n).map(|k| finite[k % finite.len()]).collect();
            assert!(check_finite("f", &base).is_ok());
            for at in 0..n {
                for bad in [f64::NAN, f64::INFINITY, f64::NEG_INFINITY] {
                    let mut field = base.clone();
                    field[at] = bad;
                    field[n - 1] = bad;
                    match check_finite("f", &field) {
                        Err(Error::NonFinite { what: "f", index }) => assert_eq!(index, at),
                        other => panic!("n {n}, at {at}: {other:?}"),
                    }
                }
            }
        }
        assert!(check_finite("f", &[]).is_ok());
    }

    #[test]
    fn indexing_round_trips_and_wraps() {
        let g = Grid::try_new(5, 4, 0.5, [-1.0, 2.0]).unwrap();
        for j in 0..4 {
            for i in 0..5 {
                assert_eq!(g.ij(g.idx(i, j)), (i, j));
                assert_eq!(g.wrap(i as isize - 5, j as isize + 8), g.idx(i, j));
            }
        }
        assert_eq!(g.coords(2, 3), [0.0, 3.5]);
        assert_eq!(g.neighbours_x(0), (4, 1));
        assert_eq!(g.neighbours_y(3), (2, 0));
    }

    #[test]
    fn deserialisation_validates() {
        let g: Grid = toml::from_str("nx = 8\nny = 6\nh = 2.0\norigin = [0.0, -6.0]").unwrap();
        assert_eq!(g, Grid::try_new(8, 6, 2.0, [0.0, -6.0]).unwrap());
        let bad: std::result::Result<Grid, _> =
            toml::from_str("nx = 2\nny = 6\nh = 2.0\norigin = [0.0, 0.0]");
        assert!(bad.unwrap_err().to_string().contains("too small"));
    }

    #[test]
    fn rejects_bad_grids() {
        assert!(matches!(
            Grid::try_new(3, 10, 1.0, [0.0; 2]),
            Err(Error::GridTooSmall { .. })
        ));
        assert!(Grid::try_new(10, 10, 0.0, [0.0; 2]).is_err());
        assert!(Grid::try_new(10, 10, f64::NAN, [0.0; 2]).is_err());
        assert!(Grid::paper_electrical().coarsen(3).is_err());
        let m = Grid::paper_electrical().coarsen(4).unwrap();
        assert_eq!((m.nx(), m.ny(), m.h()), (50, 50, 4.0));
    }
}
