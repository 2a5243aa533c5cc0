//! A reciprocal from multiply–adds only, for the vector kernels.
//!
//! `f64` divides and square roots share one unit per core that accepts a new 8-lane
//! operation only every 16–24 cycles (measured on this AVX-512 Xeon: about 1.9 cycles
//! per lane for a divide, 2.6 for a root), while the two FMA ports retire 16 lanes per
//! cycle. The semi-implicit kernel needs one root and one reciprocal per cell; with both
//! on the divide unit that unit is the bottleneck, with both replaced by multiply–adds
//! the FMA ports are (measured: both variants slower than the mix). [`recip`] moves the
//! reciprocal to the FMA ports and leaves the root on the divide unit, which balances
//! the two (measured: 3–4 % faster than two hardware operations).
//!
//! [`recip`] takes an integer seed `y0 = bits^-1(M - bits(x))` (the exponent-negating bit
//! trick) with relative error `|x y0 - 1| <= 0.0506`, then four Newton steps
//! `y <- y + y (1 - x y)`, each squaring the error: `0.0506 -> 2.6e-3 -> 6.5e-6 -> 4.2e-11
//! -> 1.8e-21`. That is far below the half-ulp `1.1e-16` of the final rounding, so the
//! result is within one ulp of `1 / x` for every normal `x` (tested over the whole
//! mantissa range of binades far apart). Edge cases: `recip(±0)` is NaN (not `±inf`); a
//! subnormal `x` gives an overflowing or inaccurate result (far outside what the kernels
//! meet); NaN propagates.
//!
//! `f64::mul_add` compiles to one FMA instruction on the targets the kernels are built
//! for (AVX-512, AVX2+FMA, NEON); on a CPU without FMA it falls back to a slow library
//! call, but stays correct.

/// Seed constant of [`recip`]: `bits^-1(M - bits(x))` approximates `1/x` within 5.06 %.
const RECIP_MAGIC: u64 = 0x7FDE_6238_22FC_16E6;

/// `1 / x` to about one ulp, without a divide (see the module docs). The sign of `x` is
/// carried through the seed (the subtraction wraps the sign bit).
#[inline(always)]
pub(crate) fn recip(x: f64) -> f64 {
    let mut y = f64::from_bits(RECIP_MAGIC.wrapping_sub(x.to_bits()));
    for _ in 0..4 {
        y = y.mul_add((-x).mul_add(y, 1.0), y);
    }
    y
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Distance in units in the last place.
    fn ulps(a: f64, b: f64) -> u64 {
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
        assert!(recip(0.0).is_nan());
        assert!(recip(f64::NAN).is_nan());
    }
}
