//! The job scripts `gearc cluster slurm` writes for a sweep: an array job (one shard per
//! task, `--shard slurm/N`, logs `%x-%A_%a` appended to on requeue, the absolute gearc
//! path checked on the node), a merge job meant to depend on it with `afterany` (it runs
//! also when a task failed or was cancelled, checks with `gearc sweep --status` that
//! every shard is complete and fails, naming what to re-submit, when one is not), and a
//! submit script holding the two `sbatch` lines. Built as text from a [`JobSpec`]; the
//! command line writes the files.

use std::fmt::Write as _;
use std::path::{Path, PathBuf};

/// Everything a sweep's job scripts say.
#[derive(Clone, Debug, PartialEq)]
pub struct JobSpec {
    /// The array job's name (`%x` in the log names); the merge job's is `<name>-merge`.
    pub job_name: String,
    /// Array tasks, one shard each (task IDs 1 to `tasks`).
    pub tasks: usize,
    /// Runs in the whole grid.
    pub grid_runs: usize,
    /// CPUs per task (the worker threads of each shard's sweep).
    pub cpus_per_task: usize,
    /// Each task's time limit, as Slurm writes it (`01:00:00`).
    pub time: String,
    /// The merge job's time limit.
    pub merge_time: String,
    /// The partition, if not the cluster's default.
    pub partition: Option<String>,
    /// The gearc binary, absolute.
    pub gearc: PathBuf,
    /// The folder the jobs run in (`--chdir`), absolute.
    pub submit_dir: PathBuf,
    /// The sweep's folder, absolute: `shard-K/`, `merged/`, `logs/`, `slurm/`.
    pub out: PathBuf,
    /// The sweep's arguments after `gearc sweep` (the model and the grid), without
    /// `--shard`, `-o` and `--jobs`.
    pub sweep_args: Vec<String>,
}

/// The text of the three files.
#[derive(Clone, Debug, PartialEq)]
pub struct JobScripts {
    /// `slurm/sweep.sbatch`, the array job.
    pub sweep: String,
    /// `slurm/merge.sbatch`, the merge job.
    pub merge: String,
    /// `slurm/submit.sh`, both `sbatch` lines.
    pub submit: String,
}

impl JobSpec {
    /// Where the array job's script goes.
    pub fn sweep_script(&self) -> PathBuf {
        self.out.join("slurm/sweep.sbatch")
    }

    /// Where the merge job's script goes.
    pub fn merge_script(&self) -> PathBuf {
        self.out.join("slurm/merge.sbatch")
    }

    /// Where the submit script goes.
    pub fn submit_script(&self) -> PathBuf {
        self.out.join("slurm/submit.sh")
    }

    /// The folder the jobs' logs go to (it must exist before they start).
    pub fn log_dir(&self) -> PathBuf {
        self.out.join("logs")
    }

    /// The merged table.
    pub fn merged_table(&self) -> PathBuf {
        self.out.join("merged/results.csv")
    }

    /// The two `sbatch` lines, as a user types them.
    pub fn sbatch_lines(&self) -> [String; 2] {
        [
            format!(
                "jid=$(sbatch --parsable {})",
                shell_quote(self.sweep_script())
            ),
            format!(
                "sbatch --dependency=afterany:${{jid%%;*}} {}",
                shell_quote(self.merge_script())
            ),
        ]
    }
}

/// A word for a POSIX shell: as it is when it holds only safe characters, else in
/// single quotes.
pub fn shell_quote(word: impl AsRef<std::ffi::OsStr>) -> String {
    let w = word.as_ref().to_string_lossy();
    let safe = |c: char| c.is_ascii_alphanumeric() || "_./:=,+-@%".contains(c);
    if !w.is_empty() && w.chars().all(safe) {
        w.into_owned()
    } else {
        format!("'{}'", w.replace('\'', r"'\''"))
    }
}

