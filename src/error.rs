//! The crate's error type.
//!
//! Every fallible public function returns [`Result`]. Variants carry structured
//! fields (the offending value, the expected range, where in the grid) so a caller can
//! react programmatically, and their `Display` is a one-line message fit for a CLI.

use std::path::PathBuf;

/// Result alias used throughout the crate.
pub type Result<T, E = Error> = std::result::Result<T, E>;

/// A number as messages print it: plain (`0.15`, `600`) between `1e-4` and `1e15` in
/// magnitude and for zero, in exponent form (`1e-300`, `2.5e20`) otherwise, so that an
/// extreme value never prints as hundreds of digits. Shortest round-trip digits either
/// way.
#[derive(Clone, Copy, Debug, PartialEq)]
pub struct Short(pub f64);

impl std::fmt::Display for Short {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let x = self.0;
        if x == 0.0 || !x.is_finite() || (1e-4..1e15).contains(&x.abs()) {
            write!(f, "{x}")
        } else {
            write!(f, "{x:e}")
        }
    }
}

/// Everything that can go wrong in cardiomech.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum Error {
    /// A model or numerical parameter is outside its admissible range.
    #[error("invalid parameter `{name}` = {}: {reason}", Short(*value))]
    InvalidParameter {
        /// Parameter name as it appears in the configuration.
        name: &'static str,
        /// The rejected value.
        value: f64,
        /// What the parameter must satisfy.
        reason: &'static str,
    },
    /// The explicit diffusion step would be unstable.
    #[error("time step dt = {} exceeds the explicit diffusion stability limit {limit:.6} (reduce dt or the conductivity)", Short(*dt))]
    UnstableTimeStep {
        /// Requested time step.
        dt: f64,
        /// Largest stable time step for this operator.
        limit: f64,
    },
    /// The grid has too few nodes for the periodic stencils.
    #[error("grid {nx} x {ny} is too small: at least {min} nodes per side are needed")]
    GridTooSmall {
        /// Nodes along X.
        nx: usize,
        /// Nodes along Y.
        ny: usize,
        /// Minimum nodes per side.
        min: usize,
    },
    /// The grid has more nodes than the machine can address (`nx * ny` overflows).
    #[error("grid {nx} x {ny} is too large: its node count overflows this machine's addresses")]
    GridTooLarge {
        /// Nodes along X.
        nx: usize,
        /// Nodes along Y.
        ny: usize,
    },
    /// An array does not have the shape the operation needs.
    #[error("shape mismatch for {what}: expected {expected}, found {found}")]
    ShapeMismatch {
        /// Which array.
        what: &'static str,
        /// The shape that was needed.
        expected: String,
        /// The shape that was given.
        found: String,
    },
    /// A non-finite or exploding value appeared in a field.
    #[error("blow-up in `{field}` at t = {time}: value {} at node (i = {i}, j = {j})", Short(*value))]
    BlowUp {
        /// Field name (`v`, `w`, ...).
        field: &'static str,
        /// Simulation time of the step that produced it.
        time: f64,
        /// Node index along X.
        i: usize,
        /// Node index along Y.
        j: usize,
        /// The offending value.
        value: f64,
    },
    /// An input array contains a NaN or an infinity.
    #[error("non-finite value in {what} at flat index {index}")]
    NonFinite {
        /// Which input.
        what: &'static str,
        /// Flat index of the first offending entry.
        index: usize,
    },
    /// A tensor field (e.g. a diffusion tensor) is not symmetric positive semi-definite,
    /// or not finite, somewhere.
    #[error("{what} is not a finite positive semi-definite tensor at flat index {index}: (xx, yy, xy) = ({xx}, {yy}, {xy})")]
    NotPositiveSemiDefinite {
        /// Which tensor field.
        what: &'static str,
        /// Flat index (layout of [`crate::grid`]) of the first offending entry.
        index: usize,
        /// Its `xx` component.
        xx: f64,
        /// Its `yy` component.
        yy: f64,
        /// Its `xy` component.
        xy: f64,
    },
    /// The ionic model does not implement the requested integration scheme.
    #[error("ionic model `{model}` does not support the {scheme} scheme")]
    UnsupportedScheme {
        /// Model name.
        model: String,
        /// Scheme name.
        scheme: String,
    },
    /// The nonlinear mechanics solve did not converge.
    #[error("mechanics: Newton did not converge in {iterations} iterations (residual {residual:.3e}, tolerance {tolerance:.3e})")]
    NoConvergence {
        /// Iterations performed.
        iterations: usize,
        /// Final residual norm.
        residual: f64,
        /// Requested tolerance.
        tolerance: f64,
    },
    /// The deformation inverted an element (J <= 0).
    #[error(
        "mechanics: inverted element, J = {jacobian:.4e} <= 0 at mechanics node (I = {i}, J = {j})"
    )]
    InvertedElement {
        /// The Jacobian determinant found.
        jacobian: f64,
        /// Mechanics node index along X.
        i: usize,
        /// Mechanics node index along Y.
        j: usize,
    },
    /// The mechanics residual became NaN or infinite.
    #[error("mechanics: non-finite residual at Newton iteration {iteration}")]
    NonFiniteResidual {
        /// Newton iteration at which it happened.
        iteration: usize,
    },
    /// The sparse linear solver failed (singular or malformed matrix).
    #[error("linear solver: {0}")]
    LinearSolver(String),
    /// A textual specification on the command line (a parameter range
    /// `start:stop:step`, a shard `K/N`) is malformed or out of bounds.
    #[error("invalid {what} `{text}`: {reason}")]
    InvalidSpec {
        /// What was being parsed (`range`, `shard`).
        what: &'static str,
        /// The text given.
        text: String,
        /// What is wrong with it.
        reason: String,
    },
    /// A configuration file or value is invalid.
    #[error("configuration: {0}")]
    Config(String),

    /// A result folder that another run or sweep is writing into (its
    /// [`crate::io::FolderLock`] is held).
    #[error("{} is in use by {holder} (another cardiomech run, sweep or init writes there; wait for it or choose another folder)", dir.display())]
    InUse {
        /// The folder.
        dir: std::path::PathBuf,
        /// `"process N"`, or `"another process"` if its id is unknown.
        holder: String,
    },
    /// An observer asked the run to stop now (its caller was interrupted, e.g. Ctrl-C
    /// in Python). The interval under way is complete and, where the run writes
    /// checkpoints, checkpointed: a rerun resumes from it.
    #[error("interrupted after mechanics interval {interval}: {reason}")]
    Interrupted {
        /// The last interval completed.
        interval: u64,
        /// Who asked.
        reason: String,
    },
    /// A file is not in the expected format (wrong magic, version, truncated, ...).
    #[error("{path}: {reason}")]
    Format {
        /// The file.
        path: PathBuf,
        /// What is wrong with it.
        reason: String,
    },
    /// An operating-system I/O error.
    #[error("{path}: {source}")]
    Io {
        /// The file involved.
        path: PathBuf,
        /// The underlying error.
        #[source]
        source: std::io::Error,
    },
}

