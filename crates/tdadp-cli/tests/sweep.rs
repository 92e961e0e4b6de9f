//! Sweeps: results independent of `--jobs`, nothing lost or repeated when a killed sweep is
//! started again, and shards merged into exactly the single-machine results.

mod common;

use common::tdadp;
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

const SWEEP: &str = r#"
base = "paper"
samples = 2
sweep_seed = 5
[parameters]
steps = [1500]
"plant.delay.state_max" = [18, 20]
plant.soil.k_rc = { uniform = [0.06, 0.2] }
seed = { range = [0, 3] }
[controllers]
adp = "paper"
pid = "paper-pid"
"#;

/// Asserts exit code 0, showing stderr otherwise.
fn succeeded(o: &Output) {
    assert_eq!(
        o.status.code(),
        Some(0),
        "{}",
        String::from_utf8_lossy(&o.stderr)
    );
}

fn read(p: &Path) -> Vec<u8> {
    std::fs::read(p).unwrap_or_else(|e| panic!("{}: {e}", p.display()))
}

#[test]
fn results_are_byte_identical_whatever_the_number_of_jobs() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.toml"), SWEEP).unwrap();
    for (out, jobs) in [("j1", "1"), ("j2", "2"), ("j3", "3")] {
        let o = tdadp(
            &["sweep", "s.toml", "--out", out, "--jobs", jobs],
            dir.path(),
        );
        succeeded(&o);
    }
    let one = read(&dir.path().join("j1/results.csv"));
    // 2 controllers × 2 grid values × 3 seeds × 2 samples = 24 runs and a header.
    assert_eq!(String::from_utf8_lossy(&one).lines().count(), 25);
    assert!(
        one == read(&dir.path().join("j2/results.csv"))
            && one == read(&dir.path().join("j3/results.csv"))
    );
    let stdout =
        String::from_utf8_lossy(&tdadp(&["sweep", "s.toml", "--out", "j1"], dir.path()).stdout)
            .into_owned();
    assert!(
        stdout.contains("| adp | tail_rms_v |") && stdout.contains("| pid |"),
        "{stdout}"
    );
}

#[test]
fn a_killed_sweep_resumes_without_losing_or_repeating_runs() {
    let dir = tempfile::tempdir().unwrap();
    let long = SWEEP
        .replace("steps = [1500]", "steps = [6000]")
        .replace("range = [0, 3]", "range = [0, 10]");
    std::fs::write(dir.path().join("s.toml"), &long).unwrap();
    let o = tdadp(
        &["sweep", "s.toml", "--out", "whole", "--jobs", "2"],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(0));
    // Start again in another folder and kill it once a few runs are on disk.
    let mut child = Command::new(env!("CARGO_BIN_EXE_tdadp"))
        .args(["sweep", "s.toml", "--out", "cut", "--jobs", "2"])
        .current_dir(dir.path())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let progress = dir.path().join("cut/progress-0-of-1.csv");
    // Lines ended by a newline: a kill may land while a row is being written, and resume keeps
    // only whole lines, so only whole lines count.
    let complete_lines = |p: &Path| {
        std::fs::read_to_string(p).map_or(0, |t| t.bytes().filter(|b| *b == b'\n').count())
    };
    let start = Instant::now();
    while complete_lines(&progress) < 6 && start.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(5));
    }
    child.kill().unwrap();
    child.wait().unwrap();
    let lines_before = complete_lines(&progress);
    assert!(
        lines_before < 81,
        "the sweep finished before it could be killed"
    );
    // A torn line, as if the process died in the middle of a write.
    let mut text = std::fs::read_to_string(&progress).unwrap();
    text.push_str("79,pid,0.1");
    std::fs::write(&progress, text).unwrap();
    let o = tdadp(
        &["sweep", "s.toml", "--out", "cut", "--jobs", "2"],
        dir.path(),
    );
    succeeded(&o);
    let err = String::from_utf8_lossy(&o.stderr).into_owned();
    assert!(
        err.contains(&format!("({} done", lines_before - 1)),
        "{err}"
    );
    assert!(
        read(&dir.path().join("whole/results.csv")) == read(&dir.path().join("cut/results.csv"))
    );
    // Every run once in the progress file.
    let runs: Vec<String> = std::fs::read_to_string(&progress)
        .unwrap()
        .lines()
        .skip(1)
        .map(|l| l.split(',').next().unwrap().to_string())
        .collect();
    let unique: std::collections::BTreeSet<&String> = runs.iter().collect();
    assert_eq!(unique.len(), runs.len());
}

