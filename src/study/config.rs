//! The configuration of a study: one TOML file for the tissue, the pre-run, the
//! coupled run, the mechanics, the analysis and the outputs (`cardiomech config
//! --print-default`).

use std::path::Path;

use serde::{Deserialize, Serialize};

use crate::analysis::AnalysisConfig;
use crate::conduction::Conductivity;
use crate::coupled::StretchActivatedCurrent;
use crate::electrics::observables::PhaseSingularities;
use crate::electrics::{Prerun, Tissue};
use crate::error::{Error, Result};
use crate::grid::Grid;
use crate::measure::ecg::EcgConfiguration;
use crate::mechanics::MechanicsConfig;
use crate::real::Precision;

use super::models::{self, ActivationChoice, IonicChoice, MaterialChoice};
use super::CaseSettings;

/// The whole configuration of a study (TOML; `cardiomech config --print-default`).
#[derive(Clone, Debug, Default, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Config {
    /// The electrical tissue: grid, rigid conductivity, time step, scheme, kernel.
    pub tissue: Tissue,
    /// The rigid pre-run that makes the initial condition: protocol, length, precision.
    pub prerun: Prerun,
    /// The ionic model, of the pre-run and the coupled run.
    #[serde(deserialize_with = "models::ionic_table")]
    pub ionic: IonicChoice,
    /// The coupled run.
    pub coupling: Coupling,
    /// The activation law `gamma(v)`.
    #[serde(deserialize_with = "models::activation_table")]
    pub activation: ActivationChoice,
    /// The stretch-activated current (`kind`: `invariant`, `stretch` or `none`; `gs`).
    pub sac: StretchActivatedCurrent,
    /// The mechanics solver and grid.
    pub mechanics: MechanicsConfig,
    /// The tissue's strain energy.
    #[serde(deserialize_with = "models::material_table")]
    pub material: MaterialChoice,
    /// The correlation analysis.
    pub analysis: AnalysisConfig,
    /// What is written.
    pub output: Output,
}

/// Parameters of the coupled run (the `[coupling]` table).
#[derive(Clone, Copy, Debug, PartialEq, Serialize, Deserialize)]
#[serde(default, deny_unknown_fields)]
pub struct Coupling {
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
    /// Track the spiral tips at every mechanics interval (`tips.csv`,
    /// `tip_events.csv`, `tips.png`, `summary.json` `tips`; [`crate::measure::tips`]).
    pub tips: bool,
    /// Largest distance (length units) a tip may move between two samples and keep its
    /// id; also the largest separation of two tips that annihilate.
    pub tip_link_radius: f64,
    /// The phase reference point `[v*, w*]` of the tips: inside the loop an action
    /// potential draws in the (potential, recovery state) plane (with `tip_delay`, in
    /// the (v, delayed v) plane: both coordinates potentials).
    pub tip_reference: [f64; 2],
    /// The tips' second variable: `0` (default) the model's recovery state; `tau > 0`
    /// the potential `tau` time units earlier, `v(t - tau)`, for models whose recovery
    /// state does not loop around a point (Gray et al. 1998's time-delay embedding;
    /// `tau` about a quarter of the rotation period). A whole number of mechanics
    /// intervals; the tips are tracked from `t = tau` on. Left out of a serialised
    /// configuration when 0.
    #[serde(skip_serializing_if = "is_zero")]
    pub tip_delay: f64,
    /// Pseudo-ECG electrodes `[x, y, z]`, `z > 0` the height above the sheet (`ecg.csv`,
    /// `ecg.png`; [`crate::measure::ecg`]); empty: no ECG.
    pub electrodes: Vec<[f64; 3]>,
    /// Take the ECG every this many mechanics intervals.
    pub ecg_every: u64,
    /// Whether the ECG sees the tissue `"deformed"` (it moves under the electrodes) or in
    /// its `"reference"` configuration.
    pub ecg_configuration: EcgConfiguration,
    /// Record the activation time of every node for every beat and the conduction
    /// velocity (`activation.npy`, `cv.npy`, `activation.png`, `summary.json`
    /// `activation`; [`crate::measure::activation`]). Off by default: the beats' maps
    /// double the restart checkpoint of a spiral run (18 beats at 200 x 200: 5.8 MB).
    pub activation: bool,
    /// Write a VTK frame of the fields every this many mechanics intervals
    /// (`frames/fields_<interval>.vts`, listed in `fields.pvd`; 0: none, only the final
    /// `fields_end.vts`).
    pub vtk_every: u64,
}

