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
//! (`ionic::division_free`, private: bit-trick seed and four Newton steps in `f64`, three
//! in `f32`, within one ulp), and the products and sums are fused multiply–adds: the
//! divide unit and the FMA ports are
//! then about equally loaded (both on the divide unit, or both on the FMA ports, measured
//! slower). Explicit Euler takes its one reciprocal, `1 / (mu2 + v)`, the same way.
//!
//! # The divide kernel
//!
//! Where the divide unit is fast, [`Kernel::Divide`] computes (29) with a hardware
//! divide and (30) multiplied through by `P = mu2 + v'` only, a second divide:
//!
//! ```text
//! v' = N / Q,   c = k v' (v' - a2 - 1),   A' = dt mu1,   B' = (1 + dt eps) P + dt mu1 c,
//! C' = (dt eps c - w) P,   w' = -2 C' / (B' + sqrt(B'^2 - 4 A' C')).
//! ```
//!
//! Two divides and one root, a third of the multiplies of the division-free form and a
//! shorter chain from the inputs to the root. The roots are again those of (30); the
//! results differ from the division-free kernel's in the last bits. The batch runs in
//! two passes over the row, `v'` for every cell and then the recovery from it: the
//! same operations as one pass (the same bits), but each pass's chain of dependent
//! operations (a divide; a root and a divide) is half as long, so the out-of-order
//! window holds twice as many cells of it (1.1–1.35x the one-pass row on AMD Zen 5,
//! `docs/electrics.md` §10; a third pass, splitting the root from the last divide, and
//! a division-free reciprocal for the last divide were both slower there). The second
//! pass also takes independent work of the caller into its loop
//! ([`IonicModel::step_bounded_interleaved`]: the tissue stepper's 5-point terms of its
//! next call), whose loads and multiply–adds fill ports the roots and divides leave
//! idle (`docs/electrics.md` §10). Forward
//! Euler takes its reciprocal with a divide. Which kernel runs is [`AlievPanfilov::kernel`], by
//! default the host CPU's ([`Kernel::Auto`], table in [`crate::ionic::kernel`]).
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
//! to zero with a branch-free select. The default threshold is per precision,
//! [`Real::DEFAULT_FLUSH_BELOW`]: `1e-150` in `f64`, `1e-18` in `f32`, chosen so that
//! the product of two stored values stays normal (`1e-300 > 2.2e-308`,
//! `1e-36 > 1.18e-38`), so no subnormal appears inside the kernel either. The change it
//! makes is far under the round-off of O(1) values; the tests show the fields of a
//! tissue run with and without the flush agree to that level.
//!
//! # Precision
//!
//! `AlievPanfilov<T>` evaluates its kernels in `T: Real` (`f64` by default, or `f32`):
//! the parameters are `f64` (validated once), the per-step constants are computed in
//! `f64` and rounded to `T` once per batch, and the cell arithmetic is in `T`. The
//! constructors ([`AlievPanfilov::try_new`], `Default`, deserialisation of a
//! configuration) give the `f64` model; [`AlievPanfilov::to_precision`] gives the same
//! parameters in another precision. In `f32` the kernel runs 16 cells per AVX-512
//! instruction instead of 8 and the root costs less, about twice the throughput; the
//! result agrees with the `f64` kernel to a few `f32` ulps per step (tested), and a
//! tissue run stays close to the `f64` run (see `docs/electrics.md`).

use serde::{Deserialize, Serialize};

use super::{division_free, BoundCheck, IonicModel, Kernel, Scheme};
use crate::error::{ensure_finite, ensure_non_negative, ensure_positive, Error, Result};
use crate::real::Real;

/// The Aliev–Panfilov model (parameters of SPEC §2 by default), evaluated in `T`
/// (`f64` by default; see the module docs).
///
/// Deserialization validates (missing fields take the paper's values), so a
/// `[model]` table of a TOML configuration is either a valid model or an error.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(
    try_from = "Parameters",
    into = "Parameters",
    bound(serialize = "", deserialize = "")
)]
pub struct AlievPanfilov<T: Real = f64> {
    /// The validated rate parameters (`f64`; their `flush_below` is not used).
    rates: Parameters,
    flush_below: T,
    /// The kernel variant (never [`Kernel::Auto`]; not part of the parameters' serde
    /// form, it is `[tissue] kernel`).
    kernel: Kernel,
}

/// Plain parameter record (the serde mirror of [`AlievPanfilov`]; the paper's values,
/// SPEC §2, by default); a missing `flush_below` takes the default of the precision.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
struct Parameters {
    k: f64,
    a1: f64,
    a2: f64,
    eps: f64,
    mu1: f64,
    mu2: f64,
    #[serde(skip_serializing_if = "Option::is_none")]
    flush_below: Option<f64>,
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
            flush_below: None,
        }
    }
}

