//! The Aliev–Panfilov model with the paper's semi-implicit step and forward Euler.
//!
//! Reaction (SPEC §1, paper eqs. (9)–(10) with the recovery sign of SPEC §7 restored),
//! dimensionless potential `v` (rest 0, peak about 1) and recovery variable `w`:
//!
//! ```text
//! dv/dt = -k v (v - a1)(v - 1) - v w + source
//! dw/dt = -(eps + mu1 w / (mu2 + v)) (w + k v (v - a2 - 1))
//! ```
//!
//! # Semi-implicit step (paper eqs. (29)–(30), corrected)
//!
//! The cubic is implicit in its linear factor and `w` is implicit in its own equation:
//!
//! ```text
//! v' = (v + dt (source - v w)) / (1 + dt k (v - a1)(v - 1))                       (29)
//! w' = w - dt (eps + mu1 w' / (mu2 + v')) (w' + k v' (v' - a2 - 1))               (30)
//! ```
//!
//! (30) is the quadratic `A w'^2 + B w' + C = 0` with `m = mu1 / (mu2 + v')`,
//! `c = k v' (v' - a2 - 1)`, `A = dt m`, `B = 1 + dt (eps + m c)`, `C = dt eps c - w`.
//! For `w >= 0` and `0 < v' < 1 + a2` we have `c < 0`, hence `C < 0 < A`, and the
//! quadratic has exactly one positive root, taken in the cancellation-free form
//! `w' = -2 C / (B + sqrt(B^2 - 4 A C))` (no difference of nearly equal numbers).
//!
//! To spend one divide and one square root per cell instead of three divides and a
//! root, the kernel writes `v' = N / Q` (`N`, `Q` the numerator and denominator of (29))
//! and multiplies the quadratic through by `(mu2 + v') Q^2 = P Q` with `P = mu2 Q + N`:
//!
//! ```text
//! A'' = dt mu1 Q^3,   B'' = (1 + dt eps) P Q^2 + dt mu1 K Q,   C'' = (dt eps K - w Q^2) P,
//! K = k N (N - (1 + a2) Q)   (= c Q^2),     X = B'' + sqrt(B''^2 - 4 A'' C''),
//! r = 1 / (Q X),     v' = N X r,     w' = -2 C'' Q r.
//! ```
//!
//! The roots are those of (30); only the rounding differs (a few ulps). The root runs
//! on the divide unit, the reciprocal `r` is computed from multiply–adds only
//! (`ionic::division_free`, private: bit-trick seed and four Newton steps, within one ulp), and
//! the products and sums are fused multiply–adds: the divide unit and the FMA ports are
//! then about equally loaded (both on the divide unit, or both on the FMA ports, measured
//! slower). Explicit Euler takes its one reciprocal, `1 / (mu2 + v)`, the same way.
//!
//! # Outside the nominal range
//!
//! * `Q = 1 + dt k (v - a1)(v - 1) >= 1 - dt k (1 - a1)^2 / 4` for every `v`, so `Q > 0`
//!   for all `v` iff `dt < 4 / (k (1 - a1)^2)`; [`IonicModel::check_step`] enforces it.
//! * `v' > 1 + a2` or `v' < 0` (overshoot, undershoot ahead of a front) gives `c >= 0`;
//!   if also `w` is small, `C >= 0` and both roots are `<= 0`. The formula then returns
//!   the root that continues the positive one (the root that tends to the linear
//!   solution `-C / B` as `A -> 0`), a small negative `w'` consistent with the
//!   equation's own target `w = -k v (v - a2 - 1)`; `w` is not clamped.
//! * `w < 0` is handled by the same root. A negative discriminant (it needs
//!   `w < -B^2 / (4 A)`, about `-19` at the paper's `dt`) is clamped to zero.
//! * `v' <= -mu2` is the pole of the recovery rate; the model is undefined there and the
//!   tissue stepper's blow-up check reports the run long before.
//!
//! # Subnormal numbers
//!
//! Resting tissue ahead of a wave decays towards `v = 0` exponentially, and its values
//! pass through the subnormal range, where arithmetic is about a hundred times slower on
//! x86. Both kernels therefore flush every new `v` and `w` with `|x| < flush_below`
//! (default `1e-150`) to zero with a branch-free select. The threshold is chosen so
//! that the product of two stored values stays normal (`1e-300 > 2.2e-308`), so no
//! subnormal appears inside the kernel either. The change it makes is below `1e-150`
//! in absolute value, far under the round-off of O(1) values; the tests show the
//! fields of a tissue run with and without the flush agree to that level.
//!
//! # Why `f64` only
//!
//! The crate's fields, operators and mechanics are `f64`, the flush threshold above is
//! an `f64` argument, and the implementations this scheme is checked against (the
//! peers, the Dormand–Prince reference) are `f64`; the kernels are not generic over the
//! float type.