#[test]
fn shards_merge_into_the_single_machine_results() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("s.toml"), SWEEP).unwrap();
    assert_eq!(
        tdadp(&["sweep", "s.toml", "--out", "local"], dir.path())
            .status
            .code(),
        Some(0)
    );
    for i in 0..3 {
        let shard = format!("{i}/3");
        let o = tdadp(
            &["sweep", "s.toml", "--out", "sharded", "--shard", &shard],
            dir.path(),
        );
        succeeded(&o);
    }
    // The environment of a Slurm array task selects the shard too.
    let o = Command::new(env!("CARGO_BIN_EXE_tdadp"))
        .args(["sweep", "s.toml", "--out", "env"])
        .env("SLURM_ARRAY_TASK_ID", "1")
        .env("SLURM_ARRAY_TASK_COUNT", "2")
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(String::from_utf8_lossy(&o.stdout).contains("shard 1/2 done"));
    let o = tdadp(&["merge", "env"], dir.path());
    assert_eq!(
        o.status.code(),
        Some(2),
        "a merge with missing shards must fail"
    );
    assert!(String::from_utf8_lossy(&o.stderr).contains("missing"));
    let o = tdadp(&["merge", "sharded"], dir.path());
    succeeded(&o);
    assert!(
        read(&dir.path().join("local/results.csv"))
            == read(&dir.path().join("sharded/results.csv"))
    );
    // --slurm writes an array script without running anything.
    let o = tdadp(
        &[
            "sweep",
            "s.toml",
            "--out",
            "sl",
            "--slurm",
            "--runs-per-task",
            "10",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(0));
    let script = std::fs::read_to_string(dir.path().join("sl/sweep.sbatch")).unwrap();
    assert!(
        script.contains("#SBATCH --array=0-2") && script.contains("sweep"),
        "{script}"
    );
    assert!(!dir.path().join("sl/results.csv").exists());
}

#[test]
fn bad_sweep_files_are_rejected_with_the_key_named() {
    let dir = tempfile::tempdir().unwrap();
    for (text, needle) in [
        ("samples = 1", "base"),
        ("base = \"paper\"\ncolour = 1", "colour"),
        (
            "base = \"paper\"\n[parameters]\nplant.colour = [1, 2]",
            "colour",
        ),
        (
            "base = \"paper\"\n[parameters]\nseed = { range = [3, 1] }",
            "seed",
        ),
        (
            "base = \"paper\"\n[parameters]\n\"plant.soil.k_rc\" = { uniform = [0.2] }",
            "plant.soil.k_rc",
        ),
        ("base = \"nosuch\"", "nosuch"),
    ] {
        std::fs::write(dir.path().join("bad.toml"), text).unwrap();
        let o = tdadp(&["sweep", "bad.toml", "--out", "o"], dir.path());
        let err = String::from_utf8_lossy(&o.stderr);
        assert_eq!(o.status.code(), Some(2), "{text}: {err}");
        assert!(err.contains(needle), "{text}: {err}");
    }
}

#[test]
fn trajectories_are_written_only_when_asked() {
    let dir = tempfile::tempdir().unwrap();
    let small = "base = \"paper-pid\"\n[parameters]\nsteps = [500]\nseed = { range = [0, 2] }\n";
    std::fs::write(dir.path().join("no.toml"), small).unwrap();
    std::fs::write(
        dir.path().join("yes.toml"),
        format!("trajectories = true\n{small}"),
    )
    .unwrap();
    assert_eq!(
        tdadp(&["sweep", "no.toml", "--out", "no"], dir.path())
            .status
            .code(),
        Some(0)
    );
    assert_eq!(
        tdadp(&["sweep", "yes.toml", "--out", "yes"], dir.path())
            .status
            .code(),
        Some(0)
    );
    assert!(!dir.path().join("no/runs").exists());
    for i in 0..2 {
        let t = std::fs::read_to_string(dir.path().join(format!("yes/runs/run-{i}.csv"))).unwrap();
        assert_eq!(t.lines().count(), 501, "header and 500 steps");
    }
}