impl Output {
    /// [`Output::tip_delay`] in mechanics intervals of `mechanics_dt` (0: the tips pair
    /// `v` with the recovery state).
    ///
    /// # Errors
    /// [`Error::InvalidParameter`] naming `[output] tip_delay` if it is negative, not
    /// finite, or not a whole number of intervals.
    pub fn tip_delay_intervals(&self, mechanics_dt: f64) -> Result<usize> {
        let tau = self.tip_delay;
        let bad = |reason| Error::InvalidParameter {
            name: "[output] tip_delay",
            value: tau,
            reason,
        };
        if !(tau >= 0.0 && tau.is_finite()) {
            return Err(bad(
                "must be finite and >= 0 (0: pair v with the recovery state)",
            ));
        }
        let intervals = (tau / mechanics_dt).round();
        if tau > 0.0
            && (intervals < 1.0 || (tau / mechanics_dt - intervals).abs() > 1e-9 * intervals)
        {
            return Err(bad(
                "must be a whole number of mechanics intervals ([coupling] mechanics_interval x [tissue] dt)",
            ));
        }
        Ok(intervals as usize)
    }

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
        crate::error::ensure_positive("[output] tip_link_radius", self.tip_link_radius)?;
        for (k, &c) in self.tip_reference.iter().enumerate() {
            if !c.is_finite() {
                return Err(Error::InvalidParameter {
                    name: "[output] tip_reference",
                    value: c,
                    reason: ["v* must be finite", "w* must be finite"][k],
                });
            }
        }
        for e in &self.electrodes {
            if !(e.iter().all(|c| c.is_finite()) && e[2] > 0.0) {
                return Err(Error::InvalidParameter {
                    name: "[output] electrodes",
                    value: e[2],
                    reason: "an electrode [x, y, z] must be finite with its height z above the sheet > 0",
                });
            }
        }
        if self.ecg_every == 0 {
            return Err(Error::InvalidParameter {
                name: "[output] ecg_every",
                value: 0.0,
                reason:
                    "must be >= 1 mechanics interval (an empty electrodes list turns the ECG off)",
            });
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
            tips: true,
            tip_link_radius: 5.0,
            tip_reference: PhaseSingularities::DEFAULT_REFERENCE,
            tip_delay: 0.0,
            electrodes: vec![[0.0, 0.0, 20.0], [50.0, 50.0, 20.0]],
            ecg_every: 1,
            ecg_configuration: EcgConfiguration::Deformed,
            activation: false,
            vtk_every: 0,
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
        let config = Self::from_toml_str(&text)
            .map_err(|reason| Error::Config(format!("{}: {reason}", path.display())))?;
        config
            .validate()
            .map_err(|e| Error::Config(format!("{}: {e}", path.display())))?;
        Ok(config)
    }