use multiversion::multiversion;
use serde::{Deserialize, Serialize};

use super::{division_free, IonicModel, Scheme};
use crate::error::{ensure_finite, ensure_non_negative, ensure_positive, Error, Result};

/// The Aliev–Panfilov model (parameters of SPEC §2 by default).
///
/// Deserialization validates (missing fields take the paper's values), so a
/// `[model]` table of a TOML configuration is either a valid model or an error.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(try_from = "Parameters", into = "Parameters")]
pub struct AlievPanfilov {
    p: Parameters,
}

/// Plain parameter record (the serde mirror of [`AlievPanfilov`]).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct Parameters {
    k: f64,
    a1: f64,
    a2: f64,
    eps: f64,
    mu1: f64,
    mu2: f64,
    flush_below: f64,
}

impl Default for Parameters {
    fn default() -> Self {
        Self {
            k: 8.0,
            a1: 0.15,
            a2: 0.15,
            eps: 0.002,
            mu1: 0.2,
            mu2: 0.3,
            flush_below: AlievPanfilov::DEFAULT_FLUSH_BELOW,
        }
    }
}

impl TryFrom<Parameters> for AlievPanfilov {
    type Error = Error;

    fn try_from(p: Parameters) -> Result<Self> {
        ensure_positive("k", p.k)?;
        ensure_finite("a1", p.a1)?;
        if !(p.a1 > 0.0 && p.a1 < 1.0) {
            return Err(Error::InvalidParameter {
                name: "a1",
                value: p.a1,
                reason: "must lie in (0, 1)",
            });
        }
        ensure_non_negative("a2", p.a2)?;
        ensure_non_negative("eps", p.eps)?;
        ensure_non_negative("mu1", p.mu1)?;
        ensure_positive("mu2", p.mu2)?;
        ensure_non_negative("flush_below", p.flush_below)?;
        if p.flush_below > Self::MAX_FLUSH_BELOW {
            return Err(Error::InvalidParameter {
                name: "flush_below",
                value: p.flush_below,
                reason: "must be <= 1e-100 (it only removes subnormal-prone values)",
            });
        }
        Ok(Self { p })
    }
}

impl From<AlievPanfilov> for Parameters {
    fn from(m: AlievPanfilov) -> Self {
        m.p
    }
}

impl Default for AlievPanfilov {
    /// The paper's parameters (SPEC §2).
    fn default() -> Self {
        Self {
            p: Parameters::default(),
        }
    }
}

impl AlievPanfilov {
    /// Default flush threshold for new `v`, `w` values (see the module docs).
    pub const DEFAULT_FLUSH_BELOW: f64 = 1e-150;
    /// Largest accepted flush threshold.
    pub const MAX_FLUSH_BELOW: f64 = 1e-100;

    /// A model with the given parameters: excitability `k`, excitation threshold `a1`,
    /// recovery offset `a2`, recovery rates `eps`, `mu1`, `mu2` (all dimensionless; time
    /// in the model's units).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] unless `k > 0`, `0 < a1 < 1`, `a2, eps, mu1 >= 0`,
    /// `mu2 > 0`, all finite.
    pub fn try_new(k: f64, a1: f64, a2: f64, eps: f64, mu1: f64, mu2: f64) -> Result<Self> {
        Self::try_from(Parameters {
            k,
            a1,
            a2,
            eps,
            mu1,
            mu2,
            flush_below: Self::DEFAULT_FLUSH_BELOW,
        })
    }

