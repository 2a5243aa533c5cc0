//! Measurements of excitation waves from fields and probes (SPEC §4–§5: the rigid spiral's
//! period and wavelengths, spiral tips, activation times).
//!
//! All crossings are of the level `v = 0.5` by default (half the action-potential
//! amplitude of Aliev–Panfilov), upward, located by linear interpolation between samples:
//!
//! - [`UpstrokeDetector`]: upstroke times of a probe time series and the **period**, the
//!   mean interval between consecutive upstrokes;
//! - [`wavelengths`]: the mean distance between successive upward crossings along every
//!   row (**wavelength along X**) and every column (**along Y**), periodic;
//! - [`PhaseSingularities`]: spiral **tips** as phase singularities of the `(v, w)` map;
//!
//! The activation times of every beat are in [`crate::measure::activation`].

use crate::error::{ensure_finite, Error, Result};
use crate::grid::Grid;

/// The default crossing level, `v = 0.5`.
pub const DEFAULT_LEVEL: f64 = 0.5;

/// Where in `[0, 1]` between two samples `a < level <= b` the level is crossed, if it is
/// crossed upward.
#[inline]
pub(crate) fn upward_crossing(a: f64, b: f64, level: f64) -> Option<f64> {
    (a < level && b >= level).then(|| (level - a) / (b - a))
}

/// Upstroke times (upward crossings of `level`, linearly interpolated) of one probe,
/// fed sample by sample.
#[derive(Clone, Debug, PartialEq)]
pub struct UpstrokeDetector {
    level: f64,
    last: Option<(f64, f64)>,
    upstrokes: Vec<f64>,
}

impl UpstrokeDetector {
    /// A detector of upward crossings of `level` (dimensionless potential).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if `level` is not finite.
    pub fn try_new(level: f64) -> Result<Self> {
        ensure_finite("crossing level", level)?;
        Ok(Self {
            level,
            last: None,
            upstrokes: Vec::new(),
        })
    }

    /// All upstrokes of the series `(times[k], values[k])`.
    ///
    /// # Errors
    /// [`Error::ShapeMismatch`] if the lengths differ; as [`UpstrokeDetector::push`].
    pub fn from_series(level: f64, times: &[f64], values: &[f64]) -> Result<Self> {
        if times.len() != values.len() {
            return Err(Error::ShapeMismatch {
                what: "probe series",
                expected: format!("{} values (one per time)", times.len()),
                found: format!("{} values", values.len()),
            });
        }
        let mut detector = Self::try_new(level)?;
        for (&t, &v) in times.iter().zip(values) {
            detector.push(t, v)?;
        }
        Ok(detector)
    }

    /// Feeds the sample `v` at time `t`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if `t` or `v` is not finite or `t` does not increase.
    pub fn push(&mut self, t: f64, v: f64) -> Result<()> {
        ensure_finite("probe time", t)?;
        ensure_finite("probe value", v)?;
        if let Some((t0, v0)) = self.last {
            if t <= t0 {
                return Err(Error::InvalidParameter {
                    name: "probe time",
                    value: t,
                    reason: "must increase from sample to sample",
                });
            }
            if let Some(s) = upward_crossing(v0, v, self.level) {
                self.upstrokes.push(t0 + s * (t - t0));
            }
        }
        self.last = Some((t, v));
        Ok(())
    }

    /// The upstroke times so far.
    pub fn upstrokes(&self) -> &[f64] {
        &self.upstrokes
    }

    /// The mean interval between consecutive upstrokes, `(t_last - t_first) / (n - 1)`,
    /// or `None` with fewer than two upstrokes.
    pub fn period(&self) -> Option<f64> {
        match self.upstrokes.as_slice() {
            [first, .., last] => Some((last - first) / (self.upstrokes.len() - 1) as f64),
            _ => None,
        }
    }
}

/// Wavelengths of a potential map along X and Y.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Wavelengths {
    /// Mean distance between successive upward crossings along the rows (length units),
    /// `None` if no row has two crossings.
    pub x: Option<f64>,
    /// The same along the columns.
    pub y: Option<f64>,
    /// Rows that contributed (at least two crossings).
    pub rows: usize,
    /// Columns that contributed.
    pub columns: usize,
}

