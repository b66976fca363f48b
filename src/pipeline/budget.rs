//! What a run will cost before it starts: the stiffness-table breakpoints it will stop
//! at, the samples it will keep, and the bytes of memory and output files they take. A
//! run past the limit is refused with the estimate and the flag that raises the limit,
//! instead of growing until the allocator aborts (issue 21: `--t-end 1e9s` asked for
//! 4.3 GB of breakpoints, `--rate 1e12Hz` and `gearc stiffness --t-end 1e9s` for
//! terabytes, and ended with exit 134).

use crate::assemble::EquationSystem;
use crate::simulate::SimOptions;

/// The default limit on a run's estimated memory and on its output files, bytes (4 GiB):
/// 100x the thesis's 3 s run at 10 kHz, a sixth of the reference machine's memory.
pub const DEFAULT_SIZE_LIMIT: f64 = 4.0 * 1024.0 * 1024.0 * 1024.0;

/// The default sample memory above which `gearc simulate` streams a run's samples to
/// disk instead of holding them (256 MiB: ten outputs of a 300 s run at 10 kHz), so such
/// a run is limited by disk, not memory.
pub const DEFAULT_STREAM_ABOVE: f64 = 256.0 * 1024.0 * 1024.0;

/// Columns of samples a streamed run holds at once: time and one output, and the
/// summary's work on that output (spectra, condition indicators), as measured: a
/// streamed run of 2,000,001 samples peaked at 15 columns' worth over the process's
/// 18 MB, the chunk buffers included.
const STREAMED_COLUMNS_IN_MEMORY: f64 = 16.0;

/// Bytes a streamed run holds for the chunks of rows it writes the files from (a chunk,
/// its record batch and a Parquet row group of about 16 MiB each).
const STREAMED_CHUNK_BYTES: f64 = 64.0 * 1024.0 * 1024.0;

/// Bytes a value takes in memory.
const VALUE_BYTES: f64 = 8.0;

/// Bytes a value takes on disk: the Arrow IPC copy (8) plus its CSV text (at most 24).
const FILE_BYTES_PER_VALUE: f64 = 32.0;

/// The estimated cost of a run, in counts and bytes (floating point, so an absurd run
/// cannot overflow the estimate itself).
#[derive(Clone, Debug, PartialEq)]
pub struct Estimate {
    /// Stiffness-table jumps the integration will stop at.
    pub breakpoints: f64,
    /// Samples per column.
    pub samples: f64,
    /// Columns kept (time and each output, or each table).
    pub columns: usize,
    /// Memory for breakpoints and samples, bytes.
    pub memory: f64,
    /// Output files, bytes.
    pub files: f64,
}

/// A run whose estimate exceeds the limit.
#[derive(Debug, Clone, PartialEq)]
pub struct TooLarge {
    /// The estimate.
    pub estimate: Estimate,
    /// The limit it exceeds, bytes.
    pub limit: f64,
}

impl std::fmt::Display for TooLarge {
    fn fmt(&self, f: &mut std::fmt::Formatter<'_>) -> std::fmt::Result {
        let e = &self.estimate;
        write!(
            f,
            "this run would need about {} of memory and {} of output files ({:.3e} \
             stiffness-table breakpoints, {:.3e} samples x {} columns), over the limit of {}: \
             ask for less (a shorter end time, a lower rate, a smaller grid), or raise the \
             limit with --size-limit {}",
            bytes(e.memory),
            bytes(e.files),
            e.breakpoints,
            e.samples,
            e.columns,
            bytes(self.limit),
            bytes(e.memory.max(e.files) * 1.1).replace(' ', "")
        )
    }
}

impl std::error::Error for TooLarge {}

/// A byte count for people: `4.0 GiB`, `512 KiB`, `3.2 TiB`.
pub fn bytes(b: f64) -> String {
    const UNITS: [&str; 7] = ["B", "KiB", "MiB", "GiB", "TiB", "PiB", "EiB"];
    let mut v = b.max(0.0);
    let mut i = 0;
    while v >= 1024.0 && i + 1 < UNITS.len() {
        v /= 1024.0;
        i += 1;
    }
    if i == 0 {
        format!("{v:.0} B")
    } else {
        format!("{v:.1} {}", UNITS[i])
    }
}

