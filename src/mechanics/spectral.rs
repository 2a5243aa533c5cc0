//! The FFT-diagonalised reference operator, used as a preconditioner.
//!
//! On the periodic lattice, the Q1 stiffness of a *constant* tangent `A0` is
//! block-circulant: a Fourier mode `u_p = û e^{i θ·p}` (node `p`, wavenumber `θ`) is
//! mapped to `K̂(θ) û e^{i θ·p}` with the 2x2 Hermitian symbol
//!
//! ```text
//! K̂_cd(θ) = sum_{j l} A0[(2c + j), (2d + l)] H_jl(θ),
//! H(θ)    = sum_g w conj(ĝ_g(θ)) ĝ_g(θ)^T,   ĝ_g(θ) = sum_a e^{i θ·o_a} grad N_a(X_g),
//! ```
//!
//! (`o_a` the corner offsets of the element). `K̂(0) = 0` (translations) and `K̂(θ)` is
//! positive definite for `θ ≠ 0` when `A0` is (full Gauss integration: no hourglass
//! mode). The preconditioner applies `K0^+` — the pseudo-inverse, zero on the mean — with
//! one complex 2D FFT of `u_X + i u_Y` and one inverse (the two real components share one
//! transform). `A0` is the mean tangent over the quadrature points, so `K0` is the
//! closest constant-coefficient operator to the current tangent.

use std::sync::Arc;

use rustfft::num_complex::Complex;
use rustfft::{Fft, FftPlanner};

use crate::constitutive::Tangent;
use crate::error::{Error, Result};

use super::lattice::{Lattice, CORNERS, GAUSS_POINTS};

type C64 = Complex<f64>;

/// Inverse symbol of one wavenumber: `[[a, b], [conj b, d]]`.
#[derive(Clone, Copy, Debug, Default)]
struct Block {
    a: f64,
    b: C64,
    d: f64,
}

/// `K0^+ r` by FFT for a constant reference tangent (see module docs).
pub struct SpectralPreconditioner {
    nx: usize,
    ny: usize,
    /// `(H_xx, H_xy, H_yy)` per wavenumber, index `kx * ny + ky` (the layout of the
    /// column-transformed spectrum).
    geometry: Vec<(f64, C64, f64)>,
    /// The inverse symbol per wavenumber (same index).
    inverse: Vec<Block>,
    /// The index of `-θ` for every wavenumber `θ` (same index).
    mirror: Vec<usize>,
    row_fwd: Arc<dyn Fft<f64>>,
    row_inv: Arc<dyn Fft<f64>>,
    col_fwd: Arc<dyn Fft<f64>>,
    col_inv: Arc<dyn Fft<f64>>,
    spectrum: Vec<C64>,
    transposed: Vec<C64>,
    scratch: Vec<C64>,
}

impl std::fmt::Debug for SpectralPreconditioner {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        f.debug_struct("SpectralPreconditioner")
            .field("nx", &self.nx)
            .field("ny", &self.ny)
            .finish_non_exhaustive()
    }
}

impl SpectralPreconditioner {
    /// Plans the transforms and tabulates `H(θ)` for `lattice`.
    pub fn new(lattice: &Lattice) -> Self {
        let (nx, ny) = (lattice.grid().nx(), lattice.grid().ny());
        let mut planner = FftPlanner::new();
        let (row_fwd, row_inv) = (planner.plan_fft_forward(nx), planner.plan_fft_inverse(nx));
        let (col_fwd, col_inv) = (planner.plan_fft_forward(ny), planner.plan_fft_inverse(ny));
        let scratch_len = [&row_fwd, &row_inv, &col_fwd, &col_inv]
            .iter()
            .map(|f| f.get_inplace_scratch_len())
            .max()
            .unwrap_or(0);
        let w = lattice.weight();
        let geometry = (0..nx)
            .flat_map(|kx| (0..ny).map(move |ky| (kx, ky)))
            .map(|(kx, ky)| {
                let theta = [
                    std::f64::consts::TAU * kx as f64 / nx as f64,
                    std::f64::consts::TAU * ky as f64 / ny as f64,
                ];
                let mut h = (0.0, C64::new(0.0, 0.0), 0.0);
                for g in 0..GAUSS_POINTS {
                    let mut gh = [C64::new(0.0, 0.0); 2];
                    for (a, [ox, oy]) in CORNERS.into_iter().enumerate() {
                        let phase =
                            C64::from_polar(1.0, theta[0] * ox as f64 + theta[1] * oy as f64);
                        let dn = lattice.shape_gradients(g)[a];
                        gh[0] += phase * dn.x;
                        gh[1] += phase * dn.y;
                    }
                    h.0 += w * gh[0].norm_sqr();
                    h.1 += w * gh[0].conj() * gh[1];
                    h.2 += w * gh[1].norm_sqr();
                }
                h
            })
            .collect();
        let n = nx * ny;
        let negative = |k: usize, n: usize| (n - k) % n;
        let mirror = (0..nx)
            .flat_map(|kx| (0..ny).map(move |ky| negative(kx, nx) * ny + negative(ky, ny)))
            .collect();
        Self {
            nx,
            ny,
            geometry,
            mirror,
            inverse: vec![Block::default(); n],
            row_fwd,
            row_inv,
            col_fwd,
            col_inv,
            spectrum: vec![C64::new(0.0, 0.0); n],
            transposed: vec![C64::new(0.0, 0.0); n],
            scratch: vec![C64::new(0.0, 0.0); scratch_len],
        }
    }

