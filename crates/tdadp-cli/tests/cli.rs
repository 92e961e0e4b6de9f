//! The `tdadp` command end to end: outputs, determinism, exit codes, and bad input that writes
//! nothing.

mod common;

use common::tdadp;
use std::process::{Command, Output};

fn stderr(o: &Output) -> String {
    String::from_utf8_lossy(&o.stderr).into_owned()
}

fn stdout(o: &Output) -> String {
    String::from_utf8_lossy(&o.stdout).into_owned()
}

#[test]
fn run_writes_every_file_and_the_resolved_scenario_reproduces_it_byte_for_byte() {
    let dir = tempfile::tempdir().unwrap();
    let o = tdadp(
        &["run", "paper", "--out", "a", "--set", "steps=3000", "--svg"],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = stdout(&o);
    assert!(out.contains("tail RMS") && out.contains("wrote a"), "{out}");
    for f in [
        "trajectory.csv",
        "summary.json",
        "scenario.toml",
        "states.png",
        "path.png",
        "torques.png",
        "states.svg",
    ] {
        assert!(dir.path().join("a").join(f).is_file(), "missing {f}");
    }
    // The default controller learns: Fig. 5 and the learned weights are written.
    for f in ["weights.png", "weights.json"] {
        assert!(dir.path().join("a").join(f).is_file(), "missing {f}");
    }
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("a/summary.json")).unwrap())
            .unwrap();
    assert_eq!(summary["scenario"], "paper");
    assert_eq!(summary["controller"], "adp-tracker");
    assert!(summary["learning"]["identifier_error_rms_head"].is_number());
    assert_eq!(summary["steps"], 3000);
    assert_eq!(summary["termination"]["status"], "completed");
    assert!(summary["tool"]["version"].is_string() && summary["schema_version"].is_number());
    for ch in 0..2 {
        let t = &summary["metrics"]["tracking"][ch];
        assert!(
            t["whole"]["rms"].is_number()
                && t["tail"]["max_abs"].is_number()
                && t["whole"]["iae"].is_number()
        );
    }
    let header = std::fs::read_to_string(dir.path().join("a/trajectory.csv")).unwrap();
    let header = header.lines().next().unwrap();
    for col in [
        "t_s",
        "v",
        "omega",
        "v_d",
        "e_omega",
        "tau1_cmd",
        "tau2_applied",
        "x_m",
        "y_d_m",
        "resistance_1_nm",
        "input_delay",
    ] {
        assert!(
            header.split(',').any(|c| c == col),
            "no column {col} in {header}"
        );
    }
    // The written scenario runs unchanged and gives the same bytes (same inputs, same seed).
    let o = tdadp(&["run", "a/scenario.toml", "--out", "b"], dir.path());
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    for f in ["trajectory.csv", "summary.json"] {
        let (x, y) = (
            std::fs::read(dir.path().join("a").join(f)).unwrap(),
            std::fs::read(dir.path().join("b").join(f)).unwrap(),
        );
        assert!(
            x == y,
            "{f} differs between a run and the rerun of its scenario.toml"
        );
    }
    // Another seed changes the time-varying delays, hence the trajectory.
    let o = tdadp(
        &["run", "a/scenario.toml", "--out", "c", "--seed", "99"],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(0));
    assert!(
        std::fs::read(dir.path().join("a/trajectory.csv")).unwrap()
            != std::fs::read(dir.path().join("c/trajectory.csv")).unwrap()
    );
}

