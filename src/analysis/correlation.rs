//! Normalised periodic cross-correlation of a potential map with a reference map
//! (paper eqs. (32)–(33), SPEC §5), computed by real 2D FFTs planned once.
//!
//! # Definition
//!
//! On a periodic `nx x ny` grid with nodes `X = (i, j)`, for an integer shift
//! `s = (s_x, s_y)` (in nodes),
//!
//! ```text
//! C(s, t) = sum_X r(X + s) f(X, t) / ( ||r|| ||f(., t)|| ),     Cmax(t) = max_s C(s, t)
//! ```
//!
//! where `X + s` is taken modulo the periods, `||g|| = sqrt(sum_X g(X)^2)` and
//! ([`Correlation`]):
//! - [`Correlation::Paper`]: `r = v(., 0)`, `f = v(., t)` — eq. (32) as printed;
//! - [`Correlation::MeanRemoved`]: `r = v(., 0) - mean v(., 0)`, `f = v(., t) - mean v(., t)`,
//!   the Pearson correlation coefficient between the shifted reference and the frame.
//!
//! The node sum is eq. (32)'s integral by the rectangle rule; the cell area `h^2`
//! cancels between numerator and denominator, so `C` is dimensionless and, by
//! Cauchy–Schwarz, `|C| <= 1`, with `C(s) = 1` exactly when `f` is a positive multiple
//! of the reference translated by `s` (for the mean-removed variant: up to an additive
//! constant too).
//!
//! # Shift convention and index order
//!
//! The reported shift `s` is the arg-max of `C(s)`: the frame looks like the reference
//! *read at* `X + s`, `f(X) ≈ r(X + s)`, so the pattern itself has moved by `-s`.
//! In NumPy terms, `f = np.roll(r, (-s_y, -s_x), axis=(0, 1))` for a field stored with
//! shape `(ny, nx)` gives `(shift_x, shift_y) = (s_x, s_y)`. Components are in grid
//! nodes along X (index `i`, the fastest axis, NPY's last) and Y (index `j`), wrapped to
//! `(-n/2, n/2]`; multiply by the spacing `h` for length units
//! ([`CorrelationPeak::shift_length`]). The correlation map returned by
//! [`Correlator::correlation_map`] stores `C(s)` at flat index `s_y * nx + s_x` with
//! `0 <= s_x < nx`, `0 <= s_y < ny` (the grid layout of [`crate::grid`]). Ties are
//! broken by the first maximum in that index order (up to round-off of the FFT).
//!
//! # Vanishing norm
//!
//! `Cmax = 0` (shift `(0, 0)`) when the frame's norm vanishes, precisely when
//! `||f|| <= NORM_FLOOR (||r|| + ||v(., t)||)` with [`Correlator::NORM_FLOOR`]: the
//! first term catches an extinguished frame, the second a uniform frame whose
//! mean-removed norm is round-off. A reference that vanishes in the same sense is an
//! error.
//!
//! # Algorithm
//!
//! `C = IDFT( R · conj(F) ) / (N ||r|| ||f||)` with `N = nx ny`, `R`, `F` the unnormalised
//! 2D DFTs: since both maps are real, `sum_X r(X + s) f(X) = (1/N) sum_k R(k) conj(F(k))
//! e^{2 pi i k·s/N}`. Rows are transformed with `realfft` (real-to-complex, `nx/2 + 1`
//! bins), columns with `rustfft`. The reference spectrum, scaled by `1 / (N ||r||)`, is
//! computed once; each frame costs one forward and one inverse transform and no
//! allocation, in three parallel passes over four fixed bands: the
//! forward X transforms by bands of rows; then, by bands of columns, the gather of the
//! band's columns, their forward Y transforms, the product with the reference spectrum
//! and the inverse Y transforms, all while the band is in cache; then, by bands of rows,
//! the gather of the rows, the inverse X transforms and each band's maximum. Every 1D
//! transform and every product is computed alone, so the result does not depend on the
//! thread count.

use std::sync::Arc;

use rayon::prelude::*;
use realfft::num_complex::Complex;
use realfft::{ComplexToReal, RealFftPlanner, RealToComplex};
use rustfft::{Fft, FftPlanner};
use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::grid::{check_finite, Grid};

