//! The files of a sweep directory: the plan (`sweep.json`) and one record per finished
//! point (`points/beta<B>_gs<G>.json`), each written atomically.

use std::path::{Path, PathBuf};

use serde::{Deserialize, Serialize};

use super::{ParamRange, Point, SweepPlan};
use crate::error::{Error, Result};
use crate::study::{Config, RunSummary};

/// Name of the plan file in a sweep directory.
pub const PLAN_FILE: &str = "sweep.json";
/// Directory of the point records in a sweep directory.
pub const POINTS_DIR: &str = "points";

/// The crate version written into every file.
const VERSION: &str = env!("CARGO_PKG_VERSION");

/// A finished point as stored in `points/beta<B>_gs<G>.json`.
#[derive(Clone, Debug, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct PointRecord {
    /// Version of cardiomech that computed it.
    pub version: String,
    /// The complete configuration of the point (TOML, `beta` and `gs` set).
    pub config: String,
    /// What the run measured.
    pub summary: RunSummary,
}

impl PointRecord {
    /// The record of `summary`, computed with `config` by this version.
    pub fn new(config: &Config, summary: RunSummary) -> Self {
        Self {
            version: VERSION.into(),
            config: config.to_toml(),
            summary,
        }
    }
}

/// What a sweep directory holds for one point.
#[derive(Clone, Debug)]
pub enum PointState {
    /// No record.
    Missing,
    /// A record that cannot be read (truncated, not JSON, wrong point); the reason.
    Corrupt(String),
    /// A readable record computed with another configuration.
    Stale,
    /// A record computed with the point's configuration.
    Finished(Box<PointRecord>),
}

impl PointState {
    /// A short description (`finished`, `missing`, `computed with another
    /// configuration`, `corrupt record (...)`).
    pub fn describe(&self) -> String {
        match self {
            PointState::Missing => "missing".into(),
            PointState::Corrupt(why) => format!("corrupt record ({why})"),
            PointState::Stale => "computed with another configuration".into(),
            PointState::Finished(_) => "finished".into(),
        }
    }
}

/// Path of the record of `point` in the sweep directory `dir`.
pub fn point_path(dir: &Path, point: &Point) -> PathBuf {
    dir.join(POINTS_DIR).join(format!("{}.json", point.name()))
}

/// The state of `point` of `plan` in the sweep directory `dir`.
///
/// # Errors
/// [`Error::Io`] if the record exists but cannot be read.
pub fn point_state(dir: &Path, plan: &SweepPlan, point: &Point) -> Result<PointState> {
    let path = point_path(dir, point);
    let bytes = match std::fs::read(&path) {
        Ok(bytes) => bytes,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(PointState::Missing),
        Err(e) => return Err(Error::io(&path, e)),
    };
    Ok(classify_record(&bytes, &plan.point_config(point)?, point))
}

fn classify_record(bytes: &[u8], expected: &Config, point: &Point) -> PointState {
    let record: PointRecord = match serde_json::from_slice(bytes) {
        Ok(record) => record,
        Err(e) => return PointState::Corrupt(e.to_string()),
    };
    let config = match Config::from_toml_str(&record.config) {
        Ok(config) => config,
        Err(reason) => return PointState::Corrupt(format!("configuration: {reason}")),
    };
    if (record.summary.beta, record.summary.gs) != (point.beta, point.gs) {
        return PointState::Corrupt(format!(
            "holds beta = {}, Gs = {}",
            record.summary.beta, record.summary.gs
        ));
    }
    if config == *expected {
        PointState::Finished(Box::new(record))
    } else {
        PointState::Stale
    }
}

/// Writes the record of `point` atomically into `dir/points/`.
///
/// # Errors
/// I/O errors.
pub fn write_point(dir: &Path, point: &Point, record: &PointRecord) -> Result<()> {
    write_json(&point_path(dir, point), record)
}

/// `sweep.json`: the ranges and the base configuration of a sweep directory.
#[derive(Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
struct PlanFile {
    version: String,
    beta: ParamRange,
    gs: ParamRange,
    config: String,
}

/// Writes `plan` as `dir/sweep.json` (atomically).
///
/// # Errors
/// I/O errors.
pub fn write_plan(dir: &Path, plan: &SweepPlan) -> Result<()> {
    let file = PlanFile {
        version: VERSION.into(),
        beta: plan.beta,
        gs: plan.gs,
        config: plan.config.to_toml(),
    };
    write_json(&dir.join(PLAN_FILE), &file)
}

/// Reads the plan of the sweep directory `dir`.
///
/// # Errors
/// [`Error::Io`] if `dir/sweep.json` cannot be read (not a sweep directory);
/// [`Error::Format`] if it is malformed.
pub fn read_plan(dir: &Path) -> Result<SweepPlan> {
    let path = dir.join(PLAN_FILE);
    let bytes = std::fs::read(&path).map_err(|e| Error::io(&path, e))?;
    let file: PlanFile =
        serde_json::from_slice(&bytes).map_err(|e| Error::format(&path, e.to_string()))?;
    let config = Config::from_toml_str(&file.config)
        .map_err(|reason| Error::format(&path, format!("configuration: {reason}")))?;
    Ok(SweepPlan::new(config, file.beta, file.gs))
}

/// Pretty JSON with a final newline, written atomically.
pub(super) fn write_json<T: Serialize>(path: &Path, value: &T) -> Result<()> {
    let mut text =
        serde_json::to_vec_pretty(value).map_err(|e| Error::format(path, e.to_string()))?;
    text.push(b'\n');
    crate::io::write_atomic(path, &text)
}
