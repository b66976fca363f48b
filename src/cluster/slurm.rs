//! The shard of a Slurm array task (`--shard slurm`, `--shard slurm/N`,
//! `--shard slurm/A-B`) and the worker count under Slurm, from the environment
//! variables Slurm sets (passed in as a lookup, never read here).
//!
//! The rule: the stated range `A-B` (`slurm/N` is `1-N`) maps task ID `A` to shard 1 and
//! `B` to shard N = B - A + 1, so a 1-based array (`--array=1-4`, `slurm/4`) and a
//! 0-based one (`--array=0-3`, `slurm/0-3`) are both explicit. The array's declared
//! range (`SLURM_ARRAY_TASK_MIN`/`MAX`) must lie inside the stated one, so a 0-based
//! array under `slurm/4` is refused on every task rather than leaving a shard out; a
//! re-submitted task (`sbatch --array=2`) keeps its shard because N is stated. Bare
//! `slurm` takes the range from the array itself, which only a whole array starting at
//! 0 or 1 can give.

/// Environment variable names Slurm sets in an array task.
pub mod vars {
    /// This task's index in the array.
    pub const TASK_ID: &str = "SLURM_ARRAY_TASK_ID";
    /// The array's lowest index.
    pub const TASK_MIN: &str = "SLURM_ARRAY_TASK_MIN";
    /// The array's highest index.
    pub const TASK_MAX: &str = "SLURM_ARRAY_TASK_MAX";
    /// How many tasks the array has.
    pub const TASK_COUNT: &str = "SLURM_ARRAY_TASK_COUNT";
    /// The array's index step (`--array=1-7:2`).
    pub const TASK_STEP: &str = "SLURM_ARRAY_TASK_STEP";
    /// The CPUs given to each task (`--cpus-per-task`).
    pub const CPUS_PER_TASK: &str = "SLURM_CPUS_PER_TASK";
    /// Set in every Slurm job.
    pub const JOB_ID: &str = "SLURM_JOB_ID";
}

/// A shard resolved from a Slurm array task.
#[derive(Clone, Debug, PartialEq, Eq)]
pub struct SlurmShard {
    /// The shard, 1-based.
    pub k: usize,
    /// The number of shards.
    pub n: usize,
    /// How it was found, for the task's log (`SLURM_ARRAY_TASK_ID=0 of 0-3`).
    pub origin: String,
}

/// Whether `spec` asks for the shard from Slurm (`slurm`, `slurm/...`).
pub fn is_slurm_spec(spec: &str) -> bool {
    let s = spec.trim();
    s == "slurm" || s.starts_with("slurm/")
}

fn index(env: &dyn Fn(&str) -> Option<String>, name: &str) -> Result<Option<u64>, String> {
    match env(name) {
        None => Ok(None),
        Some(v) if v.trim().is_empty() => Ok(None),
        Some(v) => v
            .trim()
            .parse::<u64>()
            .map(Some)
            .map_err(|_| format!("{name}={v} is not a task index")),
    }
}

/// The stated range of `slurm/N` or `slurm/A-B`.
fn stated_range(spec: &str, rest: &str) -> Result<(u64, u64), String> {
    let num = |s: &str| {
        s.trim()
            .parse::<u64>()
            .map_err(|_| format!("--shard {spec}: `{s}` is not a whole number"))
    };
    let (a, b) = match rest.split_once('-') {
        Some((a, b)) => (num(a)?, num(b)?),
        None => {
            let n = num(rest)?;
            if n == 0 {
                return Err(format!("--shard {spec}: N must be at least 1"));
            }
            (1, n)
        }
    };
    if b < a {
        return Err(format!("--shard {spec}: the range {a}-{b} is empty"));
    }
    Ok((a, b))
}

