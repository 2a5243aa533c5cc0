//! `cardiomech.Config`: the library's [`Config`] with attribute access to its tables
//! and keys (`config.coupling.t_end`), read from defaults, a TOML file or text, or a
//! dict. Every change is parsed by the library, so a misspelt key or a value of the
//! wrong type is refused at once, with the library's message naming it.

use std::path::PathBuf;

use pyo3::exceptions::PyAttributeError;
use pyo3::prelude::*;
use pyo3::types::{PyBool, PyDict, PyFloat, PyInt, PyList, PyString, PyTuple};

use cardiomech::study::{current_path, Config, ELECTRICS_KEYS};

use crate::errors::{lib, ConfigError};

/// The configuration of a study: every table of `cardiomech config --print-default`
/// (`tissue`, `prerun`, `ionic`, `coupling`, `activation`, `sac`, `mechanics`,
/// `material`, `analysis`, `output`) as an attribute; and `electrics`, the older
/// layout's table of `tissue` and `prerun` together, which reads and sets their keys.
#[pyclass(name = "Config", module = "cardiomech")]
#[derive(Clone)]
pub struct PyConfig {
    /// The library's configuration.
    pub inner: Config,
}

#[pymethods]
impl PyConfig {
    /// The default configuration (the paper's case).
    #[new]
    fn new() -> Self {
        Self {
            inner: Config::default(),
        }
    }

    /// Reads a TOML file (missing keys take their defaults) and validates it.
    #[staticmethod]
    fn from_toml(path: PathBuf) -> PyResult<Self> {
        lib(Config::from_toml_file(&path)).map(|inner| Self { inner })
    }

    /// Parses TOML text (missing keys take their defaults) and validates it.
    #[staticmethod]
    fn from_toml_str(text: &str) -> PyResult<Self> {
        let inner = Config::from_toml_str(text).map_err(ConfigError::new_err)?;
        lib(inner.validate())?;
        Ok(Self { inner })
    }

    /// A configuration from a dict of tables (`{"coupling": {"t_end": 50.0}}`),
    /// missing keys taking their defaults; validated.
    #[staticmethod]
    fn from_dict(tables: &Bound<'_, PyDict>) -> PyResult<Self> {
        match to_toml(tables.as_any(), "the configuration")? {
            toml::Value::Table(table) => Self::from_toml_str(&table.to_string()),
            _ => unreachable!("a dict is a table"),
        }
    }

    /// The complete configuration as TOML (every key; parses back to an equal one).
    fn to_toml(&self) -> String {
        self.inner.to_toml_complete()
    }

    /// The complete configuration as a dict of tables.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        to_python(py, &toml::Value::Table(complete(&self.inner)))
    }

    /// Checks what the tables' own parsing cannot (`Config::validate`): raises
    /// `ParameterError` naming the key.
    fn validate(&self) -> PyResult<()> {
        lib(self.inner.validate())
    }

    /// A copy.
    fn copy(&self) -> Self {
        self.clone()
    }

    fn __getattr__(slf: &Bound<'_, Self>, name: &str) -> PyResult<Py<PyAny>> {
        get(slf, Vec::new(), name)
    }

    fn __setattr__(&mut self, name: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        self.inner = with_value(&self.inner, &[], name, value)?;
        Ok(())
    }

    fn __dir__(&self) -> Vec<String> {
        complete(&self.inner).keys().cloned().collect()
    }

    fn __eq__(&self, other: &Self) -> bool {
        self.inner == other.inner
    }

    fn __repr__(&self) -> String {
        format!(
            "cardiomech.Config.from_toml_str('''\n{}''')",
            self.to_toml()
        )
    }
}

/// A table of a [`PyConfig`] (`config.coupling`, `config.material.passive`): reading
/// and setting its keys reads and changes the configuration it belongs to.
#[pyclass(module = "cardiomech")]
pub struct Table {
    config: Py<PyConfig>,
    path: Vec<String>,
}

#[pymethods]
impl Table {
    fn __getattr__(&self, py: Python<'_>, name: &str) -> PyResult<Py<PyAny>> {
        get(self.config.bind(py), self.path.clone(), name)
    }

