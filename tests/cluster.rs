//! Cluster sweeps (issue 18) against the real binary: the shard taken from a Slurm
//! array task's environment, the job scripts `gearc cluster slurm` writes (a snapshot,
//! paths normalised), `gearc merge` refusing a missing shard, another N, other settings
//! and an unfinished shard, and `gearc sweep --status`. The run on a real Slurm is
//! scripts/slurm-e2e.sh (docs/cluster.md).

use std::path::{Path, PathBuf};
use std::process::{Command, Output};

fn root() -> PathBuf {
    PathBuf::from(env!("CARGO_MANIFEST_DIR"))
}

/// The binary, with no Slurm variables of the machine running the tests.
fn bin() -> Command {
    let mut c = Command::new(env!("CARGO_BIN_EXE_gearc"));
    c.current_dir(root());
    for (k, _) in std::env::vars() {
        if k.starts_with("SLURM_") {
            c.env_remove(k);
        }
    }
    c
}

fn run(c: &mut Command) -> Output {
    c.output().unwrap()
}

fn text(b: &[u8]) -> String {
    String::from_utf8_lossy(b).into_owned()
}

fn spur() -> String {
    root()
        .join("examples/spur_pair.gear")
        .to_string_lossy()
        .into_owned()
}

/// `gearc sweep` of the spur pair over `values` into `out`, with `extra` arguments.
fn sweep(out: &Path, values: &str, extra: &[&str]) -> Command {
    let mut c = bin();
    c.args(["sweep", &spur(), "--param", values])
        .args([
            "--t-end", "0.05s", "--rate", "5kHz", "--jobs", "1", "-q", "-o",
        ])
        .arg(out)
        .args(extra);
    c
}

fn record(dir: &Path) -> serde_json::Value {
    serde_json::from_str(&std::fs::read_to_string(dir.join("sweep.json")).unwrap()).unwrap()
}

#[test]
fn the_shard_comes_from_the_array_task_and_a_mismatch_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    // Task 0 of a 0-based array of 3, stated as such: shard 1/3.
    let out = dir.path().join("t0");
    let o = run(sweep(&out, "torque=10:10:60", &["--shard", "slurm/0-2"])
        .env("SLURM_ARRAY_TASK_ID", "0")
        .env("SLURM_ARRAY_TASK_MIN", "0")
        .env("SLURM_ARRAY_TASK_MAX", "2"));
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert_eq!(record(&out)["shard"], serde_json::json!([1, 3]));
    assert!(text(&o.stdout).starts_with("2 runs"), "{}", text(&o.stdout));

    // A re-submitted task 3 of `slurm/3` (the array is then just 3-3) is shard 3/3.
    let out = dir.path().join("t3");
    let o = run(sweep(&out, "torque=10:10:60", &["--shard", "slurm/3"])
        .env("SLURM_ARRAY_TASK_ID", "3")
        .env("SLURM_ARRAY_TASK_MIN", "3")
        .env("SLURM_ARRAY_TASK_MAX", "3")
        .env("SLURM_ARRAY_TASK_COUNT", "1"));
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert_eq!(record(&out)["shard"], serde_json::json!([3, 3]));

    // A 0-based array under a 1-based `slurm/3`: refused on every task, nothing run.
    let out = dir.path().join("bad");
    let o = run(sweep(&out, "torque=10:10:60", &["--shard", "slurm/3"])
        .env("SLURM_ARRAY_TASK_ID", "1")
        .env("SLURM_ARRAY_TASK_MIN", "0")
        .env("SLURM_ARRAY_TASK_MAX", "2"));
    assert_eq!(o.status.code(), Some(1));
    let e = text(&o.stderr);
    assert!(
        e.contains("declared as 0-2") && e.contains("slurm/0-2"),
        "{e}"
    );
    assert!(!out.exists());

    // Bare `slurm` in a one-task re-submission cannot know N.
    let o = run(sweep(&out, "torque=10:10:60", &["--shard", "slurm"])
        .env("SLURM_ARRAY_TASK_ID", "2")
        .env("SLURM_ARRAY_TASK_MIN", "2")
        .env("SLURM_ARRAY_TASK_MAX", "2"));
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o.stderr).contains("slurm/N"), "{}", text(&o.stderr));

    // Outside an array task.
    let o = run(&mut sweep(&out, "torque=10:10:60", &["--shard", "slurm/3"]));
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o.stderr).contains("SLURM_ARRAY_TASK_ID is not set"));
}