    /// Parses a TOML configuration (missing keys take their defaults), without
    /// [`Config::validate`]. A key of an older layout is refused with where it moved
    /// ([`MOVED_KEYS`]).
    ///
    /// # Errors
    /// The reason, as one sentence: a moved key, a malformed file, an unknown key.
    pub fn from_toml_str(text: &str) -> std::result::Result<Self, String> {
        let message = |e: toml::de::Error| e.message().trim_end().to_string();
        if let Ok(mut table) = text.parse::<toml::Table>() {
            if let Some((old, new)) = MOVED_KEYS.iter().find(|(old, _)| has_key(&table, old)) {
                return Err(format!(
                    "{} moved to {new} (this configuration is of an older layout)",
                    spelled(old)
                ));
            }
            if split_electrics(&mut table)? {
                return toml::Value::Table(table).try_into().map_err(message);
            }
        }
        toml::from_str(text).map_err(message)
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
        crate::error::ensure_finite("beta", self.beta())?;
        crate::error::ensure_non_negative("gs", self.sac.gs)?;
        crate::error::ensure_finite("reversal", self.sac.reversal)?;
        self.ionic.validate()?;
        self.prerun.protocol.check_on(&self.tissue.grid)?;
        CaseSettings::from_config(self).validate(&self.tissue.grid, self.mechanics_dt())
    }

    /// The contraction ratio `beta` of the activation law (`--beta`).
    pub fn beta(&self) -> f64 {
        self.activation.beta()
    }

    /// Sets the contraction ratio of the activation law, keeping its kind.
    ///
    /// # Errors
    /// As [`ActivationChoice::with_beta`].
    pub fn set_beta(&mut self, beta: f64) -> Result<()> {
        self.activation = self.activation.with_beta(beta)?;
        Ok(())
    }

    /// The SAC conductance `Gs` (`--gs`).
    pub fn gs(&self) -> f64 {
        self.sac.gs
    }

    /// Sets the SAC conductance, keeping its kind.
    pub fn set_gs(&mut self, gs: f64) {
        self.sac.gs = gs;
    }

    /// The time between two mechanics solves, `[coupling] mechanics_interval x
    /// [tissue] dt`.
    pub fn mechanics_dt(&self) -> f64 {
        self.tissue.dt * self.coupling.mechanics_interval as f64
    }

    /// The configuration as TOML text.
    pub fn to_toml(&self) -> String {
        toml::to_string_pretty(self).expect("the configuration serialises to TOML")
    }

    /// The configuration as a person would write it, for `cardiomech config
    /// --print-default`: every key, also those a serialised configuration leaves out at
    /// their default (the two `precision` keys, `[tissue] kernel`, `[sac] reversal`,
    /// `[output] tip_delay`); a comment per
    /// top-level table ([`TABLE_COMMENTS`]); short numbers (`1e-150`, shortest
    /// round-trip form); arrays inline. Parses back to the same configuration.
    pub fn to_toml_complete(&self) -> String {
        let mut table = toml::Table::try_from(self).expect("the configuration serialises to TOML");
        let name = |n: &str| toml::Value::String(n.into());
        let implied = [
            ("tissue", "kernel", name(self.tissue.kernel.name())),
            ("prerun", "precision", name(self.prerun.precision.name())),
            (
                "coupling",
                "precision",
                name(self.coupling.precision.name()),
            ),
            ("sac", "reversal", toml::Value::Float(self.sac.reversal)),
            (
                "output",
                "tip_delay",
                toml::Value::Float(self.output.tip_delay),
            ),
        ];
        for (section, key, value) in implied {
            if let Some(toml::Value::Table(section)) = table.get_mut(section) {
                section.entry(key).or_insert(value);
            }
        }
        let mut text = String::new();
        for (name, value) in &table {
            if let toml::Value::Table(section) = value {
                let comment = TABLE_COMMENTS.iter().find(|(table, _)| table == name);
                if let Some((_, comment)) = comment {
                    write_comment(&mut text, comment);
                }
                write_table(&mut text, name, section);
            }
        }
        text
    }

    /// This configuration with `[tissue] kernel = "auto"` replaced by the host CPU's
    /// kernel: the form whose text identifies results (the cached initial condition,
    /// the run checkpoints, the sweep's plan and records), so that results of one
    /// kernel are never continued or reused with another.
    pub fn resolved(&self) -> Config {
        let mut config = self.clone();
        config.tissue.kernel = config.tissue.kernel.resolve();
        config
    }

