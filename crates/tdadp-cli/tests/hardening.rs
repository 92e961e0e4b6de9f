//! Hostile and careless use of the `tdadp` command (issue 13): every refusal is exit 2 in one
//! line naming the key, quickly, before anything is written; `--force` never replaces what
//! tdadp did not write; signals and concurrent runs never lose a finished result or leave a
//! staging folder; a write error on stdout is an exit 1.

mod common;

use common::tdadp;
use std::path::Path;
use std::process::{Command, Output, Stdio};
use std::time::{Duration, Instant};

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

/// Entries of `dir` whose name starts with a dot (staging folders).
fn hidden(dir: &Path) -> Vec<String> {
    std::fs::read_dir(dir)
        .unwrap()
        .filter_map(|e| e.ok())
        .map(|e| e.file_name().to_string_lossy().into_owned())
        .filter(|n| n.starts_with('.'))
        .collect()
}

#[test]
fn hostile_inputs_exit_2_in_one_line_naming_the_key_within_seconds() {
    let dir = tempfile::tempdir().unwrap();
    let long = format!("steps=\"{}\"", "x".repeat(100_000));
    let cases: &[(&[&str], &str)] = &[
        // A check that took 42 s (the game Riccati iteration at rounding noise).
        (&["check", "paper", "--set", "dt_s=1e6"], "controller.p0"),
        // Memory bombs: critic networks, a recording of 9e6 rows.
        (
            &[
                "check",
                "paper",
                "--set",
                "controller.critic_nodes=[10000,10000]",
            ],
            "controller.critic_nodes",
        ),
        (
            &[
                "run",
                "paper",
                "--out",
                "o",
                "--set",
                "controller.window=100000",
                "--set",
                "controller.critic_nodes=[3000,3000]",
            ],
            "controller.window",
        ),
        (
            &["check", "open-loop", "--set", "steps=20000000"],
            "output.record_every",
        ),
        // Sections as arrays, an empty schedule.
        (&["check", "paper", "--set", "actuator=[]"], "actuator"),
        (
            &[
                "check",
                "paper",
                "--set",
                "plant.delay=[30, 31, 40, 10, 10, 14]",
            ],
            "plant.delay",
        ),
        (
            &[
                "check",
                "open-loop",
                "--set",
                "controller.times_s=[]",
                "--set",
                "controller.torques=[]",
            ],
            "controller.times_s",
        ),
        // A 100 kB value is not echoed whole.
        (&["check", "paper", "--set", &long], "steps"),
        // clap's own errors, in one line.
        (&["run", "--nosuch"], "--nosuch"),
        (&["compare", "--seeds", "abc"], "--seeds"),
        (&["sweep"], "FILE"),
    ];
    for (args, needle) in cases {
        let start = Instant::now();
        let o = tdadp(args, dir.path());
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: `{needle}` not in {err}");
        assert_eq!(
            err.trim_end().lines().count(),
            1,
            "{args:?}: not one line: {err}"
        );
        assert!(err.len() < 1500, "{args:?}: {} bytes", err.len());
        assert!(
            start.elapsed() < Duration::from_secs(20),
            "{args:?}: {:?}",
            start.elapsed()
        );
        assert!(!dir.path().join("o").exists());
    }
}

