//! Parameter ranges `start:stop:step` and shards `K/N` as given on the command line.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result, Short};
use crate::io::Axis;

/// Most values a [`ParamRange`] may hold (a guard against a mistyped step).
pub const MAX_RANGE_LEN: usize = 10_000;

/// Most decimals a value of a range is rounded to.
const MAX_DECIMALS: u32 = 12;

/// Relative tolerance on `(stop - start) / step` being a whole number.
const WHOLE_STEPS_TOLERANCE: f64 = 1e-6;

/// An inclusive range of parameter values `start, start + step, ..., stop`.
///
/// Value `k` is `start + k step` rounded to the decimals of `start` and `step` (at most
/// 12), so `0.05:0.45:0.05` holds `0.15`, not `0.15000000000000002`, and values print
/// cleanly in file names and CSV. Parsed from `start:stop:step` or a single value `v`
/// (a one-value range). Serialised as that text.
///
/// ```
/// use cardiomech::sweep::ParamRange;
///
/// let beta: ParamRange = "0.05:0.45:0.05".parse()?;
/// assert_eq!(beta.len(), 9);
/// assert_eq!(beta.value(2), 0.15);
/// assert_eq!(beta.to_string(), "0.05:0.45:0.05");
/// assert_eq!("0.3".parse::<ParamRange>()?.values(), vec![0.3]);
/// # Ok::<(), cardiomech::Error>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(into = "String", try_from = "String")]
pub struct ParamRange {
    start: f64,
    step: f64,
    len: usize,
    decimals: u32,
}

impl ParamRange {
    /// The values `start, start + step, ..., stop`.
    ///
    /// # Errors
    /// [`Error::InvalidSpec`] if a bound is not finite, `step <= 0`, `stop < start`,
    /// `stop - start` is not a whole number of steps, the range would hold more than
    /// [`MAX_RANGE_LEN`] values, or two of its values round to the same 12 decimals.
    pub fn try_new(start: f64, stop: f64, step: f64) -> Result<Self> {
        let text = format!("{}:{}:{}", Short(start), Short(stop), Short(step));
        let bad = |reason: String| Error::InvalidSpec {
            what: "range",
            text: text.clone(),
            reason,
        };
        if !(start.is_finite() && stop.is_finite() && step.is_finite()) {
            return Err(bad("start, stop and step must be finite".into()));
        }
        if !(step > 0.0) {
            return Err(bad("the step must be > 0".into()));
        }
        if stop < start {
            return Err(bad("the stop must not be below the start".into()));
        }
        let steps = (stop - start) / step;
        let whole = steps.round();
        if (steps - whole).abs() > WHOLE_STEPS_TOLERANCE * whole.max(1.0) {
            return Err(bad("stop - start must be a whole number of steps".into()));
        }
        if whole >= MAX_RANGE_LEN as f64 {
            return Err(bad(format!(
                "{} values, at most {MAX_RANGE_LEN} are allowed",
                whole + 1.0
            )));
        }
        let range = Self {
            start,
            step,
            len: whole as usize + 1,
            decimals: decimals(start).max(decimals(step)),
        };
        // the values are rounded to at most 12 decimals: steps below that would give
        // points with the same value (and the same file name)
        if (1..range.len).any(|k| range.value(k) <= range.value(k - 1)) {
            return Err(bad(format!(
                "values closer than 1e-{MAX_DECIMALS} collide (a range keeps {MAX_DECIMALS} decimals)"
            )));
        }
        Ok(range)
    }

    /// The one-value range `value`.
    ///
    /// # Errors
    /// [`Error::InvalidSpec`] if `value` is not finite, or nonzero and below the 12
    /// decimals a range keeps.
    pub fn single(value: f64) -> Result<Self> {
        if !value.is_finite() {
            return Err(Error::InvalidSpec {
                what: "range",
                text: Short(value).to_string(),
                reason: "the value must be finite".into(),
            });
        }
        let decimals = decimals(value);
        if value != 0.0 && round_to(value, decimals) == 0.0 {
            return Err(Error::InvalidSpec {
                what: "range",
                text: Short(value).to_string(),
                reason: format!("a nonzero value below 1e-{MAX_DECIMALS} rounds to 0 (a range keeps {MAX_DECIMALS} decimals)"),
            });
        }
        Ok(Self {
            start: value,
            // a nominal spacing: the width of the value's cell in a map
            step: 10f64.powi(-(decimals as i32)),
            len: 1,
            decimals,
        })
    }

    /// Number of values.
    #[inline]
    pub fn len(&self) -> usize {
        self.len
    }

    /// Always `false`: a range holds at least one value.
    #[inline]
    pub fn is_empty(&self) -> bool {
        false
    }

    /// Value `k` (`k < len`), `start + k step` rounded to the range's decimals.
    pub fn value(&self, k: usize) -> f64 {
        round_to(self.start + k as f64 * self.step, self.decimals)
    }