    /// The text that identifies the initial condition: the `[tissue]` and `[prerun]`
    /// keys, with the kernel resolved, then the `[ionic]` table. The first part is
    /// spelled as the `[electrics]` table that held both before they were split, so
    /// that the caches made then are still found.
    pub fn init_key(&self) -> String {
        let resolved = self.resolved();
        let (tissue, prerun) = (&resolved.tissue, &resolved.prerun);
        let electrics = Electrics {
            grid: tissue.grid,
            conductivity: tissue.conductivity,
            dt: tissue.dt,
            scheme: tissue.scheme,
            protocol: prerun.protocol,
            t_end: prerun.t_end,
            precision: prerun.precision,
            kernel: tissue.kernel,
        };
        let electrics = toml::to_string(&electrics).expect("the pre-run serialises");
        let ionic = toml::to_string(&Ionic { ionic: self.ionic }).expect("serialises");
        electrics + &ionic
    }
}

/// The `[ionic]` table alone, for [`Config::init_key`].
#[derive(Serialize)]
struct Ionic {
    ionic: IonicChoice,
}

/// The `[electrics]` table of the layout before `[tissue]` and `[prerun]`, its keys in
/// their order, for [`Config::init_key`].
#[derive(Serialize)]
struct Electrics {
    grid: Grid,
    conductivity: [f64; 2],
    dt: f64,
    scheme: crate::ionic::Scheme,
    protocol: crate::electrics::protocol::Protocol,
    t_end: f64,
    #[serde(skip_serializing_if = "Precision::is_f64")]
    precision: Precision,
    #[serde(skip_serializing_if = "crate::ionic::Kernel::is_auto")]
    kernel: crate::ionic::Kernel,
}

/// Keys of older configuration layouts and where they are now: `(old, new)`, the old
/// one as a dotted path.
pub const MOVED_KEYS: &[(&str, &str)] = &[
    (
        "electrics.model",
        "[ionic] (with model = \"aliev-panfilov\")",
    ),
    ("coupling.beta", "[activation] beta"),
    ("coupling.gs", "[sac] gs"),
    ("coupling.sac", "[sac] kind"),
    ("mechanics.mu", "[material.passive] mu"),
    ("mechanics.alpha", "[material.volumetric] alpha"),
];

/// Where each key of the `[electrics]` table of the older layout is now: `(key, table)`.
/// A configuration with `[electrics]` still reads ([`Config::from_toml_str`]), and a
/// sweep key `electrics.<key>...` still names its key ([`current_path`]).
pub const ELECTRICS_KEYS: &[(&str, &str)] = &[
    ("grid", "tissue"),
    ("conductivity", "tissue"),
    ("dt", "tissue"),
    ("scheme", "tissue"),
    ("kernel", "tissue"),
    ("protocol", "prerun"),
    ("t_end", "prerun"),
    ("precision", "prerun"),
];

/// The dotted key `path` in the current layout: `electrics.<key>.rest` as
/// `<table>.<key>.rest` for the table of [`ELECTRICS_KEYS`] that holds `<key>` now;
/// any other path as it is.
pub fn current_path(path: &str) -> std::borrow::Cow<'_, str> {
    let moved = path.strip_prefix("electrics.").and_then(|rest| {
        let key = rest.split('.').next()?;
        let (_, table) = ELECTRICS_KEYS.iter().find(|(k, _)| *k == key)?;
        Some(format!("{table}.{rest}"))
    });
    moved.map_or(path.into(), Into::into)
}

