//! Kernel variants of the Aliev–Panfilov reaction, and the per-CPU table that `auto`
//! chooses from.
//!
//! Both variants compute the same scheme (paper eqs. (29)–(30), or forward Euler); they
//! differ in how they divide, and so in the last bits (a few ulps per step; the tests
//! bound the difference against the paper's form of the scheme):
//!
//! * [`Kernel::DivisionFree`]: one square root and one reciprocal per cell, the
//!   reciprocal from multiply–adds only (`ionic::division_free`). It pays where the
//!   divide unit is slow (the project's Intel Xeon, where it was tuned).
//! * [`Kernel::Divide`]: the hardware divide and square root, two divides and one root
//!   per cell in the semi-implicit step (fewer multiplies, shorter dependency chains).
//!   It pays where the divider is fast (AMD Zen 4).
//!
//! # The `auto` table
//!
//! [`Kernel::Auto`] resolves from the CPU's identity ([`Cpu`]), never from a timing, so
//! that a machine always gives the same bits:
//!
//! | CPU | kernel | why |
//! |---|---|---|
//! | AMD, family 25 (0x19) or 26 (0x1A): Zen 3, Zen 4, Zen 5 | `divide` | Zen 4 (EPYC, family 25 model 17) measured: the kernel alone 1.54 ns/cell against 1.87 ns/cell (fastest of 25 interleaved rounds, 200-cell rows, f64). Zen 5 (EPYC, family 26 model 2) measured: 0.73 against 1.08 ns/cell (criterion `kernel_variants`, 200-cell rows, f64), the rigid 200² tissue 1.24x. Both in `docs/electrics.md`. Zen 3 not measured: it shares Zen 4's divider (Agner Fog's instruction tables), an assumption |
//! | Intel (any) | `division-free` | measured on the project's Xeon (sessions 1–7): 3–4 % faster than two hardware operations |
//! | anything else (older AMD, AArch64, unknown) | `division-free` | not measured; the historical kernel, so results there do not change |
//!
//! `[tissue] kernel` in a configuration and `--kernel` on `rigid`, `init`, `run` and
//! `sweep` override the table; `summary.json` records the kernel that ran and the CPU.

use std::fmt;
use std::str::FromStr;

use serde::{Deserialize, Serialize};

use crate::error::{Error, Result};
use crate::host::{Cpu, Vendor};

/// How the Aliev–Panfilov kernels divide (configuration key `[tissue] kernel`, CLI
/// `--kernel`; see the module docs).
#[derive(Clone, Copy, Debug, Default, PartialEq, Eq, Hash, Serialize, Deserialize)]
#[serde(rename_all = "kebab-case")]
pub enum Kernel {
    /// The kernel of the CPU's row in the table of the module docs.
    #[default]
    Auto,
    /// Reciprocals from multiply–adds (the historical kernel).
    DivisionFree,
    /// Hardware divides.
    Divide,
}

impl Kernel {
    /// The variants a user can name, in the order of the docs.
    pub const ALL: [Kernel; 3] = [Kernel::Auto, Kernel::DivisionFree, Kernel::Divide];

    /// The configuration spelling (`"auto"`, `"division-free"`, `"divide"`).
    pub fn name(self) -> &'static str {
        match self {
            Kernel::Auto => "auto",
            Kernel::DivisionFree => "division-free",
            Kernel::Divide => "divide",
        }
    }

    /// The concrete kernel: `self`, or for [`Kernel::Auto`] the host CPU's choice.
    pub fn resolve(self) -> Kernel {
        match self {
            Kernel::Auto => Kernel::for_cpu(Cpu::host()),
            concrete => concrete,
        }
    }

    /// The table of the module docs.
    pub fn for_cpu(cpu: &Cpu) -> Kernel {
        match (cpu.vendor, cpu.family) {
            (Vendor::Amd, 0x19 | 0x1A) => Kernel::Divide,
            _ => Kernel::DivisionFree,
        }
    }

    /// Whether this is [`Kernel::Auto`] (the default, left out of serialised
    /// configurations).
    pub fn is_auto(&self) -> bool {
        *self == Kernel::Auto
    }
}

impl fmt::Display for Kernel {
    fn fmt(&self, f: &mut fmt::Formatter<'_>) -> fmt::Result {
        f.write_str(self.name())
    }
}

impl FromStr for Kernel {
    type Err = Error;

    /// Parses `"auto"`, `"division-free"` or `"divide"`.
    fn from_str(s: &str) -> Result<Self> {
        Kernel::ALL
            .into_iter()
            .find(|k| k.name() == s)
            .ok_or_else(|| {
                Error::Config(format!(
                    "unknown kernel `{s}` (expected auto, division-free or divide)"
                ))
            })
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    fn cpu(vendor: Vendor, family: u32, model: u32) -> Cpu {
        Cpu {
            vendor,
            family,
            model,
            model_name: String::new(),
        }
    }

    #[test]
    fn table_rows() {
        assert_eq!(Kernel::for_cpu(&cpu(Vendor::Amd, 25, 17)), Kernel::Divide);
        assert_eq!(Kernel::for_cpu(&cpu(Vendor::Amd, 26, 2)), Kernel::Divide);
        assert_eq!(
            Kernel::for_cpu(&cpu(Vendor::Amd, 23, 49)),
            Kernel::DivisionFree
        );
        assert_eq!(
            Kernel::for_cpu(&cpu(Vendor::Intel, 6, 85)),
            Kernel::DivisionFree
        );
        assert_eq!(
            Kernel::for_cpu(&cpu(Vendor::Other, 0, 0)),
            Kernel::DivisionFree
        );
        let host = Kernel::Auto.resolve();
        assert_ne!(host, Kernel::Auto);
        assert_eq!(host, Kernel::for_cpu(Cpu::host()));
        assert_eq!(Kernel::Divide.resolve(), Kernel::Divide);
    }

    #[test]
    fn names_round_trip_and_bad_names_are_refused() {
        for k in Kernel::ALL {
            assert_eq!(k.name().parse::<Kernel>().unwrap(), k);
            let toml = format!("kernel = \"{k}\"");
            #[derive(Deserialize)]
            struct T {
                kernel: Kernel,
            }
            assert_eq!(toml::from_str::<T>(&toml).unwrap().kernel, k);
        }
        let err = "fast".parse::<Kernel>().unwrap_err().to_string();
        assert!(
            err.contains("fast") && err.contains("division-free"),
            "{err}"
        );
    }
}