    /// All values, increasing.
    pub fn values(&self) -> Vec<f64> {
        (0..self.len).map(|k| self.value(k)).collect()
    }

    /// The map axis of the range: its values, `step` apart (a single value gets a
    /// nominal cell width of one unit of its last decimal).
    pub fn axis(&self) -> Axis {
        Axis::try_new(self.start, self.step, self.len).expect("a valid range is a valid axis")
    }
}

impl fmt::Display for ParamRange {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        if self.len == 1 {
            write!(f, "{}", self.value(0))
        } else {
            let step = round_to(self.step, self.decimals);
            write!(f, "{}:{}:{}", self.value(0), self.value(self.len - 1), step)
        }
    }
}

impl FromStr for ParamRange {
    type Err = Error;

    /// Parses `start:stop:step` or a single value.
    fn from_str(text: &str) -> Result<Self> {
        let numbers = text
            .split(':')
            .map(|part| {
                part.trim().parse::<f64>().map_err(|_| Error::InvalidSpec {
                    what: "range",
                    text: text.into(),
                    reason: format!("`{part}` is not a number"),
                })
            })
            .collect::<Result<Vec<_>>>()?;
        match numbers[..] {
            [value] => Self::single(value),
            [start, stop, step] => Self::try_new(start, stop, step),
            _ => Err(Error::InvalidSpec {
                what: "range",
                text: text.into(),
                reason: "expected start:stop:step or a single value".into(),
            }),
        }
    }
}

impl From<ParamRange> for String {
    fn from(range: ParamRange) -> Self {
        range.to_string()
    }
}

impl TryFrom<String> for ParamRange {
    type Error = Error;

    fn try_from(text: String) -> Result<Self> {
        text.parse()
    }
}

/// The fewest decimals `d <= 12` with which `x` is exactly `round(x 10^d) / 10^d`
/// (12 if none).
fn decimals(x: f64) -> u32 {
    (0..MAX_DECIMALS)
        .find(|&d| round_to(x, d) == x)
        .unwrap_or(MAX_DECIMALS)
}

/// `x` rounded to `d` decimals (unchanged if `x 10^d` is beyond the integers an `f64`
/// holds exactly); `-0` becomes `0`.
fn round_to(x: f64, d: u32) -> f64 {
    const EXACT_INTEGERS: f64 = 9_007_199_254_740_992.0; // 2^53
    let scaled = x * 10f64.powi(d as i32);
    let r = if scaled.abs() < EXACT_INTEGERS {
        scaled.round() / 10f64.powi(d as i32)
    } else {
        x
    };
    if r == 0.0 {
        0.0
    } else {
        r
    }
}

/// One of `count` deterministic parts of a sweep: `K/N` on the command line.
///
/// Point `i` of the sorted point list belongs to shard `(i mod N) + 1`: the shards
/// interleave, so each gets a similar mix of cheap (vanishing) and full points.
///
/// ```
/// use cardiomech::sweep::Shard;
///
/// let shard: Shard = "2/3".parse()?;
/// let mine: Vec<usize> = (0..8).filter(|&i| shard.contains(i)).collect();
/// assert_eq!(mine, vec![1, 4, 7]);
/// # Ok::<(), cardiomech::Error>(())
/// ```
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub struct Shard {
    index: usize,
    count: usize,
}

impl Shard {
    /// The whole sweep, `1/1`.
    pub const ALL: Shard = Shard { index: 1, count: 1 };

    /// Shard `index` of `count` (1-based).
    ///
    /// # Errors
    /// [`Error::InvalidSpec`] unless `1 <= index <= count`.
    pub fn try_new(index: usize, count: usize) -> Result<Self> {
        if index == 0 || index > count {
            return Err(Error::InvalidSpec {
                what: "shard",
                text: format!("{index}/{count}"),
                reason: "expected K/N with 1 <= K <= N".into(),
            });
        }
        Ok(Self { index, count })
    }

    /// The 1-based index `K`.
    pub fn index(&self) -> usize {
        self.index
    }

    /// The number of shards `N`.
    pub fn count(&self) -> usize {
        self.count
    }

    /// Whether point `i` (0-based, in the sorted point list) is in this shard.
    pub fn contains(&self, i: usize) -> bool {
        i % self.count + 1 == self.index
    }
}

impl Default for Shard {
    fn default() -> Self {
        Self::ALL
    }
}

impl fmt::Display for Shard {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        write!(f, "{}/{}", self.index, self.count)
    }
}

impl FromStr for Shard {
    type Err = Error;

    /// Parses `K/N`.
    fn from_str(text: &str) -> Result<Self> {
        let bad = || Error::InvalidSpec {
            what: "shard",
            text: text.into(),
            reason: "expected K/N with whole numbers 1 <= K <= N".into(),
        };
        let (k, n) = text.split_once('/').ok_or_else(bad)?;
        let k = k.trim().parse().map_err(|_| bad())?;
        let n = n.trim().parse().map_err(|_| bad())?;
        Self::try_new(k, n).map_err(|_| bad())
    }
}