    /// Sets the reference tangent `A0` and inverts the symbol at every wavenumber.
    ///
    /// # Errors
    /// [`Error::LinearSolver`] if the symbol is not positive definite at some `θ ≠ 0`
    /// (`A0` not positive definite).
    pub fn set_reference(&mut self, a0: &Tangent) -> Result<()> {
        let a0 = 0.5 * (a0 + a0.transpose());
        let scale = 1.0 / (self.nx * self.ny) as f64;
        for (k, (&(hxx, hxy, hyy), inv)) in self.geometry.iter().zip(&mut self.inverse).enumerate()
        {
            if k == 0 {
                *inv = Block::default();
                continue;
            }
            let hm = [[C64::new(hxx, 0.0), hxy], [hxy.conj(), C64::new(hyy, 0.0)]];
            let sym = |c: usize, d: usize| -> C64 {
                let mut s = C64::new(0.0, 0.0);
                for (j, row) in hm.iter().enumerate() {
                    for (l, hjl) in row.iter().enumerate() {
                        s += *hjl * a0[(2 * c + j, 2 * d + l)];
                    }
                }
                s
            };
            let (kxx, kxy, kyy) = (sym(0, 0).re, sym(0, 1), sym(1, 1).re);
            let det = kxx * kyy - kxy.norm_sqr();
            if !(kxx > 0.0 && det > 1e-12 * kxx * kyy) {
                return Err(Error::LinearSolver(
                    "reference operator of the FFT preconditioner is not positive definite".into(),
                ));
            }
            let f = scale / det;
            *inv = Block {
                a: f * kyy,
                b: -f * kxy,
                d: f * kxx,
            };
        }
        Ok(())
    }

    /// `z = K0^+ r` for interleaved nodal vectors (`2 p + c`); `z` has zero mean.
    pub fn apply(&mut self, r: &[f64], z: &mut [f64]) {
        let (nx, ny) = (self.nx, self.ny);
        for (s, pair) in self.spectrum.iter_mut().zip(r.chunks_exact(2)) {
            *s = C64::new(pair[0], pair[1]);
        }
        self.row_fwd
            .process_with_scratch(&mut self.spectrum, &mut self.scratch);
        transpose(&self.spectrum, &mut self.transposed, nx, ny);
        self.col_fwd
            .process_with_scratch(&mut self.transposed, &mut self.scratch);
        // transposed[kx * ny + ky] = Z(kx, ky); write W into `spectrum` (same layout)
        let forward = &self.transposed;
        let points = self.spectrum.iter_mut().zip(&self.inverse);
        for ((w, blk), (&zk, &minus)) in points.zip(forward.iter().zip(&self.mirror)) {
            let zm = forward[minus].conj();
            let ux = 0.5 * (zk + zm);
            let uy = C64::new(0.0, -0.5) * (zk - zm);
            let wx = blk.a * ux + blk.b * uy;
            let wy = blk.b.conj() * ux + blk.d * uy;
            *w = wx + C64::new(0.0, 1.0) * wy;
        }
        self.col_inv
            .process_with_scratch(&mut self.spectrum, &mut self.scratch);
        transpose(&self.spectrum, &mut self.transposed, ny, nx);
        self.row_inv
            .process_with_scratch(&mut self.transposed, &mut self.scratch);
        for (pair, s) in z.chunks_exact_mut(2).zip(&self.transposed) {
            pair[0] = s.re;
            pair[1] = s.im;
        }
    }
}

/// `out[i * rows + j] = a[j * cols + i]` for `a` of `rows` rows of length `cols`.
fn transpose(a: &[C64], out: &mut [C64], cols: usize, rows: usize) {
    for (j, row) in a.chunks_exact(cols).enumerate() {
        for (i, &v) in row.iter().enumerate() {
            out[i * rows + j] = v;
        }
    }
}
