//! The timings file `evaluate --timings` writes and `submerge bench` reads, and the peak
//! memory of this process.

use serde::{Deserialize, Serialize};

/// The peak resident memory of this process in bytes (`VmHWM`), where the system reports it
/// (Linux); memory-mapped file pages that were read count too.
pub fn peak_memory_bytes() -> Option<u64> {
    let status = std::fs::read_to_string("/proc/self/status").ok()?;
    let line = status.lines().find(|l| l.starts_with("VmHWM:"))?;
    let kb: u64 = line.split_whitespace().nth(1)?.parse().ok()?;
    Some(kb * 1024)
}

/// One step of a run and its wall-clock time.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct StageTime {
    /// The step, e.g. `read trajectory` or `S_vpr NAME`.
    pub stage: String,
    /// Seconds it took.
    pub seconds: f64,
}

/// What `evaluate --timings` writes: the steps in the order they ran, the whole run, and
/// the peak memory.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct Timings {
    /// The steps.
    pub stages: Vec<StageTime>,
    /// Seconds from start to finish of the command.
    pub total_seconds: f64,
    /// Peak resident memory in bytes, where the system reports it.
    pub peak_memory_bytes: Option<u64>,
    /// Worker threads.
    pub threads: usize,
    /// The kernel of the screening products that ran (`bf16-amx`, `bf16-emulated`, `f32`,
    /// `f64`; see [`submerge_core::distances::Kernel`]).
    #[serde(default)]
    pub screening: Option<String>,
    /// What each screening found, in the order they ran.
    #[serde(default)]
    pub screenings: Vec<submerge_core::distances::ScreeningStats>,
}