use super::reduce;

/// Which correlation coefficient [`Correlator`] computes (see the [module docs](self)).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Correlation {
    /// The paper's eq. (32): raw maps, no mean removal. Two unrelated non-negative maps
    /// already correlate strongly under it (the mean dominates).
    #[default]
    Paper,
    /// Pearson variant: both maps have their spatial mean removed before correlating,
    /// so unrelated maps give `C ≈ 0` and only the pattern counts.
    MeanRemoved,
}

impl Correlation {
    /// The name used in configuration files and `summary.json` (`paper`, `mean-removed`).
    pub fn label(self) -> &'static str {
        match self {
            Correlation::Paper => "paper",
            Correlation::MeanRemoved => "mean-removed",
        }
    }
}

/// The maximum of the correlation and where it is (paper eq. (33)).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct CorrelationPeak {
    /// `Cmax = max_s C(s)`, dimensionless, in `[-1, 1]`; `0` for a vanishing frame.
    pub cmax: f64,
    /// `s_x` of the arg-max, in nodes along X, in `(-nx/2, nx/2]` (frame ≈ reference at `X + s`).
    pub shift_x: isize,
    /// `s_y` of the arg-max, in nodes along Y, in `(-ny/2, ny/2]`.
    pub shift_y: isize,
}

impl CorrelationPeak {
    /// The shift in length units, `(s_x h, s_y h)` for node spacing `h`.
    pub fn shift_length(&self, h: f64) -> [f64; 2] {
        [self.shift_x as f64 * h, self.shift_y as f64 * h]
    }
}

/// Plans, reference spectrum and scratch buffers for correlating frames with one
/// reference map on one grid (plan once, correlate many).
pub struct Correlator {
    grid: Grid,
    definition: Correlation,
    /// `nx / 2 + 1`: complex bins per row of the real-to-complex transform.
    bins: usize,
    /// Norm of the (centred) reference, `||r||`.
    reference_norm: f64,
    row_forward: Arc<dyn RealToComplex<f64>>,
    row_inverse: Arc<dyn ComplexToReal<f64>>,
    column_forward: Arc<dyn Fft<f64>>,
    column_inverse: Arc<dyn Fft<f64>>,
    /// `R(k) / (N ||r||)`, column-major (`kx * ny + ky`), like `columns`.
    reference_spectrum: Vec<Complex<f64>>,
    /// Real field, `j * nx + i`: the centred frame in, the correlation map out.
    real: Vec<f64>,
    /// Row spectra, `j * bins + kx`.
    rows: Vec<Complex<f64>>,
    /// Transposed spectra, `kx * ny + j` (columns contiguous for the Y transforms).
    columns: Vec<Complex<f64>>,
    /// One scratch buffer per band of rows or columns transformed in parallel.
    scratch: Vec<Vec<Complex<f64>>>,
}

impl std::fmt::Debug for Correlator {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("Correlator")
            .field("grid", &self.grid)
            .field("definition", &self.definition)
            .field("reference_norm", &self.reference_norm)
            .finish_non_exhaustive()
    }
}

/// Centred copy of a field and the norms the vanishing test needs.
struct Centred {
    /// `||f||` of the centred field (equal to `raw` for [`Correlation::Paper`]).
    norm: f64,
    /// `||v||` of the field as given.
    raw: f64,
}

impl Correlator {
    /// Relative floor under which a norm counts as zero (see the [module docs](self)):
    /// well above the round-off of a mean removal on grids of up to ~10^6 nodes, well
    /// below any physical amplitude.
    pub const NORM_FLOOR: f64 = 1e-9;

    /// Bands of rows (or columns) whose 1D transforms run as one parallel task each: a
    /// fixed number, so the work split, and every transform, is the same whatever the
    /// thread count (each 1D transform is computed alone, so the results are too).
    const BANDS: usize = 4;