#[test]
fn force_never_replaces_a_fifo_the_test_made() {
    let dir = tempfile::tempdir().unwrap();
    let fifo = dir.path().join("fifo");
    let made = Command::new("mkfifo").arg(&fifo).status();
    if !made.is_ok_and(|s| s.success()) {
        eprintln!("skipped: no mkfifo");
        return;
    }
    let o = tdadp(
        &[
            "run",
            "open-loop",
            "--set",
            "steps=10",
            "--out",
            "fifo",
            "--force",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    use std::os::unix::fs::FileTypeExt;
    assert!(
        std::fs::symlink_metadata(&fifo)
            .unwrap()
            .file_type()
            .is_fifo()
    );
    assert!(hidden(dir.path()).is_empty(), "{:?}", hidden(dir.path()));
}

#[test]
fn a_write_error_on_stdout_is_exit_1() {
    // A full-device node of the test's own (char 1,7, as /dev/full), never a system one.
    let dir = tempfile::tempdir().unwrap();
    let full = dir.path().join("full");
    let made = Command::new("mknod")
        .arg(&full)
        .args(["c", "1", "7"])
        .status();
    if !made.is_ok_and(|s| s.success()) {
        eprintln!("skipped: cannot mknod (not root)");
        return;
    }
    let o = Command::new(env!("CARGO_BIN_EXE_tdadp"))
        .args(["scenario", "show", "paper"])
        .stdout(std::fs::File::create(&full).unwrap())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert_eq!(stderr(&o).lines().count(), 1, "{}", stderr(&o));
    assert!(stderr(&o).contains("stdout"));
}

#[test]
fn sigint_and_sigterm_exit_130_and_143_and_leave_no_staging_folder() {
    for (signal, code) in [("INT", 130), ("TERM", 143)] {
        let dir = tempfile::tempdir().unwrap();
        let mut child = Command::new(env!("CARGO_BIN_EXE_tdadp"))
            .args([
                "run",
                "paper",
                "--set",
                "steps=3000000",
                "--set",
                "output.record_every=10",
                "--out",
                "o",
            ])
            .current_dir(dir.path())
            .stdout(Stdio::null())
            .stderr(Stdio::null())
            .spawn()
            .unwrap();
        std::thread::sleep(Duration::from_millis(1500));
        let killed = Command::new("kill")
            .args([format!("-{signal}"), child.id().to_string()])
            .status()
            .unwrap();
        assert!(killed.success());
        let status = child.wait().unwrap();
        assert_eq!(status.code(), Some(code), "SIG{signal}: {status:?}");
        assert!(!dir.path().join("o").exists());
        assert!(
            hidden(dir.path()).is_empty(),
            "SIG{signal}: {:?}",
            hidden(dir.path())
        );
    }
}

#[test]
fn concurrent_runs_into_one_folder_lose_no_result_and_say_where_it_is() {
    let dir = tempfile::tempdir().unwrap();
    let children: Vec<_> = (0..3)
        .map(|_| {
            Command::new(env!("CARGO_BIN_EXE_tdadp"))
                .args(["run", "open-loop", "--set", "steps=3000", "--out", "same"])
                .current_dir(dir.path())
                .stdout(Stdio::piped())
                .stderr(Stdio::piped())
                .spawn()
                .unwrap()
        })
        .collect();
    let outputs: Vec<Output> = children
        .into_iter()
        .map(|c| c.wait_with_output().unwrap())
        .collect();
    let ok = outputs
        .iter()
        .filter(|o| o.status.code() == Some(0))
        .count();
    assert!(ok >= 1, "none succeeded");
    assert!(dir.path().join("same/summary.json").is_file());
    for o in outputs.iter().filter(|o| o.status.code() != Some(0)) {
        let err = stderr(o);
        // Either refused before running (the folder was there) or kept elsewhere: the folder
        // the message names holds the results.
        if let Some(kept) = err.split("kept in ").nth(1) {
            let kept = kept.trim();
            assert!(
                dir.path().join(kept).join("summary.json").is_file(),
                "the message names {kept}, which holds no result: {err}"
            );
        } else {
            assert_eq!(o.status.code(), Some(2), "{err}");
        }
    }
}

#[test]
fn a_run_without_a_trajectory_keeps_the_metrics_and_the_default_stays_out_of_the_scenario() {
    let dir = tempfile::tempdir().unwrap();
    let o = tdadp(
        &[
            "run",
            "open-loop",
            "--set",
            "steps=2000",
            "--set",
            "output.trajectory=false",
            "--out",
            "flat",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let flat = dir.path().join("flat");
    assert!(flat.join("summary.json").is_file() && !flat.join("trajectory.csv").exists());
    let summary = std::fs::read_to_string(flat.join("summary.json")).unwrap();
    assert!(summary.contains("\"tracking\""), "{summary}");
    assert!(
        std::fs::read_to_string(flat.join("scenario.toml"))
            .unwrap()
            .contains("trajectory = false")
    );
    // At its default the key is not written: stored tunings fingerprint the resolved table.
    let o = tdadp(
        &["run", "open-loop", "--set", "steps=10", "--out", "full"],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let resolved = std::fs::read_to_string(dir.path().join("full/scenario.toml")).unwrap();
    assert!(!resolved.contains("trajectory"), "{resolved}");
}

// Issue 21 (hardening II).

/// Defect 4: documented servo keys that `check` accepted panicked (exit 101 with a
/// backtrace) around steps 2,500–3,000; now `check` refuses them: exit 2, one line, the key.
#[test]
fn servo_keys_that_panicked_exit_2_naming_the_key() {
    let dir = tempfile::tempdir().unwrap();
    for (set, key) in [
        (
            "controller.ripple_prior_std=1000",
            "controller.ripple_prior_std",
        ),
        (
            "controller.bias_jump_sigmas=1e-100",
            "controller.bias_jump_sigmas",
        ),
    ] {
        let o = tdadp(
            &[
                "run",
                "paper-servo",
                "--out",
                "o",
                "--set",
                "steps=3000",
                "--set",
                set,
            ],
            dir.path(),
        );
        let e = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{e}");
        assert!(e.contains(key) && e.trim().lines().count() == 1, "{e}");
        assert!(!dir.path().join("o").exists());
    }
}

/// Medium defect: `scenario upgrade` wrote the backup through a dangling symlink planted
/// at `FILE.v1` (a file outside the folder was created).
#[test]
fn upgrade_never_writes_through_a_link_at_the_backup_name() {
    let dir = tempfile::tempdir().unwrap();
    let old = include_str!("../../tdadp/tests/fixtures/v1/paper-pid.toml");
    std::fs::write(dir.path().join("s.toml"), old).unwrap();
    let outside = dir.path().join("outside.txt");
    std::os::unix::fs::symlink(&outside, dir.path().join("s.toml.v1")).unwrap();
    let o = tdadp(&["scenario", "upgrade", "s.toml"], dir.path());
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("s.toml.v1"), "{}", stderr(&o));
    assert!(!outside.exists(), "the link was followed");
    assert_eq!(
        std::fs::read_to_string(dir.path().join("s.toml")).unwrap(),
        old
    );
}

/// Medium defect: `--out 'o$(touch INJECTED)'` ran the command when the generated
/// `sweep.sbatch` ran. The script's command line, run with `printf` in place of `exec`,
/// gives back every path unchanged and runs nothing.
#[test]
fn the_generated_sbatch_quotes_every_path() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("s.toml"),
        "base = \"open-loop\"\n[parameters]\nseed = [1, 2]\n",
    )
    .unwrap();
    let out = "o$(touch INJECTED)";
    let o = tdadp(&["sweep", "s.toml", "--slurm", "--out", out], dir.path());
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let script = std::fs::read_to_string(dir.path().join(out).join("sweep.sbatch")).unwrap();
    let cd = script.lines().find(|l| l.starts_with("cd ")).unwrap();
    let exec = script.lines().find(|l| l.starts_with("exec ")).unwrap();
    let probe = format!("{cd}\nprintf '%s\\n' {}", &exec["exec ".len()..]);
    let run = Command::new("bash")
        .arg("-c")
        .arg(&probe)
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert!(run.status.success(), "{}", stderr(&run));
    let words = String::from_utf8_lossy(&run.stdout).into_owned();
    assert!(
        words.lines().any(|w| w.ends_with("/o$(touch INJECTED)")),
        "{words}"
    );
    assert!(!dir.path().join("INJECTED").exists(), "{script}");
}

/// Medium defect: two sweeps into one folder at once — the first reported `results.csv`
/// with 37 of 40 rows. The second is now refused while the first holds the folder's lock.
#[test]
fn a_second_sweep_into_a_folder_being_written_is_refused() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(
        dir.path().join("s.toml"),
        "base = \"paper\"\n[parameters]\nsteps = [200000]\nseed = { range = [0, 4] }\n",
    )
    .unwrap();
    let mut first = Command::new(env!("CARGO_BIN_EXE_tdadp"))
        .args(["sweep", "s.toml", "--out", "sw", "--jobs", "1"])
        .current_dir(dir.path())
        .stdout(Stdio::null())
        .stderr(Stdio::null())
        .spawn()
        .unwrap();
    let progress = dir.path().join("sw/progress-0-of-1.csv");
    let start = Instant::now();
    while !progress.exists() && start.elapsed() < Duration::from_secs(60) {
        std::thread::sleep(Duration::from_millis(20));
    }
    let o = tdadp(
        &["sweep", "s.toml", "--out", "sw", "--jobs", "1"],
        dir.path(),
    );
    let still_running = first.try_wait().unwrap().is_none();
    let _ = first.kill();
    let _ = first.wait();
    assert!(
        still_running,
        "the first sweep ended before the second started"
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("another tdadp process"),
        "{}",
        stderr(&o)
    );
}

/// Medium defect: a tunings folder that cannot be written threw the finished comparison
/// away. The comparison is written first; the failure to store the tunings is exit 1
/// naming where the comparison is.
#[test]
fn an_unwritable_tunings_folder_keeps_the_comparison() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("tuned"), "a file, not a folder").unwrap();
    let o = tdadp(
        &[
            "compare",
            "paper",
            "--out",
            "cmp",
            "--set",
            "steps=1500",
            "--quick",
            "--variants",
            "pid",
            "--no-corners",
            "--tunings",
            "tuned",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(1), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("the comparison is in"),
        "{}",
        stderr(&o)
    );
    assert!(dir.path().join("cmp/compare.md").is_file());
}
