//! Parameter sweeps: a grid of cases and parameter values, run in parallel, resumable,
//! shardable.
//!
//! Each run has a canonical key (`case=8;crack=0.25`). Finished runs are appended to
//! `results.csv` one row at a time (see [`crate::output::ResultsTable`]: a row is on disk
//! before the next starts, and a killed sweep leaves at most one partial line, which is
//! discarded on resume). Re-running the same sweep skips every key already finished
//! (status ok); a failing run is recorded with its error, the sweep goes on, and a re-run
//! tries it again. The folder is locked while a sweep writes it, and `sweep.json`
//! records the grid (size and hash), the shard, the settings and the units, so shards
//! are merged only with their siblings.
//!
//! * this file: grids, shards and their keys;
//! * [`plan`], one check of the model, cases, names and settings before any run;
//! * [`run`], the parallel runs into the table;
//! * [`record`], the `sweep.json` record;
//! * [`report`], `results.arrow` and `trends/` from the typed table in memory;
//! * [`merge`], joining shards;
//! * [`status`], which runs and shards of a sweep are done, failed or missing.

mod error;
pub mod merge;
pub mod plan;
pub mod record;
pub mod report;
pub mod run;
pub mod status;

pub use error::{ErrorKind, SweepError};
pub use merge::merge_tables;
pub use plan::{plan, Plan};
pub use run::{run_sweep, SweepOptions, SweepReport};

/// One swept parameter and its values (as text, so units pass through to `--set`).
#[derive(Clone, Debug, PartialEq)]
pub struct Axis {
    /// Parameter path (`crack`, `sun_bearing.clearance`).
    pub name: String,
    /// Its values, in order.
    pub values: Vec<String>,
}

/// Formats a grid value without floating-point noise from the stepping.
fn tidy(v: f64) -> String {
    let r = format!("{:.12e}", v);
    let x: f64 = r.parse().unwrap_or(v);
    format!("{x}")
}

/// Parses `name=start:step:stop` (inclusive, numbers) or `name=v1,v2,...` (any values).
pub fn parse_axis(spec: &str) -> Result<Axis, SweepError> {
    parse_axis_text(spec).map_err(SweepError::Argument)
}

fn parse_axis_text(spec: &str) -> Result<Axis, String> {
    let (name, rest) = spec.split_once('=').ok_or_else(|| {
        format!("--param expects NAME=START:STEP:STOP or NAME=V1,V2,..., got `{spec}`")
    })?;
    let name = name.trim().to_string();
    if name.is_empty() {
        return Err(format!("--param `{spec}` has no parameter name"));
    }
    let rest = rest.trim();
    let values = if rest.contains(':') {
        let parts: Vec<&str> = rest.split(':').collect();
        if parts.len() != 3 {
            return Err(format!(
                "--param {name}: a range is START:STEP:STOP, got `{rest}`"
            ));
        }
        let num = |s: &str| {
            s.trim()
                .parse::<f64>()
                .ok()
                .filter(|v| v.is_finite())
                .ok_or_else(|| format!("--param {name}: `{s}` is not a number"))
        };
        let (a, h, b) = (num(parts[0])?, num(parts[1])?, num(parts[2])?);
        if h <= 0.0 || b < a {
            return Err(format!(
                "--param {name}: need STEP > 0 and STOP >= START, got {a}:{h}:{b}"
            ));
        }
        let n = ((b - a) / h + 1e-9).floor() as usize + 1;
        if n > 1_000_000 {
            return Err(format!("--param {name}: {n} values is too many"));
        }
        (0..n).map(|i| tidy(a + i as f64 * h)).collect()
    } else {
        rest.split(',')
            .map(|s| s.trim().to_string())
            .filter(|s| !s.is_empty())
            .collect::<Vec<_>>()
    };
    if values.is_empty() {
        return Err(format!("--param {name} has no values"));
    }
    let number = |v: &str| {
        v.split_whitespace()
            .next()
            .and_then(|n| n.parse::<f64>().ok())
    };
    if let Some(bad) = values
        .iter()
        .find(|v| number(v).is_some_and(|x| !x.is_finite()))
    {
        return Err(format!("--param {name}: `{bad}` is not a finite number"));
    }
    Ok(Axis { name, values })
}

/// Parses `1..8`, `1,3,8` or a single case name.
pub fn parse_cases(spec: &str) -> Result<Vec<String>, SweepError> {
    parse_cases_text(spec).map_err(SweepError::Argument)
}

fn parse_cases_text(spec: &str) -> Result<Vec<String>, String> {
    if let Some((a, b)) = spec.split_once("..") {
        let a: i64 = a
            .trim()
            .parse()
            .map_err(|_| format!("--cases: `{a}` is not a number"))?;
        let b: i64 = b
            .trim()
            .parse()
            .map_err(|_| format!("--cases: `{b}` is not a number"))?;
        if b < a {
            return Err(format!("--cases {spec}: the range is empty"));
        }
        return Ok((a..=b).map(|c| c.to_string()).collect());
    }
    let v: Vec<String> = spec
        .split(',')
        .map(|s| s.trim().to_string())
        .filter(|s| !s.is_empty())
        .collect();
    if v.is_empty() {
        return Err("--cases is empty".into());
    }
    Ok(v)
}

