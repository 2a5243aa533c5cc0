//! What a coupled case runs with besides its models ([`CaseSettings`]: its length, the
//! analysis, the outputs, the identity its checkpoints carry) and what it reports
//! ([`RunSummary`], `summary.json`).

use serde::{Deserialize, Serialize};

use crate::analysis::{AnalysisConfig, AnalysisSummary};
use crate::coupled::Timings;
use crate::error::{Error, Result};
use crate::grid::Grid;
use crate::ionic::Kernel;

use super::measurements::{ActivationSummary, TipsSummary};
use super::models::IonicChoice;
use super::{Config, Output};

/// What a coupled case records and writes besides its models: the length of the run,
/// the analysis, the outputs, the labels of its summary, and the text that identifies
/// it in its checkpoints.
#[derive(Clone, Debug, PartialEq)]
pub struct CaseSettings {
    /// Length of the coupled run after the initial condition (time units; rounded to
    /// whole mechanics intervals).
    pub t_end: f64,
    /// End the run early once the activity has stayed extinct this long
    /// (`f64::INFINITY`: never; see [`super::Coupling::stop_after_extinction`]).
    pub stop_after_extinction: f64,
    /// The correlation analysis of `Cmax(t)`.
    pub analysis: AnalysisConfig,
    /// Probes, picture options and the checkpoint interval.
    pub output: Output,
    /// Contraction ratio reported in the summary and the `Cmax` plot's title.
    pub beta: f64,
    /// SAC conductance reported likewise.
    pub gs: f64,
    /// Identifies the case's configuration in its checkpoints: a checkpoint is resumed
    /// only by a case with the same identity (and the same initial condition and ionic
    /// model name). For a case of your own models, put their parameters in it.
    pub identity: String,
    /// The Aliev–Panfilov kernel variant reported in the summary (`None` for other
    /// models).
    pub kernel: Option<Kernel>,
}

impl CaseSettings {
    /// The settings of the paper's case of `config`: `[coupling]` `t_end`,
    /// `stop_after_extinction`, `beta` and `gs`, `[analysis]`, `[output]`, the resolved
    /// configuration's TOML as identity ([`Config::resolved`]) and its resolved kernel.
    pub fn from_config(config: &Config) -> Self {
        let coupling = &config.coupling;
        Self {
            t_end: coupling.t_end,
            stop_after_extinction: coupling.stop_after_extinction,
            analysis: config.analysis,
            output: config.output.clone(),
            beta: config.beta(),
            gs: config.gs(),
            identity: config.resolved().to_toml(),
            kernel: matches!(config.ionic, IonicChoice::AlievPanfilov(_))
                .then(|| config.tissue.kernel.resolve()),
        }
    }

    /// Checks the settings for a run on the electrical `grid` with mechanics solves
    /// every `mechanics_dt`: `t_end` positive and at least one interval long (rounded),
    /// `stop_after_extinction >= 0`, the probes inside the grid.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the key.
    pub fn validate(&self, grid: &Grid, mechanics_dt: f64) -> Result<()> {
        crate::error::ensure_positive("t_end", self.t_end)?;
        if self.stop_after_extinction.is_nan() || self.stop_after_extinction < 0.0 {
            return Err(Error::InvalidParameter {
                name: "stop_after_extinction",
                value: self.stop_after_extinction,
                reason: "must be >= 0 (inf: never stop early)",
            });
        }
        if self.intervals(mechanics_dt) < 1 {
            return Err(Error::InvalidParameter {
                name: "t_end",
                value: self.t_end,
                reason: "shorter than half a mechanics interval ([coupling] mechanics_interval x [tissue] dt): the run would simulate nothing",
            });
        }
        let delay = self.output.tip_delay_intervals(mechanics_dt)?;
        crate::host::ensure_memory(
            "[output] tip_delay: the delayed potential maps",
            (delay as u64).saturating_mul(grid.len() as u64),
            8,
        )?;
        self.output.validate(grid)
    }

    /// Mechanics intervals of the run: `t_end / mechanics_dt`, rounded.
    pub fn intervals(&self, mechanics_dt: f64) -> u64 {
        (self.t_end / mechanics_dt).round() as u64
    }
}

/// What `run` reports (`summary.json`).
#[derive(Clone, Debug, Serialize, Deserialize)]
pub struct RunSummary {
    /// `beta`.
    pub beta: f64,
    /// `Gs`.
    pub gs: f64,
    /// The analysis (correlation definition, indicators, classification).
    #[serde(flatten)]
    pub analysis: AnalysisSummary,
    /// Largest `max |J - 1|` over the run.
    pub max_abs_j_minus_1: f64,
    /// Mean over the run of the spatial mean of `|J - 1|`.
    pub mean_abs_j_minus_1: f64,
    /// Mean Newton iterations per mechanics solve.
    pub newton_iterations_mean: f64,
    /// Mechanics intervals run.
    pub intervals: u64,
    /// Whether the run ended before `t_end` because the activity had stayed extinct
    /// for `[coupling] stop_after_extinction` (the `Cmax` series, the probes and the
    /// `|J - 1|` and Newton statistics then end there too).
    #[serde(default)]
    pub stopped_early: bool,
    /// Wall time per part (seconds).
    pub timings: Timings,
    /// Total wall time (seconds).
    pub seconds: f64,
    /// The Aliev–Panfilov kernel variant that ran (absent for other models).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub kernel: Option<Kernel>,
    /// The CPU the run (or its last part, after a resume) ran on (brand string).
    #[serde(default)]
    pub cpu: String,
    /// The configured length of the run (`[coupling] t_end`, time units).
    #[serde(default)]
    pub t_end: f64,
    /// Version of cardiomech that wrote the summary.
    #[serde(default)]
    pub version: String,
    /// The spiral tips (absent when `[output] tips = false`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub tips: Option<TipsSummary>,
    /// The activation and conduction velocity (absent when `[output] activation =
    /// false`).
    #[serde(default, skip_serializing_if = "Option::is_none")]
    pub activation: Option<ActivationSummary>,
}