    /// The same model with another subnormal flush threshold (`0` disables flushing).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] unless `0 <= flush_below <= 1e-100`.
    pub fn with_flush_below(self, flush_below: f64) -> Result<Self> {
        Self::try_from(Parameters {
            flush_below,
            ..self.p
        })
    }

    /// Excitability `k`.
    pub fn k(&self) -> f64 {
        self.p.k
    }
    /// Excitation threshold `a1` (the paper's `alpha_1`).
    pub fn a1(&self) -> f64 {
        self.p.a1
    }
    /// Recovery offset `a2` (the paper's `alpha_2`).
    pub fn a2(&self) -> f64 {
        self.p.a2
    }
    /// Recovery rate `eps`.
    pub fn eps(&self) -> f64 {
        self.p.eps
    }
    /// Recovery coefficient `mu1`.
    pub fn mu1(&self) -> f64 {
        self.p.mu1
    }
    /// Recovery coefficient `mu2`.
    pub fn mu2(&self) -> f64 {
        self.p.mu2
    }
    /// Subnormal flush threshold.
    pub fn flush_below(&self) -> f64 {
        self.p.flush_below
    }

    /// Largest `dt` (exclusive) for which the denominator of (29) is positive for every
    /// `v`: `4 / (k (1 - a1)^2)`.
    pub fn semi_implicit_dt_limit(&self) -> f64 {
        4.0 / (self.p.k * (1.0 - self.p.a1).powi(2))
    }

    /// Reaction `f_v(v, w) = -k v (v - a1)(v - 1) - v w` (eq. (9) without diffusion
    /// and SAC).
    #[inline]
    pub fn f_v(&self, v: f64, w: f64) -> f64 {
        -self.p.k * v * (v - self.p.a1) * (v - 1.0) - v * w
    }

    /// Recovery rate `dw/dt = -(eps + mu1 w / (mu2 + v)) (w + k v (v - a2 - 1))`
    /// (eq. (10), sign corrected per SPEC §7).
    #[inline]
    pub fn f_w(&self, v: f64, w: f64) -> f64 {
        let p = &self.p;
        -(p.eps + p.mu1 * w / (p.mu2 + v)) * (w + p.k * v * (v - p.a2 - 1.0))
    }

    /// One semi-implicit step (29)–(30) of a single cell: returns `(v', w')`.
    /// `source` is added to `dv/dt` (diffusion, stimulus, minus the SAC current).
    #[inline]
    pub fn semi_implicit_cell(&self, dt: f64, v: f64, w: f64, source: f64) -> (f64, f64) {
        Coefficients::new(self, dt).semi_implicit(v, w, source)
    }

    /// One forward-Euler step of a single cell: returns `(v', w')`.
    #[inline]
    pub fn explicit_euler_cell(&self, dt: f64, v: f64, w: f64, source: f64) -> (f64, f64) {
        Coefficients::new(self, dt).explicit_euler(v, w, source)
    }
}

/// Per-step constants of the kernels, computed once per batch.
#[derive(Clone, Copy, Debug)]
struct Coefficients {
    dt: f64,
    k: f64,
    dt_k: f64,
    a1: f64,
    one_plus_a2: f64,
    eps: f64,
    mu1: f64,
    mu2: f64,
    dt_mu1: f64,
    four_dt_mu1: f64,
    dt_eps: f64,
    one_plus_dt_eps: f64,
    flush_below: f64,
}

impl Coefficients {
    fn new(m: &AlievPanfilov, dt: f64) -> Self {
        let p = &m.p;
        Self {
            dt,
            k: p.k,
            dt_k: dt * p.k,
            a1: p.a1,
            one_plus_a2: 1.0 + p.a2,
            eps: p.eps,
            mu1: p.mu1,
            mu2: p.mu2,
            dt_mu1: dt * p.mu1,
            four_dt_mu1: 4.0 * dt * p.mu1,
            dt_eps: dt * p.eps,
            one_plus_dt_eps: 1.0 + dt * p.eps,
            flush_below: p.flush_below,
        }
    }

