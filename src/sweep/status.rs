//! `gearc sweep --status DIR...`: which shards of a sweep are done, running, failed,
//! incomplete or missing, from each folder's `sweep.json` (the grid's size and hash, the
//! shard K/N) and the complete rows of its `results.csv`, read-only. A shard is done
//! when every run of its slice has an ok row; the report says which shards to run
//! again (re-running a shard into its folder skips its finished runs), so a user or a
//! merge job knows what to re-submit.

use super::record::SweepRecord;
use super::{shard_size, SweepError};
use crate::output::{lock_holder, ResultsTable, Value};
use std::collections::{BTreeMap, BTreeSet};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// One shard's state, over every folder given that holds it.
#[derive(Clone, Debug, PartialEq)]
pub struct ShardStatus {
    /// The shard, 1-based.
    pub k: usize,
    /// Shards in the sweep (1 when it is not sharded).
    pub n: usize,
    /// The folders that hold it.
    pub folders: Vec<PathBuf>,
    /// Runs in its slice of the grid.
    pub expected: usize,
    /// Runs with an ok row.
    pub ok: usize,
    /// Runs recorded only as failed: key and error.
    pub failed: Vec<(String, String)>,
    /// Who writes one of its folders now, if anyone.
    pub running: Option<String>,
}

impl ShardStatus {
    /// Runs of its slice with no row at all.
    pub fn not_run(&self) -> usize {
        self.expected.saturating_sub(self.ok + self.failed.len())
    }

    /// Every run of the slice has an ok row, and nobody is writing it.
    pub fn done(&self) -> bool {
        self.ok >= self.expected && self.running.is_none()
    }

    fn state(&self) -> &'static str {
        if self.running.is_some() {
            "running"
        } else if self.folders.is_empty() {
            "missing"
        } else if self.done() {
            "done"
        } else if !self.failed.is_empty() {
            "failed"
        } else {
            "incomplete"
        }
    }
}

/// The state of a sweep's folders.
#[derive(Clone, Debug, PartialEq)]
pub struct SweepStatus {
    /// The grid's size and hash (`None` when no folder has a record yet).
    pub grid: Option<(usize, String)>,
    /// Every shard of the sweep, 1 to N.
    pub shards: Vec<ShardStatus>,
    /// Folders given that hold no sweep yet (no `sweep.json`): not started.
    pub not_started: Vec<PathBuf>,
    /// Folders whose table ends in a partial row (a run being written, or one killed
    /// mid-write, which a re-run redoes).
    pub partial_rows: Vec<PathBuf>,
}

impl SweepStatus {
    /// Every shard present and done.
    pub fn complete(&self) -> bool {
        self.grid.is_some() && self.shards.iter().all(ShardStatus::done)
    }

    /// The shards to run again: not done and not running now.
    pub fn to_rerun(&self) -> Vec<usize> {
        self.shards
            .iter()
            .filter(|s| !s.done() && s.running.is_none())
            .map(|s| s.k)
            .collect()
    }

    /// The report, as printed.
    pub fn render(&self) -> String {
        let mut out = String::new();
        let Some((runs, hash)) = &self.grid else {
            out.push_str("no sweep has started in the folders given (none has a sweep.json):\n");
            for d in &self.not_started {
                let _ = writeln!(out, "  {}: not started", d.display());
            }
            return out;
        };
        let n = self.shards.len();
        let _ = writeln!(
            out,
            "a {runs}-run grid ({hash}){}:",
            if n > 1 {
                format!(" in {n} shards")
            } else {
                String::new()
            }
        );
        for s in &self.shards {
            self.render_shard(&mut out, s);
        }
        for d in &self.not_started {
            let _ = writeln!(out, "  {}: not started (no sweep.json)", d.display());
        }
        for d in &self.partial_rows {
            let _ = writeln!(
                out,
                "  {}: its table ends in a partial row (a run being written, or killed \
                 mid-write; a re-run redoes it)",
                d.display()
            );
        }
        let ok: usize = self.shards.iter().map(|s| s.ok).sum();
        let failed: usize = self.shards.iter().map(|s| s.failed.len()).sum();
        let not_run: usize = self.shards.iter().map(ShardStatus::not_run).sum();
        let _ = writeln!(
            out,
            "{ok} of {runs} runs ok, {failed} failed, {not_run} not run"
        );
        let rerun = self.to_rerun();
        if self.complete() {
            out.push_str("complete: every run is ok\n");
        } else if rerun.is_empty() {
            out.push_str("not complete yet: wait for the running shards\n");
        } else if n == 1 {
            out.push_str(
                "to finish: run the same sweep into the same folder again (finished runs \
                 are skipped)\n",
            );
        } else {
            let list = rerun
                .iter()
                .map(ToString::to_string)
                .collect::<Vec<_>>()
                .join(",");
            let (what, folders, k) = match rerun.as_slice() {
                [one] => ("shard", "its folder", one.to_string()),
                _ => ("shards", "their folders", "K".to_string()),
            };
            let _ = writeln!(
                out,
                "to finish: re-run {what} {list} into {folders} (gearc sweep ... \
                 --shard {k}/{n}; finished runs are skipped), under Slurm: \
                 sbatch --array={list} <the sweep's job script>"
            );
        }
        out
    }