impl Parameters {
    /// The rates checked (`flush_below` is checked per precision by
    /// [`flush_threshold`]).
    fn validated_rates(self) -> Result<Self> {
        ensure_positive("k", self.k)?;
        ensure_finite("a1", self.a1)?;
        if !(self.a1 > 0.0 && self.a1 < 1.0) {
            return Err(Error::InvalidParameter {
                name: "a1",
                value: self.a1,
                reason: "must lie in (0, 1)",
            });
        }
        ensure_non_negative("a2", self.a2)?;
        ensure_non_negative("eps", self.eps)?;
        ensure_non_negative("mu1", self.mu1)?;
        ensure_positive("mu2", self.mu2)?;
        Ok(self)
    }
}

impl<T: Real> TryFrom<Parameters> for AlievPanfilov<T> {
    type Error = Error;

    fn try_from(p: Parameters) -> Result<Self> {
        let flush_below = p
            .flush_below
            .map_or(Ok(T::DEFAULT_FLUSH_BELOW), flush_threshold)?;
        let rates = Parameters {
            flush_below: None,
            ..p.validated_rates()?
        };
        Ok(Self {
            rates,
            flush_below,
            kernel: Kernel::Auto.resolve(),
        })
    }
}

/// A flush threshold given in `f64`, checked for precision `T`: `0`, or a normal
/// number of `T` not above [`Real::MAX_FLUSH_BELOW`].
fn flush_threshold<T: Real>(x: f64) -> Result<T> {
    ensure_non_negative("flush_below", x)?;
    let normal = x >= T::min_positive_value().widen();
    if x > T::MAX_FLUSH_BELOW || (x > 0.0 && !normal) {
        return Err(Error::InvalidParameter {
            name: "flush_below",
            value: x,
            reason: "must be 0 or a normal number <= 1e-100 (f64), in [1.2e-38, 1e-15] (f32)",
        });
    }
    Ok(T::narrow(x))
}

impl<T: Real> From<AlievPanfilov<T>> for Parameters {
    fn from(m: AlievPanfilov<T>) -> Self {
        Self {
            flush_below: Some(m.flush_below.widen()),
            ..m.rates
        }
    }
}

impl Default for AlievPanfilov {
    /// The paper's parameters (SPEC §2), in `f64`, with the host CPU's kernel.
    fn default() -> Self {
        Self {
            rates: Parameters::default(),
            flush_below: f64::DEFAULT_FLUSH_BELOW,
            kernel: Kernel::Auto.resolve(),
        }
    }
}

impl AlievPanfilov {
    /// Default flush threshold of the `f64` model (see the module docs and
    /// [`Real::DEFAULT_FLUSH_BELOW`] for the other precisions).
    pub const DEFAULT_FLUSH_BELOW: f64 = <f64 as Real>::DEFAULT_FLUSH_BELOW;
    /// Largest accepted flush threshold of the `f64` model.
    pub const MAX_FLUSH_BELOW: f64 = <f64 as Real>::MAX_FLUSH_BELOW;

    /// A model in `f64` with the given parameters: excitability `k`, excitation
    /// threshold `a1`, recovery offset `a2`, recovery rates `eps`, `mu1`, `mu2` (all
    /// dimensionless; time in the model's units). Other precisions:
    /// [`AlievPanfilov::to_precision`].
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
            flush_below: None,
        })
    }
}

impl AlievPanfilov {
    /// The model as configured, run in precision `T`: these parameters, this flush
    /// threshold if it is valid in `T` (else `T`'s default), and the kernel variant
    /// `kernel` (resolved for the host if [`Kernel::Auto`]).
    pub fn configured_in<T: Real>(&self, kernel: Kernel) -> AlievPanfilov<T> {
        let in_t = self.to_precision::<T>().with_kernel(kernel);
        in_t.with_flush_below(self.flush_below()).unwrap_or(in_t)
    }
}

impl<T: Real> AlievPanfilov<T> {
    /// The same parameters evaluated in precision `U`, with `U`'s default flush
    /// threshold ([`Real::DEFAULT_FLUSH_BELOW`]; change it with
    /// [`AlievPanfilov::with_flush_below`]).
    pub fn to_precision<U: Real>(&self) -> AlievPanfilov<U> {
        AlievPanfilov {
            rates: self.rates,
            flush_below: U::DEFAULT_FLUSH_BELOW,
            kernel: self.kernel,
        }
    }

