//! The machine a process runs on: the CPU's identity (vendor, family, model, brand
//! string), the limits every thread count and every large allocation of the crate is
//! checked against ([`MAX_THREADS`], [`ensure_memory`]), and an allocator that puts large
//! blocks on cache-line boundaries for the vector kernels ([`CacheLineAligned`]).
//!
//! # The CPU
//!
//! Kernel choices that change the last bits of results (the Aliev–Panfilov
//! [`Kernel`](crate::ionic::Kernel)) are made from this identity, never from a timing at
//! start-up, so that the same machine always gives the same bits. It is read once per
//! process (`CPUID` on x86-64 through `raw-cpuid`; other architectures report an
//! unknown vendor) and recorded in `summary.json` and the benchmark output.

use std::alloc::{GlobalAlloc, Layout, System};
use std::sync::OnceLock;

use serde::Serialize;

use crate::error::{Error, Result};

/// A global allocator that starts every block of at least [`CacheLineAligned::FROM_BYTES`]
/// bytes on a 64-byte boundary (a cache line, and an AVX-512 vector), and otherwise is
/// the system allocator. Install it in a binary with
///
/// ```ignore
/// #[global_allocator]
/// static ALLOCATOR: cardiomech::host::CacheLineAligned = cardiomech::host::CacheLineAligned;
/// ```
///
/// as the `cardiomech` program does. The system allocator gives a large `Vec<f64>` 16
/// bytes past a 64-byte boundary (glibc's `malloc`), so that every vector load and store
/// of the kernels' rows is split across two cache lines. Aligned, the rows of a 200-wide
/// field start on a line (200 values of 8 bytes are 25 lines). It changes no bit of any
/// result (the computation does not depend on addresses); on AMD EPYC Zen 5 it makes a
/// coupled run's electrics faster (`docs/electrics.md` §10, session 22).
///
/// This is the crate's second `unsafe`: [`GlobalAlloc`] is an unsafe trait. Each method
/// passes its arguments to [`System`] with the alignment raised by
/// [`CacheLineAligned::layout`], a function of the layout alone, so that a block is
/// always freed and resized with the layout it was allocated with; a `realloc` across
/// [`CacheLineAligned::FROM_BYTES`] allocates, copies and frees.
#[derive(Clone, Copy, Debug, Default)]
pub struct CacheLineAligned;

impl CacheLineAligned {
    /// The smallest block that is aligned (bytes): below it, the alignment asked for.
    pub const FROM_BYTES: usize = 1024;
    /// The alignment of blocks of at least [`CacheLineAligned::FROM_BYTES`] bytes.
    pub const ALIGN: usize = 64;

    /// The layout the system allocator is asked for: `layout` with its alignment raised
    /// to [`CacheLineAligned::ALIGN`] if it has at least
    /// [`CacheLineAligned::FROM_BYTES`] bytes.
    pub fn layout(layout: Layout) -> Layout {
        if layout.size() >= Self::FROM_BYTES {
            layout.align_to(Self::ALIGN).unwrap_or(layout)
        } else {
            layout
        }
    }
}

// SAFETY: every call is the system allocator's with the layout mapped by
// `CacheLineAligned::layout`, which keeps the size and only raises the alignment (so the
// block satisfies the caller's layout) and depends on the layout alone (so `dealloc`
// and `realloc` see the layout the block was allocated with, as `System` requires).
unsafe impl GlobalAlloc for CacheLineAligned {
    unsafe fn alloc(&self, layout: Layout) -> *mut u8 {
        // SAFETY: the caller's contract (non-zero size), unchanged by the mapping.
        unsafe { System.alloc(Self::layout(layout)) }
    }

    unsafe fn alloc_zeroed(&self, layout: Layout) -> *mut u8 {
        // SAFETY: as `alloc`.
        unsafe { System.alloc_zeroed(Self::layout(layout)) }
    }

    unsafe fn dealloc(&self, ptr: *mut u8, layout: Layout) {
        // SAFETY: `ptr` was allocated by this allocator with `layout`, hence by
        // `System` with `Self::layout(layout)`.
        unsafe { System.dealloc(ptr, Self::layout(layout)) }
    }

    unsafe fn realloc(&self, ptr: *mut u8, layout: Layout, new_size: usize) -> *mut u8 {
        let Ok(new_layout) = Layout::from_size_align(new_size, layout.align()) else {
            return std::ptr::null_mut();
        };
        let (old, new) = (Self::layout(layout), Self::layout(new_layout));
        if old.align() == new.align() {
            // SAFETY: `ptr` was allocated by `System` with `old`, and the block it
            // returns has the alignment `new` asks for: the one `dealloc` will map
            // `new_layout` to.
            return unsafe { System.realloc(ptr, old, new_size) };
        }
        // Across `FROM_BYTES` the alignments differ. SAFETY: a new block of the new
        // layout (non-zero size: the caller's contract), the old block's first bytes
        // copied into it (both valid for that many bytes, and distinct blocks), then the
        // old block freed with its own layout; on failure the old block is left as it
        // was, as `realloc` requires.
        unsafe {
            let new = self.alloc(new_layout);
            if !new.is_null() {
                std::ptr::copy_nonoverlapping(ptr, new, layout.size().min(new_size));
                self.dealloc(ptr, layout);
            }
            new
        }
    }
}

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