    /// Plans the transforms for `grid` and stores the spectrum of `reference` (the map
    /// `v(., 0)`, layout `j * nx + i`).
    ///
    /// # Errors
    /// [`Error::ShapeMismatch`] if `reference` is not one value per node;
    /// [`Error::NonFinite`] if it holds a NaN or infinity; [`Error::InvalidParameter`]
    /// if its (centred) norm vanishes, e.g. a uniform map with
    /// [`Correlation::MeanRemoved`].
    pub fn try_new(grid: &Grid, reference: &[f64], definition: Correlation) -> Result<Self> {
        let (nx, ny) = (grid.nx(), grid.ny());
        let mut real_planner = RealFftPlanner::<f64>::new();
        let mut planner = FftPlanner::<f64>::new();
        let row_forward = real_planner.plan_fft_forward(nx);
        let row_inverse = real_planner.plan_fft_inverse(nx);
        let column_forward = planner.plan_fft_forward(ny);
        let column_inverse = planner.plan_fft_inverse(ny);
        let scratch_len = [
            row_forward.get_scratch_len(),
            row_inverse.get_scratch_len(),
            column_forward.get_inplace_scratch_len(),
            column_inverse.get_inplace_scratch_len(),
        ]
        .into_iter()
        .max()
        .unwrap_or(0);
        let bins = nx / 2 + 1;
        let zero = Complex::new(0.0, 0.0);
        let mut correlator = Self {
            grid: *grid,
            definition,
            bins,
            reference_norm: 0.0,
            row_forward,
            row_inverse,
            column_forward,
            column_inverse,
            reference_spectrum: Vec::new(),
            real: vec![0.0; grid.len()],
            rows: vec![zero; ny * bins],
            columns: vec![zero; ny * bins],
            scratch: vec![vec![zero; scratch_len]; Self::BANDS],
        };
        let norms = correlator.load("reference map", reference)?;
        if norms.norm <= Self::NORM_FLOOR * norms.raw {
            return Err(Error::InvalidParameter {
                name: "reference map norm",
                value: norms.norm,
                reason: "must not vanish (a zero map, or a uniform map with mean removal, cannot be correlated)",
            });
        }
        correlator.transform_rows();
        correlator.transform_columns(ColumnPass::Spectrum);
        let scale = 1.0 / (grid.len() as f64 * norms.norm);
        correlator.reference_spectrum = correlator.columns.iter().map(|z| z * scale).collect();
        correlator.reference_norm = norms.norm;
        Ok(correlator)
    }

    /// The grid the correlator was planned for.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// The correlation definition in use.
    pub fn definition(&self) -> Correlation {
        self.definition
    }

    /// `Cmax` of `frame` (layout `j * nx + i`) and its arg-max shift, eq. (33).
    /// Allocation-free.
    ///
    /// # Errors
    /// [`Error::ShapeMismatch`] if `frame` is not one value per node;
    /// [`Error::NonFinite`] if it holds a NaN or infinity.
    pub fn correlate(&mut self, frame: &[f64]) -> Result<CorrelationPeak> {
        let Some((norm, (index, max))) = self.correlate_unscaled(frame)? else {
            return Ok(CorrelationPeak {
                cmax: 0.0,
                shift_x: 0,
                shift_y: 0,
            });
        };
        let (sx, sy) = self.grid.ij(index);
        Ok(CorrelationPeak {
            cmax: max / norm,
            shift_x: wrap_shift(sx, self.grid.nx()),
            shift_y: wrap_shift(sy, self.grid.ny()),
        })
    }

    /// The whole correlation map `C(s)` of eq. (32), `C(s)` at index `s_y * nx + s_x`,
    /// `0 <= s_x < nx`, `0 <= s_y < ny` (all zeros for a vanishing frame). Borrowed from
    /// the correlator's buffer, valid until the next call. Allocation-free.
    ///
    /// # Errors
    /// As [`Correlator::correlate`].
    pub fn correlation_map(&mut self, frame: &[f64]) -> Result<&[f64]> {
        match self.correlate_unscaled(frame)? {
            Some((norm, _)) => self.real.iter_mut().for_each(|c| *c /= norm),
            None => self.real.fill(0.0),
        }
        Ok(&self.real)
    }

