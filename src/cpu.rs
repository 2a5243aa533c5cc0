//! The identity of the CPU a process runs on: vendor, family, model and brand string.
//!
//! Kernel choices that change the last bits of results (the Aliev–Panfilov
//! [`Kernel`](crate::ionic::Kernel)) are made from this identity, never from a timing at
//! start-up, so that the same machine always gives the same bits. It is read once per
//! process (`CPUID` on x86-64 through `raw-cpuid`; other architectures report an
//! unknown vendor) and recorded in `summary.json` and the benchmark output.

use std::sync::OnceLock;

use serde::Serialize;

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
    fn host_is_read_once_and_described() {
        let cpu = Cpu::host();
        assert!(std::ptr::eq(cpu, Cpu::host()));
        assert!(!cpu.model_name.is_empty());
        assert!(cpu.describe().contains(&cpu.model_name));
    }
}