#[test]
fn bad_input_exits_2_with_one_line_naming_the_key_and_writes_nothing() {
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("bad.toml"), "name = \"x\"\n[plant\n").unwrap();
    std::fs::write(
        dir.path().join("unknown.toml"),
        tdadp::scenario::presets::find("paper")
            .unwrap()
            .text()
            .replace("mass_kg = 26.4", "mass_kg = 26.4\nmass_lb = 58.2"),
    )
    .unwrap();
    let cases: &[(&[&str], &str)] = &[
        (&["run", "bad.toml", "--out", "o"], "line 2"),
        (&["run", "unknown.toml", "--out", "o"], "mass_lb"),
        (
            &["run", "paper", "--out", "o", "--set", "plant.mass_kg=-1"],
            "plant.mass_kg",
        ),
        (&["run", "paper", "--out", "o", "--set", "dt_s=0"], "dt_s"),
        (
            &[
                "run",
                "paper",
                "--out",
                "o",
                "--set",
                "plant.delay.state_min=3",
            ],
            "plant.delay.state_min",
        ),
        (
            &[
                "run",
                "paper",
                "--out",
                "o",
                "--set",
                "plant.delay.input_nominal=2.5",
            ],
            "plant.delay.input_nominal",
        ),
        (
            &[
                "run",
                "paper",
                "--out",
                "o",
                "--set",
                "plant.inertia_kg_m2=nan",
            ],
            "plant.inertia_kg_m2",
        ),
        (
            &["run", "paper", "--out", "o", "--set", "nokey"],
            "KEY=VALUE",
        ),
        (&["run", "nosuch", "--out", "o"], "nosuch"),
        (&["run", "missing.toml", "--out", "o"], "missing.toml"),
        (&["check", "unknown.toml"], "mass_lb"),
        (&["scenario", "show", "nosuch"], "nosuch"),
        (&["plot", "nowhere"], "trajectory.csv"),
    ];
    for (args, needle) in cases {
        let o = tdadp(args, dir.path());
        let err = stderr(&o);
        assert_eq!(o.status.code(), Some(2), "{args:?}: {err}");
        assert!(err.contains(needle), "{args:?}: `{needle}` not in: {err}");
        assert_eq!(
            err.trim_end().lines().count(),
            1,
            "{args:?}: not one line: {err}"
        );
        assert!(!err.contains("panicked"), "{args:?}: {err}");
        assert!(
            !dir.path().join("o").exists() && !dir.path().join("runs").exists(),
            "{args:?} wrote output"
        );
    }
}

#[test]
fn force_replaces_only_a_folder_tdadp_wrote() {
    let dir = tempfile::tempdir().unwrap();
    // A folder of the user's is never replaced, with or without --force.
    std::fs::create_dir(dir.path().join("keep")).unwrap();
    std::fs::write(dir.path().join("keep/precious.txt"), "data").unwrap();
    for force in [false, true] {
        let mut args = vec!["run", "paper", "--out", "keep", "--set", "steps=100"];
        if force {
            args.push("--force");
        }
        let o = tdadp(&args, dir.path());
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(
            stderr(&o).contains("not written by tdadp"),
            "{}",
            stderr(&o)
        );
        assert_eq!(
            std::fs::read_to_string(dir.path().join("keep/precious.txt")).unwrap(),
            "data"
        );
    }
    // Nor a file.
    std::fs::write(dir.path().join("afile"), "mine").unwrap();
    let o = tdadp(
        &[
            "run",
            "paper",
            "--out",
            "afile",
            "--set",
            "steps=100",
            "--force",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert_eq!(
        std::fs::read_to_string(dir.path().join("afile")).unwrap(),
        "mine"
    );
    // A folder tdadp wrote is refused without --force and replaced with it.
    let run = |extra: &[&str]| {
        let mut args = vec!["run", "paper", "--out", "mine", "--set", "steps=100"];
        args.extend_from_slice(extra);
        tdadp(&args, dir.path())
    };
    assert_eq!(run(&[]).status.code(), Some(0));
    let o = run(&[]);
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("--force"));
    let o = run(&["--force"]);
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(dir.path().join("mine/summary.json").is_file());
    // Without --out, a second run goes next to the first instead of over it.
    for _ in 0..2 {
        assert_eq!(
            tdadp(&["run", "paper", "--set", "steps=100"], dir.path())
                .status
                .code(),
            Some(0)
        );
    }
    assert!(
        dir.path().join("runs/paper/summary.json").is_file()
            && dir.path().join("runs/paper-2/summary.json").is_file()
    );
    // No staging folder is left behind.
    let leftovers: Vec<_> = std::fs::read_dir(dir.path().join("runs"))
        .unwrap()
        .filter_map(|e| e.ok())
        .filter(|e| e.file_name().to_string_lossy().starts_with('.'))
        .collect();
    assert!(leftovers.is_empty());
}

#[test]
fn divergence_stops_the_run_keeps_what_ran_and_exits_3() {
    let dir = tempfile::tempdir().unwrap();
    // A bound of 0.5 m/s on the state is crossed while the robot speeds up to 1.2 m/s.
    let o = tdadp(
        &[
            "run",
            "paper-pid",
            "--out",
            "d",
            "--set",
            "limits.state_abs_max=0.5",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(3), "{}", stderr(&o));
    assert!(stderr(&o).contains("state v"), "{}", stderr(&o));
    let summary: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("d/summary.json")).unwrap())
            .unwrap();
    let t = &summary["termination"];
    assert_eq!(t["status"], "diverged");
    assert_eq!(t["signal"], "state v");
    let step = t["step"].as_u64().unwrap();
    assert!(step > 0 && step < 3000, "{t}");
    let rows = std::fs::read_to_string(dir.path().join("d/trajectory.csv"))
        .unwrap()
        .lines()
        .count()
        - 1;
    assert_eq!(
        rows as u64, step,
        "every step before the divergence is kept"
    );
    assert!(dir.path().join("d/states.png").is_file());
}

