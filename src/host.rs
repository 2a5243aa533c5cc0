//! The machine a process runs on: the CPU's identity (vendor, family, model, brand
//! string), and the limits every thread count and every large allocation of the crate is
//! checked against ([`MAX_THREADS`], [`ensure_memory`]).
//!
//! # The CPU
//!
//! Kernel choices that change the last bits of results (the Aliev–Panfilov
//! [`Kernel`](crate::ionic::Kernel)) are made from this identity, never from a timing at
//! start-up, so that the same machine always gives the same bits. It is read once per
//! process (`CPUID` on x86-64 through `raw-cpuid`; other architectures report an
//! unknown vendor) and recorded in `summary.json` and the benchmark output.

use std::sync::OnceLock;

use serde::Serialize;

use crate::error::{Error, Result};

/// Most threads a thread count of the crate may ask for (`cardiomech rigid --threads`,
/// `RAYON_NUM_THREADS`, [`crate::sweep::SweepOptions`]): beyond it a request is refused
/// with an error instead of spawning thousands of OS threads (seconds to minutes of
/// start-up on the two-core machines of this project, and no speed).
pub const MAX_THREADS: usize = 1024;

/// Refuses a thread count of 0 or above [`MAX_THREADS`], naming it `what` (the flag or
/// variable the user wrote).
///
/// # Errors
/// [`Error::InvalidParameter`] naming `what` and the limit.
pub fn ensure_threads(what: &'static str, n: usize) -> Result<()> {
    if (1..=MAX_THREADS).contains(&n) {
        Ok(())
    } else {
        Err(Error::InvalidParameter {
            name: what,
            value: n as f64,
            reason: "a thread count must lie between 1 and 1024 (host::MAX_THREADS)",
        })
    }
}

/// `x` with three significant digits, in exponent form when large (`2.38e9`).
fn short(x: f64) -> String {
    if x < 1e4 {
        format!("{x:.3}")
    } else {
        format!("{x:.2e}")
    }
}

/// The memory the operating system says is available to a new allocation
/// (`MemAvailable` of `/proc/meminfo`, in bytes), or `None` where it is not known.
pub fn available_memory() -> Option<u64> {
    let text = std::fs::read_to_string("/proc/meminfo").ok()?;
    let line = text.lines().find(|l| l.starts_with("MemAvailable:"))?;
    let kib: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    kib.checked_mul(1024)
}

/// Refuses, before anything is allocated, a job whose memory estimate (`nodes` nodes of
/// `bytes_per_node` bytes each, the documented estimate of the job) exceeds what is
/// available ([`available_memory`]; not checked where unknown) or overflows;
/// `what` names the job and the keys that size it, for the message.
///
/// # Errors
/// [`Error::Config`] with the estimate, what is available and `what`.
pub fn ensure_memory(what: &str, nodes: u64, bytes_per_node: u64) -> Result<()> {
    let gib = |b: u64| short(b as f64 / f64::from(1u32 << 30));
    let Some(needed) = nodes.checked_mul(bytes_per_node) else {
        return Err(Error::Config(format!(
            "{what}: {} of them overflow any memory estimate",
            short(nodes as f64)
        )));
    };
    match available_memory() {
        Some(available) if needed > available => Err(Error::Config(format!(
            "{what}: about {} GiB needed ({} x {bytes_per_node} bytes), {} GiB available",
            gib(needed),
            short(nodes as f64),
            gib(available)
        ))),
        _ => Ok(()),
    }
}

/// CPU vendors the kernel table distinguishes.
#[derive(Clone, Copy, Debug, PartialEq, Eq, Hash, Serialize)]
#[serde(rename_all = "lowercase")]
pub enum Vendor {
    /// `GenuineIntel`.
    Intel,
    /// `AuthenticAMD` (and `HygonGenuine`, the same cores).
    Amd,
    /// Anything else (including every non-x86 CPU).
    Other,
}

/// Vendor, family and model of a CPU (`CPUID` leaf 1 with the extended fields folded in,
/// as `/proc/cpuinfo` shows them) and its brand string.
#[derive(Clone, Debug, PartialEq, Eq, Hash, Serialize)]
pub struct Cpu {
    /// The vendor.
    pub vendor: Vendor,
    /// Family (e.g. 25 = 0x19 for AMD Zen 3 and Zen 4, 6 for Intel's server cores).
    pub family: u32,
    /// Model within the family (e.g. 17 for AMD EPYC Zen 4 "Genoa").
    pub model: u32,
    /// The brand string (`lscpu`'s "Model name"), or the architecture's name.
    pub model_name: String,
}

impl Cpu {
    /// The CPU this process runs on (read once, then cached).
    pub fn host() -> &'static Cpu {
        static HOST: OnceLock<Cpu> = OnceLock::new();
        HOST.get_or_init(read_host)
    }

    /// `"vendor family/model (model name)"`, for messages and benchmark headers.
    pub fn describe(&self) -> String {
        format!(
            "{:?} family {} model {} ({})",
            self.vendor, self.family, self.model, self.model_name
        )
    }
}

#[cfg(target_arch = "x86_64")]
fn read_host() -> Cpu {
    let cpuid = raw_cpuid::CpuId::new();
    let vendor = match cpuid.get_vendor_info().as_ref().map(|v| v.as_str()) {
        Some("GenuineIntel") => Vendor::Intel,
        Some("AuthenticAMD" | "HygonGenuine") => Vendor::Amd,
        _ => Vendor::Other,
    };
    let (family, model) = cpuid.get_feature_info().map_or((0, 0), |f| {
        (u32::from(f.family_id()), u32::from(f.model_id()))
    });
    let model_name = cpuid
        .get_processor_brand_string()
        .map_or_else(|| "x86_64".to_string(), |b| b.as_str().trim().to_string());
    Cpu {
        vendor,
        family,
        model,
        model_name,
    }
}

#[cfg(not(target_arch = "x86_64"))]
fn read_host() -> Cpu {
    Cpu {
        vendor: Vendor::Other,
        family: 0,
        model: 0,
        model_name: std::env::consts::ARCH.to_string(),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn thread_counts_are_bounded() {
        assert!(ensure_threads("--threads", 1).is_ok());
        assert!(ensure_threads("--threads", MAX_THREADS).is_ok());
        assert_eq!(
            MAX_THREADS.to_string(),
            "1024",
            "the limit the messages state"
        );
        for n in [0, MAX_THREADS + 1, usize::MAX] {
            let e = ensure_threads("--threads", n).unwrap_err().to_string();
            assert!(
                e.contains("--threads") && e.contains("between 1 and 1024"),
                "{e}"
            );
        }
    }

    #[test]
    fn memory_estimates_beyond_the_machine_are_refused() {
        assert!(ensure_memory("small", 1000, 100).is_ok());
        let e = ensure_memory("[tissue.grid] nx x ny", u64::MAX / 2, 1024).unwrap_err();
        assert!(e.to_string().contains("[tissue.grid] nx x ny"), "{e}");
        if let Some(available) = available_memory() {
            assert!(available > 0);
            assert!(ensure_memory("job", available / 8 + 1, 8).is_err());
            assert!(ensure_memory("job", available / 16, 8).is_ok());
        }
    }

    #[test]
    fn host_is_read_once_and_described() {
        let cpu = Cpu::host();
        assert!(std::ptr::eq(cpu, Cpu::host()));
        assert!(!cpu.model_name.is_empty());
        assert!(cpu.describe().contains(&cpu.model_name));
    }
}