/// Checks a Slurm time limit: `MM`, `MM:SS`, `HH:MM:SS`, `D-HH`, `D-HH:MM` or
/// `D-HH:MM:SS`, digits only.
pub fn check_time(spec: &str) -> Result<(), String> {
    let digits = |s: &str| !s.is_empty() && s.chars().all(|c| c.is_ascii_digit());
    let (days, clock) = match spec.split_once('-') {
        Some((d, c)) => (Some(d), c),
        None => (None, spec),
    };
    let parts: Vec<&str> = clock.split(':').collect();
    let ok = days.is_none_or(digits)
        && parts.iter().all(|p| digits(p))
        && (1..=3).contains(&parts.len());
    if ok {
        Ok(())
    } else {
        Err(format!(
            "--time `{spec}` is not a Slurm time limit (MM, MM:SS, HH:MM:SS, D-HH, D-HH:MM \
             or D-HH:MM:SS)"
        ))
    }
}

/// Checks the CPUs asked per task against the most a node offers, when known (`None`:
/// not checked, with a note saying so).
pub fn check_cpus(requested: usize, offered: Option<usize>) -> Result<String, String> {
    if requested == 0 {
        return Err("--cpus-per-task must be at least 1".into());
    }
    let cpus = if requested == 1 { "CPU" } else { "CPUs" };
    match offered {
        Some(n) if requested > n => Err(format!(
            "--cpus-per-task {requested}: no node offers more than {n} CPUs, so the tasks \
             would pend forever; ask for {n} or fewer"
        )),
        Some(n) => Ok(format!(
            "{requested} {cpus} per task (nodes offer up to {n})"
        )),
        None => Ok(format!(
            "{requested} {cpus} per task (not checked against the nodes: sinfo gave no \
             answer; --node-cpus states it)"
        )),
    }
}

/// Refuses a path an `#SBATCH` line cannot hold (white space, quotes, `%`, which Slurm
/// reads as a file-name pattern) or that is not absolute.
pub fn check_job_path(what: &str, path: &Path) -> Result<(), String> {
    let text = path.to_string_lossy();
    if !path.is_absolute() {
        return Err(format!("{what} {text} is not absolute"));
    }
    if let Some(c) = text
        .chars()
        .find(|c| c.is_whitespace() || "%'\"\\$`".contains(*c))
    {
        return Err(format!(
            "{what} {text} holds `{c}`, which a job script's #SBATCH lines cannot carry; \
             use a folder without it"
        ));
    }
    Ok(())
}

fn header(s: &JobSpec, name: &str, time: &str, cpus: usize, log: &str) -> String {
    let mut h = String::new();
    let _ = writeln!(h, "#SBATCH --job-name={name}");
    let _ = writeln!(h, "#SBATCH --cpus-per-task={cpus}");
    let _ = writeln!(h, "#SBATCH --time={time}");
    if let Some(p) = &s.partition {
        let _ = writeln!(h, "#SBATCH --partition={p}");
    }
    let _ = writeln!(h, "#SBATCH --chdir={}", s.submit_dir.display());
    let _ = writeln!(h, "#SBATCH --output={}/{log}", s.log_dir().display());
    // A requeued task appends to its log instead of overwriting it.
    let _ = writeln!(h, "#SBATCH --open-mode=append");
    h
}

fn gearc_check(s: &JobSpec) -> String {
    format!(
        "gearc={}\nout={}\nif [ ! -x \"$gearc\" ]; then\n  echo \"error: $gearc is not \
         an executable on $(hostname): the job scripts need gearc at that path on every \
         node (a shared file system); regenerate them with --gearc PATH\" >&2\n  exit 1\n\
         fi\n",
        shell_quote(&s.gearc),
        shell_quote(&s.out)
    )
}

fn sweep_script(s: &JobSpec) -> String {
    let [submit, then] = s.sbatch_lines();
    let per = s.grid_runs.div_ceil(s.tasks.max(1));
    let mut t = String::from("#!/bin/bash\n");
    let _ = write!(
        t,
        "# Written by `gearc cluster slurm`: a {runs}-run sweep as a {n}-task array, one \
         shard of at most\n# {per} runs per task (task K runs --shard K/{n} into \
         shard-K/). Submit it with its merge:\n#   {submit}\n#   {then}\n# Re-submit \
         shard K alone (a failed, cancelled or timed-out task; its finished runs\n# are \
         kept), then the merge again with that job's id:\n#   sbatch --array=K {sweep}\n\
         # `gearc sweep --status {out}/shard-*` says which shards are done.\n",
        runs = s.grid_runs,
        n = s.tasks,
        sweep = shell_quote(s.sweep_script()),
        out = shell_quote(&s.out),
    );
    t.push_str(&header(
        s,
        &s.job_name,
        &s.time,
        s.cpus_per_task,
        "%x-%A_%a.out",
    ));
    let _ = writeln!(t, "#SBATCH --array=1-{}", s.tasks);
    t.push_str("#SBATCH --requeue\nset -euo pipefail\n");
    t.push_str(&gearc_check(s));
    let args: Vec<String> = s.sweep_args.iter().map(shell_quote).collect();
    let _ = writeln!(
        t,
        "# --jobs defaults to SLURM_CPUS_PER_TASK.\nexec \"$gearc\" sweep {} \\\n  \
         --shard slurm/{} -q -o \"$out/shard-$SLURM_ARRAY_TASK_ID\"",
        args.join(" "),
        s.tasks
    );
    t
}

