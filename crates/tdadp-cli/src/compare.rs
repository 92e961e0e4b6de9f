//! `tdadp compare`: several controllers on one scenario, over one or more seeds, as a table
//! (markdown on stdout and in `compare.md`, data in `compare.json`) and overlay plots.
//!
//! The variants (docs/method.md §8):
//! - `adp` — the scenario's ADP tracker as configured (critic law (53) by default);
//! - `adp-ls` — the same with the least-squares critic (TDADP-4) started from zero, a 100-sample
//!   learning period and a slower actor;
//! - `adp-frozen` — no network learns (the initial design alone);
//! - `adp-identifier-only` — only the identifier learns;
//! - `adp-no-NET-learning` — everything learns but NET (critic, action, resistance, identifier):
//!   the ablation;
//! - `adp-no-delay-comp` — T̂1 = T̂2 = 0 and no preview (delay-unaware);
//! - `pid` — the PID baseline with nominal feedforward, gains tuned for this scenario;
//! - `pid-preview` — the same, tuned again with the feedforward previewing the reference by T̂2;
//! - `feedforward-only` — the nominal-model feedforward with preview, no feedback.
//!
//! PID tuning (documented search): per channel, a log grid of Kp ∈ 2^0 … 2^14 (1/s) times
//! Ki/Kp ∈ {0, 1, 3, 10, 30, 100, 300, 1000} (1/s), extended while the best point lies on its
//! edge, then refined around the best point; the channels are tuned in turn (v, ω, v). The
//! objective is the tail RMS error of the tuned channel divided by its target 0.01, averaged
//! over the compared seeds; a diverged run scores infinity.

use crate::{Failure, load, output};
use anyhow::anyhow;
use rayon::prelude::*;
use serde_json::json;
use std::path::PathBuf;
use tdadp::control::adp_tracker::TrackerConfig;
use tdadp::control::pid::PidConfig;
use tdadp::scenario::Scenario;
use tdadp::sim::RunResult;
use tdadp_plot::{Figure, Format, Panel, Series};
use toml::Value;

/// One controller variant: overrides applied to the resolved scenario.
#[derive(Debug, Clone)]
struct Variant {
    name: String,
    learning: &'static str,
    overrides: Vec<(String, Value)>,
}

fn v(text: &str) -> Value {
    tdadp::scenario::parse_override_value(text)
}

fn pid_table(kp: [f64; 2], ki: [f64; 2], preview: usize, feedback: bool) -> Value {
    let mut t = toml::Table::new();
    t.insert("kind".into(), Value::String("pid".into()));
    let arr = |x: [f64; 2]| Value::Array(vec![Value::Float(x[0]), Value::Float(x[1])]);
    let (kp, ki) = if feedback {
        (kp, ki)
    } else {
        ([0.0; 2], [0.0; 2])
    };
    t.insert("kp".into(), arr(kp));
    t.insert("ki".into(), arr(ki));
    t.insert("preview_steps".into(), Value::Integer(preview as i64));
    Value::Table(t)
}

fn scenario_with(base: &str, overrides: &[(String, Value)]) -> Result<Scenario, Failure> {
    Scenario::from_toml(base, "compare", overrides).map_err(Failure::input)
}

fn run_once(base: &str, overrides: &[(String, Value)], record: bool) -> Result<RunResult, Failure> {
    let checked = scenario_with(base, overrides)?
        .check()
        .map_err(Failure::input)?;
    let mut sim = checked.build(record).map_err(Failure::input)?;
    sim.run();
    Ok(sim.finish())
}

fn tail_rms(r: &RunResult, channel: usize) -> f64 {
    if r.termination.diverged() {
        return f64::INFINITY;
    }
    r.metrics.tracking[channel]
        .tail
        .map_or(f64::INFINITY, |t| t.rms)
}