    /// The same model computed with kernel variant `kernel` ([`Kernel::Auto`]: the host
    /// CPU's, see [`crate::ionic::kernel`]).
    pub fn with_kernel(self, kernel: Kernel) -> Self {
        Self {
            kernel: kernel.resolve(),
            ..self
        }
    }

    /// The kernel variant the batched and single-cell steps use (never
    /// [`Kernel::Auto`]).
    pub fn kernel(&self) -> Kernel {
        self.kernel
    }

    /// The same model with another subnormal flush threshold (`0` disables flushing).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] unless `flush_below` is `0` or a normal number of `T`
    /// with `flush_below <= Real::MAX_FLUSH_BELOW` (`1e-100` in `f64`, `1e-15` in `f32`).
    pub fn with_flush_below(self, flush_below: f64) -> Result<Self> {
        Ok(Self {
            flush_below: flush_threshold(flush_below)?,
            ..self
        })
    }

    /// Excitability `k`.
    pub fn k(&self) -> f64 {
        self.rates.k
    }
    /// Excitation threshold `a1` (the paper's `alpha_1`).
    pub fn a1(&self) -> f64 {
        self.rates.a1
    }
    /// Recovery offset `a2` (the paper's `alpha_2`).
    pub fn a2(&self) -> f64 {
        self.rates.a2
    }
    /// Recovery rate `eps`.
    pub fn eps(&self) -> f64 {
        self.rates.eps
    }
    /// Recovery coefficient `mu1`.
    pub fn mu1(&self) -> f64 {
        self.rates.mu1
    }
    /// Recovery coefficient `mu2`.
    pub fn mu2(&self) -> f64 {
        self.rates.mu2
    }
    /// Subnormal flush threshold.
    pub fn flush_below(&self) -> T {
        self.flush_below
    }

    /// Largest `dt` (exclusive) for which the denominator of (29) is positive for every
    /// `v`: `4 / (k (1 - a1)^2)`.
    pub fn semi_implicit_dt_limit(&self) -> f64 {
        4.0 / (self.rates.k * (1.0 - self.rates.a1).powi(2))
    }

    /// Reaction `f_v(v, w) = -k v (v - a1)(v - 1) - v w` (eq. (9) without diffusion
    /// and SAC).
    #[inline]
    pub fn f_v(&self, v: T, w: T) -> T {
        let (k, a1) = (T::narrow(self.rates.k), T::narrow(self.rates.a1));
        -k * v * (v - a1) * (v - T::one()) - v * w
    }

    /// Recovery rate `dw/dt = -(eps + mu1 w / (mu2 + v)) (w + k v (v - a2 - 1))`
    /// (eq. (10), sign corrected per SPEC §7).
    #[inline]
    pub fn f_w(&self, v: T, w: T) -> T {
        let r = &self.rates;
        let c = T::narrow;
        -(c(r.eps) + c(r.mu1) * w / (c(r.mu2) + v)) * (w + c(r.k) * v * (v - c(r.a2) - T::one()))
    }

    /// One semi-implicit step (29)–(30) of a single cell: returns `(v', w')`.
    /// `source` is added to `dv/dt` (diffusion, stimulus, minus the SAC current).
    #[inline]
    pub fn semi_implicit_cell(&self, dt: T, v: T, w: T, source: T) -> (T, T) {
        let c = Coefficients::new(self, dt);
        match self.kernel {
            Kernel::Divide => c.semi_implicit_divide(v, w, source),
            _ => c.semi_implicit(v, w, source),
        }
    }

    /// One forward-Euler step of a single cell: returns `(v', w')`.
    #[inline]
    pub fn explicit_euler_cell(&self, dt: T, v: T, w: T, source: T) -> (T, T) {
        let c = Coefficients::new(self, dt);
        match self.kernel {
            Kernel::Divide => c.explicit_euler_with(v, w, source, |x| T::one() / x),
            _ => c.explicit_euler_with(v, w, source, division_free::recip),
        }
    }
}

/// Per-step constants of the kernels, computed once per batch in `f64` and rounded to
/// `T` once.
#[derive(Clone, Copy, Debug)]
struct Coefficients<T> {
    dt: T,
    k: T,
    dt_k: T,
    a1: T,
    one_plus_a2: T,
    eps: T,
    mu1: T,
    mu2: T,
    dt_mu1: T,
    four_dt_mu1: T,
    dt_eps: T,
    one_plus_dt_eps: T,
    flush_below: T,
}