/// One point of the grid.
#[derive(Clone, Debug, PartialEq)]
pub struct RunSpec {
    /// Case, if cases are swept.
    pub case: Option<String>,
    /// Parameter values, in axis order.
    pub sets: Vec<(String, String)>,
}

impl RunSpec {
    /// The canonical key: `case=8;crack=0.25`.
    pub fn key(&self) -> String {
        let mut parts = Vec::new();
        if let Some(c) = &self.case {
            parts.push(format!("case={c}"));
        }
        for (k, v) in &self.sets {
            parts.push(format!("{k}={v}"));
        }
        parts.join(";")
    }
}

/// The full grid: cases (outermost) x axis 1 x axis 2 ...
pub fn grid(cases: &[Option<String>], axes: &[Axis]) -> Vec<RunSpec> {
    let mut out = Vec::new();
    for case in cases {
        let mut combos: Vec<Vec<(String, String)>> = vec![vec![]];
        for ax in axes {
            let mut next = Vec::new();
            for c in &combos {
                for v in &ax.values {
                    let mut c2 = c.clone();
                    c2.push((ax.name.clone(), v.clone()));
                    next.push(c2);
                }
            }
            combos = next;
        }
        for sets in combos {
            out.push(RunSpec {
                case: case.clone(),
                sets,
            });
        }
    }
    out
}

/// Parses `K/N` (1-based K).
pub fn parse_shard(spec: &str) -> Result<(usize, usize), SweepError> {
    parse_shard_text(spec).map_err(SweepError::Argument)
}

fn parse_shard_text(spec: &str) -> Result<(usize, usize), String> {
    let (k, n) = spec
        .split_once('/')
        .ok_or_else(|| format!("--shard expects K/N (e.g. 2/8), got `{spec}`"))?;
    let k: usize = k
        .trim()
        .parse()
        .map_err(|_| format!("--shard: `{k}` is not a number"))?;
    let n: usize = n
        .trim()
        .parse()
        .map_err(|_| format!("--shard: `{n}` is not a number"))?;
    if n == 0 || k == 0 || k > n {
        return Err(format!("--shard {spec}: need 1 <= K <= N"));
    }
    Ok((k, n))
}

/// The runs of shard K of N: every N-th run of the grid, starting at K - 1.
pub fn shard(runs: Vec<RunSpec>, k: usize, n: usize) -> Vec<RunSpec> {
    runs.into_iter()
        .enumerate()
        .filter(|(i, _)| i % n == k - 1)
        .map(|(_, r)| r)
        .collect()
}

/// How many runs shard K of N holds in a grid of `runs` (what [`shard`] keeps).
pub fn shard_size(runs: usize, k: usize, n: usize) -> usize {
    if n == 0 || k == 0 || k > runs {
        0
    } else {
        (runs - k) / n + 1
    }
}

/// A stable 64-bit hash (FNV-1a) of the grid's keys in order, as 16 hex digits: the
/// same grid gives the same hash on every machine and build, so shards can be matched.
pub fn grid_hash(runs: &[RunSpec]) -> String {
    let mut h: u64 = 0xcbf2_9ce4_8422_2325;
    for r in runs {
        for b in r.key().bytes().chain(std::iter::once(b'\n')) {
            h ^= u64::from(b);
            h = h.wrapping_mul(0x0100_0000_01b3);
        }
    }
    format!("{h:016x}")
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn parses_ranges_lists_cases_and_shards() {
        let a = parse_axis("crack=0:0.005:0.5").unwrap();
        assert_eq!(a.values.len(), 101);
        assert_eq!(a.values[1], "0.005");
        assert_eq!(a.values[100], "0.5");
        assert_eq!(a.values[3], "0.015");
        let b = parse_axis("sun_bearing.clearance=0 mm, 0.08 mm").unwrap();
        assert_eq!(b.values, vec!["0 mm", "0.08 mm"]);
        assert!(parse_axis("crack").is_err());
        assert!(parse_axis("crack=1:0:2").is_err());
        assert!(parse_axis("crack=0,NaN").is_err());
        assert!(parse_axis("crack=0,inf mm").is_err());
        assert_eq!(parse_cases("1..8").unwrap().len(), 8);
        assert_eq!(parse_cases("1,3").unwrap(), vec!["1", "3"]);
        assert_eq!(parse_shard("2/8").unwrap(), (2, 8));
        assert!(parse_shard("9/8").is_err());
    }

    #[test]
    fn grid_and_shards_partition_the_runs() {
        let axes = vec![
            parse_axis("crack=0,0.5").unwrap(),
            parse_axis("k=1,2,3").unwrap(),
        ];
        let cases = vec![Some("1".to_string()), Some("8".to_string())];
        let g = grid(&cases, &axes);
        assert_eq!(g.len(), 12);
        assert_eq!(g[0].key(), "case=1;crack=0;k=1");
        let mut keys: Vec<String> = (1..=3)
            .flat_map(|k| shard(g.clone(), k, 3))
            .map(|r| r.key())
            .collect();
        keys.sort();
        for k in 1..=5 {
            assert_eq!(shard(g.clone(), k, 5).len(), shard_size(g.len(), k, 5));
        }
        assert_eq!(shard_size(3, 4, 4), 0);
        let mut all: Vec<String> = g.iter().map(|r| r.key()).collect();
        all.sort();
        assert_eq!(keys, all);
    }
}