    fn render_shard(&self, out: &mut String, s: &ShardStatus) {
        let name = if s.n > 1 {
            format!("shard {}/{}", s.k, s.n)
        } else {
            "the sweep".to_string()
        };
        if s.folders.is_empty() {
            let _ = writeln!(out, "  {name}: missing (no folder given holds it)");
            return;
        }
        let folders = s
            .folders
            .iter()
            .map(|f| f.display().to_string())
            .collect::<Vec<_>>()
            .join(", ");
        let mut line = format!(
            "  {name}: {}, {} of {} runs ok",
            s.state(),
            s.ok,
            s.expected
        );
        if !s.failed.is_empty() {
            let _ = write!(line, ", {} failed", s.failed.len());
        }
        if s.not_run() > 0 {
            let _ = write!(line, ", {} not run", s.not_run());
        }
        let _ = write!(line, " ({folders})");
        if let Some(h) = &s.running {
            let _ = write!(line, "; written by {h}");
        }
        let _ = writeln!(out, "{line}");
        for (key, error) in s.failed.iter().take(5) {
            let short: String = error.chars().take(160).collect();
            let _ = writeln!(out, "      failed {key}: {short}");
        }
        if s.failed.len() > 5 {
            let _ = writeln!(out, "      ... and {} more", s.failed.len() - 5);
        }
    }
}

/// What one folder holds.
struct Folder {
    dir: PathBuf,
    record: SweepRecord,
    ok: BTreeSet<String>,
    failed: BTreeMap<String, String>,
    running: Option<String>,
}

fn text(v: Option<&Value>) -> Option<String> {
    match v? {
        Value::Text(s) => Some(s.clone()),
        Value::Number(x) => Some(x.to_string()),
    }
}

/// Reads one folder: `Ok(None)` when it holds no sweep yet.
fn read_folder(dir: &Path, partial_rows: &mut Vec<PathBuf>) -> Result<Option<Folder>, SweepError> {
    let table = dir.join("results.csv");
    let Some(record) = SweepRecord::read(dir).map_err(SweepError::BadInput)? else {
        if table.exists() {
            return Err(SweepError::Incompatible(format!(
                "{} has a results.csv but no sweep.json (a table from an older gearc): its \
                 shard cannot be told",
                dir.display()
            )));
        }
        return Ok(None);
    };
    let (_, rows, partial) = if table.exists() {
        ResultsTable::read_complete_rows(&table).map_err(|e| SweepError::BadInput(e.to_string()))?
    } else {
        (Vec::new(), Vec::new(), false)
    };
    if partial {
        partial_rows.push(dir.to_path_buf());
    }
    let mut ok = BTreeSet::new();
    let mut failed = BTreeMap::new();
    for r in &rows {
        let Some(key) = text(r.get("key")) else {
            continue;
        };
        if text(r.get("status")).as_deref() == Some("ok") {
            failed.remove(&key);
            ok.insert(key);
        } else if !ok.contains(&key) {
            failed.insert(key, text(r.get("error")).unwrap_or_default());
        }
    }
    Ok(Some(Folder {
        dir: dir.to_path_buf(),
        record,
        ok,
        failed,
        running: lock_holder(dir),
    }))
}

/// The state of the sweep whose folders (one per shard, or the one folder of an
/// unsharded sweep) are `dirs`. Folders of different grids, shard counts or settings
/// are an error.
pub fn sweep_status(dirs: &[PathBuf]) -> Result<SweepStatus, SweepError> {
    if dirs.is_empty() {
        return Err(SweepError::Argument(
            "--status needs the sweep's folders (one per shard)".into(),
        ));
    }
    let mut partial_rows = Vec::new();
    let mut not_started = Vec::new();
    let mut folders: Vec<Folder> = Vec::new();
    for d in dirs {
        match read_folder(d, &mut partial_rows)? {
            Some(f) => folders.push(f),
            None => not_started.push(d.clone()),
        }
    }
    let Some(first) = folders.first().map(|f| f.record.clone()) else {
        return Ok(SweepStatus {
            grid: None,
            shards: Vec::new(),
            not_started,
            partial_rows,
        });
    };
    let n = first.shard.map_or(1, |[_, n]| n);
    for f in &folders {
        let r = &f.record;
        if r.grid_hash != first.grid_hash || r.shard.map_or(1, |[_, n]| n) != n {
            return Err(SweepError::Incompatible(format!(
                "{} holds {}, but {} holds {}: give the folders of one sweep",
                f.dir.display(),
                r.describe(),
                folders[0].dir.display(),
                first.describe()
            )));
        }
        if r.settings != first.settings {
            return Err(SweepError::Incompatible(format!(
                "{} was run with other settings than {}: give the folders of one sweep",
                f.dir.display(),
                folders[0].dir.display()
            )));
        }
    }
    let shards = (1..=n)
        .map(|k| {
            let mine: Vec<&Folder> = folders
                .iter()
                .filter(|f| f.record.shard.map_or(1, |[k, _]| k) == k)
                .collect();
            let ok: BTreeSet<&String> = mine.iter().flat_map(|f| &f.ok).collect();
            let mut failed: BTreeMap<&String, &String> = BTreeMap::new();
            for f in &mine {
                failed.extend(f.failed.iter().filter(|(key, _)| !ok.contains(key)));
            }
            ShardStatus {
                k,
                n,
                folders: mine.iter().map(|f| f.dir.clone()).collect(),
                expected: shard_size(first.grid_runs, k, n),
                ok: ok.len(),
                failed: failed
                    .into_iter()
                    .map(|(k, e)| (k.clone(), e.clone()))
                    .collect(),
                running: mine.iter().find_map(|f| f.running.clone()),
            }
        })
        .collect();
    Ok(SweepStatus {
        grid: Some((first.grid_runs, first.grid_hash.clone())),
        shards,
        not_started,
        partial_rows,
    })
}