/// The PID gains found by the search, and whether it stopped at its hard limits.
#[derive(Debug, Clone, serde::Serialize)]
struct Tuned {
    kp: [f64; 2],
    ki: [f64; 2],
    objective: [f64; 2],
    runs: usize,
    at_search_limit: [bool; 2],
}

fn tune_pid(base: &str, preview: usize, seeds: &[u64]) -> Result<Tuned, Failure> {
    const RATIOS: [f64; 8] = [0.0, 1.0, 3.0, 10.0, 30.0, 100.0, 300.0, 1000.0];
    let mut kp = [40.0, 40.0];
    let mut ki = [400.0, 400.0];
    let mut best_obj = [f64::INFINITY; 2];
    let mut runs = 0;
    let mut limit = [false; 2];
    // Mean over the compared seeds, so the gains are tuned for the scenario, not for one draw
    // of its time-varying delays; any divergence scores infinity.
    let evaluate = |kp: [f64; 2], ki: [f64; 2], ch: usize| -> f64 {
        let mut total = 0.0;
        for seed in seeds {
            let o = vec![
                ("controller".to_string(), pid_table(kp, ki, preview, true)),
                ("seed".to_string(), Value::Integer(*seed as i64)),
            ];
            total += run_once(base, &o, false).map_or(f64::INFINITY, |r| tail_rms(&r, ch) / 0.01);
        }
        total / seeds.len() as f64
    };
    // Scores every (Kp, Ki/Kp) candidate for channel `ch` in parallel; the best index and score.
    let best = |cands: &[(f64, f64)], kp: [f64; 2], ki: [f64; 2], ch: usize| -> (usize, f64) {
        let scores: Vec<f64> = cands
            .par_iter()
            .map(|&(p, r)| {
                let (mut kp2, mut ki2) = (kp, ki);
                kp2[ch] = p;
                ki2[ch] = p * r;
                evaluate(kp2, ki2, ch)
            })
            .collect();
        scores.iter().enumerate().fold(
            (0, f64::INFINITY),
            |b, (i, s)| if *s < b.1 { (i, *s) } else { b },
        )
    };
    for ch in [0usize, 1, 0] {
        let (mut lo, mut hi) = (0i32, 14i32);
        loop {
            let cands: Vec<(f64, f64)> = (lo..=hi)
                .flat_map(|e| RATIOS.iter().map(move |r| (2f64.powi(e), *r)))
                .collect();
            runs += cands.len();
            let (idx, score) = best(&cands, kp, ki, ch);
            let (p, r) = cands[idx];
            kp[ch] = p;
            ki[ch] = p * r;
            best_obj[ch] = score;
            let e = p.log2().round() as i32;
            if e == lo && lo > -6 {
                lo -= 4;
            } else if e == hi && hi < 22 {
                hi += 4;
            } else {
                limit[ch] = e == lo || e == hi;
                break;
            }
        }
        // Refine: Kp × 2^(j/4), Ki/Kp × 3^(j/4) (or small ratios when Ki = 0).
        let ratio0 = if kp[ch] > 0.0 { ki[ch] / kp[ch] } else { 0.0 };
        let cands: Vec<(f64, f64)> = (-4..=4)
            .flat_map(|a| {
                let p = kp[ch] * 2f64.powf(a as f64 / 4.0);
                (-4..=4).map(move |b| {
                    (
                        p,
                        if ratio0 > 0.0 {
                            ratio0 * 3f64.powf(b as f64 / 4.0)
                        } else {
                            (b.max(0) as f64) * 0.25
                        },
                    )
                })
            })
            .collect();
        runs += cands.len();
        let (idx, score) = best(&cands, kp, ki, ch);
        if score < best_obj[ch] {
            kp[ch] = cands[idx].0;
            ki[ch] = cands[idx].0 * cands[idx].1;
            best_obj[ch] = score;
        }
    }
    Ok(Tuned {
        kp,
        ki,
        objective: best_obj,
        runs,
        at_search_limit: limit,
    })
}