    /// Zero if `|x| < flush_below`, else `x` (compiles to a compare and a blend).
    #[inline(always)]
    fn flush(&self, x: f64) -> f64 {
        if x.abs() < self.flush_below {
            0.0
        } else {
            x
        }
    }

    /// (29)–(30) with one square root and one division-free reciprocal (see the module
    /// docs), multiply–adds fused.
    #[inline(always)]
    fn semi_implicit(&self, v: f64, w: f64, source: f64) -> (f64, f64) {
        let num = self.dt.mul_add((-v).mul_add(w, source), v);
        let den = (self.dt_k * (v - self.a1)).mul_add(v - 1.0, 1.0);
        let den2 = den * den;
        let kk = self.k * num * (-self.one_plus_a2).mul_add(den, num);
        let p = self.mu2.mul_add(den, num);
        let qa4 = self.four_dt_mu1 * den2 * den;
        let qb = (self.one_plus_dt_eps * p).mul_add(den2, self.dt_mu1 * kk * den);
        let qc = self.dt_eps.mul_add(kk, -w * den2) * p;
        let x = qb + qb.mul_add(qb, -qa4 * qc).max(0.0).sqrt();
        let r = division_free::recip(den * x);
        (self.flush(num * x * r), self.flush(-2.0 * qc * den * r))
    }

    /// Forward Euler on both variables, old values on the right-hand side; the divide of
    /// the recovery rate is the division-free reciprocal.
    #[inline(always)]
    fn explicit_euler(&self, v: f64, w: f64, source: f64) -> (f64, f64) {
        let fv = (-self.k * v * (v - self.a1)).mul_add(v - 1.0, -v * w);
        let rate = (self.mu1 * w).mul_add(division_free::recip(self.mu2 + v), self.eps);
        let fw = -rate * (self.k * v).mul_add(v - self.one_plus_a2, w);
        (
            self.flush(self.dt.mul_add(fv + source, v)),
            self.flush(self.dt.mul_add(fw, w)),
        )
    }
}

/// One cell update `(v, w, source) -> (v_new, w_new)` applied over a batch (`w`
/// updated in place). Compiled for AVX-512, AVX2+FMA and NEON with runtime dispatch;
/// `cell` is inlined into each version and the loop autovectorised.
#[multiversion(targets(
    "x86_64+avx512f+avx512vl+avx512dq+avx512bw+avx2+fma",
    "x86_64+avx2+fma",
    "aarch64+neon"
))]
fn batch<F: Fn(f64, f64, f64) -> (f64, f64)>(
    cell: F,
    v: &[f64],
    source: &[f64],
    w: &mut [f64],
    v_new: &mut [f64],
) {
    for (((vn, wc), &vc), &s) in v_new.iter_mut().zip(w.iter_mut()).zip(v).zip(source) {
        (*vn, *wc) = cell(vc, *wc, s);
    }
}

impl IonicModel for AlievPanfilov {
    fn name(&self) -> &str {
        "aliev-panfilov"
    }

    fn state_names(&self) -> &[&'static str] {
        &["w"]
    }

    fn resting_state(&self) -> (f64, Vec<f64>) {
        (0.0, vec![0.0])
    }

    fn rates(&self, v: f64, states: &[f64], dstates: &mut [f64]) -> f64 {
        let w = states[0];
        dstates[0] = self.f_w(v, w);
        self.f_v(v, w)
    }

    fn supports(&self, _scheme: Scheme) -> bool {
        true
    }

    /// Besides the default checks, the semi-implicit scheme needs
    /// `dt < 4 / (k (1 - a1)^2)` (positive denominator of (29)).
    fn check_step(&self, scheme: Scheme, dt: f64) -> Result<()> {
        ensure_positive("dt", dt)?;
        if scheme == Scheme::SemiImplicit && dt >= self.semi_implicit_dt_limit() {
            return Err(Error::InvalidParameter {
                name: "dt",
                value: dt,
                reason: "semi-implicit Aliev-Panfilov needs dt < 4 / (k (1 - a1)^2)",
            });
        }
        Ok(())
    }