/// The wavelengths of the map `v` along X and Y: on every row (column) with at least two
/// upward crossings of `level` (in the direction of increasing X (Y)), the intervals
/// between successive crossings, taken periodically (the last crossing to the first plus
/// one period); the mean over all intervals of all such rows (columns). Periodic
/// intervals of a row add up to its period `nx h`, so the mean is the total length of the
/// contributing rows over their number of crossings (the crossing positions drop out).
/// A plane wave of wavelength `lambda` whose wave vector makes the angle `phi` with X
/// gives `lambda / |cos phi|` along X.
///
/// # Errors
/// [`Error::ShapeMismatch`] if `v` does not fit `grid`; [`Error::InvalidParameter`] if
/// `level` is not finite.
pub fn wavelengths(grid: &Grid, v: &[f64], level: f64) -> Result<Wavelengths> {
    grid.check_len("potential map", v)?;
    ensure_finite("crossing level", level)?;
    let (nx, ny) = (grid.nx(), grid.ny());
    let along = |lines: usize, len: usize, value: &dyn Fn(usize, usize) -> f64| {
        let (mut crossings, mut used) = (0usize, 0usize);
        for l in 0..lines {
            let c = (0..len)
                .filter(|&k| upward_crossing(value(l, k), value(l, (k + 1) % len), level).is_some())
                .count();
            if c >= 2 {
                crossings += c;
                used += 1;
            }
        }
        let mean = (used > 0).then(|| (used * len) as f64 * grid.h() / crossings as f64);
        (mean, used)
    };
    let (x, rows) = along(ny, nx, &|j, i| v[j * nx + i]);
    let (y, columns) = along(nx, ny, &|i, j| v[j * nx + i]);
    Ok(Wavelengths {
        x,
        y,
        rows,
        columns,
    })
}

/// A phase singularity (spiral tip) of the `(v, w)` map.
#[derive(Clone, Copy, Debug, PartialEq, serde::Serialize, serde::Deserialize)]
pub struct Tip {
    /// Position `[X, Y]`: the centre of the plaquette that carries the charge.
    pub position: [f64; 2],
    /// Position `[X, Y]` to sub-grid accuracy: the point of the plaquette where the
    /// bilinear interpolants of `v - v*` and `w - w*` both vanish, the singular point
    /// of the phase ([`singular_point`]; the plaquette centre if there is none inside).
    /// Inside the grid's period, like `position`.
    pub core: [f64; 2],
    /// Topological charge: `+1` when the phase increases counter-clockwise around the tip
    /// (X right, Y up), `-1` otherwise.
    pub charge: i32,
    /// Lower-left node `(i, j)` of the plaquette.
    pub plaquette: (usize, usize),
}

/// Phase-singularity detection on the `(v, w)` map (plan once, detect many times).
///
/// The phase of a node is `theta = atan2(w - w*, v - v*)` around the reference point
/// `(v*, w*)`, by default `(0.5, 0.5)`. The reference must lie inside the loop an action
/// potential draws in the `(v, w)` plane, so that `theta` turns once per beat: for
/// Aliev–Panfilov (`k = 8`, `a = 0.15`) the loop runs along `w ~ 0` on the upstroke, up
/// the right branch of the `v`-nullcline `w = k (v - a)(1 - v)` to its knee at
/// `(0.575, 1.45)`, back to `v ~ 0` and down; `(0.5, 0.5)` is inside it (a test integrates
/// an action potential and checks its winding number). The phase then increases in time,
/// counter-clockwise in the `(v, w)` plane.
///
/// The charge of a plaquette `(i, j)-(i+1, j)-(i+1, j+1)-(i, j+1)` is the sum of the
/// wrapped phase differences (in `(-pi, pi]`) along its edges, counter-clockwise, over
/// `2 pi`; plaquettes across the periodic seams are included. On a torus the charges sum
/// to zero, so spiral tips come in pairs. A plaquette whose four corners all have
/// `v > v*` (or all `v < v*`, or likewise for `w`) has its phases in an open half-plane
/// and so charge 0: the phases are computed only at the others.
#[derive(Clone, Debug)]
pub struct PhaseSingularities {
    grid: Grid,
    reference: [f64; 2],
    tips: Vec<Tip>,
}

impl PhaseSingularities {
    /// The default reference point `(v*, w*)`.
    pub const DEFAULT_REFERENCE: [f64; 2] = [0.5, 0.5];

    /// A detector for maps on `grid` with reference point `reference = [v*, w*]`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if the reference is not finite.
    pub fn try_new(grid: Grid, reference: [f64; 2]) -> Result<Self> {
        ensure_finite("phase reference v*", reference[0])?;
        ensure_finite("phase reference w*", reference[1])?;
        Ok(Self {
            grid,
            reference,
            tips: Vec::new(),
        })
    }

    /// The grid of the maps.
    pub fn grid(&self) -> &Grid {
        &self.grid
    }

    /// The reference point `[v*, w*]`.
    pub fn reference(&self) -> [f64; 2] {
        self.reference
    }

