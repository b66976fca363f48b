//! Labelled datasets of sensor records for fault-detection studies (`gearc dataset`,
//! docs/signals.md): a sampling plan over named parameters (random or Latin hypercube,
//! seeded), one fixed-length run per sample with its own noise seed, and one row per
//! sample (labels, parameters, indicators, each recorded signal as a list) in
//! `dataset.parquet`, described by `manifest.json`.
//!
//! * `plan`: the parameters' ranges, the sampling and the per-sample values and seeds,
//!   which depend only on the master seed, the sample count and the sample's index.
//! * `run`: the runs in parallel, each finished sample written as a part file (so a
//!   killed run resumes where it stopped), then the table assembled from the parts.
//! * `table`: the Parquet file.

mod plan;
mod run;
mod table;

pub use plan::{parse_range, parse_shard, Plan, Range, Sample, Sampling};
pub use run::{run_dataset, DatasetError, DatasetOptions, DatasetReport};

/// A stable 64-bit hash (FNV-1a) of bytes, as 16 hex digits: the model file's identity in
/// the manifest, the same on every machine.
pub fn fnv_hex(bytes: &[u8]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for &b in bytes {
        h ^= u64::from(b);
        h = h.wrapping_mul(0x0100_0000_01b3);
    }
    format!("{h:016x}")
}