/// The range of bare `slurm`: the array's declared one, which must be whole (step 1,
/// every index present) and start at 0 or 1.
fn declared_range(
    min: Option<u64>,
    max: Option<u64>,
    env: &dyn Fn(&str) -> Option<String>,
) -> Result<(u64, u64), String> {
    let (Some(a), Some(b)) = (min, max) else {
        return Err(format!(
            "--shard slurm: {} and {} are not set, so the array's size is unknown; \
             state it: --shard slurm/N (task IDs 1-N) or slurm/0-M",
            vars::TASK_MIN,
            vars::TASK_MAX
        ));
    };
    let state_it = "state the shards: --shard slurm/N for --array=1-N, slurm/0-M for --array=0-M";
    if let Some(step) = index(env, vars::TASK_STEP)? {
        if step != 1 {
            return Err(format!(
                "--shard slurm: the array steps by {step} ({a}-{b}:{step}), so its range is \
                 not the shards; {state_it}"
            ));
        }
    }
    if let Some(count) = index(env, vars::TASK_COUNT)? {
        if count != b - a + 1 {
            return Err(format!(
                "--shard slurm: the array has {count} tasks between {a} and {b}, not the \
                 whole range (a re-submission of some tasks?); {state_it}"
            ));
        }
    }
    if a == b {
        return Err(format!(
            "--shard slurm: the array has the one task {a} (a re-submitted task?), which \
             does not say how many shards there are; {state_it}"
        ));
    }
    if a > 1 {
        return Err(format!(
            "--shard slurm: the array starts at {a}, not 0 or 1, so it is not the whole \
             sweep; {state_it}"
        ));
    }
    Ok((a, b))
}

/// The shard of this array task for `spec` (`slurm`, `slurm/N`, `slurm/A-B`), with
/// `env` the environment (`|name| std::env::var(name).ok()` in the command line).
pub fn resolve_shard(
    spec: &str,
    env: &dyn Fn(&str) -> Option<String>,
) -> Result<SlurmShard, String> {
    let spec = spec.trim();
    let rest = match spec.strip_prefix("slurm") {
        Some("") => None,
        Some(r) if r.starts_with('/') => Some(&r[1..]),
        _ => {
            return Err(format!(
                "--shard `{spec}`: expected slurm, slurm/N or slurm/A-B"
            ))
        }
    };
    let Some(id) = index(env, vars::TASK_ID)? else {
        return Err(format!(
            "--shard {spec}: {} is not set; this is not a Slurm array task (submit with \
             sbatch --array=..., or give --shard K/N)",
            vars::TASK_ID
        ));
    };
    let min = index(env, vars::TASK_MIN)?;
    let max = index(env, vars::TASK_MAX)?;
    let (a, b) = match rest {
        Some(r) => stated_range(spec, r)?,
        None => declared_range(min, max, env)?,
    };
    if id < a || id > b {
        let hint = if id == 0 && a == 1 {
            format!(" (a 0-based array? say --shard slurm/0-{})", b - 1)
        } else {
            String::new()
        };
        return Err(format!(
            "--shard {spec}: {}={id} is outside the shards' task IDs {a}-{b}{hint}",
            vars::TASK_ID
        ));
    }
    if let (Some(lo), Some(hi)) = (min, max) {
        if lo < a || hi > b {
            return Err(format!(
                "--shard {spec}: the array is declared as {lo}-{hi}, but the shards are \
                 task IDs {a}-{b}; submit with --array={a}-{b} (or a part of it), or \
                 state the array's range: --shard slurm/{lo}-{hi}",
            ));
        }
    }
    let n = usize::try_from(b - a + 1).map_err(|_| format!("--shard {spec}: too many shards"))?;
    let k = usize::try_from(id - a + 1).map_err(|_| format!("--shard {spec}: too many shards"))?;
    Ok(SlurmShard {
        k,
        n,
        origin: format!("{}={id} of {a}-{b}", vars::TASK_ID),
    })
}

/// The worker count Slurm grants this task (`SLURM_CPUS_PER_TASK`), when running
/// under Slurm; `None` otherwise (or when it is not a positive number).
pub fn slurm_jobs(env: &dyn Fn(&str) -> Option<String>) -> Option<usize> {
    env(vars::JOB_ID)?;
    env(vars::CPUS_PER_TASK)?
        .trim()
        .parse::<usize>()
        .ok()
        .filter(|&n| n > 0)
}

#[cfg(test)]
mod tests {
    use super::*;
    use std::collections::HashMap;

    fn env(pairs: &[(&str, &str)]) -> impl Fn(&str) -> Option<String> {
        let m: HashMap<String, String> = pairs
            .iter()
            .map(|(k, v)| (k.to_string(), v.to_string()))
            .collect();
        move |k| m.get(k).cloned()
    }

