//! A fuzz harness on stable Rust: seeded random mutations (driven through `arbitrary`'s
//! `Unstructured`) of every text a user hands tdadp — scenario files, `--set` overrides,
//! sweep files, sweep progress files and `weights.json` — asserting that none makes the
//! library panic, that every refusal is a one-line error of bounded length, and that what
//! `check` accepts builds and steps.
//!
//! `cargo test` runs a bounded budget (`TDADP_FUZZ_CASES`, default 10,000 cases over the five
//! targets); a long campaign sets it higher, e.g. `TDADP_FUZZ_CASES=1000000`, and
//! `TDADP_FUZZ_SEED` picks another stream of cases. A failure prints the target, the case
//! number and its input.

use arbitrary::Unstructured;
use rand::{Rng, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::panic::{AssertUnwindSafe, catch_unwind};
use tdadp::control::Weights;
use tdadp::error::ConfigError;
use tdadp::experiment::sweep::Sweep;
use tdadp::scenario::{Scenario, parse_override_value, presets};

/// Values that broke or strained tdadp once, and the edges of every type.
const VALUES: &[&str] = &[
    "0",
    "1",
    "-1",
    "2",
    "0.0",
    "-0.0",
    "1e308",
    "-1e308",
    "1.7976931348623157e308",
    "1e-300",
    "5e-324",
    "nan",
    "inf",
    "-inf",
    "18446744073709551615",
    "9223372036854775807",
    "-9223372036854775808",
    "4611686018427387904",
    "100000",
    "100001",
    "1000000",
    "1e6",
    "1e9",
    "2.64e-5",
    "1e-100",
    "1000",
    "0.5",
    "3",
    "23",
    "\"\"",
    "\"x\"",
    "\"..\"",
    "\"/dev/zero\"",
    "\"a\\u0000b\"",
    "\"a\\tb\"",
    "\"\\u001b[31m\"",
    "true",
    "false",
    "[]",
    "[[]]",
    "[1]",
    "[1, 2]",
    "[0.0, 0.0]",
    "[[1.0]]",
    "[[1e155]]",
    "[\"abc\"]",
    "{}",
    "{ kind = \"jump\" }",
    "{ uniform = [-1e308, 1e308] }",
    "{ uniform = [1, 1] }",
    "{ range = [0, 3] }",
    "{ range = [5, 0] }",
    "\"paper\"",
    "\"flat\"",
    "\"sine\"",
    "\"constant\"",
    "\"lqr\"",
    "\"auto\"",
    "\"gradient\"",
    "\"least-squares\"",
    "\"random-walk\"",
    "\"pid\"",
    "\"open-loop\"",
    "\"adp-tracker\"",
    "\"linear\"",
    "\"wmr\"",
    "1979-05-27T07:32:00Z",
];

fn budget() -> usize {
    std::env::var("TDADP_FUZZ_CASES")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(10_000)
}

fn seed() -> u64 {
    std::env::var("TDADP_FUZZ_SEED")
        .ok()
        .and_then(|v| v.parse().ok())
        .unwrap_or(13)
}

/// Random bytes for one case's `Unstructured`.
fn bytes(rng: &mut ChaCha8Rng) -> Vec<u8> {
    let mut b = vec![0u8; 512];
    rng.fill_bytes(&mut b);
    b
}

fn pick<'a, T>(u: &mut Unstructured<'_>, items: &'a [T]) -> &'a T {
    u.choose(items).unwrap_or(&items[0])
}

/// Every dotted key the presets mention, and a few that exist nowhere.
fn vocabulary() -> Vec<String> {
    let mut keys = vec![
        "a.b".to_string(),
        "plant.nosuch".into(),
        "controller.model.mass_kg".into(),
        "controller.window".into(),
        "controller.critic_law.forgetting".into(),
        "output.trajectory".into(),
        "output.record_every".into(),
        "sensor.noise_std".into(),
        "tuning.seeds".into(),
        "plant.delay.profile.hold_steps".into(),
        "controller.initial_weights".into(),
    ];
    for p in presets::PRESETS {
        collect_keys(
            &toml::Value::Table(p.load().unwrap().to_table()),
            "",
            &mut keys,
        );
    }
    keys.sort();
    keys.dedup();
    keys
}

fn collect_keys(v: &toml::Value, prefix: &str, out: &mut Vec<String>) {
    if let toml::Value::Table(t) = v {
        for (k, v) in t {
            let key = if prefix.is_empty() {
                k.clone()
            } else {
                format!("{prefix}.{k}")
            };
            out.push(key.clone());
            collect_keys(v, &key, out);
        }
    }
}

/// A mutated copy of `text`: lines dropped, repeated, swapped, cut, values replaced by edge
/// values, keys added, bytes inserted.
fn mutate(text: &str, u: &mut Unstructured<'_>, keys: &[String]) -> String {
    let mut lines: Vec<String> = text.lines().map(str::to_string).collect();
    let rounds = u.int_in_range(1..=4).unwrap_or(1);
    for _ in 0..rounds {
        if lines.is_empty() {
            lines.push(String::new());
        }
        let i = u.choose_index(lines.len()).unwrap_or(0);
        match u.int_in_range(0..=9).unwrap_or(0) {
            0 => {
                lines.remove(i);
            }
            1 => {
                let l = lines[i].clone();
                lines.insert(i, l);
            }
            2 => {
                let j = u.choose_index(lines.len()).unwrap_or(0);
                lines.swap(i, j);
            }
            3 => {
                let cut = u.choose_index(lines[i].len() + 1).unwrap_or(0);
                let cut = (0..=cut)
                    .rev()
                    .find(|c| lines[i].is_char_boundary(*c))
                    .unwrap_or(0);
                lines[i].truncate(cut);
            }
            4..=6 => {
                if let Some((k, _)) = lines[i].split_once('=') {
                    lines[i] = format!("{k}= {}", pick(u, VALUES));
                }
            }
            7 => {
                let key = pick(u, keys).rsplit('.').next().unwrap_or("x").to_string();
                lines.insert(i, format!("{key} = {}", pick(u, VALUES)));
            }
            8 => {
                let junk: String = (0..u.int_in_range(1..=6).unwrap_or(1))
                    .map(|_| {
                        *pick(
                            u,
                            &['[', ']', '{', '}', '"', '=', '.', '\n', '#', ',', 'é', '\0'],
                        )
                    })
                    .collect();
                let at = u.choose_index(lines[i].len() + 1).unwrap_or(0);
                let at = (0..=at)
                    .rev()
                    .find(|c| lines[i].is_char_boundary(*c))
                    .unwrap_or(0);
                lines[i].insert_str(at, &junk);
            }
            _ => {
                let depth = u.int_in_range(1..=3000).unwrap_or(1);
                lines.insert(
                    i,
                    format!("deep = {}{}", "[".repeat(depth), "]".repeat(depth)),
                );
            }
        }
    }
    lines.join("\n")
}

/// An error must be one line of bounded length.
fn clean_error(e: &ConfigError, input: &dyn std::fmt::Debug) {
    let text = e.to_string();
    assert!(!text.is_empty(), "empty error for {input:?}");
    assert!(
        !text.contains('\n'),
        "multi-line error {text:?} for {input:?}"
    );
    assert!(
        text.len() < 4000,
        "{} bytes of error for {input:?}",
        text.len()
    );
}

/// What `check` accepts builds and runs a few steps without a panic.
fn accepted(scenario: Scenario, input: &dyn std::fmt::Debug) {
    match scenario.check() {
        Ok(checked) => {
            if checked.scenario().controller.initial_weights().is_some() {
                return;
            }
            let mut sim = checked
                .build(false)
                .unwrap_or_else(|e| panic!("check accepted, build refused: {e} for {input:?}"));
            sim.run_for(20);
        }
        Err(e) => clean_error(&e, input),
    }
}

/// Runs `cases` cases of `target`, reporting the case that panicked.
fn campaign(name: &str, cases: usize, salt: u64, target: &dyn Fn(&mut Unstructured<'_>) -> String) {
    let mut rng = ChaCha8Rng::seed_from_u64(seed() ^ salt);
    let start = std::time::Instant::now();
    for case in 0..cases {
        let data = bytes(&mut rng);
        let mut u = Unstructured::new(&data);
        let mut input = String::new();
        let outcome = catch_unwind(AssertUnwindSafe(|| {
            input = target(&mut u);
        }));
        if let Err(panic) = outcome {
            let data_hex: String = data.iter().map(|b| format!("{b:02x}")).collect();
            eprintln!("fuzz {name}: case {case} panicked; bytes {data_hex}");
            std::panic::resume_unwind(panic);
        }
    }
    eprintln!(
        "fuzz {name}: {cases} cases in {:.1} s",
        start.elapsed().as_secs_f64()
    );
}

/// A preset's text, weighted towards the cheap ones (a check of the tracker does Riccati
/// designs).
fn preset_text(u: &mut Unstructured<'_>) -> String {
    let names = [
        "open-loop",
        "lq-check",
        "paper-pid",
        "figure-eight",
        "paper",
        "paper-literal",
        // The servo's keys (issue 21: two of them passed `check` and panicked).
        "paper-servo",
    ];
    let name: &&str = pick(u, &names[..]);
    presets::find(name).unwrap().text()
}

#[test]
fn mutated_scenario_files_are_refused_cleanly_or_build() {
    let keys = vocabulary();
    campaign("scenario", budget() * 3 / 10, 1, &|u| {
        let text = mutate(&preset_text(u), u, &keys);
        match Scenario::from_toml(&text, "fuzz.toml", &[]) {
            Ok(s) => accepted(s, &text),
            Err(e) => clean_error(&e, &text),
        }
        text
    });
}

#[test]
fn random_set_overrides_are_refused_cleanly_or_build() {
    let keys = vocabulary();
    campaign("set", budget() * 3 / 10, 2, &|u| {
        let base = preset_text(u);
        let n = u.int_in_range(1..=3).unwrap_or(1);
        let mut overrides = Vec::new();
        for _ in 0..n {
            let mut key = pick(u, &keys).clone();
            if u.ratio(1, 10).unwrap_or(false) {
                key.push_str(".x");
            }
            if u.ratio(1, 20).unwrap_or(false) {
                key = vec!["a"; u.int_in_range(1..=40).unwrap_or(1)].join(".");
            }
            let value = if u.ratio(1, 4).unwrap_or(false) {
                let bytes: Vec<u8> = (0..u.int_in_range(0..=12).unwrap_or(0))
                    .map(|_| u.arbitrary::<u8>().unwrap_or(b'x'))
                    .collect();
                String::from_utf8_lossy(&bytes).into_owned()
            } else {
                pick(u, VALUES).to_string()
            };
            overrides.push((key, parse_override_value(&value)));
        }
        match Scenario::from_toml(&base, "fuzz", &overrides) {
            Ok(s) => accepted(s, &overrides),
            Err(e) => clean_error(&e, &overrides),
        }
        format!("{overrides:?}")
    });
}

const SWEEP: &str = r#"base = "open-loop"
samples = 2
sweep_seed = 0
trajectories = false
[parameters]
"plant.mass_kg" = [20.0, 26.4]
"plant.soil.k_rc" = { uniform = [0.06, 0.2] }
seed = { range = [0, 2] }
[zip.pair]
"plant.delay.input_max" = [0, 2]
"plant.delay.input_min" = [0, 1]
[controllers]
a = "open-loop"
"#;

fn sweep_loader(name: &str) -> Result<Scenario, ConfigError> {
    presets::find(name).map(|p| p.load()).unwrap_or_else(|| {
        Err(ConfigError::Parse {
            key: None,
            message: format!("no preset `{}`", tdadp::error::truncated(name)),
        })
    })
}

#[test]
fn mutated_sweep_files_are_refused_cleanly_or_validate() {
    let keys: Vec<String> = [
        "samples",
        "sweep_seed",
        "base",
        "trajectories",
        "steps",
        "seed",
    ]
    .iter()
    .map(|s| s.to_string())
    .chain(vocabulary())
    .collect();
    campaign("sweep", budget() * 2 / 10, 3, &|u| {
        let text = mutate(SWEEP, u, &keys);
        match Sweep::from_toml(&text, "fuzz-sweep.toml", &sweep_loader) {
            Ok(sweep) => {
                let total = sweep.total();
                assert!(
                    (1..=tdadp::experiment::sweep::MAX_RUNS).contains(&total),
                    "{total} runs: {text}"
                );
                let i = u.choose_index(total).unwrap_or(0);
                if let Err(e) = sweep.validate(i..i + 1) {
                    clean_error(&e, &text);
                }
            }
            Err(e) => clean_error(&e, &text),
        }
        text
    });
}

#[test]
fn mutated_progress_files_keep_only_well_formed_rows_of_the_sweep() {
    let sweep = Sweep::from_toml(SWEEP, "s.toml", &sweep_loader).unwrap();
    let header = sweep.header();
    let (row, _) = sweep.run(0).unwrap();
    let good = format!("{header}\n{}\n", row.line);
    let keys: Vec<String> = vec!["0".into(), "7".into(), "9999".into()];
    campaign("progress", budget() / 10, 4, &|u| {
        let text = mutate(&good, u, &keys)
            + if u.arbitrary().unwrap_or(false) {
                "\n"
            } else {
                ""
            };
        if let Ok((rows, complete)) = sweep.parse_rows(&text) {
            assert!(complete <= text.len());
            for (run, r) in &rows {
                assert!(*run < sweep.total(), "run {run} kept from {text:?}");
                assert!(!r.line.contains('\n'));
                // A kept row is a whole row of this sweep: as many columns as the header.
                let fields = tdadp::experiment::sweep::split_csv(&r.line).unwrap();
                assert_eq!(
                    fields.len(),
                    tdadp::experiment::sweep::split_csv(&header).unwrap().len()
                );
            }
        }
        text
    });
}

#[test]
fn mutated_weights_files_are_refused_cleanly() {
    let doc = r#"{"schema_version": 2, "tool": "tdadp", "controller": "adp-tracker",
 "weights": {"critic": [[0.1, 0.2], [0.3]], "action": [[1.0], [2.0]]}}"#;
    let keys: Vec<String> = vec!["critic".into(), "weights".into()];
    campaign("weights", budget() / 10, 5, &|u| {
        let text = mutate(doc, u, &keys).replace(" = ", ": ");
        if let Ok(value) = serde_json::from_str::<serde_json::Value>(&text) {
            let _ = Weights::from_json(&value);
        }
        text
    });
}