/// Samples of a run of `t_end` s at `rate` Hz (both ends included).
pub fn sample_count(t_end: f64, rate: f64) -> f64 {
    (t_end * rate).floor() + 1.0
}

impl Estimate {
    /// The cost of integrating `system` with `sim`: one stop per table jump per period
    /// of every turning mesh, and every output sampled at `sim.rate`.
    pub fn of_run(system: &EquationSystem, sim: &SimOptions) -> Estimate {
        let breakpoints: f64 = system
            .tables
            .iter()
            .zip(&system.mesh_kinematics)
            .filter(|(_, k)| k.frequency > 0.0)
            .map(|(t, k)| t.jumps().len() as f64 * (sim.t_end * k.frequency / t.period + 1.0))
            .sum();
        let samples = sample_count(sim.t_end, sim.rate);
        let columns = system.outputs.len() + 1;
        Estimate {
            breakpoints,
            samples,
            columns,
            memory: (breakpoints + samples * columns as f64) * VALUE_BYTES,
            files: samples * columns as f64 * FILE_BYTES_PER_VALUE,
        }
    }

    /// The cost of a table of `columns` columns of `samples` values (`gearc stiffness`).
    pub fn of_table(samples: f64, columns: usize) -> Estimate {
        Estimate {
            breakpoints: 0.0,
            samples,
            columns,
            memory: samples * columns as f64 * VALUE_BYTES,
            files: samples * columns as f64 * FILE_BYTES_PER_VALUE,
        }
    }

    /// The memory the samples take when held, bytes: whether a run streams them.
    pub fn sample_memory(&self) -> f64 {
        self.samples * self.columns as f64 * VALUE_BYTES
    }

    /// The same run with its samples streamed to disk: memory for the breakpoints and a
    /// few columns at a time, files for the outputs plus the samples' spool beside them.
    pub fn streamed(&self) -> Estimate {
        Estimate {
            memory: (self.breakpoints + self.samples * STREAMED_COLUMNS_IN_MEMORY) * VALUE_BYTES
                + STREAMED_CHUNK_BYTES,
            files: self.files + self.sample_memory(),
            ..self.clone()
        }
    }

    /// Refuses an estimate whose memory or files exceed `limit` bytes (a NaN estimate,
    /// from an absurd model, is refused too).
    pub fn check(&self, limit: f64) -> Result<(), TooLarge> {
        let worst = self.memory.max(self.files);
        if worst <= limit && !self.memory.is_nan() && !self.files.is_nan() {
            Ok(())
        } else {
            Err(TooLarge {
                estimate: self.clone(),
                limit,
            })
        }
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn tables_past_the_limit_are_refused_with_the_flag() {
        let small = Estimate::of_table(sample_count(3.0, 20e3), 7);
        assert!(small.check(DEFAULT_SIZE_LIMIT).is_ok());
        let huge = Estimate::of_table(sample_count(1e9, 20e3), 7);
        let e = huge.check(DEFAULT_SIZE_LIMIT).unwrap_err();
        let m = e.to_string();
        assert!(m.contains("--size-limit"), "{m}");
        assert!(m.contains("TiB") || m.contains("PiB"), "{m}");
        assert!(Estimate::of_table(f64::NAN, 2)
            .check(DEFAULT_SIZE_LIMIT)
            .is_err());
    }

    #[test]
    fn a_streamed_run_needs_disk_rather_than_memory() {
        let held = Estimate::of_table(sample_count(100.0, 1e6), 40);
        let streamed = held.streamed();
        assert!(held.sample_memory() > DEFAULT_STREAM_ABOVE);
        assert!(streamed.memory < held.memory / 2.0);
        assert!(streamed.files > held.files);
        assert!(streamed.check(DEFAULT_SIZE_LIMIT).is_err());
        assert!(streamed.check(streamed.files).is_ok());
    }

    #[test]
    fn byte_counts_read_well() {
        assert_eq!(bytes(512.0), "512 B");
        assert_eq!(bytes(DEFAULT_SIZE_LIMIT), "4.0 GiB");
        assert_eq!(bytes(1.5 * 1024.0 * 1024.0), "1.5 MiB");
    }
}
