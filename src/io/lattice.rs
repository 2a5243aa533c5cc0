//! Rectangular lattices of sample points: the domain of heat maps and contours.
//!
//! A [`Lattice`] is the product of two [`Axis`]es, `x_i = x.start + i x.step` and
//! `y_j = y.start + j y.step`. Values on it are stored like grid fields
//! ([`crate::grid`]): the value at `(x_i, y_j)` is at flat index `j * nx + i`. A grid
//! field is a lattice with the grid's spacing on both axes ([`Lattice::of_grid`]); a
//! parameter sweep over `(beta, Gs)` is a lattice with `beta` along x and `Gs` along y.

use crate::error::{Error, Result};
use crate::grid::Grid;

/// Equally spaced sample positions `start + k step`, `k = 0..len`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Axis {
    start: f64,
    step: f64,
    len: usize,
}

impl Axis {
    /// `len` samples from `start`, `step` apart.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if `start` is not finite, `step` is not finite and
    /// positive, or `len` is zero.
    pub fn try_new(start: f64, step: f64, len: usize) -> Result<Self> {
        crate::error::ensure_finite("axis start", start)?;
        crate::error::ensure_positive("axis step", step)?;
        if len == 0 {
            return Err(Error::InvalidParameter {
                name: "axis length",
                value: 0.0,
                reason: "must be at least 1",
            });
        }
        Ok(Self { start, step, len })
    }

    /// The samples of an inclusive range `start:stop:step` (as the sweep's `--beta`
    /// option): `round((stop - start) / step) + 1` samples.
    ///
    /// # Errors
    /// As [`Axis::try_new`], and if `stop < start`.
    pub fn inclusive(start: f64, stop: f64, step: f64) -> Result<Self> {
        crate::error::ensure_finite("axis stop", stop)?;
        crate::error::ensure_positive("axis step", step)?;
        if stop < start {
            return Err(Error::InvalidParameter {
                name: "axis stop",
                value: stop,
                reason: "must not be below the start",
            });
        }
        Self::try_new(start, step, ((stop - start) / step).round() as usize + 1)
    }

    /// Position of sample `k`.
    #[inline]
    pub fn value(&self, k: usize) -> f64 {
        self.start + k as f64 * self.step
    }

    /// Position of the first sample.
    #[inline]
    pub fn start(&self) -> f64 {
        self.start
    }

    /// Spacing between samples.
    #[inline]
    pub fn step(&self) -> f64 {
        self.step
    }

    /// Number of samples.
    #[inline]
    pub fn len(&self) -> usize {
        self.len
    }

    /// Always `false`: an axis has at least one sample.
    #[inline]
    pub fn is_empty(&self) -> bool {
        false
    }

    /// The extent covered by the cells centred on the samples,
    /// `[start - step/2, start + (len - 1/2) step]`.
    pub fn cell_span(&self) -> (f64, f64) {
        (
            self.start - 0.5 * self.step,
            self.start + (self.len as f64 - 0.5) * self.step,
        )
    }
}

/// A rectangular lattice of sample points, values stored at `j * nx + i`.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Lattice {
    /// Samples along x (fastest index `i`).
    pub x: Axis,
    /// Samples along y (slow index `j`).
    pub y: Axis,
}

impl Lattice {
    /// The lattice of `x` by `y` samples.
    pub fn new(x: Axis, y: Axis) -> Self {
        Self { x, y }
    }

    /// The nodes of a grid.
    pub fn of_grid(grid: &Grid) -> Self {
        let [x0, y0] = grid.origin();
        Self {
            x: Axis {
                start: x0,
                step: grid.h(),
                len: grid.nx(),
            },
            y: Axis {
                start: y0,
                step: grid.h(),
                len: grid.ny(),
            },
        }
    }

    /// Samples along x.
    #[inline]
    pub fn nx(&self) -> usize {
        self.x.len
    }

    /// Samples along y.
    #[inline]
    pub fn ny(&self) -> usize {
        self.y.len
    }

    /// Number of samples, `nx * ny`.
    #[inline]
    pub fn len(&self) -> usize {
        self.nx() * self.ny()
    }

    /// Always `false`.
    #[inline]
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Position of sample `(i, j)`.
    #[inline]
    pub fn point(&self, i: usize, j: usize) -> [f64; 2] {
        [self.x.value(i), self.y.value(j)]
    }

    /// Checks that `values` has one entry per sample.
    ///
    /// # Errors
    /// [`Error::ShapeMismatch`] naming `what`.
    pub fn check_len(&self, what: &'static str, values: &[f64]) -> Result<()> {
        if values.len() == self.len() {
            Ok(())
        } else {
            Err(Error::ShapeMismatch {
                what,
                expected: format!("{} values ({} x {})", self.len(), self.ny(), self.nx()),
                found: format!("{} values", values.len()),
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn inclusive_ranges_count_both_ends() {
        let beta = Axis::inclusive(0.05, 0.45, 0.05).unwrap();
        assert_eq!(beta.len(), 9);
        assert!((beta.value(8) - 0.45).abs() < 1e-15);
        assert_eq!(Axis::inclusive(0.0, 0.5, 0.05).unwrap().len(), 11);
        assert_eq!(Axis::inclusive(1.0, 1.0, 0.1).unwrap().len(), 1);
        assert!(Axis::inclusive(1.0, 0.0, 0.1).is_err());
        assert!(Axis::try_new(0.0, 0.0, 3).is_err());
        assert!(Axis::try_new(0.0, 1.0, 0).is_err());
    }

    #[test]
    fn grid_lattice_matches_grid_coordinates() {
        let g = Grid::try_new(6, 4, 0.5, [-1.0, 2.0]).unwrap();
        let l = Lattice::of_grid(&g);
        assert_eq!((l.nx(), l.ny(), l.len()), (6, 4, 24));
        assert_eq!(l.point(3, 2), g.coords(3, 2));
        assert_eq!(l.x.cell_span(), (-1.25, 1.75));
        assert!(l.check_len("f", &[0.0; 23]).is_err());
    }
}
