//! The paper's correlation analysis (§5, SPEC §5): how much the potential map at time
//! `t` still looks like the initial one, and what that says about the spiral.
//!
//! - [`correlation`]: the normalised periodic cross-correlation `C(s, t)` and its maximum
//!   `Cmax(t)` (eqs. (32)–(33)) by real FFTs, the paper's definition or mean-removed;
//! - [`indicators`]: peaks of `Cmax(t)`, the four indicators of Fig. 7, vanishing and the
//!   stable / unstable / vanishing classification;
//! - [`CmaxTrace`]: records `Cmax`, its shift and the map amplitude frame by frame (what a
//!   simulation observer or the `analyze` command feeds), then computes the indicators
//!   and writes `cmax.csv`; [`analyze_stack`] records a whole stack of maps.
//!
//! ```
//! use cardiomech::analysis::{AnalysisConfig, Classification, CmaxTrace};
//! use cardiomech::Grid;
//! use std::f64::consts::PI;
//!
//! // A standing wave breathing with period 20: it matches the reference (up to a
//! // half-wavelength shift) every 10 time units.
//! let grid = Grid::try_new(16, 8, 1.0, [0.0, 0.0])?;
//! let map = |t: f64| grid.sample(|x, _| 0.2 + 0.8 * (2.0 * PI * x / 16.0).cos() * (2.0 * PI * t / 20.0).cos());
//! let mut trace = CmaxTrace::try_new(&grid, &map(0.0), &AnalysisConfig::default())?;
//! for k in 0..100 {
//!     trace.record(k as f64, &map(k as f64))?;
//! }
//! let indicators = trace.indicators()?;
//! assert_eq!(indicators.cycles, 9); // t = 10, 20, ..., 90
//! assert!((indicators.mean_period.unwrap() - 10.0).abs() < 1e-9);
//! assert_eq!(indicators.classification, Classification::Stable);
//! # Ok::<(), cardiomech::Error>(())
//! ```

pub mod correlation;
pub mod indicators;
mod reduce;
mod stack;

use std::path::Path;

use serde::{Deserialize, Serialize};

pub use correlation::{Correlation, CorrelationPeak, Correlator};
pub use indicators::{Classification, Indicators, Thresholds, UnstableKind};
pub use stack::analyze_stack;

use crate::error::{Error, Result};
use crate::grid::Grid;

/// Everything the analysis can be configured with (a `[analysis]` table in TOML).
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct AnalysisConfig {
    /// Correlation definition: `paper` (eq. (32), default) or `mean-removed`.
    pub correlation: Correlation,
    /// Peak, vanishing and classification thresholds.
    pub thresholds: Thresholds,
}

/// One recorded frame.
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
pub struct Sample {
    /// Time of the frame.
    pub t: f64,
    /// `Cmax` and its shift.
    pub peak: CorrelationPeak,
    /// Spatial amplitude `max v - min v` relative to the reference's.
    pub relative_amplitude: f64,
}

/// What `summary.json` holds about the analysis: the correlation definition used and
/// the indicators (flattened).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct AnalysisSummary {
    /// Which correlation definition `Cmax` was computed with.
    pub correlation: Correlation,
    /// Indicators and classification.
    #[serde(flatten)]
    pub indicators: Indicators,
}

/// A `Cmax(t)` recorder: correlates each frame with the reference and keeps the series.
#[derive(Debug)]
pub struct CmaxTrace {
    correlator: Correlator,
    thresholds: Thresholds,
    reference_amplitude: f64,
    samples: Vec<Sample>,
}

impl CmaxTrace {
    /// A recorder against `reference` (the map `v(., 0)` on `grid`). The reference itself
    /// is not recorded: pass it to [`CmaxTrace::record`] as well to have the `t = 0` row.
    ///
    /// # Errors
    /// As [`Correlator::try_new`]; [`Error::InvalidParameter`] if a threshold is invalid
    /// or the reference is uniform (zero amplitude).
    pub fn try_new(grid: &Grid, reference: &[f64], config: &AnalysisConfig) -> Result<Self> {
        config.thresholds.validate()?;
        let correlator = Correlator::try_new(grid, reference, config.correlation)?;
        let reference_amplitude = reduce::range(reference);
        if reference_amplitude <= 0.0 {
            return Err(Error::InvalidParameter {
                name: "reference map amplitude",
                value: reference_amplitude,
                reason: "must be > 0: a uniform reference has no pattern to follow",
            });
        }
        Ok(Self {
            correlator,
            thresholds: config.thresholds,
            reference_amplitude,
            samples: Vec::new(),
        })
    }