/// `gearc cluster slurm` run in `dir` (the submit folder), writing into `dir/sweep`.
fn cluster(dir: &Path, extra: &[&str]) -> Output {
    let model = root().join("models/uofa_stage2.gear");
    let mut c = bin();
    c.current_dir(dir)
        .args(["cluster", "slurm"])
        .arg(&model)
        .args([
            "--param",
            "crack=0:0.1:0.5",
            "--cases",
            "1,8",
            "--t-end",
            "0.05s",
        ])
        .args(["--set", "sun_bearing.clearance=0.01 mm", "-o", "sweep"])
        .args(extra);
    run(&mut c)
}

#[test]
fn the_job_scripts_are_ready_to_submit() {
    let dir = tempfile::tempdir().unwrap();
    let submit = std::fs::canonicalize(dir.path()).unwrap();
    let o = cluster(
        &submit,
        &["--tasks", "4", "--cpus-per-task", "2", "--node-cpus", "2"],
    );
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let exe = std::fs::canonicalize(env!("CARGO_BIN_EXE_gearc")).unwrap();
    let normalise = |t: &str| {
        t.replace(exe.to_str().unwrap(), "[GEARC]")
            .replace(submit.to_str().unwrap(), "[SUBMIT]")
            .replace(root().to_str().unwrap(), "[ROOT]")
    };
    let slurm = submit.join("sweep/slurm");
    for name in ["sweep.sbatch", "merge.sbatch", "submit.sh"] {
        let t = std::fs::read_to_string(slurm.join(name)).unwrap();
        insta::assert_snapshot!(format!("cluster_slurm_{name}"), normalise(&t));
        #[cfg(unix)]
        {
            use std::os::unix::fs::PermissionsExt;
            let mode = std::fs::metadata(slurm.join(name))
                .unwrap()
                .permissions()
                .mode();
            assert_eq!(mode & 0o111, 0o111, "{name} is not executable");
        }
    }
    insta::assert_snapshot!("cluster_slurm_stdout", normalise(&text(&o.stdout)));
    assert!(submit.join("sweep/logs").is_dir());

    // Asking more CPUs than a node has, more tasks than runs, a malformed time limit,
    // and a bad grid (found before any script is written) are refused.
    let o = cluster(&submit, &["--cpus-per-task", "4", "--node-cpus", "2"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o.stderr).contains("2 or fewer"),
        "{}",
        text(&o.stderr)
    );
    let o = cluster(&submit, &["--tasks", "13", "--node-cpus", "2"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o.stderr).contains("12 runs"), "{}", text(&o.stderr));
    let o = cluster(&submit, &["--time", "1h", "--node-cpus", "2"]);
    assert_eq!(o.status.code(), Some(1));
    assert!(
        text(&o.stderr).contains("Slurm time limit"),
        "{}",
        text(&o.stderr)
    );
    let o = cluster(&submit, &["--cases", "99", "--node-cpus", "2"]);
    assert_eq!(o.status.code(), Some(1));
}

/// Shards 1..=n of a 6-run spur-pair sweep into `dir/shard-K`, `extra` for shard `odd`.
fn shards(dir: &Path, n: usize, odd: usize, extra: &[&str]) -> Vec<PathBuf> {
    (1..=n)
        .map(|k| {
            let out = dir.join(format!("shard-{k}"));
            let spec = format!("{k}/{n}");
            let mut args = vec!["--shard", spec.as_str()];
            if k == odd {
                args.extend(extra);
            }
            let o = run(&mut sweep(&out, "torque=10:10:60", &args));
            assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
            out
        })
        .collect()
}