impl<T: Real> Coefficients<T> {
    fn new(m: &AlievPanfilov<T>, dt: T) -> Self {
        let (p, c, h) = (&m.rates, T::narrow, dt.widen());
        Self {
            dt,
            k: c(p.k),
            dt_k: c(h * p.k),
            a1: c(p.a1),
            one_plus_a2: c(1.0 + p.a2),
            eps: c(p.eps),
            mu1: c(p.mu1),
            mu2: c(p.mu2),
            dt_mu1: c(h * p.mu1),
            four_dt_mu1: c(4.0 * h * p.mu1),
            dt_eps: c(h * p.eps),
            one_plus_dt_eps: c(1.0 + h * p.eps),
            flush_below: m.flush_below,
        }
    }

    /// Zero if `|x| < flush_below`, else `x` (compiles to a compare and a blend).
    #[inline(always)]
    fn flush(&self, x: T) -> T {
        if x.abs() < self.flush_below {
            T::zero()
        } else {
            x
        }
    }

    /// (29)–(30) with one square root and one division-free reciprocal (see the module
    /// docs), multiply–adds fused.
    #[inline(always)]
    fn semi_implicit(&self, v: T, w: T, source: T) -> (T, T) {
        let one = T::one();
        let num = self.dt.mul_add((-v).mul_add(w, source), v);
        let den = (self.dt_k * (v - self.a1)).mul_add(v - one, one);
        let den2 = den * den;
        let kk = self.k * num * (-self.one_plus_a2).mul_add(den, num);
        let p = self.mu2.mul_add(den, num);
        let qa4 = self.four_dt_mu1 * den2 * den;
        let qb = (self.one_plus_dt_eps * p).mul_add(den2, self.dt_mu1 * kk * den);
        let qc = self.dt_eps.mul_add(kk, -w * den2) * p;
        let x = qb + qb.mul_add(qb, -qa4 * qc).max(T::zero()).sqrt();
        let r = division_free::recip(den * x);
        let minus_two = -(one + one);
        (
            self.flush(num * x * r),
            self.flush(minus_two * qc * den * r),
        )
    }

    /// The divide kernel's (29)–(30): two divides and one root (see the module docs).
    #[inline(always)]
    fn semi_implicit_divide(&self, v: T, w: T, source: T) -> (T, T) {
        self.divide_recovery(self.divide_potential(v, w, source), w)
    }

    /// The divide kernel's (29), `v' = N / Q`, not flushed.
    #[inline(always)]
    fn divide_potential(&self, v: T, w: T, source: T) -> T {
        let one = T::one();
        let num = self.dt.mul_add((-v).mul_add(w, source), v);
        let den = (self.dt_k * (v - self.a1)).mul_add(v - one, one);
        num / den
    }

    /// The divide kernel's (30) from `v'` of [`Self::divide_potential`] and the old `w`:
    /// `(flush(v'), flush(w'))`.
    #[inline(always)]
    fn divide_recovery(&self, v_new: T, w: T) -> (T, T) {
        let one = T::one();
        let c = self.k * v_new * (v_new - self.one_plus_a2);
        let p = self.mu2 + v_new;
        let qb = self.one_plus_dt_eps.mul_add(p, self.dt_mu1 * c);
        let qc = self.dt_eps.mul_add(c, -w) * p;
        let x = qb + qb.mul_add(qb, -self.four_dt_mu1 * qc).max(T::zero()).sqrt();
        let minus_two = -(one + one);
        (self.flush(v_new), self.flush(minus_two * qc / x))
    }

    /// Forward Euler on both variables, old values on the right-hand side; the divide of
    /// the recovery rate is `recip` (the division-free reciprocal or a divide).
    #[inline(always)]
    fn explicit_euler_with(&self, v: T, w: T, source: T, recip: impl Fn(T) -> T) -> (T, T) {
        let fv = (-self.k * v * (v - self.a1)).mul_add(v - T::one(), -v * w);
        let rate = (self.mu1 * w).mul_add(recip(self.mu2 + v), self.eps);
        let fw = -rate * (self.k * v).mul_add(v - self.one_plus_a2, w);
        (
            self.flush(self.dt.mul_add(fv + source, v)),
            self.flush(self.dt.mul_add(fw, w)),
        )
    }
}

