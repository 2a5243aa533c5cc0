//! The configuration of a study: one TOML file for the pre-run, the coupled run, the
//! mechanics, the analysis and the outputs (`cardiomech config --print-default`).

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::analysis::AnalysisConfig;
use crate::conduction::Conductivity;
use crate::coupled::SacForm;
use crate::electrics::protocol::Prerun;
use crate::error::{Error, Result};
use crate::grid::Grid;
use crate::mechanics::MechanicsConfig;
use crate::real::Precision;

use super::CaseSettings;

/// The whole configuration of a study (TOML; `cardiomech config --print-default`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// The electrical tissue and the rigid pre-run that makes the initial condition.
    pub electrics: Prerun,
    /// The coupled run.
    pub coupling: Coupling,
    /// The mechanics.
    pub mechanics: MechanicsConfig,
    /// The correlation analysis.
    pub analysis: AnalysisConfig,
    /// What is written.
    pub output: Output,
}

/// Parameters of the coupled run (the `[coupling]` table).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Coupling {
    /// Contraction ratio `beta` of `gamma = -beta v` (paper: 0.05 ... 0.45).
    pub beta: f64,
    /// SAC conductance `Gs` (paper: 0 ... 0.5).
    pub gs: f64,
    /// SAC strain measure.
    pub sac: SacForm,
    /// Electrical steps per mechanics solve (paper: 50).
    pub mechanics_interval: usize,
    /// Length of the coupled run after the initial condition (paper: 600).
    pub t_end: f64,
    /// Conductivity in the deformed configuration (default: the paper's fixed
    /// `D = diag(2, 1)`; `kind = "fibre-aligned"` for `D` following the fibres).
    pub conductivity: Conductivity,
    /// Uniform fibre direction (paper: `[1, 0]`).
    pub fibre: [f64; 2],
    /// End the run early once the activity has stayed extinct (relative amplitude
    /// below `[analysis.thresholds] vanish_amplitude`) for this long (time units;
    /// default 50, about 1.5 rotation periods; `inf`: always run to `t_end`). The
    /// indicators do not change (see `docs/analysis.md`, "Ending a run early").
    pub stop_after_extinction: f64,
    /// Float type of the electrical fields during the coupled run (`"f64"` default, or
    /// `"f32"`: about twice as fast; the mechanics, transfer and analysis stay `f64`,
    /// see `docs/coupling.md`). Left out of a serialised configuration when `f64`.
    #[serde(skip_serializing_if = "Precision::is_f64")]
    pub precision: Precision,
}

impl Default for Coupling {
    fn default() -> Self {
        Self {
            beta: 0.15,
            gs: 0.15,
            sac: SacForm::Invariant,
            mechanics_interval: 50,
            t_end: 600.0,
            conductivity: Conductivity::default(),
            fibre: [1.0, 0.0],
            stop_after_extinction: 50.0,
            precision: Precision::F64,
        }
    }
}

/// Output options (the `[output]` table).
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Output {
    /// Probe positions `[X, Y]` (material coordinates; nearest node).
    pub probes: Vec<[f64; 2]>,
    /// Displacement amplification of the deformed-grid picture (paper: 5).
    pub amplify: f64,
    /// Write a restart checkpoint every this many mechanics intervals (0: never).
    pub checkpoint_every: u64,
}

impl Output {
    /// Every probe finite and inside the electrical domain `grid` (`[x0, x0 + nx h) x
    /// [y0, y0 + ny h)`): a probe outside is a typo, not a periodic image.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming `[output] probes`.
    pub fn validate(&self, grid: &Grid) -> Result<()> {
        let ([x0, y0], [lx, ly]) = (grid.origin(), grid.extent());
        for &[x, y] in &self.probes {
            for (value, low, length) in [(x, x0, lx), (y, y0, ly)] {
                if !(value >= low && value < low + length) {
                    return Err(Error::InvalidParameter {
                        name: "[output] probes",
                        value,
                        reason: "a probe coordinate must be finite and inside the electrical grid",
                    });
                }
            }
        }
        Ok(())
    }
}

impl Default for Output {
    fn default() -> Self {
        Self {
            probes: vec![[0.0, 0.0], [50.0, 50.0]],
            amplify: 5.0,
            checkpoint_every: 100,
        }
    }
}

impl Config {
    /// Reads a TOML configuration; missing keys take their defaults.
    ///
    /// # Errors
    /// [`Error::Io`] if unreadable, [`Error::Config`] for a malformed file or an unknown key.
    pub fn from_toml_file(path: impl AsRef<Path>) -> Result<Self> {
        let path = path.as_ref();
        let text = std::fs::read_to_string(path).map_err(|e| Error::io(path, e))?;
        let config: Config = toml::from_str(&text)
            .map_err(|e| Error::Config(format!("{}: {}", path.display(), e.message())))?;
        config
            .validate()
            .map_err(|e| Error::Config(format!("{}: {e}", path.display())))?;
        Ok(config)
    }

    /// Checks the values that the tables' own deserialisation cannot: `[coupling]`
    /// (`beta` finite, `t_end` positive and at least one mechanics interval long, ...)
    /// and the probes of `[output]` against the electrical grid. Done when a file is
    /// read, and again by [`super::run_init`], every coupled case and the sweep, after the
    /// command line has changed keys.
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming the key.
    pub fn validate(&self) -> Result<()> {
        crate::error::ensure_finite("beta", self.coupling.beta)?;
        CaseSettings::from_config(self).validate(&self.electrics.grid, self.mechanics_dt())
    }

    /// The time between two mechanics solves, `[coupling] mechanics_interval x
    /// [electrics] dt`.
    pub fn mechanics_dt(&self) -> f64 {
        self.electrics.dt * self.coupling.mechanics_interval as f64
    }

    /// The configuration as TOML text.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("the configuration serialises to TOML")
    }

    /// As [`Config::to_toml`], with every key written, also those a serialised
    /// configuration leaves out at their default (the two `precision` keys and
    /// `[electrics] kernel`), for `cardiomech config --print-default`. Parses back to
    /// the same configuration.
    pub fn to_toml_complete(&self) -> String {
        let implied = |header: &'static str, key: &str, value: &str, left_out: bool| {
            left_out.then(|| (header, format!("{header}{key} = \"{value}\"\n")))
        };
        let (electrics, coupling) = ("[electrics]\n", "[coupling]\n");
        let keys = [
            implied(
                electrics,
                "kernel",
                self.electrics.kernel.name(),
                self.electrics.kernel.is_auto(),
            ),
            implied(
                electrics,
                "precision",
                self.electrics.precision.name(),
                self.electrics.precision.is_f64(),
            ),
            implied(
                coupling,
                "precision",
                self.coupling.precision.name(),
                self.coupling.precision.is_f64(),
            ),
        ];
        keys.into_iter()
            .flatten()
            .fold(self.to_toml(), |text, (header, with_key)| {
                text.replacen(header, &with_key, 1)
            })
    }

    /// This configuration with `[electrics] kernel = "auto"` replaced by the host CPU's
    /// kernel: the form whose text identifies results (the cached initial condition,
    /// the run checkpoints, the sweep's plan and records), so that results of one
    /// kernel are never continued or reused with another.
    pub fn resolved(&self) -> Config {
        let mut config = self.clone();
        config.electrics.kernel = config.electrics.kernel.resolve();
        config
    }

    /// The text that identifies the initial condition: the `[electrics]` table, with
    /// the kernel resolved.
    pub(super) fn init_key(&self) -> String {
        toml::to_string(&self.resolved().electrics).expect("the pre-run serialises to TOML")
    }
}