/// Moves the keys of an `[electrics]` table of the older layout to `[tissue]` and
/// `[prerun]` ([`ELECTRICS_KEYS`]); whether there was one.
///
/// # Errors
/// The reason, as one sentence: `[electrics]` beside `[tissue]` or `[prerun]`, not a
/// table, or holding a key that is neither's.
fn split_electrics(table: &mut toml::Table) -> std::result::Result<bool, String> {
    let Some(electrics) = table.remove("electrics") else {
        return Ok(false);
    };
    let toml::Value::Table(electrics) = electrics else {
        return Err("electrics must be a table ([tissue] and [prerun] in this layout)".into());
    };
    if let Some(new) = ["tissue", "prerun"]
        .iter()
        .find(|t| table.contains_key(**t))
    {
        return Err(format!(
            "[electrics] is the older layout of [tissue] and [prerun]: write [{new}] or [electrics], not both"
        ));
    }
    for (key, value) in electrics {
        let Some((_, home)) = ELECTRICS_KEYS.iter().find(|(k, _)| *k == key) else {
            return Err(format!(
                "unknown key `{key}` in [electrics] (the older layout of [tissue] and [prerun])"
            ));
        };
        if let toml::Value::Table(home) = table
            .entry(*home)
            .or_insert_with(|| toml::Value::Table(toml::Table::new()))
        {
            home.insert(key, value);
        }
    }
    Ok(true)
}

/// Whether the dotted `path` names a key of `table`.
fn has_key(table: &toml::Table, path: &str) -> bool {
    let mut parts = path.split('.');
    let Some(mut value) = parts.next().and_then(|key| table.get(key)) else {
        return false;
    };
    for key in parts {
        match value.get(key) {
            Some(inner) => value = inner,
            None => return false,
        }
    }
    true
}

/// `a.b.c` as `[a.b] c`.
fn spelled(path: &str) -> String {
    match path.rsplit_once('.') {
        Some((table, key)) => format!("[{table}] {key}"),
        None => path.to_string(),
    }
}

/// The comment `config --print-default` writes above each top-level table.
pub const TABLE_COMMENTS: &[(&str, &str)] = &[
    ("tissue", "The electrical tissue of the pre-run and the coupled run: grid, rigid conductivity [Dxx, Dyy], time step, reaction scheme, Aliev-Panfilov kernel."),
    ("prerun", "The rigid pre-run that makes the initial condition: the spiral-initiation protocol, its length t_end, its float type."),
    ("ionic", "The ionic model: model = \"aliev-panfilov\", \"mitchell-schaeffer\", \"fenton-karma\", \"bueno-orovio\" or \"luo-rudy-1991\", with its parameters (fenton-karma, bueno-orovio: a published set, preset = \"...\", and keys overriding it)."),
    ("coupling", "The coupled run: mechanics every mechanics_interval electrical steps, its length t_end, the conductivity in the deformed tissue, the fibres."),
    ("activation", "The activation law gamma(v): kind = \"linear\" (gamma = -beta v), \"saturating\" (gamma = -gamma_max tanh(beta v / gamma_max)) or \"normalised\" (gamma = -beta clamp((v - v_rest) / (v_peak - v_rest), 0, 1)); --beta sets beta."),
    ("sac", "The stretch-activated current Gs (Ic - 1)(v - reversal): kind = \"invariant\" (paper), \"stretch\" or \"none\"; --gs sets gs; reversal (default 1, the paper's) in the unit of the ionic model's potential."),
    ("mechanics", "The quasi-static mechanics: node spacing (in electrical nodes) and the Newton solver."),
    ("material", "The strain energy: kind = \"neo-hookean-penalty\" (paper) or \"holzapfel-ogden\", each with a quadratic volumetric penalty."),
    ("analysis", "The correlation analysis of Cmax(t) and its classification thresholds."),
    ("output", "Probes, the deformed-grid picture's amplification, the checkpoint interval, the tip tracking, the pseudo-ECG (electrodes = [] turns it off) and the activation maps."),
];

/// Writes `comment` as `# ` lines of at most 88 characters.
fn write_comment(text: &mut String, comment: &str) {
    let mut line = String::from("#");
    for word in comment.split_whitespace() {
        if line.len() + 1 + word.len() > 88 {
            text.push_str(&line);
            text.push('\n');
            line = String::from("#");
        }
        line.push(' ');
        line.push_str(word);
    }
    text.push_str(&line);
    text.push('\n');
}