/// One cell update `(v, w, source) -> (v_new, w_new)` applied over a batch (`w`
/// updated in place); returns whether every new value
/// [`is_bounded`](super::is_bounded), checked as the largest [`Real::abs_bits`]
/// ([`BoundCheck`]: two integer operations per value where a float compare and a mask
/// reduction made the row 5–15 % slower on AMD Zen 5, `docs/electrics.md` §10).
/// Compiled for AVX-512, AVX2+FMA and NEON with runtime dispatch; `cell` is inlined
/// into each version and the loop autovectorised (8 lanes per AVX-512 instruction in
/// `f64`, 16 in `f32`).
#[cardiomech_simd::dispatch]
fn batch<T: Real, F: Fn(T, T, T) -> (T, T)>(
    cell: F,
    v: &[T],
    source: &[T],
    w: &mut [T],
    v_new: &mut [T],
) -> bool {
    let mut check = BoundCheck::new();
    for (((vn, wc), &vc), &s) in v_new.iter_mut().zip(w.iter_mut()).zip(v).zip(source) {
        (*vn, *wc) = cell(vc, *wc, s);
        check.add(*vn);
        check.add(*wc);
    }
    check.all_bounded()
}

/// [`batch`] of a cell update split in two: `first` writes an intermediate per cell into
/// `v_new` over the whole batch, then `second` turns it and the old state into the new
/// pair. Each pass's chain of dependent operations is shorter than the whole update's,
/// so the out-of-order window holds more cells of it at once.
///
/// The second pass also writes `work_out[i] = ` the `i`-th value of `work` beside its
/// own cell `i` ([`IonicModel::step_bounded_interleaved`]): independent loads and
/// multiply–adds that run while the cells' roots and divides wait on each other
/// (`docs/electrics.md` §10). `work_out` is not longer than `v_new`; `work` yields at
/// least `work_out.len()` values (both checked).
#[cardiomech_simd::dispatch]
#[allow(clippy::too_many_arguments)]
fn batch_two_pass<
    T: Real,
    A: Fn(T, T, T) -> T,
    B: Fn(T, T) -> (T, T),
    I: ExactSizeIterator<Item = T>,
>(
    first: A,
    second: B,
    v: &[T],
    source: &[T],
    w: &mut [T],
    v_new: &mut [T],
    work: I,
    work_out: &mut [T],
) -> bool {
    let beside = work_out.len();
    assert!(
        beside <= v_new.len().min(w.len()) && work.len() >= beside,
        "batch_two_pass: {} values of work for {beside} cells beside {} cells",
        work.len(),
        v_new.len().min(w.len())
    );
    for (((vn, &wc), &vc), &s) in v_new.iter_mut().zip(w.iter()).zip(v).zip(source) {
        *vn = first(vc, wc, s);
    }
    let mut check = BoundCheck::new();
    let (v_beside, v_rest) = v_new.split_at_mut(beside);
    let (w_beside, w_rest) = w.split_at_mut(beside);
    let cells_beside = v_beside.iter_mut().zip(w_beside.iter_mut());
    for ((vn, wc), (o, x)) in cells_beside.zip(work_out.iter_mut().zip(work)) {
        (*vn, *wc) = second(*vn, *wc);
        check.add(*vn);
        check.add(*wc);
        *o = x;
    }
    for (vn, wc) in v_rest.iter_mut().zip(w_rest.iter_mut()) {
        (*vn, *wc) = second(*vn, *wc);
        check.add(*vn);
        check.add(*wc);
    }
    check.all_bounded()
}

impl<T: Real> IonicModel<T> for AlievPanfilov<T> {
    fn name(&self) -> &str {
        "aliev-panfilov"
    }

    fn state_names(&self) -> &[&'static str] {
        &["w"]
    }

    fn resting_state(&self) -> (T, Vec<T>) {
        (T::zero(), vec![T::zero()])
    }

    fn rates(&self, v: T, states: &[T], dstates: &mut [T]) -> T {
        let w = states[0];
        dstates[0] = self.f_w(v, w);
        self.f_v(v, w)
    }

    /// The semi-implicit scheme and forward Euler; not Rush–Larsen (the recovery
    /// equation is not linear in `w`: no gates).
    fn supports(&self, scheme: Scheme) -> bool {
        scheme != Scheme::RushLarsen
    }

    /// Besides the default checks, the semi-implicit scheme needs
    /// `dt < 4 / (k (1 - a1)^2)` (positive denominator of (29)).
    fn check_step(&self, scheme: Scheme, dt: f64) -> Result<()> {
        if !IonicModel::<T>::supports(self, scheme) {
            return Err(Error::UnsupportedScheme {
                model: "aliev-panfilov".into(),
                scheme: scheme.to_string(),
            });
        }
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
        dt: T,
        v: &[T],
        source: &[T],
        states: &mut [T],
        v_new: &mut [T],
    ) {
        self.step_bounded(scheme, dt, v, source, states, v_new);
    }