    fn __setattr__(&self, py: Python<'_>, name: &str, value: &Bound<'_, PyAny>) -> PyResult<()> {
        let mut config = self.config.bind(py).borrow_mut();
        config.inner = with_value(&config.inner, &self.path, name, value)?;
        Ok(())
    }

    /// The table as a dict.
    fn to_dict<'py>(&self, py: Python<'py>) -> PyResult<Bound<'py, PyAny>> {
        let config = self.config.bind(py).borrow();
        let table = with_older_tables(&config.inner);
        to_python(py, lookup(&table, &self.path).expect("the table exists"))
    }

    fn __dir__(&self, py: Python<'_>) -> Vec<String> {
        let config = self.config.bind(py).borrow();
        let table = with_older_tables(&config.inner);
        match lookup(&table, &self.path) {
            Some(toml::Value::Table(t)) => t.keys().cloned().collect(),
            _ => Vec::new(),
        }
    }

    fn __repr__(&self, py: Python<'_>) -> PyResult<String> {
        Ok(format!(
            "<cardiomech table [{}] {}>",
            self.path.join("."),
            self.to_dict(py)?.repr()?
        ))
    }
}

/// The configuration as a TOML table with every key (also those a serialised
/// configuration leaves out at their default).
fn complete(config: &Config) -> toml::Table {
    config
        .to_toml_complete()
        .parse()
        .expect("the complete configuration parses")
}

/// [`complete`] and the older layout's `electrics` table, the keys of `tissue` and
/// `prerun` together ([`cardiomech::study::ELECTRICS_KEYS`]), for reading.
fn with_older_tables(config: &Config) -> toml::Table {
    let mut table = complete(config);
    let electrics: toml::Table = ELECTRICS_KEYS
        .iter()
        .filter_map(|(key, home)| {
            let value = table.get(*home)?.get(key)?;
            Some((key.to_string(), value.clone()))
        })
        .collect();
    table.insert("electrics".into(), toml::Value::Table(electrics));
    table
}

/// The value at `path` in `table`.
fn lookup<'a>(table: &'a toml::Table, path: &[String]) -> Option<&'a toml::Value> {
    let (first, rest) = path.split_first()?;
    rest.iter()
        .try_fold(table.get(first)?, |value, key| value.get(key))
}

/// `[a.b] key` for messages.
fn spelled(path: &[String], name: &str) -> String {
    if path.is_empty() {
        format!("[{name}]")
    } else {
        format!("[{}] {name}", path.join("."))
    }
}

/// `config.<path>.<name>`: a [`Table`] for a table, the value otherwise.
fn get(config: &Bound<'_, PyConfig>, mut path: Vec<String>, name: &str) -> PyResult<Py<PyAny>> {
    let py = config.py();
    let table = with_older_tables(&config.borrow().inner);
    let key = spelled(&path, name);
    path.push(name.to_string());
    match lookup(&table, &path) {
        None => Err(PyAttributeError::new_err(format!(
            "the configuration has no {key}"
        ))),
        Some(toml::Value::Table(_)) => Ok(Py::new(
            py,
            Table {
                config: config.clone().unbind(),
                path,
            },
        )?
        .into_any()),
        Some(value) => Ok(to_python(py, value)?.unbind()),
    }
}

/// `config` with `<path>.<name>` set to `value` (a dict replaces a whole table),
/// parsed again by the library. At the top level only whole tables can be set.
fn with_value(
    config: &Config,
    path: &[String],
    name: &str,
    value: &Bound<'_, PyAny>,
) -> PyResult<Config> {
    let key = spelled(path, name);
    let value = to_toml(value, &key)?;
    if path.is_empty() && !value.is_table() {
        return Err(ConfigError::new_err(format!(
            "{key} is a table: set it to a dict, or set its keys"
        )));
    }
    // a key of the older `electrics` table is set where it is now
    let dotted: Vec<&str> = path.iter().map(String::as_str).chain([name]).collect();
    let parts: Vec<String> = current_path(&dotted.join("."))
        .split('.')
        .map(String::from)
        .collect();
    let mut table = complete(config);
    match parts.as_slice() {
        // the older layout's whole table replaces the two it holds
        [only] if only == "electrics" => {
            table.remove("tissue");
            table.remove("prerun");
        }
        [first, ..] if first == "electrics" => {
            return Err(ConfigError::new_err(format!(
                "the configuration has no {key} ([electrics] holds the keys of [tissue] and [prerun])"
            )));
        }
        _ => {}
    }
    let (name, path) = parts.split_last().expect("a key path is not empty");
    let mut parent = &mut table;
    for part in path {
        parent = match parent.get_mut(part) {
            Some(toml::Value::Table(inner)) => inner,
            _ => unreachable!("the path of a Table names a table"),
        };
    }
    parent.insert(name.to_string(), value);
    Config::from_toml_str(&table.to_string())
        .map_err(|reason| ConfigError::new_err(format!("setting {key}: {reason}")))
}

