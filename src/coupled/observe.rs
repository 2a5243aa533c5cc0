//! What a coupled run reports after each mechanics interval: the sample its observers
//! see, the interval's report and the time spent per part.

use std::time::Duration;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::grid::Grid;
use crate::mechanics::NewtonReport;
use crate::transfer::Deformation;

use super::CoupledState;
#[cfg(doc)]
use super::CoupledStepper;

/// Wall time spent in each part of a coupled run.
///
/// Each field is the wall time of its part. [`CoupledStepper::run`] solves the
/// mechanics of an interval (restriction and solve) while the observers of the previous
/// one run, so there the four can add up to more than the run's wall time.
#[derive(Clone, Copy, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct Timings {
    /// Electrical steps.
    #[serde(with = "seconds")]
    pub electrics: Duration,
    /// Mechanics solves.
    #[serde(with = "seconds")]
    pub mechanics: Duration,
    /// Restriction, prolongation, conduction tensor and SAC refresh.
    #[serde(with = "seconds")]
    pub transfer: Duration,
    /// Observers (correlation analysis, probes, snapshots).
    #[serde(with = "seconds")]
    pub analysis: Duration,
}

impl std::ops::AddAssign for Timings {
    fn add_assign(&mut self, other: Self) {
        self.electrics += other.electrics;
        self.mechanics += other.mechanics;
        self.transfer += other.transfer;
        self.analysis += other.analysis;
    }
}

impl Timings {
    /// The four times in seconds: electrics, mechanics, transfer, analysis.
    pub fn to_seconds(&self) -> [f64; 4] {
        [self.electrics, self.mechanics, self.transfer, self.analysis].map(|d| d.as_secs_f64())
    }

    /// Timings from [`Timings::to_seconds`]' order.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] for a negative or non-finite time.
    pub fn from_seconds(seconds: [f64; 4]) -> Result<Self> {
        let [electrics, mechanics, transfer, analysis] = seconds.map(|s| {
            Duration::try_from_secs_f64(s).map_err(|_| Error::InvalidParameter {
                name: "time spent",
                value: s,
                reason: "must be finite and >= 0 seconds",
            })
        });
        Ok(Self {
            electrics: electrics?,
            mechanics: mechanics?,
            transfer: transfer?,
            analysis: analysis?,
        })
    }
}

/// A [`Duration`] as a number of seconds in serialised files.
mod seconds {
    use serde::Deserialize;
    use std::time::Duration;

    pub fn serialize<S: serde::Serializer>(d: &Duration, s: S) -> Result<S::Ok, S::Error> {
        s.serialize_f64(d.as_secs_f64())
    }

    pub fn deserialize<'de, D: serde::Deserializer<'de>>(d: D) -> Result<Duration, D::Error> {
        Duration::try_from_secs_f64(f64::deserialize(d)?).map_err(serde::de::Error::custom)
    }
}

/// What one mechanics interval did.
#[derive(Clone, Debug, PartialEq)]
pub struct IntervalReport {
    /// The mechanics solve at the start of the interval.
    pub newton: NewtonReport,
    /// `max |J - 1|` over the electrical nodes.
    pub max_abs_j_minus_1: f64,
    /// `mean |J - 1|` over the electrical nodes.
    pub mean_abs_j_minus_1: f64,
}

/// What an observer sees at the end of each mechanics interval.
#[derive(Clone, Copy, Debug)]
pub struct Sample<'a> {
    /// The state at the end of the interval.
    pub state: &'a CoupledState,
    /// The electrical grid.
    pub grid: &'a Grid,
    /// The mechanics grid.
    pub mechanics_grid: &'a Grid,
    /// The deformation used during the interval, at the electrical nodes.
    pub deformation: &'a Deformation,
    /// The interval's report.
    pub report: &'a IntervalReport,
    /// Wall time the stepper has spent so far (observers of this sample excluded).
    pub timings: &'a Timings,
}

/// Watches a coupled run without editing the stepper (argmin's observers).
pub trait Observer {
    /// Called once per mechanics interval, after its electrical steps.
    ///
    /// # Errors
    /// An error stops the run and is returned by [`CoupledStepper::run`].
    fn observe(&mut self, sample: &Sample<'_>) -> Result<()>;

    /// Whether the rest of the run is not needed, from what the observer has seen so
    /// far (e.g. the activity has died out). [`CoupledStepper::run`] asks before every
    /// interval and ends the run early if any observer says so. Default: never.
    fn wants_stop(&self) -> bool {
        false
    }
}