    /// The kernel checks the bound in registers as it goes.
    fn step_bounded(
        &self,
        scheme: Scheme,
        dt: T,
        v: &[T],
        source: &[T],
        states: &mut [T],
        v_new: &mut [T],
    ) -> bool {
        let c = Coefficients::new(self, dt);
        let divide = |x: T| T::one() / x;
        let (v, s, w, out) = (v, source, states, v_new);
        match (scheme, self.kernel) {
            (Scheme::SemiImplicit, Kernel::Divide) => {
                let no_work = std::iter::empty();
                self.step_bounded_interleaved(scheme, dt, v, s, w, out, no_work, &mut [])
            }
            (Scheme::SemiImplicit, _) => batch(|v, w, s| c.semi_implicit(v, w, s), v, s, w, out),
            // Rush–Larsen is refused by `supports`/`check_step`; without gates it would
            // be forward Euler, which is what a caller breaking the contract gets
            (Scheme::ExplicitEuler | Scheme::RushLarsen, Kernel::Divide) => batch(
                |v, w, s| c.explicit_euler_with(v, w, s, divide),
                v,
                s,
                w,
                out,
            ),
            (Scheme::ExplicitEuler | Scheme::RushLarsen, _) => batch(
                |v, w, s| c.explicit_euler_with(v, w, s, division_free::recip),
                v,
                s,
                w,
                out,
            ),
        }
    }