    fn step(
        &self,
        scheme: Scheme,
        dt: f64,
        v: &[f64],
        source: &[f64],
        states: &mut [f64],
        v_new: &mut [f64],
    ) {
        let c = Coefficients::new(self, dt);
        match scheme {
            Scheme::SemiImplicit => {
                batch(|v, w, s| c.semi_implicit(v, w, s), v, source, states, v_new)
            }
            Scheme::ExplicitEuler => batch(
                |v, w, s| c.explicit_euler(v, w, s),
                v,
                source,
                states,
                v_new,
            ),
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    /// The paper's scheme as printed (corrected signs), 3 divides + 1 root: the
    /// reference for the rearranged kernel.
    fn paper_form(m: &AlievPanfilov, dt: f64, v: f64, w: f64, s: f64) -> (f64, f64) {
        let vn = (v + dt * (s - v * w)) / (1.0 + dt * m.k() * (v - m.a1()) * (v - 1.0));
        let c = m.k() * vn * (vn - m.a2() - 1.0);
        let mm = m.mu1() / (m.mu2() + vn);
        let (a, b, cc) = (dt * mm, 1.0 + dt * (m.eps() + mm * c), dt * m.eps() * c - w);
        (vn, -2.0 * cc / (b + (b * b - 4.0 * a * cc).sqrt()))
    }

    #[test]
    fn rearranged_kernel_matches_paper_form() {
        let m = AlievPanfilov::default();
        for &v in &[-0.01, 0.0, 1e-3, 0.1, 0.15, 0.5, 0.9, 1.0, 1.1] {
            for &w in &[0.0, 1e-4, 0.3, 1.0, 2.5] {
                for &s in &[-0.5, 0.0, 0.7] {
                    let (v1, w1) = m.semi_implicit_cell(0.02, v, w, s);
                    let (v2, w2) = paper_form(&m, 0.02, v, w, s);
                    assert!((v1 - v2).abs() <= 4e-16 * v2.abs().max(1e-3), "{v} {w} {s}");
                    assert!((w1 - w2).abs() <= 1e-15 * w2.abs().max(1e-3), "{v} {w} {s}");
                }
            }
        }
    }

    #[test]
    fn flush_only_touches_tiny_values() {
        let m = AlievPanfilov::default();
        let (v, w) = m.semi_implicit_cell(0.02, 1e-151, 1e-151, 0.0);
        assert_eq!((v, w), (0.0, 0.0));
        let raw = m.with_flush_below(0.0).unwrap();
        let (v, _) = raw.semi_implicit_cell(0.02, 1e-151, 0.0, 0.0);
        assert!(v > 0.0 && v < 1e-151);
        let (v, _) = m.semi_implicit_cell(0.02, 1e-140, 0.0, 0.0);
        assert_eq!(v, raw.semi_implicit_cell(0.02, 1e-140, 0.0, 0.0).0);
    }

    #[test]
    fn validation_and_serde() {
        assert!(AlievPanfilov::try_new(0.0, 0.15, 0.15, 0.002, 0.2, 0.3).is_err());
        assert!(AlievPanfilov::try_new(8.0, 1.5, 0.15, 0.002, 0.2, 0.3).is_err());
        assert!(AlievPanfilov::try_new(8.0, 0.15, 0.15, 0.002, 0.2, f64::NAN).is_err());
        let m: AlievPanfilov = toml::from_str("k = 10.0").unwrap();
        assert_eq!((m.k(), m.a1(), m.mu2()), (10.0, 0.15, 0.3));
        assert!(toml::from_str::<AlievPanfilov>("mu2 = -1.0").is_err());
        assert!(toml::from_str::<AlievPanfilov>("kk = 1.0").is_err());
        let back: AlievPanfilov = toml::from_str(&toml::to_string(&m).unwrap()).unwrap();
        assert_eq!(back, m);
        assert!(m.check_step(Scheme::SemiImplicit, 0.7).is_err());
        assert!(m.check_step(Scheme::SemiImplicit, 0.02).is_ok());
        assert!(m.check_step(Scheme::ExplicitEuler, -1.0).is_err());
    }
}