    /// Reserves room for `additional` more samples, so recording does not allocate.
    pub fn reserve(&mut self, additional: usize) {
        self.samples.reserve(additional);
    }

    /// Correlates `frame` (the map at time `t`) with the reference and records it.
    ///
    /// # Errors
    /// As [`Correlator::correlate`]; [`Error::InvalidParameter`] if `t` is not finite or
    /// not after the previous sample's time.
    pub fn record(&mut self, t: f64, frame: &[f64]) -> Result<CorrelationPeak> {
        let previous = self.samples.last().map_or(f64::NEG_INFINITY, |s| s.t);
        if !(t.is_finite() && t > previous) {
            return Err(Error::InvalidParameter {
                name: "sample time",
                value: t,
                reason: "must be finite and after the previous sample",
            });
        }
        let peak = self.correlator.correlate(frame)?;
        self.samples.push(Sample {
            t,
            peak,
            relative_amplitude: reduce::range(frame) / self.reference_amplitude,
        });
        Ok(peak)
    }

    /// The samples recorded so far.
    pub fn samples(&self) -> &[Sample] {
        &self.samples
    }

    /// How long the activity has been extinct at the last sample: the time from the
    /// first sample of the trailing run of samples whose relative amplitude is below
    /// [`Thresholds::vanish_amplitude`] to the last sample; `None` if the last sample
    /// is above it (or nothing is recorded). The first sample of that run is the
    /// `vanish_time` the indicators would report if the series ended now.
    pub fn extinct_for(&self) -> Option<f64> {
        let last = self.samples.last()?;
        let threshold = self.thresholds.vanish_amplitude;
        let first_dead = self
            .samples
            .iter()
            .rposition(|s| s.relative_amplitude >= threshold)
            .map_or(0, |alive| alive + 1);
        self.samples.get(first_dead).map(|s| last.t - s.t)
    }

    /// The correlator (for the definition in use and the grid).
    pub fn correlator(&self) -> &Correlator {
        &self.correlator
    }

    /// Indicators and classification of the recorded series.
    ///
    /// # Errors
    /// As [`Indicators::compute`] (cannot fail on a series recorded by this type).
    pub fn indicators(&self) -> Result<Indicators> {
        let column = |f: fn(&Sample) -> f64| self.samples.iter().map(f).collect::<Vec<_>>();
        Indicators::compute(
            &column(|s| s.t),
            &column(|s| s.peak.cmax),
            &column(|s| s.relative_amplitude),
            &self.thresholds,
        )
    }

    /// The summary (`correlation` + indicators) of the recorded series.
    ///
    /// # Errors
    /// As [`CmaxTrace::indicators`].
    pub fn summary(&self) -> Result<AnalysisSummary> {
        Ok(AnalysisSummary {
            correlation: self.correlator.definition(),
            indicators: self.indicators()?,
        })
    }

    /// Writes `cmax.csv`: header `t,cmax,shift_x,shift_y`, one row per sample; shifts in
    /// grid nodes (see [`correlation`] for the sign convention).
    ///
    /// # Errors
    /// [`Error::Io`] on write failure.
    pub fn write_csv(&self, path: impl AsRef<Path>) -> Result<()> {
        let path = path.as_ref();
        let mut out = String::from("t,cmax,shift_x,shift_y\n");
        for s in &self.samples {
            out.push_str(&format!(
                "{},{},{},{}\n",
                s.t, s.peak.cmax, s.peak.shift_x, s.peak.shift_y
            ));
        }
        crate::io::write_atomic(path, out.as_bytes())
    }

    /// Replaces the recorded series by `samples` recorded earlier against the same
    /// reference (e.g. read back from a restart checkpoint), without correlating again.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] if the times are not finite and increasing or a
    /// `Cmax` or amplitude is not finite (the series is then left unchanged).
    pub fn restore_samples(&mut self, samples: Vec<Sample>) -> Result<()> {
        let mut previous = f64::NEG_INFINITY;
        for s in &samples {
            if !(s.t.is_finite() && s.t > previous) {
                return Err(Error::InvalidParameter {
                    name: "restored sample time",
                    value: s.t,
                    reason: "must be finite and after the previous sample",
                });
            }
            for value in [s.peak.cmax, s.relative_amplitude] {
                crate::error::ensure_finite("restored sample", value)?;
            }
            previous = s.t;
        }
        self.samples = samples;
        Ok(())
    }
}