fn merge(inputs: &[&Path], out: &Path, extra: &[&str]) -> Output {
    let mut c = bin();
    c.arg("merge");
    for i in inputs {
        c.arg(i.join("results.csv"));
    }
    run(c.arg("-o").arg(out).args(extra))
}

#[test]
fn merge_refuses_what_is_not_one_whole_sweep() {
    let dir = tempfile::tempdir().unwrap();
    let three = shards(&dir.path().join("three"), 3, 0, &[]);
    let two = shards(&dir.path().join("two"), 2, 2, &["--rtol", "1e-5"]);
    let m = |name: &str| dir.path().join(name).join("results.csv");

    let o = merge(&[&three[0], &three[2]], &m("a"), &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o.stderr).contains("shard 2/3"), "{}", text(&o.stderr));

    let o = merge(&[&three[0], &three[1], &two[0]], &m("b"), &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o.stderr).contains("shard 1/2"), "{}", text(&o.stderr));

    let o = merge(&[&two[0], &two[1]], &m("c"), &[]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o.stderr).contains("rtol 1e-5"), "{}", text(&o.stderr));

    // A shard whose task was cancelled part-way: its table lacks a run.
    let table = three[1].join("results.csv");
    let full = std::fs::read_to_string(&table).unwrap();
    let lines: Vec<&str> = full.lines().collect();
    std::fs::write(&table, format!("{}\n{}\n", lines[0], lines[1])).unwrap();
    let o = merge(&[&three[0], &three[1], &three[2]], &m("d"), &[]);
    assert_eq!(o.status.code(), Some(1));
    let e = text(&o.stderr);
    assert!(
        e.contains("shard 2/3 has 1 of its 2 runs") && e.contains("--partial"),
        "{e}"
    );
    assert!(!m("d").exists());
    let o = merge(&[&three[0], &three[1], &three[2]], &m("e"), &["--partial"]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    assert!(text(&o.stderr).contains("warning"), "{}", text(&o.stderr));
    let (_, rows) = gearc::output::ResultsTable::read(m("e")).unwrap();
    assert_eq!(rows.len(), 5);

    std::fs::write(&table, full).unwrap();
    let o = merge(&[&three[0], &three[1], &three[2]], &m("f"), &[]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    for f in ["results.csv", "results.arrow", "sweep.json", "trends"] {
        assert!(m("f").with_file_name(f).exists(), "{f}");
    }
}

fn status(dirs: &[&Path]) -> Output {
    let mut c = bin();
    c.args(["sweep", "--status"]).args(dirs);
    run(&mut c)
}

#[test]
fn status_says_what_is_done_failed_missing_and_running() {
    let dir = tempfile::tempdir().unwrap();
    let s = shards(dir.path(), 3, 0, &[]);
    let o = status(&[&s[0], &s[1], &s[2]]);
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let t = text(&o.stdout);
    assert!(t.contains("a 6-run grid") && t.contains("complete"), "{t}");
    assert_eq!(t.matches(": done, 2 of 2 runs ok").count(), 3, "{t}");

    // Shard 2's folder never made (its task did not start), shard 3's cut short.
    let table = s[2].join("results.csv");
    let full = std::fs::read_to_string(&table).unwrap();
    let first_two: Vec<&str> = full.lines().take(2).collect();
    std::fs::write(&table, first_two.join("\n") + "\n").unwrap();
    let never = dir.path().join("shard-9");
    let o = status(&[&s[0], &never, &s[2]]);
    assert_eq!(o.status.code(), Some(2));
    let t = text(&o.stdout);
    assert!(t.contains("shard 2/3: missing"), "{t}");
    assert!(
        t.contains("shard 3/3: incomplete, 1 of 2 runs ok, 1 not run"),
        "{t}"
    );
    assert!(t.contains("shard-9: not started"), "{t}");
    assert!(t.contains("3 of 6 runs ok, 0 failed, 3 not run"), "{t}");
    assert!(t.contains("--array=2,3"), "{t}");

    // A shard being written now.
    let lock = gearc::output::FolderLock::acquire(&s[0], "gearc sweep").unwrap();
    let o = status(&[&s[0], &s[1], &s[2]]);
    assert_eq!(o.status.code(), Some(2));
    let t = text(&o.stdout);
    assert!(
        t.contains("shard 1/3: running") && t.contains("written by gearc sweep"),
        "{t}"
    );
    drop(lock);

    // A failing run: its shard is failed, its key and error named.
    let failing = dir.path().join("failing");
    let o = run(bin()
        .args(["sweep", &spur(), "--param", "pinion_bearing.clearance=0,-1"])
        .args(["--t-end", "0.05s", "-q", "-o"])
        .arg(&failing));
    assert_eq!(o.status.code(), Some(2), "{}", text(&o.stderr));
    let o = status(&[&failing]);
    assert_eq!(o.status.code(), Some(2));
    let t = text(&o.stdout);
    assert!(
        t.contains("the sweep: failed, 1 of 2 runs ok, 1 failed"),
        "{t}"
    );
    assert!(t.contains("failed pinion_bearing.clearance=-1"), "{t}");

    // Nothing started at all (every task failed before its sweep began).
    let o = status(&[&never]);
    assert_eq!(o.status.code(), Some(2));
    assert!(
        text(&o.stdout).contains("shard-9: not started"),
        "{}",
        text(&o.stdout)
    );

    // Folders of two sweeps.
    let o = status(&[&s[0], &failing]);
    assert_eq!(o.status.code(), Some(1));
    assert!(text(&o.stderr).contains("one sweep"), "{}", text(&o.stderr));
}

#[test]
fn the_example_is_what_the_generator_writes() {
    // examples/cluster/ was made in a checkout at /srv/gearc; made again in a temporary
    // submit folder, with that folder and this checkout read as /srv/gearc, it is the same.
    let dir = tempfile::tempdir().unwrap();
    let submit = std::fs::canonicalize(dir.path()).unwrap();
    let o = run(bin()
        .current_dir(&submit)
        .args(["cluster", "slurm"])
        .arg(root().join("models/uofa_stage2.gear"))
        .args([
            "--param",
            "crack=0:0.005:0.5",
            "--cases",
            "1..8",
            "--tasks",
            "16",
        ])
        .args([
            "--cpus-per-task",
            "4",
            "--time",
            "01:00:00",
            "--node-cpus",
            "4",
        ])
        .args([
            "--gearc",
            "/srv/gearc/target/release/gearc",
            "-o",
            "out/sweep-808",
        ]));
    assert_eq!(o.status.code(), Some(0), "{}", text(&o.stderr));
    let as_example = |t: &str| {
        t.replace(submit.to_str().unwrap(), "/srv/gearc")
            .replace(root().to_str().unwrap(), "/srv/gearc")
    };
    for name in ["sweep.sbatch", "merge.sbatch", "submit.sh"] {
        let made = std::fs::read_to_string(submit.join("out/sweep-808/slurm").join(name)).unwrap();
        let example =
            std::fs::read_to_string(root().join("examples/cluster/sweep-808").join(name)).unwrap();
        assert_eq!(
            as_example(&made),
            example,
            "examples/cluster/sweep-808/{name}"
        );
    }
    let readme = std::fs::read_to_string(root().join("examples/cluster/README.md")).unwrap();
    assert!(
        readme.contains(&as_example(&text(&o.stdout))),
        "the README's printed lines"
    );
}