/// Mean and sample standard deviation.
fn stats(xs: &[f64]) -> serde_json::Value {
    let finite: Vec<f64> = xs.iter().copied().filter(|x| x.is_finite()).collect();
    if finite.is_empty() {
        return json!({ "mean": null, "std": null });
    }
    let n = finite.len() as f64;
    let mean = finite.iter().sum::<f64>() / n;
    let std = if finite.len() > 1 {
        (finite.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / (n - 1.0)).sqrt()
    } else {
        0.0
    };
    json!({ "mean": mean, "std": std })
}

fn fmt_stat(s: &serde_json::Value, seeds: usize) -> String {
    match (s["mean"].as_f64(), s["std"].as_f64()) {
        (Some(m), Some(sd)) if seeds > 1 => format!("{m:.2e} ± {sd:.1e}"),
        (Some(m), _) => format!("{m:.2e}"),
        _ => "–".into(),
    }
}

/// `tdadp compare`.
pub fn compare(
    what: &str,
    out: Option<PathBuf>,
    set: &[String],
    seeds: usize,
    force: bool,
) -> Result<u8, Failure> {
    if seeds == 0 {
        return Err(Failure::input(anyhow!("--seeds 0: at least one seed")));
    }
    let loaded = load::load(what, set, None)?;
    let scenario = loaded.checked.scenario().clone();
    let base = scenario.to_toml();
    let out_dir = output::choose_out_dir(out, &format!("compare-{}", scenario.name), force)?;
    let settings = scenario.controller.as_any();
    let (t2, is_tracker) = match (
        settings.downcast_ref::<TrackerConfig>(),
        settings.downcast_ref::<PidConfig>(),
    ) {
        (Some(c), _) => (c.input_delay_estimate, true),
        (_, Some(c)) => (c.preview_steps.max(12), false),
        _ => (12, false),
    };
    let mut variants = Vec::new();
    if is_tracker {
        let off = |k: &str| (format!("controller.learn_{k}"), v("false"));
        variants.push(Variant {
            name: "adp".into(),
            learning: "all",
            overrides: vec![],
        });
        variants.push(Variant {
            name: "adp-ls".into(),
            learning: "all (least-squares critic)",
            overrides: vec![
                (
                    "controller.critic_law".into(),
                    v("{ kind = \"least-squares\", initial_covariance = 1e4 }"),
                ),
                ("controller.learning_period".into(), v("100")),
                ("controller.initial_policy.critic".into(), v("[0.0, 0.0]")),
                ("controller.actor_start_step".into(), v("5000")),
            ],
        });
        variants.push(Variant {
            name: "adp-frozen".into(),
            learning: "none",
            overrides: vec![
                off("critic"),
                off("action"),
                off("resistance"),
                off("identifier"),
            ],
        });
        variants.push(Variant {
            name: "adp-identifier-only".into(),
            learning: "identifier",
            overrides: vec![off("critic"), off("action"), off("resistance")],
        });
        for net in ["critic", "action", "resistance", "identifier"] {
            variants.push(Variant {
                name: format!("adp-no-{net}-learning"),
                learning: "all but one",
                overrides: vec![off(net)],
            });
        }
        variants.push(Variant {
            name: "adp-no-delay-comp".into(),
            learning: "all",
            overrides: vec![
                ("controller.state_delay_estimate".into(), v("0")),
                ("controller.input_delay_estimate".into(), v("0")),
                ("controller.preview".into(), v("false")),
            ],
        });
    }
    eprintln!(
        "tuning the PID baseline for {} (no preview, then preview {t2})…",
        scenario.name
    );
    let seed_list: Vec<u64> = (0..seeds as u64).map(|s| scenario.seed + s).collect();
    let tuned = tune_pid(&base, 0, &seed_list)?;
    let tuned_preview = tune_pid(&base, t2, &seed_list)?;
    variants.push(Variant {
        name: "pid".into(),
        learning: "–",
        overrides: vec![("controller".into(), pid_table(tuned.kp, tuned.ki, 0, true))],
    });
    variants.push(Variant {
        name: "pid-preview".into(),
        learning: "–",
        overrides: vec![(
            "controller".into(),
            pid_table(tuned_preview.kp, tuned_preview.ki, t2, true),
        )],
    });
    variants.push(Variant {
        name: "feedforward-only".into(),
        learning: "–",
        overrides: vec![(
            "controller".into(),
            pid_table([0.0; 2], [0.0; 2], t2, false),
        )],
    });
    let jobs: Vec<(usize, u64)> = (0..variants.len())
        .flat_map(|i| (0..seeds as u64).map(move |s| (i, s)))
        .collect();
    eprintln!("running {} variants × {seeds} seed(s)…", variants.len());
    let results: Vec<Result<RunResult, Failure>> = jobs
        .par_iter()
        .map(|&(i, s)| {
            let mut o = variants[i].overrides.clone();
            o.push(("seed".into(), Value::Integer((scenario.seed + s) as i64)));
            o.push(("output.record_every".into(), v("10")));
            run_once(&base, &o, s == 0)
        })
        .collect();
    let mut rows = Vec::new();
    let mut first_runs: Vec<(String, RunResult)> = Vec::new();
    for (vi, variant) in variants.iter().enumerate() {
        let runs: Vec<&RunResult> = jobs
            .iter()
            .zip(&results)
            .filter(|((i, _), _)| *i == vi)
            .map(|(_, r)| {
                r.as_ref()
                    .map_err(|e| anyhow!("{}: {}", variant.name, e.error))
            })
            .collect::<Result<_, _>>()
            .map_err(Failure::input)?;
        let metric =
            |f: &dyn Fn(&RunResult) -> f64| stats(&runs.iter().map(|r| f(r)).collect::<Vec<_>>());
        let tail = |ch: usize, max: bool| {
            move |r: &RunResult| {
                if r.termination.diverged() {
                    f64::NAN
                } else {
                    r.metrics.tracking[ch]
                        .tail
                        .map_or(f64::NAN, |t| if max { t.max_abs } else { t.rms })
                }
            }
        };
        let diverged = runs.iter().filter(|r| r.termination.diverged()).count();
        rows.push(json!({
            "variant": variant.name,
            "learning": variant.learning,
            "seeds": seeds,
            "diverged": diverged,
            "tail_rms_v": metric(&tail(0, false)),
            "tail_rms_omega": metric(&tail(1, false)),
            "tail_max_v": metric(&tail(0, true)),
            "tail_max_omega": metric(&tail(1, true)),
            "peak_torque_nm": metric(&|r: &RunResult| r.metrics.effort.iter().map(|e| e.peak).fold(0.0, f64::max)),
            "rms_torque_nm": metric(&|r: &RunResult| (r.metrics.effort.iter().map(|e| e.rms * e.rms).sum::<f64>() / r.metrics.effort.len() as f64).sqrt()),
        }));
        let first = jobs
            .iter()
            .zip(&results)
            .find(|((i, s), _)| *i == vi && *s == 0)
            .map(|(_, r)| r);
        if let Some(Ok(r)) = first {
            first_runs.push((variant.name.clone(), r.clone()));
        }
    }
    let mut md = format!(
        "Comparison on `{}` ({} steps, seeds {}..{}); tail = last 25 % of the run.\n\n| variant | learning | tail RMS e_v (m/s) | tail RMS e_ω (rad/s) | tail max e_v | tail max e_ω | peak τ (N·m) | RMS τ (N·m) | diverged |\n|---|---|---|---|---|---|---|---|---|\n",
        scenario.name,
        scenario.steps,
        scenario.seed,
        scenario.seed + seeds as u64 - 1
    );
    for r in &rows {
        md.push_str(&format!(
            "| {} | {} | {} | {} | {} | {} | {} | {} | {}/{} |\n",
            r["variant"].as_str().unwrap_or(""),
            r["learning"].as_str().unwrap_or(""),
            fmt_stat(&r["tail_rms_v"], seeds),
            fmt_stat(&r["tail_rms_omega"], seeds),
            fmt_stat(&r["tail_max_v"], seeds),
            fmt_stat(&r["tail_max_omega"], seeds),
            fmt_stat(&r["peak_torque_nm"], seeds),
            fmt_stat(&r["rms_torque_nm"], seeds),
            r["diverged"],
            seeds
        ));
    }
    md.push_str(&format!(
        "\nPID gains (tuned, no preview): Kp = [{:.1}, {:.1}] 1/s, Ki = [{:.1}, {:.1}] 1/s²; with preview {t2}: Kp = [{:.1}, {:.1}], Ki = [{:.1}, {:.1}] ({} + {} tuning runs; at the search limit: {:?}, {:?}).\n",
        tuned.kp[0], tuned.kp[1], tuned.ki[0], tuned.ki[1], tuned_preview.kp[0], tuned_preview.kp[1], tuned_preview.ki[0], tuned_preview.ki[1], tuned.runs, tuned_preview.runs, tuned.at_search_limit, tuned_preview.at_search_limit
    ));
    let staging = output::Staging::new(&out_dir).map_err(Failure::other)?;
    let doc = json!({
        "schema_version": tdadp::scenario::SCHEMA_VERSION,
        "tool": output::tool(),
        "scenario": scenario.name,
        "steps": scenario.steps,
        "seeds": seeds,
        "variants": rows,
        "pid_tuning": { "no_preview": tuned, "preview": tuned_preview, "preview_steps": t2 },
    });
    let write = |name: &str, text: String| {
        std::fs::write(staging.path().join(name), text)
            .map_err(|e| Failure::other(anyhow!("cannot write {name}: {e}")))
    };
    write(
        "compare.json",
        serde_json::to_string_pretty(&doc).map_err(Failure::other)? + "\n",
    )?;
    write("compare.md", md.clone())?;
    write("scenario.toml", base.clone())?;
    overlay(&first_runs, staging.path(), &scenario.name).map_err(Failure::other)?;
    staging.commit(force).map_err(Failure::other)?;
    say_text!("{md}");
    say!("wrote {}", out_dir.display());
    Ok(0)
}