    /// Leaves `||f|| C(s)` in `self.real` and returns `||f||` with the first maximum of
    /// `self.real` (index, value), or `None` if the norm vanishes (then `self.real` is
    /// garbage).
    fn correlate_unscaled(&mut self, frame: &[f64]) -> Result<Option<(f64, (usize, f64))>> {
        let norms = self.load("frame", frame)?;
        if norms.norm <= Self::NORM_FLOOR * (self.reference_norm + norms.raw) {
            return Ok(None);
        }
        self.transform_rows();
        self.transform_columns(ColumnPass::Correlate);
        Ok(Some((norms.norm, self.inverse_rows())))
    }

    /// Checks `field` and copies it, centred if the definition says so, into `self.real`.
    fn load(&mut self, what: &'static str, field: &[f64]) -> Result<Centred> {
        self.grid.check_len(what, field)?;
        check_finite(what, field)?;
        let (mean, raw) = match self.definition {
            Correlation::Paper => (0.0, None),
            Correlation::MeanRemoved => (
                field.iter().sum::<f64>() / field.len() as f64,
                Some(field.iter().map(|x| x * x).sum::<f64>().sqrt()),
            ),
        };
        let mut sum_sq = 0.0;
        for (out, x) in self.real.iter_mut().zip(field) {
            *out = x - mean;
            sum_sq += *out * *out;
        }
        let norm = sum_sq.sqrt();
        let raw = raw.unwrap_or(norm);
        if !norm.is_finite() || !raw.is_finite() {
            return Err(Error::InvalidParameter {
                name: "map norm",
                value: raw,
                reason: "overflows: values too large to correlate",
            });
        }
        Ok(Centred { norm, raw })
    }

    /// Rows per band of the row passes and columns per band of the column pass
    /// ([`Correlator::BANDS`] bands each).
    fn band_sizes(&self) -> (usize, usize) {
        (
            self.grid.ny().div_ceil(Self::BANDS),
            self.bins.div_ceil(Self::BANDS),
        )
    }

    /// X transforms: the row spectra of `self.real` into `self.rows`, in parallel bands
    /// of rows.
    fn transform_rows(&mut self) {
        let (nx, bins) = (self.grid.nx(), self.bins);
        let (band_rows, _) = self.band_sizes();
        let row_forward = &self.row_forward;
        self.real
            .par_chunks_mut(band_rows * nx)
            .zip(self.rows.par_chunks_mut(band_rows * bins))
            .zip(self.scratch.par_iter_mut())
            .for_each(|((real, rows), scratch)| {
                for (row, spectrum) in real.chunks_exact_mut(nx).zip(rows.chunks_exact_mut(bins)) {
                    row_forward
                        .process_with_scratch(row, spectrum, scratch)
                        .expect("buffer lengths are fixed at construction");
                }
            });
    }

    /// Y transforms, in parallel bands of columns: each band gathers its columns of
    /// `self.rows` into `self.columns` (column-major, `kx * ny + ky`) and transforms
    /// them forwards; with [`ColumnPass::Correlate`] it then multiplies them by the
    /// reference spectrum (`R conj(F)`) and transforms them back while they are still
    /// in its cache.
    fn transform_columns(&mut self, pass: ColumnPass) {
        let (ny, bins) = (self.grid.ny(), self.bins);
        let (_, band_columns) = self.band_sizes();
        let (rows, reference) = (&self.rows, &self.reference_spectrum);
        let (forward, inverse) = (&self.column_forward, &self.column_inverse);
        self.columns
            .par_chunks_mut(band_columns * ny)
            .zip(self.scratch.par_iter_mut())
            .enumerate()
            .for_each(|(b, (columns, scratch))| {
                let first = b * band_columns;
                let width = columns.len() / ny;
                for (j, row) in rows.chunks_exact(bins).enumerate() {
                    for (c, &z) in row[first..first + width].iter().enumerate() {
                        columns[c * ny + j] = z;
                    }
                }
                forward.process_with_scratch(columns, scratch);
                if pass == ColumnPass::Correlate {
                    let reference = &reference[first * ny..first * ny + columns.len()];
                    for (z, r) in columns.iter_mut().zip(reference) {
                        *z = r * z.conj();
                    }
                    inverse.process_with_scratch(columns, scratch);
                }
            });
    }