/// A TOML value as Python objects (tables as dicts).
fn to_python<'py>(py: Python<'py>, value: &toml::Value) -> PyResult<Bound<'py, PyAny>> {
    Ok(match value {
        toml::Value::String(s) => PyString::new(py, s).into_any(),
        toml::Value::Integer(i) => i.into_pyobject(py)?.into_any(),
        toml::Value::Float(x) => PyFloat::new(py, *x).into_any(),
        toml::Value::Boolean(b) => PyBool::new(py, *b).to_owned().into_any(),
        toml::Value::Datetime(d) => PyString::new(py, &d.to_string()).into_any(),
        toml::Value::Array(items) => {
            let items: PyResult<Vec<_>> = items.iter().map(|v| to_python(py, v)).collect();
            PyList::new(py, items?)?.into_any()
        }
        toml::Value::Table(table) => {
            let d = PyDict::new(py);
            for (k, v) in table {
                d.set_item(k, to_python(py, v)?)?;
            }
            d.into_any()
        }
    })
}

/// A Python value (bool, int, float, str, list or tuple, dict with str keys, or a numpy
/// scalar) as a TOML value, for the key `key` (for messages).
fn to_toml(value: &Bound<'_, PyAny>, key: &str) -> PyResult<toml::Value> {
    if let Ok(b) = value.cast::<PyBool>() {
        return Ok(toml::Value::Boolean(b.is_true()));
    }
    if value.is_instance_of::<PyInt>() {
        return Ok(toml::Value::Integer(value.extract()?));
    }
    if let Ok(s) = value.cast::<PyString>() {
        return Ok(toml::Value::String(s.to_str()?.to_string()));
    }
    if let Ok(d) = value.cast::<PyDict>() {
        let mut table = toml::Table::new();
        for (k, v) in d.iter() {
            let k: String = k
                .extract()
                .map_err(|_| ConfigError::new_err(format!("{key}: table keys must be strings")))?;
            let inner = to_toml(&v, &format!("{key}.{k}"))?;
            table.insert(k, inner);
        }
        return Ok(toml::Value::Table(table));
    }
    if value.is_instance_of::<PyList>() || value.is_instance_of::<PyTuple>() {
        let items: PyResult<Vec<_>> = value.try_iter()?.map(|v| to_toml(&v?, key)).collect();
        return Ok(toml::Value::Array(items?));
    }
    value.extract::<f64>().map(toml::Value::Float).map_err(|_| {
        ConfigError::new_err(format!(
            "{key}: {} is not a configuration value (bool, int, float, str, list or dict)",
            value
                .get_type()
                .name()
                .map_or("?".into(), |n| n.to_string())
        ))
    })
}

/// The configuration a call runs with: `config` (defaults if `None`) with the keyword
/// overrides `beta` (`[activation] beta`), `gs` (`[sac] gs`) and `t_end`
/// (`[coupling] t_end`) applied.
pub fn effective(
    config: Option<&PyConfig>,
    beta: Option<f64>,
    gs: Option<f64>,
    t_end: Option<f64>,
) -> PyResult<Config> {
    let mut config = config.map_or_else(Config::default, |c| c.inner.clone());
    if let Some(beta) = beta {
        lib(config.set_beta(beta))?;
    }
    if let Some(gs) = gs {
        config.set_gs(gs);
    }
    if let Some(t_end) = t_end {
        config.coupling.t_end = t_end;
    }
    Ok(config)
}