impl Error {
    /// Wraps an I/O error with the path it concerns.
    pub fn io(path: impl Into<PathBuf>, source: std::io::Error) -> Self {
        Error::Io {
            path: path.into(),
            source,
        }
    }

    /// A format error for `path`.
    pub fn format(path: impl Into<PathBuf>, reason: impl Into<String>) -> Self {
        Error::Format {
            path: path.into(),
            reason: reason.into(),
        }
    }
}

/// Checks that `value` is finite and strictly positive.
///
/// # Errors
/// [`Error::InvalidParameter`] otherwise.
pub fn ensure_positive(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value > 0.0 {
        Ok(value)
    } else {
        Err(Error::InvalidParameter {
            name,
            value,
            reason: "must be finite and > 0",
        })
    }
}

/// Checks that `value` is finite and non-negative.
///
/// # Errors
/// [`Error::InvalidParameter`] otherwise.
pub fn ensure_non_negative(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() && value >= 0.0 {
        Ok(value)
    } else {
        Err(Error::InvalidParameter {
            name,
            value,
            reason: "must be finite and >= 0",
        })
    }
}

/// Checks that every `(what, expected, found)` value count matches.
///
/// # Errors
/// [`Error::ShapeMismatch`] naming the first that does not.
pub fn ensure_counts<const N: usize>(counts: [(&'static str, usize, usize); N]) -> Result<()> {
    match counts
        .into_iter()
        .find(|&(_, expected, found)| expected != found)
    {
        None => Ok(()),
        Some((what, expected, found)) => Err(Error::ShapeMismatch {
            what,
            expected: format!("{expected} values"),
            found: format!("{found} values"),
        }),
    }
}

/// Checks that `value` is finite.
///
/// # Errors
/// [`Error::InvalidParameter`] otherwise.
pub fn ensure_finite(name: &'static str, value: f64) -> Result<f64> {
    if value.is_finite() {
        Ok(value)
    } else {
        Err(Error::InvalidParameter {
            name,
            value,
            reason: "must be finite",
        })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn extreme_numbers_print_short_and_ordinary_ones_plainly() {
        let cases = [
            (0.15, "0.15"),
            (600.0, "600"),
            (0.0, "0"),
            (-2.5, "-2.5"),
            (1e-300, "1e-300"),
            (-3e-7, "-3e-7"),
            (2.5e20, "2.5e20"),
            (f64::NAN, "NaN"),
            (f64::INFINITY, "inf"),
        ];
        for (x, text) in cases {
            assert_eq!(Short(x).to_string(), text);
        }
        let e = Error::InvalidParameter {
            name: "beta",
            value: 1e-300,
            reason: "r",
        };
        assert_eq!(e.to_string(), "invalid parameter `beta` = 1e-300: r");
    }
}