    /// The tips of the map `(v, w)`, in the order of their plaquettes (row-major).
    ///
    /// # Errors
    /// [`Error::ShapeMismatch`] if a map does not fit the grid; [`Error::NonFinite`] if a
    /// value is not finite.
    pub fn detect<'a>(&mut self, v: &'a [f64], w: &'a [f64]) -> Result<&[Tip]> {
        self.grid.check_len("potential map v", v)?;
        self.grid.check_len("recovery map w", w)?;
        crate::grid::check_finite("potential map v", v)?;
        crate::grid::check_finite("recovery map w", w)?;
        let [vr, wr] = self.reference;
        self.tips.clear();
        let g = self.grid;
        let nx = g.nx();
        let row = |f: &'a [f64], j: usize| &f[j * nx..(j + 1) * nx];
        let mut candidates = vec![false; nx];
        for j in 0..g.ny() {
            let jp = g.neighbours_y(j).1;
            let (v0, v1, w0, w1) = (row(v, j), row(v, jp), row(w, j), row(w, jp));
            mark_candidates(v0, v1, vr, w0, w1, wr, &mut candidates);
            for i in (0..nx).filter(|&i| candidates[i]) {
                let ip = g.neighbours_x(i).1;
                // corners counter-clockwise: (i, j), (i+1, j), (i+1, j+1), (i, j+1)
                let dv = [v0[i] - vr, v0[ip] - vr, v1[ip] - vr, v1[i] - vr];
                let dw = [w0[i] - wr, w0[ip] - wr, w1[ip] - wr, w1[i] - wr];
                let phase: [f64; 4] = std::array::from_fn(|k| dw[k].atan2(dv[k]));
                let winding: f64 = (0..4)
                    .map(|k| wrap_angle(phase[(k + 1) % 4] - phase[k]))
                    .sum();
                let charge = (winding / std::f64::consts::TAU).round() as i32;
                if charge != 0 {
                    let [x, y] = g.coords(i, j);
                    let [s, t] = singular_point(dv, dw).unwrap_or([0.5, 0.5]);
                    self.tips.push(Tip {
                        position: [x + 0.5 * g.h(), y + 0.5 * g.h()],
                        core: g.wrap_point([x + s * g.h(), y + t * g.h()]),
                        charge,
                        plaquette: (i, j),
                    });
                }
            }
        }
        Ok(&self.tips)
    }
}

/// Marks the plaquettes `(i, i + 1)` between the rows `a0` (lower) and `a1` (upper) of
/// `v` and of `w` (periodic along the row) whose corners are not all on one side of
/// the reference, for `v` and for `w`: the only ones that can carry a charge. A loop
/// without branches or bounds checks over the row (equal-length shifted slices), so
/// that it vectorises; compiled for the kernels' targets (AVX-512 mask compares).
#[cardiomech_simd::dispatch]
fn mark_candidates(
    v0: &[f64],
    v1: &[f64],
    vr: f64,
    w0: &[f64],
    w1: &[f64],
    wr: f64,
    out: &mut [bool],
) {
    let n = out.len();
    let straddles = |a: f64, b: f64, c: f64, d: f64, r: f64| {
        let above = (a > r) & (b > r) & (c > r) & (d > r);
        let below = (a < r) & (b < r) & (c < r) & (d < r);
        !(above | below)
    };
    fn pairs(f: &[f64], n: usize) -> (&[f64], &[f64]) {
        (&f[..n - 1], &f[1..n])
    }
    let ((v0a, v0b), (v1a, v1b)) = (pairs(v0, n), pairs(v1, n));
    let ((w0a, w0b), (w1a, w1b)) = (pairs(w0, n), pairs(w1, n));
    for (i, o) in out[..n - 1].iter_mut().enumerate() {
        *o = straddles(v0a[i], v0b[i], v1a[i], v1b[i], vr)
            & straddles(w0a[i], w0b[i], w1a[i], w1b[i], wr);
    }
    out[n - 1] = straddles(v0[n - 1], v0[0], v1[n - 1], v1[0], vr)
        & straddles(w0[n - 1], w0[0], w1[n - 1], w1[0], wr);
}

