//! `sweep.json`, beside each `results.csv`: what the table is a part of (the whole grid's
//! size and hash, the shard K/N), the run settings, each column's unit and the columns
//! to plot, so `gearc merge` can tell a missing shard, a shard of another grid or a
//! table of other settings, and write the same files as `gearc sweep`.

use serde::{Deserialize, Serialize};
use std::collections::BTreeMap;
use std::path::Path;

/// The record's file name.
pub const RECORD_FILE: &str = "sweep.json";

/// What a results table is part of.
#[derive(Clone, Debug, PartialEq, Serialize, Deserialize)]
pub struct SweepRecord {
    /// Format version of this record.
    pub version: u32,
    /// The model file, as given.
    pub model: String,
    /// Runs in the whole grid (all shards).
    pub grid_runs: usize,
    /// [`super::grid_hash`] of the whole grid.
    pub grid_hash: String,
    /// The shard, `[K, N]` (1-based K), if the sweep is sharded.
    pub shard: Option<[usize; 2]>,
    /// The run settings: rtol, atol, t_end (s), rate (Hz).
    pub settings: BTreeMap<String, f64>,
    /// Each column's unit (empty for text columns and counts).
    pub units: BTreeMap<String, String>,
    /// The swept parameter the trends are plotted against, if any.
    pub trend_axis: Option<String>,
    /// The outputs whose trends are plotted.
    pub trend_outputs: Vec<String>,
    /// Each case's doc string, by case name, for the trend legends (absent in records
    /// written before it existed).
    #[serde(default)]
    pub case_docs: BTreeMap<String, String>,
    /// The case of the runs without a case column value (the model's default case, when
    /// the sweep names no cases), for the legends.
    #[serde(default)]
    pub default_case: Option<String>,
}

impl SweepRecord {
    /// The shard as people write it: `shard 2/8 of a 808-run grid`, or `a 808-run grid`.
    pub fn describe(&self) -> String {
        let grid = format!("a {}-run grid ({})", self.grid_runs, self.grid_hash);
        match self.shard {
            Some([k, n]) => format!("shard {k}/{n} of {grid}"),
            None => format!("the whole of {grid}"),
        }
    }

    /// Reads the record in `dir`, `None` when there is none (a table written before
    /// records existed).
    pub fn read(dir: &Path) -> Result<Option<SweepRecord>, String> {
        let path = dir.join(RECORD_FILE);
        match std::fs::read_to_string(&path) {
            Ok(text) => serde_json::from_str(&text)
                .map(Some)
                .map_err(|e| format!("{}: {e}", path.display())),
            Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
            Err(e) => Err(format!("{}: {e}", path.display())),
        }
    }

    /// Writes the record to `dir` (through a temporary file, renamed into place).
    pub fn write(&self, dir: &Path) -> std::io::Result<()> {
        let text = serde_json::to_string_pretty(self).map_err(std::io::Error::other)?;
        let tmp = dir.join(format!("{RECORD_FILE}.partial"));
        std::fs::write(&tmp, text + "\n")?;
        std::fs::rename(&tmp, dir.join(RECORD_FILE))
    }
}
