//! A reciprocal from multiply–adds only, for the vector kernels.
//!
//! Divides and square roots share one unit per core that accepts a new 8-lane `f64`
//! operation only every 16–24 cycles (measured on this AVX-512 Xeon: about 1.9 cycles
//! per lane for a divide, 2.6 for a root), while the two FMA ports retire 16 lanes per
//! cycle. The semi-implicit kernel needs one root and one reciprocal per cell; with both
//! on the divide unit that unit is the bottleneck, with both replaced by multiply–adds
//! the FMA ports are (measured: both variants slower than the mix). [`recip`] moves the
//! reciprocal to the FMA ports and leaves the root on the divide unit, which balances
//! the two (measured: 3–4 % faster than two hardware operations). The same holds in
//! `f32`, with twice the lanes per instruction on both units.
//!
//! [`recip`] takes the integer seed of [`Real::recip_seed`] (`y0 = bits^-1(M - bits(x))`,
//! the exponent-negating bit trick, relative error `|x y0 - 1| <= 0.0506` in both
//! types), then [`Real::RECIP_NEWTON_STEPS`] Newton steps `y <- y + y (1 - x y)`, each
//! squaring the error: `0.0506 -> 2.6e-3 -> 6.5e-6 -> 4.2e-11 -> 1.8e-21`. Three steps
//! are far below the `f32` half-ulp `6.0e-8`, four below the `f64` half-ulp `1.1e-16`,
//! so the result is within one ulp of `1 / x` for every normal `x` whose seed is normal
//! (`|x|` below about `2^125` in `f32`, `2^1021` in `f64`; tested over the whole mantissa
//! range of binades far apart, every mantissa in `f32`). Edge cases: `recip(±0)` is NaN
//! (not `±inf`); a subnormal `x`, or one so large that `1 / x` is near the subnormal
//! range, gives an overflowing or inaccurate result (far outside what the kernels
//! meet); NaN propagates.
//!
//! `mul_add` compiles to one FMA instruction on the targets the kernels are built for
//! (AVX-512, AVX2+FMA, NEON); on a CPU without FMA it falls back to a slow library call,
//! but stays correct.

use crate::real::Real;

/// `1 / x` to about one ulp, without a divide (see the module docs). The sign of `x` is
/// carried through the seed.
#[inline(always)]
pub(crate) fn recip<T: Real>(x: T) -> T {
    let mut y = x.recip_seed();
    for _ in 0..T::RECIP_NEWTON_STEPS {
        y = y.mul_add((-x).mul_add(y, T::one()), y);
    }
    y
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place (`f64`).
    fn ulps(a: f64, b: f64) -> u64 {
        a.to_bits().abs_diff(b.to_bits())
    }

    /// Distance in units in the last place (`f32`).
    fn ulps32(a: f32, b: f32) -> u32 {
        a.to_bits().abs_diff(b.to_bits())
    }

    /// Mantissas `[1, 2)` on a fine grid, over binades far apart (the seed errors repeat
    /// with period one binade for `recip`, two for `sqrt`).
    fn samples() -> impl Iterator<Item = f64> {
        let m = 1 << 16;
        [-1000, -37, -2, -1, 0, 1, 2, 5, 300, 1000]
            .into_iter()
            .flat_map(move |e| (0..m).map(move |k| (1.0 + k as f64 / m as f64) * 2f64.powi(e)))
    }

    #[test]
    fn recip_is_within_one_ulp_of_the_quotient() {
        for x in samples() {
            assert!(ulps(recip(x), 1.0 / x) <= 1, "{x}");
            assert!(ulps(recip(-x), -1.0 / x) <= 1, "{x}");
        }
        assert!(recip(0.0_f64).is_nan());
        assert!(recip(f64::NAN).is_nan());
    }

    /// Every `f32` mantissa of binades far apart (up to the extremes of the normal range
    /// where the seed is still normal, `2^-125 <= x < 2^125`), both signs: within one ulp
    /// of the correctly rounded quotient, and the seed within its stated `0.0506`.
    #[test]
    fn recip_f32_is_within_one_ulp_over_whole_binades() {
        let mut worst_seed = 0.0_f64;
        for e in [-125, -3, -1, 0, 1, 60, 124] {
            let first = 2f32.powi(e).to_bits();
            for bits in first..first + (1 << 23) {
                let x = f32::from_bits(bits);
                assert!(ulps32(recip(x), 1.0 / x) <= 1, "{x}");
                assert!(ulps32(recip(-x), -1.0 / x) <= 1, "{x}");
                let seed = f64::from(x) * f64::from(x.recip_seed());
                worst_seed = worst_seed.max((seed - 1.0).abs());
            }
        }
        assert!(worst_seed <= 0.0506, "{worst_seed}");
        assert!(recip(0.0_f32).is_nan());
        assert!(recip(f32::NAN).is_nan());
    }
}