/// The point `[s, t]` of the unit square where the bilinear interpolants of `f` and `g`
/// both vanish, their corner values given counter-clockwise from `(0, 0)`:
/// `f(s, t) = a0 + a1 s + a2 t + a3 s t` (and `g` with `b`). Eliminating `s` leaves
/// `(b0 + b2 t)(a1 + a3 t) - (b1 + b3 t)(a0 + a2 t) = 0`, a quadratic in `t`; of its
/// roots in `[0, 1]` (with `s` in `[0, 1]` too) the one nearest the centre. `None` if
/// there is none.
pub fn singular_point(f: [f64; 4], g: [f64; 4]) -> Option<[f64; 2]> {
    // corners counter-clockwise: (0,0), (1,0), (1,1), (0,1)
    let coefficients = |c: [f64; 4]| [c[0], c[1] - c[0], c[3] - c[0], c[2] - c[1] - c[3] + c[0]];
    let [a0, a1, a2, a3] = coefficients(f);
    let [b0, b1, b2, b3] = coefficients(g);
    let q2 = b2 * a3 - b3 * a2;
    let q1 = b0 * a3 + b2 * a1 - b1 * a2 - b3 * a0;
    let q0 = b0 * a1 - b1 * a0;
    let solve_s = |t: f64| {
        // s from whichever of f, g has the larger coefficient of s
        let (df, dg) = (a1 + a3 * t, b1 + b3 * t);
        if df.abs() >= dg.abs() {
            -(a0 + a2 * t) / df
        } else {
            -(b0 + b2 * t) / dg
        }
    };
    const SLACK: f64 = 1e-9;
    let inside = |x: f64| (-SLACK..=1.0 + SLACK).contains(&x);
    quadratic_roots(q2, q1, q0)
        .into_iter()
        .flatten()
        .filter(|&t| inside(t))
        .map(|t| [solve_s(t), t])
        .filter(|&[s, _]| s.is_finite() && inside(s))
        .map(|[s, t]| [s.clamp(0.0, 1.0), t.clamp(0.0, 1.0)])
        .min_by(|p, q| {
            let d = |p: &[f64; 2]| (p[0] - 0.5).powi(2) + (p[1] - 0.5).powi(2);
            d(p).total_cmp(&d(q))
        })
}

/// The real roots of `q2 t^2 + q1 t + q0` (the linear root when `q2` is negligible),
/// by the cancellation-free formula.
fn quadratic_roots(q2: f64, q1: f64, q0: f64) -> [Option<f64>; 2] {
    let scale = q2.abs().max(q1.abs()).max(q0.abs());
    if scale == 0.0 {
        return [None, None];
    }
    if q2.abs() <= 1e-12 * scale {
        return [(q1 != 0.0).then(|| -q0 / q1), None];
    }
    let disc = q1 * q1 - 4.0 * q2 * q0;
    if disc < 0.0 {
        return [None, None];
    }
    let r = -0.5 * (q1 + q1.signum() * disc.sqrt());
    let first = r / q2;
    [Some(first), (r != 0.0).then(|| q0 / r)]
}

/// `a` wrapped to `(-pi, pi]`.
#[inline]
fn wrap_angle(a: f64) -> f64 {
    use std::f64::consts::{PI, TAU};
    let r = a - TAU * (a / TAU).round();
    if r <= -PI {
        r + TAU
    } else {
        r
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The vectorised marks against the definition, plaquette by plaquette: rows of
    /// every length from 2 to 40 (remainders of every lane width), with values above,
    /// below and exactly at the reference, the periodic last plaquette included.
    #[test]
    fn candidates_are_the_plaquettes_whose_corners_straddle_the_reference() {
        let (vr, wr) = (0.5, 0.25);
        let value = |k: usize, r: f64| [r - 0.3, r, r + 0.2, r + 0.01][(k * 7 + k / 3) % 4];
        for n in 2..=40 {
            let rows: Vec<Vec<f64>> = (0..4)
                .map(|f| {
                    (0..n)
                        .map(|i| value(i * 5 + f * 11 + n, if f < 2 { vr } else { wr }))
                        .collect()
                })
                .collect();
            let (v0, v1, w0, w1) = (&rows[0], &rows[1], &rows[2], &rows[3]);
            let mut marks = vec![false; n];
            mark_candidates(v0, v1, vr, w0, w1, wr, &mut marks);
            for i in 0..n {
                let ip = (i + 1) % n;
                let side = |f0: &[f64], f1: &[f64], r: f64| {
                    let c = [f0[i], f0[ip], f1[i], f1[ip]];
                    !(c.iter().all(|&x| x > r) || c.iter().all(|&x| x < r))
                };
                let expected = side(v0, v1, vr) && side(w0, w1, wr);
                assert_eq!(marks[i], expected, "length {n}, plaquette {i}");
            }
            let (some, not_all) = (marks.iter().any(|&m| m), marks.iter().any(|&m| !m));
            assert!((some && not_all) || n < 6, "length {n}: marks {marks:?}");
        }
    }
}