/// Overlay plots of the first seed of every variant: tracking errors and torques.
fn overlay(runs: &[(String, RunResult)], dir: &std::path::Path, name: &str) -> anyhow::Result<()> {
    let series = |col: &str| -> Vec<Series> {
        runs.iter()
            .enumerate()
            .filter_map(|(i, (n, r))| {
                let t = r.trajectory.as_ref()?;
                let (ts, ys) = (t.column("t_s")?, t.column(col)?);
                Some(Series::solid(
                    n.clone(),
                    ts.into_iter().zip(ys).collect(),
                    i,
                ))
            })
            .collect()
    };
    let errors = Figure::new(
        format!("{name}: tracking errors of every variant"),
        vec![
            Panel::new("", "time (s)", "e_v (m/s)", series("e_v")),
            Panel::new("", "time (s)", "e_ω (rad/s)", series("e_omega")),
        ],
    );
    errors.draw(&dir.join("compare_errors.png"), Format::Png)?;
    let torques = Figure::new(
        format!("{name}: applied torques of every variant"),
        vec![
            Panel::new("", "time (s)", "τ1 applied (N·m)", series("tau1_applied")),
            Panel::new("", "time (s)", "τ2 applied (N·m)", series("tau2_applied")),
        ],
    );
    torques.draw(&dir.join("compare_torques.png"), Format::Png)?;
    Ok(())
}