fn merge_script(s: &JobSpec) -> String {
    let mut t = String::from("#!/bin/bash\n");
    let _ = write!(
        t,
        "# Written by `gearc cluster slurm`: joins the {n} shards into merged/results.csv \
         once every\n# array task has ended (submit with --dependency=afterany:<array \
         job>, so it runs also\n# when a task failed or was cancelled). It first checks \
         that every shard is complete\n# (gearc sweep --status) and fails, naming the \
         shards to re-submit, when one is not.\n",
        n = s.tasks
    );
    t.push_str(&header(
        s,
        &format!("{}-merge", s.job_name),
        &s.merge_time,
        1,
        "%x-%j.out",
    ));
    t.push_str("set -uo pipefail\n");
    t.push_str(&gearc_check(s));
    let _ = write!(
        t,
        "shards=()\ntables=()\nfor k in $(seq 1 {n}); do\n  shards+=(\"$out/shard-$k\")\n  \
         tables+=(\"$out/shard-$k/results.csv\")\ndone\n\
         if ! \"$gearc\" sweep --status \"${{shards[@]}}\"; then\n  \
         echo \"error: the sweep is not complete (above: what is missing). Re-submit the \
         shards it names,\" >&2\n  \
         echo \"  sbatch --array=K[,K...] $out/slurm/sweep.sbatch\" >&2\n  \
         echo \"then this merge: sbatch --dependency=afterany:<that job id> \
         $out/slurm/merge.sbatch\" >&2\n  exit 1\nfi\n\
         exec \"$gearc\" merge \"${{tables[@]}}\" -o \"$out/merged/results.csv\"\n",
        n = s.tasks
    );
    t
}

fn submit_script(s: &JobSpec) -> String {
    let [submit, then] = s.sbatch_lines();
    format!(
        "#!/bin/bash\n# Written by `gearc cluster slurm`: submits the sweep's array job and \
         its merge.\nset -euo pipefail\n{submit}\necho \"sweep: job $jid\"\n{then}\n"
    )
}

/// The three scripts of `spec`.
pub fn job_scripts(spec: &JobSpec) -> JobScripts {
    JobScripts {
        sweep: sweep_script(spec),
        merge: merge_script(spec),
        submit: submit_script(spec),
    }
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn words_are_quoted_only_when_needed() {
        assert_eq!(shell_quote("crack=0:0.1:0.5"), "crack=0:0.1:0.5");
        assert_eq!(shell_quote("a b"), "'a b'");
        assert_eq!(shell_quote("it's"), r"'it'\''s'");
        assert_eq!(shell_quote(""), "''");
    }

    #[test]
    fn time_limits_and_cpus_are_checked() {
        for ok in ["30", "30:00", "01:00:00", "2-12", "2-12:30", "2-12:30:00"] {
            assert!(check_time(ok).is_ok(), "{ok}");
        }
        for bad in ["", "1h", "1:2:3:4", "-1", "x-1", "1:"] {
            assert!(check_time(bad).is_err(), "{bad}");
        }
        assert!(check_cpus(4, Some(2)).unwrap_err().contains("2 or fewer"));
        assert!(check_cpus(2, Some(2)).is_ok());
        assert!(check_cpus(2, None).unwrap().contains("not checked"));
        assert!(check_cpus(0, None).is_err());
        assert!(check_job_path("out", Path::new("/a b")).is_err());
        assert!(check_job_path("out", Path::new("/a%j")).is_err());
        assert!(check_job_path("out", Path::new("rel")).is_err());
        assert!(check_job_path("out", Path::new("/srv/sweep-1")).is_ok());
    }
}
