//! Colour maps for scalar fields, colour ranges, and a categorical palette.
//!
//! [`Colormap::Viridis`] (perceptually uniform, lightness increasing with the value) is
//! the default for fields like `v`, `w`, `Cmax`; [`Colormap::RdBu`] (ColorBrewer's
//! diverging red–white–blue, blue negative, white zero, red positive) is for signed
//! fields (`u_X`, `J - 1`) together with [`ColorRange::Symmetric`]. Both are tables of
//! eleven stops, linearly interpolated in sRGB.

use crate::error::{Error, Result};

/// An sRGB colour, 8 bits per channel.
pub type Rgb = [u8; 3];

/// Viridis (matplotlib), sampled at 0, 0.1, ..., 1.
const VIRIDIS: [Rgb; 11] = [
    [0x44, 0x01, 0x54],
    [0x48, 0x24, 0x75],
    [0x41, 0x44, 0x87],
    [0x35, 0x5f, 0x8d],
    [0x2a, 0x78, 0x8e],
    [0x21, 0x91, 0x8c],
    [0x22, 0xa8, 0x84],
    [0x44, 0xbf, 0x70],
    [0x7a, 0xd1, 0x51],
    [0xbd, 0xdf, 0x26],
    [0xfd, 0xe7, 0x25],
];

/// ColorBrewer RdBu (11 classes), ordered from blue (low) to red (high).
const RDBU: [Rgb; 11] = [
    [0x05, 0x30, 0x61],
    [0x21, 0x66, 0xac],
    [0x43, 0x93, 0xc3],
    [0x92, 0xc5, 0xde],
    [0xd1, 0xe5, 0xf0],
    [0xf7, 0xf7, 0xf7],
    [0xfd, 0xdb, 0xc7],
    [0xf4, 0xa5, 0x82],
    [0xd6, 0x60, 0x4d],
    [0xb2, 0x18, 0x2b],
    [0x67, 0x00, 0x1f],
];

/// The colour-blind-safe palette of Okabe and Ito (2008), without black: blue, orange,
/// bluish green, vermillion, sky blue, reddish purple, yellow. Used for the lines of a
/// plot and for categories.
pub const PALETTE: [Rgb; 7] = [
    [0x00, 0x72, 0xb2],
    [0xe6, 0x9f, 0x00],
    [0x00, 0x9e, 0x73],
    [0xd5, 0x5e, 0x00],
    [0x56, 0xb4, 0xe9],
    [0xcc, 0x79, 0xa7],
    [0xf0, 0xe4, 0x42],
];

/// Colour of a cell with no data (a non-finite value).
pub const NO_DATA: Rgb = [0xd9, 0xd9, 0xd9];

/// A continuous colour map from `[0, 1]` to colours.
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq)]
pub enum Colormap {
    /// Perceptually uniform, dark blue → green → yellow (sequential data).
    #[default]
    Viridis,
    /// Diverging blue → white → red (signed data; white at the middle of the range).
    RdBu,
}

impl Colormap {
    /// The colour of the normalised value `t` (clamped to `[0, 1]`).
    pub fn rgb(self, t: f64) -> Rgb {
        let table = match self {
            Colormap::Viridis => &VIRIDIS,
            Colormap::RdBu => &RDBU,
        };
        let x = if t.is_nan() { 0.0 } else { t.clamp(0.0, 1.0) } * (table.len() - 1) as f64;
        let k = (x.floor() as usize).min(table.len() - 2);
        let f = x - k as f64;
        let (a, b) = (table[k], table[k + 1]);
        std::array::from_fn(|c| (a[c] as f64 + f * (b[c] as f64 - a[c] as f64)).round() as u8)
    }
}

/// How the ends of a colour scale are chosen.
#[derive(Clone, Copy, Debug, Default, PartialEq)]
pub enum ColorRange {
    /// The minimum and maximum of the finite values.
    #[default]
    Auto,
    /// `[-m, m]` with `m` the largest finite magnitude (zero in the middle).
    Symmetric,
    /// Given ends; values outside are drawn with the end colours.
    Fixed(f64, f64),
}