/// Writes `[path]` and the keys of `table`, then its subtables (`[path.key]`).
fn write_table(text: &mut String, path: &str, table: &toml::Table) {
    text.push_str(&format!("[{path}]\n"));
    for (key, value) in table {
        if !value.is_table() {
            text.push_str(&format!("{key} = {}\n", inline_value(value)));
        }
    }
    text.push('\n');
    for (key, value) in table {
        if let toml::Value::Table(inner) = value {
            write_table(text, &format!("{path}.{key}"), inner);
        }
    }
}

/// A value on one line: floats in their shortest round-trip form, arrays inline.
fn inline_value(value: &toml::Value) -> String {
    match value {
        toml::Value::Float(x) if x.is_nan() => "nan".into(),
        toml::Value::Float(x) if x.is_infinite() => (if *x > 0.0 { "inf" } else { "-inf" }).into(),
        toml::Value::Float(x) => format!("{x:?}"),
        toml::Value::Array(items) => {
            let items: Vec<String> = items.iter().map(inline_value).collect();
            format!("[{}]", items.join(", "))
        }
        other => other.to_string(),
    }
}

/// A resolution of the study (`cardiomech config --preset NAME`; `docs/convergence.md`):
/// the same physical problem — domain, protocol, one mechanics solve and one `Cmax`
/// sample per time unit — on another grid.
#[derive(Clone, Copy, Debug, PartialEq, Eq)]
pub enum Resolution {
    /// The paper's: `h = 1`, `dt = 0.02`, mechanics spacing `H = 4` (the defaults).
    Paper,
    /// `h = 0.5`, `dt = 0.005`, `H = 2` (level L3 of `docs/convergence.md`): the
    /// rigid period within about 1 % of its refined limit and the runs' classes those of
    /// the finer levels; about 20 times the cost of a paper-resolution run.
    Refined,
}

impl Resolution {
    /// Every preset, in the order `--help` lists them.
    pub const ALL: [Resolution; 2] = [Resolution::Paper, Resolution::Refined];

    /// The preset's name (`--preset NAME`).
    pub fn name(self) -> &'static str {
        match self {
            Resolution::Paper => "paper",
            Resolution::Refined => "refined",
        }
    }

    /// The preset named `name`.
    ///
    /// # Errors
    /// [`Error::Config`] naming `--preset` and the known names.
    pub fn from_name(name: &str) -> Result<Self> {
        Self::ALL
            .into_iter()
            .find(|r| r.name() == name)
            .ok_or_else(|| {
                let known: Vec<&str> = Self::ALL.iter().map(|r| r.name()).collect();
                Error::Config(format!(
                    "--preset: unknown preset `{name}` (known: {})",
                    known.join(", ")
                ))
            })
    }

    /// The default configuration at this resolution: spacing `h`, `dt`, the grid of
    /// the paper's domain `[-100, 100)^2`, `mechanics_interval = 1 / dt` and the
    /// mechanics spacing in nodes.
    pub fn config(self) -> Config {
        let (h, dt, mechanics_spacing) = match self {
            Resolution::Paper => return Config::default(),
            Resolution::Refined => (0.5, 0.005, 2.0),
        };
        let mut config = Config::default();
        let nodes = (200.0 / h) as usize;
        config.tissue.grid =
            Grid::try_new(nodes, nodes, h, [-100.0, -100.0]).expect("a valid grid");
        config.tissue.dt = dt;
        config.coupling.mechanics_interval = (1.0 / dt).round() as usize;
        config.mechanics.spacing = (mechanics_spacing / h) as usize;
        config
    }
}

/// Whether `x` is `0` (serde's `skip_serializing_if` of the keys left out at 0).
fn is_zero(x: &f64) -> bool {
    *x == 0.0
}
