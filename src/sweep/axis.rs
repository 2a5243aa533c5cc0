//! What a sweep varies: a configuration key ([`SweepKey`]) and its values
//! ([`ParamRange`]), together a [`SweepAxis`].

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use super::ParamRange;
use crate::error::{Error, Result};
use crate::study::{current_path, Config};

/// A numeric configuration key that a sweep varies: `beta` (the activation law's
/// contraction ratio, [`Config::set_beta`]), `gs` (the SAC conductance,
/// [`Config::set_gs`]) — the axes of the paper's map — or any other number of the
/// configuration, as its dotted TOML path (`ionic.tau_si`, `material.passive.mu`,
/// `coupling.mechanics_interval`; `cardiomech config --print-default` lists them). A
/// path of the older `[electrics]` table (`electrics.dt`) names the key where it is now
/// (`tissue.dt`, [`crate::study::current_path`]) and keeps its spelling in the outputs.
#[derive(Clone, Debug, PartialEq, Eq, Serialize, Deserialize)]
#[serde(into = "String", try_from = "String")]
pub struct SweepKey(String);

impl SweepKey {
    /// The contraction ratio `beta`.
    pub fn beta() -> Self {
        Self("beta".into())
    }

    /// The SAC conductance `Gs`.
    pub fn gs() -> Self {
        Self("gs".into())
    }

    /// The key as written (`beta`, `ionic.tau_si`).
    pub fn name(&self) -> &str {
        &self.0
    }

    /// The key's dotted path in the current layout ([`current_path`]: `electrics.dt` is
    /// `tissue.dt`).
    pub fn path(&self) -> std::borrow::Cow<'_, str> {
        current_path(&self.0)
    }

    /// The key's value in `config`.
    ///
    /// # Errors
    /// [`Error::Config`] naming the key if `config` has no such key or it is not a
    /// number.
    pub fn get(&self, config: &Config) -> Result<f64> {
        match self.0.as_str() {
            "beta" => Ok(config.beta()),
            "gs" => Ok(config.gs()),
            _ => {
                let table = complete_table(config);
                match lookup(&table, &self.path()) {
                    Some(toml::Value::Float(x)) => Ok(*x),
                    Some(toml::Value::Integer(n)) => Ok(*n as f64),
                    Some(other) => Err(self.error(format!(
                        "is a {}, not a number",
                        other.type_str()
                    ))),
                    None => Err(self.error(
                        "is not a key of this configuration (`cardiomech config --print-default` lists them)"
                            .into(),
                    )),
                }
            }
        }
    }

    /// `config` with the key set to `value`, read back and validated as a configuration
    /// file would be.
    ///
    /// # Errors
    /// As [`SweepKey::get`]; [`Error::Config`] naming the key for a whole-number key
    /// given a fraction, or a value the configuration refuses.
    pub fn set(&self, config: &mut Config, value: f64) -> Result<()> {
        match self.0.as_str() {
            "beta" => config.set_beta(value),
            "gs" => {
                config.set_gs(value);
                Ok(())
            }
            _ => {
                let mut table = complete_table(config);
                let slot = lookup_mut(&mut table, &self.path())
                    .ok_or_else(|| self.error("is not a key of this configuration".into()))?;
                *slot = match slot {
                    toml::Value::Float(_) => toml::Value::Float(value),
                    toml::Value::Integer(_) if value.fract() == 0.0 && value.abs() < 9.0e15 => {
                        toml::Value::Integer(value as i64)
                    }
                    toml::Value::Integer(_) => {
                        return Err(self.error(format!("takes whole numbers, not {value}")))
                    }
                    other => {
                        return Err(self.error(format!("is a {}, not a number", other.type_str())))
                    }
                };
                let text = toml::to_string(&table).expect("a TOML table serialises");
                let changed = Config::from_toml_str(&text)
                    .map_err(|reason| self.error(format!("= {value}: {reason}")))?;
                changed
                    .validate()
                    .map_err(|e| self.error(format!("= {value}: {e}")))?;
                *config = changed;
                Ok(())
            }
        }
    }

    fn error(&self, reason: String) -> Error {
        Error::Config(format!("sweep key `{}` {reason}", self.0))
    }
}

/// Every key of `config`, also those a serialised configuration leaves out at their
/// default.
fn complete_table(config: &Config) -> toml::Table {
    config
        .to_toml_complete()
        .parse()
        .expect("a complete configuration parses")
}

fn lookup<'a>(table: &'a toml::Table, path: &str) -> Option<&'a toml::Value> {
    let (parents, last) = match path.rsplit_once('.') {
        Some((parents, last)) => (Some(parents), last),
        None => (None, path),
    };
    let mut t = table;
    for part in parents.into_iter().flat_map(|p| p.split('.')) {
        t = t.get(part)?.as_table()?;
    }
    t.get(last)
}

fn lookup_mut<'a>(table: &'a mut toml::Table, path: &str) -> Option<&'a mut toml::Value> {
    let mut t = table;
    let mut parts = path.split('.').peekable();
    while let Some(part) = parts.next() {
        if parts.peek().is_none() {
            return t.get_mut(part);
        }
        t = t.get_mut(part)?.as_table_mut()?;
    }
    None
}

impl fmt::Display for SweepKey {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(&self.0)
    }
}

impl FromStr for SweepKey {
    type Err = Error;

    /// A non-empty dotted path of ASCII letters, digits, `_` and `-`.
    fn from_str(text: &str) -> Result<Self> {
        let valid_part = |p: &str| {
            !p.is_empty()
                && p.chars()
                    .all(|c| c.is_ascii_alphanumeric() || c == '_' || c == '-')
        };
        if text.split('.').all(valid_part) {
            Ok(Self(text.into()))
        } else {
            Err(Error::InvalidSpec {
                what: "sweep key",
                text: text.into(),
                reason: "expected a dotted configuration key such as `ionic.tau_si`".into(),
            })
        }
    }
}

impl From<SweepKey> for String {
    fn from(key: SweepKey) -> Self {
        key.0
    }
}

impl TryFrom<String> for SweepKey {
    type Error = Error;

    fn try_from(text: String) -> Result<Self> {
        text.parse()
    }
}

/// One axis of a sweep: a key and its values.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
#[serde(deny_unknown_fields)]
pub struct SweepAxis {
    /// The configuration key.
    pub key: SweepKey,
    /// Its values.
    pub range: ParamRange,
}

impl FromStr for SweepAxis {
    type Err = Error;

    /// `KEY=start:stop:step` or `KEY=value` (`--over ionic.tau_si=20:40:5`).
    fn from_str(text: &str) -> Result<Self> {
        let (key, range) = text.split_once('=').ok_or_else(|| Error::InvalidSpec {
            what: "sweep axis",
            text: text.into(),
            reason: "expected KEY=start:stop:step".into(),
        })?;
        Ok(Self {
            key: key.trim().parse()?,
            range: range.parse()?,
        })
    }
}