    fn task(id: &str, min: &str, max: &str) -> impl Fn(&str) -> Option<String> {
        let count = max.parse::<u64>().unwrap() - min.parse::<u64>().unwrap() + 1;
        let count = count.to_string();
        env(&[
            (vars::TASK_ID, id),
            (vars::TASK_MIN, min),
            (vars::TASK_MAX, max),
            (vars::TASK_COUNT, count.as_str()),
        ])
    }

    fn shard(spec: &str, e: &dyn Fn(&str) -> Option<String>) -> Result<(usize, usize), String> {
        resolve_shard(spec, e).map(|s| (s.k, s.n))
    }

    #[test]
    fn stated_ranges_map_one_and_zero_based_ids() {
        assert_eq!(shard("slurm/4", &task("1", "1", "4")), Ok((1, 4)));
        assert_eq!(shard("slurm/4", &task("4", "1", "4")), Ok((4, 4)));
        assert_eq!(shard("slurm/0-3", &task("0", "0", "3")), Ok((1, 4)));
        assert_eq!(shard("slurm/0-3", &task("3", "0", "3")), Ok((4, 4)));
        // A re-submitted task keeps its shard.
        assert_eq!(shard("slurm/4", &task("2", "2", "2")), Ok((2, 4)));
        assert_eq!(shard("slurm/0-3", &task("1", "1", "1")), Ok((2, 4)));
    }

    #[test]
    fn mismatches_are_refused_with_the_fix() {
        let e = shard("slurm/4", &task("0", "0", "3")).unwrap_err();
        assert!(e.contains("slurm/0-3"), "{e}");
        // Every task of a 0-based array is refused, not only task 0.
        let e = shard("slurm/4", &task("2", "0", "3")).unwrap_err();
        assert!(e.contains("declared as 0-3"), "{e}");
        let e = shard("slurm/4", &task("5", "1", "8")).unwrap_err();
        assert!(e.contains("outside"), "{e}");
        let e = shard("slurm/4", &env(&[])).unwrap_err();
        assert!(e.contains("SLURM_ARRAY_TASK_ID is not set"), "{e}");
        assert!(shard("slurm/0", &task("1", "1", "1")).is_err());
        assert!(shard("slurm/3-1", &task("1", "1", "1")).is_err());
        assert!(shard("slurmx", &task("1", "1", "1")).is_err());
        assert!(shard("slurm/4", &task("x", "1", "4")).is_err());
    }

    #[test]
    fn bare_slurm_takes_a_whole_array_only() {
        assert_eq!(shard("slurm", &task("3", "1", "4")), Ok((3, 4)));
        assert_eq!(shard("slurm", &task("0", "0", "3")), Ok((1, 4)));
        // `sbatch --array=2` and `--array=1` re-submissions cannot say N.
        let e = shard("slurm", &task("2", "2", "2")).unwrap_err();
        assert!(e.contains("slurm/N"), "{e}");
        assert!(shard("slurm", &task("1", "1", "1")).is_err());
        // A part of an array (--array=1,3).
        let part = env(&[
            (vars::TASK_ID, "3"),
            (vars::TASK_MIN, "1"),
            (vars::TASK_MAX, "3"),
            (vars::TASK_COUNT, "2"),
        ]);
        assert!(shard("slurm", &part).unwrap_err().contains("2 tasks"));
        let stepped = env(&[
            (vars::TASK_ID, "3"),
            (vars::TASK_MIN, "1"),
            (vars::TASK_MAX, "7"),
            (vars::TASK_STEP, "2"),
        ]);
        assert!(shard("slurm", &stepped).unwrap_err().contains("steps by 2"));
        let e = shard("slurm", &env(&[(vars::TASK_ID, "1")])).unwrap_err();
        assert!(e.contains("SLURM_ARRAY_TASK_MIN"), "{e}");
    }

    #[test]
    fn jobs_come_from_cpus_per_task_under_slurm_only() {
        let under = env(&[(vars::JOB_ID, "7"), (vars::CPUS_PER_TASK, "3")]);
        assert_eq!(slurm_jobs(&under), Some(3));
        assert_eq!(slurm_jobs(&env(&[(vars::CPUS_PER_TASK, "3")])), None);
        let zero = env(&[(vars::JOB_ID, "7"), (vars::CPUS_PER_TASK, "0")]);
        assert_eq!(slurm_jobs(&zero), None);
        assert!(is_slurm_spec("slurm/4") && is_slurm_spec("slurm") && !is_slurm_spec("2/4"));
    }
}