impl ColorRange {
    /// The ends `(lo, hi)`, `lo < hi`, for `values` (non-finite values are ignored).
    ///
    /// A constant field `c` gets `(c - d, c + d)` with `d = max(|c|, 1) / 2`; a field
    /// without finite values gets `(0, 1)`.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if fixed ends are not finite or not increasing.
    pub fn resolve(self, values: &[f64]) -> Result<(f64, f64)> {
        let finite = values.iter().copied().filter(|x| x.is_finite());
        let (lo, hi) = match self {
            ColorRange::Fixed(lo, hi) => {
                crate::error::ensure_finite("colour range low end", lo)?;
                crate::error::ensure_finite("colour range high end", hi)?;
                if lo >= hi {
                    return Err(Error::InvalidParameter {
                        name: "colour range high end",
                        value: hi,
                        reason: "must be above the low end",
                    });
                }
                return Ok((lo, hi));
            }
            ColorRange::Auto => finite.fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), x| {
                (lo.min(x), hi.max(x))
            }),
            ColorRange::Symmetric => {
                let m = finite.fold(f64::NEG_INFINITY, |m, x| m.max(x.abs()));
                (-m, m)
            }
        };
        Ok(if lo > hi {
            (0.0, 1.0)
        } else if lo == hi {
            let d = 0.5 * lo.abs().max(1.0);
            (lo - d, hi + d)
        } else {
            (lo, hi)
        })
    }
}

/// Relative luminance of an sRGB colour (WCAG 2 / ITU-R BT.709 primaries), in `[0, 1]`.
pub fn luminance(c: Rgb) -> f64 {
    let lin = |u: u8| {
        let s = u as f64 / 255.0;
        if s <= 0.04045 {
            s / 12.92
        } else {
            ((s + 0.055) / 1.055).powf(2.4)
        }
    };
    0.2126 * lin(c[0]) + 0.7152 * lin(c[1]) + 0.0722 * lin(c[2])
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn viridis_lightness_increases_monotonically() {
        // the stops strictly, the interpolated 8-bit colours up to one quantisation
        // step of the blue channel (blue decreases where red and green increase)
        assert!(VIRIDIS
            .windows(2)
            .all(|w| luminance(w[1]) > luminance(w[0])));
        let lum: Vec<f64> = (0..=255)
            .map(|k| luminance(Colormap::Viridis.rgb(k as f64 / 255.0)))
            .collect();
        let blue_step = 0.0722 * 2.4 / 255.0 / 1.055;
        assert!(lum.windows(2).all(|w| w[1] >= w[0] - blue_step), "{lum:?}");
        assert_eq!(Colormap::Viridis.rgb(0.0), VIRIDIS[0]);
        assert_eq!(Colormap::Viridis.rgb(1.0), VIRIDIS[10]);
        assert_eq!(Colormap::Viridis.rgb(7.0), VIRIDIS[10]);
        assert_eq!(Colormap::Viridis.rgb(f64::NAN), VIRIDIS[0]);
    }

    #[test]
    fn rdbu_is_lightest_at_zero_and_blue_below_red_above() {
        let lum = |t: f64| luminance(Colormap::RdBu.rgb(t));
        for k in 0..50 {
            let t = k as f64 / 100.0;
            assert!(
                lum(t) < lum(t + 0.01) && lum(1.0 - t) < lum(0.99 - t),
                "{t}"
            );
        }
        let [r, _, b] = Colormap::RdBu.rgb(0.1);
        assert!(b > r);
        let [r, _, b] = Colormap::RdBu.rgb(0.9);
        assert!(r > b);
    }

    #[test]
    fn ranges() {
        let v = [0.5, -2.0, f64::NAN, 1.0];
        assert_eq!(ColorRange::Auto.resolve(&v).unwrap(), (-2.0, 1.0));
        assert_eq!(ColorRange::Symmetric.resolve(&v).unwrap(), (-2.0, 2.0));
        assert_eq!(ColorRange::Auto.resolve(&[3.0; 4]).unwrap(), (1.5, 4.5));
        assert_eq!(
            ColorRange::Symmetric.resolve(&[0.0; 4]).unwrap(),
            (-0.5, 0.5)
        );
        assert_eq!(ColorRange::Auto.resolve(&[f64::NAN]).unwrap(), (0.0, 1.0));
        assert_eq!(ColorRange::Fixed(0.0, 2.0).resolve(&v).unwrap(), (0.0, 2.0));
        assert!(ColorRange::Fixed(1.0, 1.0).resolve(&v).is_err());
        assert!(ColorRange::Fixed(f64::NAN, 1.0).resolve(&v).is_err());
    }
}