#[test]
fn presets_print_as_toml_that_runs_unchanged_and_plot_redraws() {
    let dir = tempfile::tempdir().unwrap();
    let list = stdout(&tdadp(&["scenario", "list"], dir.path()));
    for p in tdadp::scenario::presets::PRESETS {
        assert!(list.contains(p.name));
        let shown = tdadp(&["scenario", "show", p.name], dir.path());
        assert_eq!(shown.status.code(), Some(0));
        let file = dir.path().join(format!("{}.toml", p.name));
        std::fs::write(&file, &shown.stdout).unwrap();
        let o = tdadp(&["check", file.to_str().unwrap()], dir.path());
        assert_eq!(o.status.code(), Some(0), "{}: {}", p.name, stderr(&o));
    }
    let o = tdadp(
        &["run", "open-loop.toml", "--out", "ol", "--set", "steps=500"],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    std::fs::remove_file(dir.path().join("ol/states.png")).unwrap();
    let o = tdadp(&["plot", "ol", "--svg"], dir.path());
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    assert!(
        dir.path().join("ol/states.png").is_file() && dir.path().join("ol/torques.svg").is_file()
    );
}

#[test]
fn the_readme_lq_scenario_runs_as_written_and_reports_p_and_k() {
    let readme =
        std::fs::read_to_string(concat!(env!("CARGO_MANIFEST_DIR"), "/../../README.md")).unwrap();
    let start = readme
        .find("```toml\nschema = 2\nname = \"lq-check\"")
        .expect("the README shows the lq-check scenario")
        + "```toml\n".len();
    let end = start + readme[start..].find("```").unwrap();
    let dir = tempfile::tempdir().unwrap();
    std::fs::write(dir.path().join("lq.toml"), &readme[start..end]).unwrap();
    let o = tdadp(&["run", "lq.toml", "--out", "lq"], dir.path());
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let s: serde_json::Value =
        serde_json::from_str(&std::fs::read_to_string(dir.path().join("lq/summary.json")).unwrap())
            .unwrap();
    // The DARE solution of this double integrator with Q = I, R = 1 (value iteration in
    // tdadp::lq; scipy.linalg.solve_discrete_are gives the same to 1e-12).
    let p: Vec<Vec<f64>> =
        serde_json::from_value(s["controller_report"]["critic"]["value_matrix"].clone()).unwrap();
    let k: Vec<Vec<f64>> =
        serde_json::from_value(s["controller_report"]["action"]["gain"].clone()).unwrap();
    let (p_star, k_star): ([[f64; 2]; 2], [f64; 2]) = (
        [
            [18.342158693856458, 10.904631342900249],
            [10.904631342900249, 18.91098472466662],
        ],
        [0.9170415473519592, 1.6820521590406123],
    );
    let cells = || (0..2).flat_map(|i| (0..2).map(move |j| (i, j)));
    let p_norm = cells()
        .map(|(i, j)| p_star[i][j] * p_star[i][j])
        .sum::<f64>()
        .sqrt();
    let p_err = cells()
        .map(|(i, j)| (p[i][j] - p_star[i][j]).powi(2))
        .sum::<f64>()
        .sqrt()
        / p_norm;
    let k_norm = (k_star[0] * k_star[0] + k_star[1] * k_star[1]).sqrt();
    let k_err = ((k[0][0] - k_star[0]).powi(2) + (k[0][1] - k_star[1]).powi(2)).sqrt() / k_norm;
    assert!(p_err < 0.05 && k_err < 0.05, "P {p:?}, K {k:?}");
    assert!(
        s["controller_report"]["critic"]["bellman_residual_rms_end"]
            .as_f64()
            .unwrap()
            < s["controller_report"]["critic"]["bellman_residual_rms_start"]
                .as_f64()
                .unwrap()
    );
    assert!(dir.path().join("lq/weights.png").is_file());
}

#[test]
fn a_run_can_start_from_the_weights_of_an_earlier_run() {
    let dir = tempfile::tempdir().unwrap();
    let o = tdadp(
        &["run", "paper", "--out", "a", "--set", "steps=2000"],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // Resolved relative to the scenario file: a/scenario.toml names a/weights.json.
    let o = tdadp(
        &[
            "run",
            "a/scenario.toml",
            "--out",
            "b",
            "--set",
            "controller.initial_weights=\"weights.json\"",
            "--set",
            "controller.learn_critic=false",
            "--set",
            "controller.learn_action=false",
            "--set",
            "controller.learn_resistance=false",
            "--set",
            "controller.learn_identifier=false",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    // Nothing learns in b, so it ends with exactly the weights it started from.
    let (wa, wb) = (
        std::fs::read(dir.path().join("a/weights.json")).unwrap(),
        std::fs::read(dir.path().join("b/weights.json")).unwrap(),
    );
    assert!(wa == wb, "a frozen run must keep the loaded weights");
    std::fs::write(dir.path().join("a/bad.json"), "{\"critic\": [[1.0]]}").unwrap();
    for (file, needle) in [
        ("missing.json", "cannot read"),
        ("bad.json", "controller.initial_weights"),
    ] {
        let o = tdadp(
            &[
                "run",
                "a/scenario.toml",
                "--out",
                "c",
                "--set",
                &format!("controller.initial_weights=\"{file}\""),
            ],
            dir.path(),
        );
        assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
        assert!(
            stderr(&o).contains(needle) && stderr(&o).contains("initial_weights"),
            "{}",
            stderr(&o)
        );
        assert!(!dir.path().join("c").exists());
    }
}

#[test]
fn compare_writes_a_table_with_every_variant() {
    let dir = tempfile::tempdir().unwrap();
    let args = |out: &'static str| -> Vec<&'static str> {
        vec![
            "compare",
            "paper",
            "--out",
            out,
            "--set",
            "steps=2000",
            "--seeds",
            "2",
            "--quick",
            "--tunings",
            "tuned",
        ]
    };
    let o = tdadp(&args("cmp"), dir.path());
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let table = stdout(&o);
    for v in [
        "adp",
        "adp-ls",
        "adp-frozen",
        "adp-identifier-only",
        "adp-no-delay-comp",
        "adp-servo",
        "adp-servo-observer",
        "adp-servo-frozen",
        "pid",
        "pid-preview",
        "smith-pi",
        "lqi",
        "feedforward-only",
    ] {
        assert!(table.contains(&format!("| {v} |")), "no row {v} in {table}");
    }
    for needle in [
        "**Verdict.**",
        "worst declared e_v",
        "Ranking by mean tail RMS",
        "tuned now",
    ] {
        assert!(table.contains(needle), "no {needle:?} in {table}");
    }
    let doc: serde_json::Value = serde_json::from_str(
        &std::fs::read_to_string(dir.path().join("cmp/compare.json")).unwrap(),
    )
    .unwrap();
    assert_eq!(doc["comparison"]["seeds"].as_array().unwrap().len(), 2);
    // 9 tracker variants, the servo's three twins, 4 tuned baselines (the `-dob` ones are for
    // servo scenarios), the feedforward.
    assert_eq!(doc["comparison"]["variants"].as_array().unwrap().len(), 17);
    // `compare --help` names every variant a comparison runs (the list is written by hand).
    let help = stdout(&tdadp(&["compare", "--help"], dir.path()));
    for v in doc["comparison"]["variants"].as_array().unwrap() {
        let name = v["name"].as_str().unwrap();
        assert!(
            help.contains(&format!("`{name}`")),
            "`compare --help` lacks {name}: {help}"
        );
    }
    // The four constant corners and the square profile between them.
    assert_eq!(doc["comparison"]["corners"].as_array().unwrap().len(), 5);
    assert!(doc["schema_version"].is_number());
    for f in [
        "compare.md",
        "compare.csv",
        "compare_adp.png",
        "compare_adp-servo.png",
        "compare_baseline.png",
        "compare_rms.png",
        "compare_torques.png",
    ] {
        assert!(dir.path().join("cmp").join(f).is_file(), "missing {f}");
    }
    // One CSV row per variant, delay condition (the scenario and its 5 corners) and seed; a
    // condition whose runs do not depend on the seed is one run, one row.
    let csv = std::fs::read_to_string(dir.path().join("cmp/compare.csv")).unwrap();
    let mut rows: std::collections::BTreeMap<(String, String), usize> = Default::default();
    for line in csv.lines().skip(1) {
        let f = csv_fields(line);
        *rows.entry((f[0].clone(), f[2].clone())).or_default() += 1;
    }
    assert_eq!(rows.len(), 17 * 6, "{rows:?}");
    assert!(rows.values().all(|&n| n == 1 || n == 2), "{rows:?}");
    // The four tunings were stored; a second comparison reuses them and gives the same table.
    let stored = std::fs::read_dir(dir.path().join("tuned")).unwrap().count();
    assert_eq!(stored, 4);
    let again = tdadp(&args("cmp2"), dir.path());
    assert_eq!(again.status.code(), Some(0), "{}", stderr(&again));
    let second = stdout(&again);
    assert!(second.contains("a stored tuning") && !second.contains("tuned now"));
    let body = |t: &str| {
        t.replace("a stored tuning", "tuned now")
            .replace("cmp2", "cmp")
    };
    assert_eq!(body(&second), body(&table));
}

#[test]
fn compare_refuses_evaluation_seeds_among_the_tuning_seeds() {
    let dir = tempfile::tempdir().unwrap();
    let o = tdadp(
        &[
            "compare",
            "paper",
            "--out",
            "cmp",
            "--set",
            "seed=1000",
            "--seeds",
            "3",
        ],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(stderr(&o).contains("tuning.seeds"), "{}", stderr(&o));
    assert!(!dir.path().join("cmp").exists());
    let o = tdadp(
        &["compare", "paper", "--out", "cmp", "--variants", "adp,nope"],
        dir.path(),
    );
    assert_eq!(o.status.code(), Some(2), "{}", stderr(&o));
    assert!(
        stderr(&o).contains("nope") && stderr(&o).contains("smith-pi"),
        "{}",
        stderr(&o)
    );
}

#[test]
fn a_reader_that_goes_away_is_not_a_crash() {
    // `tdadp scenario show paper | head -1`: the read end of stdout closes before tdadp
    // writes; a write to it fails with a broken pipe, which must not panic or fail the command.
    let mut child = Command::new(env!("CARGO_BIN_EXE_tdadp"))
        .args(["scenario", "show", "paper"])
        .stdout(std::process::Stdio::piped())
        .stderr(std::process::Stdio::piped())
        .spawn()
        .unwrap();
    drop(child.stdout.take());
    let out = child.wait_with_output().unwrap();
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(out.status.success(), "exit {:?}: {stderr}", out.status);
    assert!(!stderr.contains("panicked"), "{stderr}");
}

#[test]
fn bench_runs_every_case() {
    // One sample per case (each at least 50 ms): the cases are valid and none diverges.
    let dir = tempfile::tempdir().unwrap();
    let o = tdadp(&["bench", "--repeats", "1"], dir.path());
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let out = stdout(&o);
    for case in tdadp::experiment::bench::CASES {
        assert!(out.contains(case.label), "no {} in {out}", case.label);
    }
    assert!(
        out.contains(tdadp::experiment::bench::Q_CRITIC_LABEL),
        "{out}"
    );
}

/// The fields of one CSV line (quoted fields may hold commas; `""` is a quote).
fn csv_fields(line: &str) -> Vec<String> {
    let mut fields = vec![String::new()];
    let mut quoted = false;
    let mut chars = line.chars().peekable();
    while let Some(c) = chars.next() {
        match c {
            '"' if quoted && chars.peek() == Some(&'"') => {
                chars.next();
                fields.last_mut().unwrap().push('"');
            }
            '"' => quoted = !quoted,
            ',' if !quoted => fields.push(String::new()),
            c => fields.last_mut().unwrap().push(c),
        }
    }
    fields
}

#[test]
fn long_work_writes_progress_lines_when_stderr_is_a_pipe() {
    // stderr is a pipe here (Command::output), so no bar: plain lines, one per interval (1 ms
    // here, 10 s by default), and a last line with the total; stdout is unchanged by them.
    let dir = tempfile::tempdir().unwrap();
    let o = std::process::Command::new(env!("CARGO_BIN_EXE_tdadp"))
        .args(["run", "paper-pid", "--set", "steps=20000", "--out", "r"])
        .env("TDADP_PROGRESS_INTERVAL_MS", "1")
        .current_dir(dir.path())
        .output()
        .unwrap();
    assert_eq!(o.status.code(), Some(0), "{}", stderr(&o));
    let err = stderr(&o);
    assert!(
        err.lines()
            .any(|l| l.starts_with("paper-pid: ") && l.contains("/20000 steps (")),
        "no progress line in {err}"
    );
    assert!(
        err.lines()
            .any(|l| l.starts_with("paper-pid: 20000 steps done in ")),
        "no last line in {err}"
    );
    assert!(!stdout(&o).contains("steps ("), "progress reached stdout");
    // The default interval is 10 s: a run of a second writes no progress line.
    let quiet = tdadp(
        &["run", "paper-pid", "--set", "steps=2000", "--out", "q"],
        dir.path(),
    );
    assert!(!stderr(&quiet).contains("steps done"), "{}", stderr(&quiet));
}