    /// The `divide` kernel of the semi-implicit scheme pulls `work` into its second
    /// pass (its roots and divides leave the load and multiply–add ports idle; its
    /// [`IonicModel::step_bounded`] is this without work); the other kernels, and a
    /// `work_out` longer than the batch, step and then write it.
    fn step_bounded_interleaved<I: ExactSizeIterator<Item = T>>(
        &self,
        scheme: Scheme,
        dt: T,
        v: &[T],
        source: &[T],
        states: &mut [T],
        v_new: &mut [T],
        work: I,
        work_out: &mut [T],
    ) -> bool {
        let fits = work_out.len() <= v_new.len().min(states.len());
        if !(fits && scheme == Scheme::SemiImplicit && self.kernel == Kernel::Divide) {
            return super::step_then_drain(
                self, scheme, dt, v, source, states, v_new, work, work_out,
            );
        }
        let c = Coefficients::new(self, dt);
        batch_two_pass(
            |v, w, s| c.divide_potential(v, w, s),
            |v_new, w| c.divide_recovery(v_new, w),
            v,
            source,
            states,
            v_new,
            work,
            work_out,
        )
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

    /// Both kernels, whichever the host CPU would pick.
    const KERNELS: [Kernel; 2] = [Kernel::DivisionFree, Kernel::Divide];

    #[test]
    fn every_kernel_matches_paper_form() {
        for kernel in KERNELS {
            let m = AlievPanfilov::default().with_kernel(kernel);
            assert_eq!(m.kernel(), kernel);
            for &v in &[-0.01, 0.0, 1e-3, 0.1, 0.15, 0.5, 0.9, 1.0, 1.1] {
                for &w in &[0.0, 1e-4, 0.3, 1.0, 2.5] {
                    for &s in &[-0.5, 0.0, 0.7] {
                        let (v1, w1) = m.semi_implicit_cell(0.02, v, w, s);
                        let (v2, w2) = paper_form(&m, 0.02, v, w, s);
                        let at = format!("{kernel}: {v} {w} {s}");
                        assert!((v1 - v2).abs() <= 4e-16 * v2.abs().max(1e-3), "{at}");
                        assert!((w1 - w2).abs() <= 1e-15 * w2.abs().max(1e-3), "{at}");
                    }
                }
            }
        }
    }

    /// Forward Euler of every kernel against the rates written out, and the batch
    /// against the single cell, bit for bit.
    #[test]
    fn every_kernel_matches_explicit_euler_and_batches_as_single_cells() {
        let n = 37;
        let v: Vec<f64> = (0..n).map(|i| (i as f64 * 0.07) % 1.1 - 0.02).collect();
        let source: Vec<f64> = (0..n).map(|i| 0.01 * (i % 5) as f64 - 0.02).collect();
        let w0: Vec<f64> = (0..n).map(|i| (i as f64 * 0.13) % 2.0).collect();
        for kernel in KERNELS {
            let m = AlievPanfilov::default().with_kernel(kernel);
            for scheme in [Scheme::SemiImplicit, Scheme::ExplicitEuler] {
                let (mut w, mut v_new) = (w0.clone(), vec![0.0; n]);
                m.step(scheme, 0.02, &v, &source, &mut w, &mut v_new);
                for i in 0..n {
                    let (vc, wc) = match scheme {
                        Scheme::SemiImplicit => m.semi_implicit_cell(0.02, v[i], w0[i], source[i]),
                        Scheme::ExplicitEuler | Scheme::RushLarsen => {
                            m.explicit_euler_cell(0.02, v[i], w0[i], source[i])
                        }
                    };
                    assert_eq!(
                        (v_new[i].to_bits(), w[i].to_bits()),
                        (vc.to_bits(), wc.to_bits())
                    );
                }
            }
            for i in 0..n {
                let (vc, wc) = m.explicit_euler_cell(0.02, v[i], w0[i], source[i]);
                let ve = v[i] + 0.02 * (m.f_v(v[i], w0[i]) + source[i]);
                let we = w0[i] + 0.02 * m.f_w(v[i], w0[i]);
                assert!(
                    (vc - ve).abs() <= 1e-15 && (wc - we).abs() <= 1e-15,
                    "{kernel} {i}"
                );
            }
        }
    }

    #[test]
    fn kernels_differ_only_in_the_last_bits() {
        let (df, div) = KERNELS
            .map(|k| AlievPanfilov::default().with_kernel(k))
            .into();
        let (mut equal, mut total) = (0, 0);
        for i in 0..200 {
            let (v, w) = (i as f64 * 0.0055, (i * 7 % 200) as f64 * 0.01);
            let a = df.semi_implicit_cell(0.02, v, w, 0.01);
            let b = div.semi_implicit_cell(0.02, v, w, 0.01);
            assert!(a.0.to_bits().abs_diff(b.0.to_bits()) <= 4, "{v} {w}");
            assert!(
                (a.1 - b.1).abs() <= 4.0 * f64::EPSILON * a.1.abs().max(1e-3),
                "{v} {w}"
            );
            equal += usize::from(a == b);
            total += 1;
        }
        assert!(equal < total, "the two kernels are different arithmetic");
    }

    #[test]
    fn fused_bound_check_agrees_with_checking_the_outputs() {
        let m = AlievPanfilov::default();
        let n = 37; // a partial last vector in every lane width
        let v: Vec<f64> = (0..n).map(|i| (i as f64 * 0.07) % 1.1).collect();
        for (bad, value) in [
            (None, 0.0),
            (Some(0), 1e7),
            (Some(36), 1e7),
            (Some(17), f64::NAN),
        ] {
            let mut source = vec![0.1; n];
            if let Some(i) = bad {
                source[i] = value;
            }
            for (scheme, kernel) in [Scheme::SemiImplicit, Scheme::ExplicitEuler]
                .into_iter()
                .flat_map(|s| KERNELS.map(|k| (s, k)))
            {
                let m = m.with_kernel(kernel);
                let (mut w1, mut v1) = (vec![0.2; n], vec![0.0; n]);
                let (mut w2, mut v2) = (w1.clone(), v1.clone());
                let fused = m.step_bounded(scheme, 0.02, &v, &source, &mut w1, &mut v1);
                m.step(scheme, 0.02, &v, &source, &mut w2, &mut v2);
                let checked = crate::ionic::all_bounded(&v2) && crate::ionic::all_bounded(&w2);
                assert_eq!(fused, checked, "{scheme:?}, bad cell {bad:?}");
                assert_eq!(fused, bad.is_none(), "{scheme:?}, bad cell {bad:?}");
                // same outputs (NaN compared as bits)
                let bits = |x: &[f64]| x.iter().map(|y| y.to_bits()).collect::<Vec<_>>();
                assert_eq!((bits(&v1), bits(&w1)), (bits(&v2), bits(&w2)));
            }
        }
    }

    /// `step_bounded_interleaved` is `step_bounded` and a separate copy of the work, bit
    /// for bit, with the bound check: every kernel and scheme, work over none, some,
    /// all and more than all of the cells (the last through the plain path), a bad cell
    /// inside and outside the part stepped beside the work; `f64` and `f32`.
    #[test]
    fn interleaved_work_changes_no_bit_of_the_step_or_of_the_work() {
        fn check<T: Real>() {
            let n = 37; // a partial last vector in every lane width
            let v: Vec<T> = (0..n).map(|i| T::narrow((i as f64 * 0.07) % 1.1)).collect();
            let w0: Vec<T> = (0..n).map(|i| T::narrow((i as f64 * 0.13) % 2.0)).collect();
            let work: Vec<T> = (0..n + 3)
                .map(|i| T::narrow(i as f64 * 0.3 - 4.0))
                .collect();
            let bits = |x: &[T]| x.iter().map(|y| y.widen().to_bits()).collect::<Vec<_>>();
            for (scheme, kernel, bad, beside) in [Scheme::SemiImplicit, Scheme::ExplicitEuler]
                .into_iter()
                .flat_map(|s| KERNELS.map(|k| (s, k)))
                .flat_map(|(s, k)| [None, Some(3), Some(30)].map(|b| (s, k, b)))
                .flat_map(|(s, k, b)| [0, 9, n, n + 3].map(|m| (s, k, b, m)))
            {
                let m = AlievPanfilov::default()
                    .to_precision::<T>()
                    .with_kernel(kernel);
                let mut source = vec![T::narrow(0.05); n];
                if let Some(i) = bad {
                    source[i] = T::narrow(1e7);
                }
                let dt = T::narrow(0.02);
                let (mut w1, mut v1) = (w0.clone(), vec![T::zero(); n]);
                let (mut w2, mut v2) = (w0.clone(), vec![T::zero(); n]);
                let mut out = vec![T::nan(); beside];
                let stepped = m.step_bounded(scheme, dt, &v, &source, &mut w1, &mut v1);
                let work_values = work.iter().copied();
                let interleaved = m.step_bounded_interleaved(
                    scheme,
                    dt,
                    &v,
                    &source,
                    &mut w2,
                    &mut v2,
                    work_values,
                    &mut out,
                );
                let at = format!(
                    "{scheme:?} {kernel} {}: bad {bad:?}, {beside} beside",
                    T::NAME
                );
                assert_eq!(stepped, interleaved, "{at}");
                assert_eq!(stepped, bad.is_none(), "{at}");
                assert_eq!((bits(&v1), bits(&w1)), (bits(&v2), bits(&w2)), "{at}");
                assert_eq!(bits(&out), bits(&work[..beside]), "{at}");
            }
        }
        check::<f64>();
        check::<f32>();
    }

    /// A model without its own interleaving (the trait's default) steps and then writes
    /// the work.
    #[test]
    fn the_default_interleaving_steps_then_writes_the_work() {
        let m = crate::ionic::MitchellSchaeffer::default();
        let n = 21;
        let v: Vec<f64> = (0..n).map(|i| i as f64 * 0.05).collect();
        let source = vec![0.01; n];
        let (mut h1, mut v1) = (vec![0.7; n], vec![0.0; n]);
        let (mut h2, mut v2, mut out) = (h1.clone(), v1.clone(), vec![f64::NAN; 10]);
        let scheme = Scheme::ExplicitEuler;
        let stepped = m.step_bounded(scheme, 0.02, &v, &source, &mut h1, &mut v1);
        let work = (0..12).map(|i| i as f64);
        let interleaved =
            m.step_bounded_interleaved(scheme, 0.02, &v, &source, &mut h2, &mut v2, work, &mut out);
        assert!(stepped && interleaved);
        assert_eq!((v1, h1), (v2, h2));
        assert_eq!(out, (0..10).map(|i| i as f64).collect::<Vec<_>>());
    }

    #[test]
    #[should_panic(expected = "values of work")]
    fn interleaved_work_shorter_than_its_output_is_refused() {
        let m = AlievPanfilov::default().with_kernel(Kernel::Divide);
        let (v, source) = (vec![0.1; 8], vec![0.0; 8]);
        let (mut w, mut v_new, mut out) = (vec![0.0; 8], vec![0.0; 8], vec![0.0; 4]);
        let work = [1.0, 2.0].into_iter();
        m.step_bounded_interleaved(
            Scheme::SemiImplicit,
            0.02,
            &v,
            &source,
            &mut w,
            &mut v_new,
            work,
            &mut out,
        );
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
    fn f32_flush_threshold_keeps_products_normal() {
        let m = AlievPanfilov::default().to_precision::<f32>();
        assert_eq!(m.flush_below(), 1e-18);
        // a product of two values at the threshold is still a normal f32
        assert!((m.flush_below() * m.flush_below()).is_normal());
        assert_eq!(m.semi_implicit_cell(0.02, 1e-19, 1e-19, 0.0), (0.0, 0.0));
        let (v, _) = m.semi_implicit_cell(0.02, 1e-17, 0.0, 0.0);
        assert!(v > 0.0 && v.is_normal());
        assert!(
            m.with_flush_below(1e-150).is_err(),
            "below f32's normal range"
        );
        assert!(m.with_flush_below(1e-14).is_err(), "above f32's maximum");
        assert_eq!(m.with_flush_below(1e-16).unwrap().flush_below(), 1e-16);
        assert_eq!(m.with_flush_below(0.0).unwrap().flush_below(), 0.0);
        let back: AlievPanfilov = m.to_precision();
        assert_eq!(back, AlievPanfilov::default());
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
        assert!(matches!(
            m.check_step(Scheme::RushLarsen, 0.02),
            Err(Error::UnsupportedScheme { .. })
        ));
    }
}