    /// Inverse X transforms (unnormalised) of the spectrum in `self.columns` into
    /// `self.real`, in parallel bands of rows (each gathers its rows of the spectrum
    /// into `self.rows` first); returns the first maximum of `self.real` (index, value).
    fn inverse_rows(&mut self) -> (usize, f64) {
        let (nx, ny, bins) = (self.grid.nx(), self.grid.ny(), self.bins);
        let (band_rows, _) = self.band_sizes();
        let (columns, row_inverse) = (&self.columns, &self.row_inverse);
        self.rows
            .par_chunks_mut(band_rows * bins)
            .zip(self.real.par_chunks_mut(band_rows * nx))
            .zip(self.scratch.par_iter_mut())
            .enumerate()
            .map(|(b, ((rows, real), scratch))| {
                let first = b * band_rows;
                let height = rows.len() / bins;
                for (kx, column) in columns.chunks_exact(ny).enumerate() {
                    for (j, &z) in column[first..first + height].iter().enumerate() {
                        rows[j * bins + kx] = z;
                    }
                }
                for (spectrum, row) in rows.chunks_exact_mut(bins).zip(real.chunks_exact_mut(nx)) {
                    // The X transform of a real field is real at kx = 0 (and kx = nx/2):
                    // drop the round-off imaginary parts the real inverse transform
                    // expects to be zero.
                    spectrum[0].im = 0.0;
                    if nx.is_multiple_of(2) {
                        spectrum[bins - 1].im = 0.0;
                    }
                    row_inverse
                        .process_with_scratch(spectrum, row, scratch)
                        .expect("buffer lengths are fixed at construction");
                }
                let (index, max) = reduce::first_maximum(real);
                (first * nx + index, max)
            })
            .reduce(|| (0, f64::NEG_INFINITY), first_of_larger)
    }
}

/// The larger of two (index, value) maxima, the smaller index on a tie: commutative and
/// associative, so the bands' maxima combine to the first maximum in any order.
fn first_of_larger(a: (usize, f64), b: (usize, f64)) -> (usize, f64) {
    if b.1 > a.1 || (b.1 == a.1 && b.0 < a.0) {
        b
    } else {
        a
    }
}

/// What [`Correlator::transform_columns`] does after the forward Y transforms.
#[derive(Clone, Copy, PartialEq, Eq)]
enum ColumnPass {
    /// Nothing more: `self.columns` holds the 2D spectrum (of the reference).
    Spectrum,
    /// Multiply by the reference spectrum and transform back.
    Correlate,
}

/// Maps a shift index `0 <= k < n` to its representative in `(-n/2, n/2]`.
fn wrap_shift(k: usize, n: usize) -> isize {
    if 2 * k > n {
        k as isize - n as isize
    } else {
        k as isize
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn shifts_wrap_to_the_half_open_interval() {
        assert_eq!(
            (0..6).map(|k| wrap_shift(k, 6)).collect::<Vec<_>>(),
            [0, 1, 2, 3, -2, -1]
        );
        assert_eq!(
            (0..5).map(|k| wrap_shift(k, 5)).collect::<Vec<_>>(),
            [0, 1, 2, -2, -1]
        );
    }

    #[test]
    fn rejects_degenerate_references_and_frames() {
        let g = Grid::try_new(6, 5, 1.0, [0.0; 2]).unwrap();
        let uniform = vec![0.7; g.len()];
        assert!(Correlator::try_new(&g, &uniform, Correlation::Paper).is_ok());
        assert!(matches!(
            Correlator::try_new(&g, &uniform, Correlation::MeanRemoved),
            Err(Error::InvalidParameter { .. })
        ));
        assert!(Correlator::try_new(&g, &g.zeros(), Correlation::Paper).is_err());
        let mut c = Correlator::try_new(&g, &uniform, Correlation::Paper).unwrap();
        assert!(matches!(
            c.correlate(&[1.0; 7]),
            Err(Error::ShapeMismatch { .. })
        ));
        let mut nan = uniform.clone();
        nan[3] = f64::NAN;
        assert!(matches!(
            c.correlate(&nan),
            Err(Error::NonFinite { index: 3, .. })
        ));
    }
}
