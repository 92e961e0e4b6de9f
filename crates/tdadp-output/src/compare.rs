//! A comparison's folder: `compare.md` (the table), `compare.json` (everything, typed),
//! `compare.csv` (one row per variant, delay condition and seed), `scenario.toml`, the
//! baselines' tunings (`tunings/`) and the overlay figures.

use crate::folder::Staging;
use crate::run::json_text;
use crate::{OutputError, SCHEMA_VERSION, tool};
use serde_json::json;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use tdadp::experiment::compare::{Comparison, VariantResult};
use tdadp::experiment::sweep::csv_quote;
use tdadp::scenario::CheckedScenario;
use tdadp_plot::{Dash, Figure, Format, PALETTE_LEN, Panel, Series};

/// The per-variant, per-seed metrics as CSV: one row per variant, delay condition (`scenario`,
/// or a declared corner) and seed.
pub fn csv(c: &Comparison) -> String {
    let mut cols = vec![
        "variant".to_string(),
        "model".into(),
        "delays".into(),
        "seed".into(),
        "termination".into(),
    ];
    for metric in ["tail_rms", "tail_max", "rms"] {
        cols.extend(c.channels.iter().map(|ch| format!("{metric}_{ch}")));
    }
    cols.push("peak_input".into());
    cols.push("rms_input".into());
    cols.push("schema_version".into());
    let mut out = cols.join(",") + "\n";
    let opt = |x: Option<f64>| x.map_or(String::new(), |v| format!("{v}"));
    for (v, condition, run, seed) in c.run_rows() {
        let status = match &run.termination {
            tdadp::sim::Termination::Completed { .. } => "completed".to_string(),
            tdadp::sim::Termination::Diverged { step, signal, .. } => {
                format!("diverged at {step}: {signal}")
            }
        };
        let mut fields = vec![
            csv_quote(&v.name),
            csv_quote(&v.knowledge_label()),
            csv_quote(condition),
            seed.to_string(),
            csv_quote(&status),
        ];
        fields.extend(run.tail_rms.iter().map(|x| opt(*x)));
        fields.extend(run.tail_max.iter().map(|x| opt(*x)));
        fields.extend(run.rms.iter().map(|x| opt(Some(*x))));
        fields.push(format!("{}", run.peak_input));
        fields.push(format!("{}", run.rms_input));
        fields.push(SCHEMA_VERSION.to_string());
        let _ = writeln!(out, "{}", fields.join(","));
    }
    out
}

/// `compare.json`: the comparison with its schema version and the tool's identity.
pub fn document(c: &Comparison) -> serde_json::Value {
    json!({
        "schema_version": SCHEMA_VERSION,
        "tool": tool(),
        "comparison": c,
    })
}

/// Seconds of the moving window of the RMS panels.
const RMS_WINDOW_S: f64 = 0.25;

/// Per recorded step: the mean, lowest and highest over the seeds of `col` (a run that
/// diverged early contributes while it lasts).
fn over_seeds(
    v: &VariantResult,
    col: &str,
    f: impl Fn(&[f64]) -> Vec<f64>,
) -> Vec<(f64, f64, f64, f64)> {
    let runs: Vec<(Vec<f64>, Vec<f64>)> = v
        .recorded
        .iter()
        .filter_map(|r| {
            let t = r.trajectory.as_ref()?;
            Some((t.column("t_s")?, f(&t.column(col)?)))
        })
        .collect();
    let longest = runs.iter().map(|r| r.0.len()).max().unwrap_or(0);
    (0..longest)
        .map(|i| {
            let here: Vec<(f64, f64)> = runs
                .iter()
                .filter_map(|(t, y)| Some((*t.get(i)?, *y.get(i)?)))
                .collect();
            let n = here.len() as f64;
            let mean = here.iter().map(|p| p.1).sum::<f64>() / n;
            let lo = here.iter().map(|p| p.1).fold(f64::INFINITY, f64::min);
            let hi = here.iter().map(|p| p.1).fold(f64::NEG_INFINITY, f64::max);
            (here[0].0, mean, lo, hi)
        })
        .collect()
}

/// The centred moving RMS over `window` samples.
fn moving_rms(y: &[f64], window: usize) -> Vec<f64> {
    let half = window / 2;
    let mut prefix = vec![0.0; y.len() + 1];
    for (i, v) in y.iter().enumerate() {
        prefix[i + 1] = prefix[i] + v * v;
    }
    (0..y.len())
        .map(|i| {
            let (a, b) = (i.saturating_sub(half), (i + half + 1).min(y.len()));
            ((prefix[b] - prefix[a]) / (b - a) as f64).sqrt()
        })
        .collect()
}

/// A line (the mean over the seeds) with its band (lowest to highest seed).
fn banded(
    label: &str,
    stats: Vec<(f64, f64, f64, f64)>,
    color: usize,
    dash: Dash,
    band: bool,
) -> Series {
    let line = stats.iter().map(|s| (s.0, s.1)).collect();
    let s = Series::styled(label, line, color, dash);
    if band {
        s.with_band(stats.iter().map(|s| (s.0, s.2, s.3)).collect())
    } else {
        s
    }
}

/// The families of the comparison's variants, in order of first appearance.
fn families(c: &Comparison) -> Vec<&str> {
    let mut out: Vec<&str> = Vec::new();
    for v in &c.variants {
        if !out.contains(&v.family.as_str()) {
            out.push(&v.family);
        }
    }
    out
}

/// Colour and line style of variant `i` within its group: 8 colours, then the next style.
const _: () = assert!(
    PALETTE_LEN.is_multiple_of(4),
    "style() needs PALETTE_LEN a multiple of 4"
);

fn style(i: usize) -> (usize, Dash) {
    // Colour and stroke both change from one variant to the next, and the pair repeats only
    // after PALETTE_LEN × 4 variants: i and i + k·PALETTE_LEN share a colour, and their dashes
    // differ by (k·PALETTE_LEN + k) mod 4 = k mod 4 (PALETTE_LEN is a multiple of 4).
    let dashes = Dash::ALL.len();
    (i % PALETTE_LEN, Dash::ALL[(i + i / PALETTE_LEN) % dashes])
}

/// The seconds of one recorded step of the comparison (for the RMS window).
fn recorded_dt(c: &Comparison) -> f64 {
    c.variants
        .iter()
        .find_map(|v| {
            let t = v.recorded.first()?.trajectory.as_ref()?.column("t_s")?;
            Some(t.get(1)? - t.first()?)
        })
        .filter(|d| *d > 0.0)
        .unwrap_or(0.01)
}

/// The figures of a comparison, every line the mean over the seeds with a band from the
/// lowest to the highest seed:
/// - `compare_FAMILY` per family of variants (the ADP tracker's, the baselines, …): each
///   channel's error, and its moving RMS over 0.25 s on a log axis;
/// - `compare_rms`: the moving RMS of every variant on log axes, one style per family;
/// - `compare_torques`: the applied inputs of every variant.
pub fn overlays(c: &Comparison) -> Vec<(String, Figure)> {
    let seeds = c.seeds.len();
    let band = seeds > 1;
    let window = ((RMS_WINDOW_S / recorded_dt(c)).round() as usize).max(1);
    let rms = |y: &[f64]| moving_rms(y, window);
    let raw = |y: &[f64]| y.to_vec();
    let seeds_text = if seeds > 1 {
        format!("mean over {seeds} seeds, band: lowest to highest seed")
    } else {
        "one seed".to_string()
    };
    let mut out = Vec::new();
    for family in families(c) {
        let members: Vec<&VariantResult> =
            c.variants.iter().filter(|v| v.family == family).collect();
        let mut panels = Vec::new();
        for (ch, u) in c.channels.iter().zip(&c.units) {
            let (pretty, _) = crate::figures::label(ch);
            let col = format!("e_{ch}");
            let lines = |f: &dyn Fn(&[f64]) -> Vec<f64>| -> Vec<Series> {
                members
                    .iter()
                    .enumerate()
                    .map(|(i, v)| {
                        let (color, dash) = style(i);
                        banded(&v.name, over_seeds(v, &col, f), color, dash, band)
                    })
                    .collect()
            };
            panels.push(Panel::new(
                "",
                "time (s)",
                format!("e_{pretty} ({u})"),
                lines(&raw),
            ));
            panels.push(
                Panel::new(
                    "",
                    "time (s)",
                    format!("RMS e_{pretty} over {RMS_WINDOW_S} s ({u}, log)"),
                    lines(&rms),
                )
                .log_y(),
            );
        }
        out.push((
            format!("compare_{family}"),
            Figure::new(
                format!("{}: the {family} variants ({seeds_text})", c.scenario),
                panels,
            ),
        ));
    }
    // Every variant: colour by place, style by family.
    let fams = families(c);
    let all = |col: &str, f: &dyn Fn(&[f64]) -> Vec<f64>| -> Vec<Series> {
        c.variants
            .iter()
            .enumerate()
            .map(|(i, v)| {
                let k = fams.iter().position(|x| *x == v.family).unwrap_or(0);
                banded(
                    &v.name,
                    over_seeds(v, col, f),
                    i % PALETTE_LEN,
                    Dash::ALL[k % Dash::ALL.len()],
                    false,
                )
            })
            .collect()
    };
    let rms_panels = c
        .channels
        .iter()
        .zip(&c.units)
        .map(|(ch, u)| {
            let (pretty, _) = crate::figures::label(ch);
            Panel::new(
                "",
                "time (s)",
                format!("RMS e_{pretty} over {RMS_WINDOW_S} s ({u}, log)"),
                all(&format!("e_{ch}"), &rms),
            )
            .log_y()
        })
        .collect();
    out.push((
        "compare_rms".into(),
        Figure::new(
            format!("{}: moving RMS error of every variant (mean over {seeds} seed(s); line style = family)", c.scenario),
            rms_panels,
        ),
    ));
    let inputs: Vec<String> = c
        .variants
        .iter()
        .find_map(|v| v.recorded.first()?.trajectory.as_ref())
        .map(|t| {
            t.columns
                .iter()
                .filter_map(|col| col.strip_suffix("_applied").map(str::to_string))
                .collect()
        })
        .unwrap_or_default();
    let torques = inputs
        .iter()
        .map(|u| {
            Panel::new(
                "",
                "time (s)",
                format!("{} applied ({})", u.replace("tau", "τ"), c.input_unit),
                all(&format!("{u}_applied"), &raw),
            )
        })
        .collect();
    out.push((
        "compare_torques".into(),
        Figure::new(
            format!(
                "{}: applied inputs of every variant (mean over {seeds} seed(s))",
                c.scenario
            ),
            torques,
        ),
    ));
    out
}

/// The delay-margin figure (`delay_margin.png`): per delay (T2, T1) and channel, each variant's
/// tail RMS against the offset δ from its estimate on a log axis; the line is solid over the
/// offsets where the variant stays within 2× of its own tail at δ = 0 (every channel) and
/// dotted beyond. A diverged offset leaves a gap. None without curves.
pub fn delay_margin_figure(c: &Comparison) -> Option<Figure> {
    let m = c.delay_margin.as_ref()?;
    let mut panels = Vec::new();
    for (which, offsets, curves, symbol) in [
        ("T2 − T̂2", &m.input_offsets, &m.input, "T2"),
        ("T1 − T̂1", &m.state_offsets, &m.state, "T1"),
    ] {
        for (ch, (name, unit)) in c.channels.iter().zip(&c.units).enumerate() {
            let (pretty, _) = crate::figures::label(name);
            let mut series = Vec::new();
            for (i, curve) in curves.iter().enumerate() {
                let (color, _) = style(i);
                let within = curve.within(offsets);
                let points = |keep: &dyn Fn(usize) -> bool| -> Vec<(f64, f64)> {
                    offsets
                        .iter()
                        .enumerate()
                        .filter(|(j, _)| keep(*j))
                        .filter_map(|(j, d)| Some((*d as f64, curve.tail_rms[j][ch]?)))
                        .filter(|p| p.1 > 0.0)
                        .collect()
                };
                series.push(Series::styled("", points(&|_| true), color, Dash::Dotted));
                series.push(Series::solid(
                    curve.name.clone(),
                    points(&|j| within[j]),
                    color,
                ));
            }
            panels.push(
                Panel::new(
                    format!("constant {symbol}, the other delay at its estimate"),
                    format!("{which} (samples)"),
                    format!("tail RMS e_{pretty} ({unit}, log)"),
                    series,
                )
                .log_y(),
            );
        }
    }
    Some(Figure::new(
        format!(
            "{}: delay margin (T̂1 = {}, T̂2 = {}); solid where within 2× of its own tail at δ = 0",
            c.scenario, m.estimates.0, m.estimates.1
        ),
        panels,
    ))
}

/// Writes the comparison's folder at `target` atomically (replacing a folder tdadp wrote if
/// `replace`).
pub fn write_comparison(
    target: &Path,
    checked: &CheckedScenario,
    c: &Comparison,
    replace: bool,
) -> Result<PathBuf, OutputError> {
    crate::folder::check_target(target, replace)?;
    let staging = Staging::new(target, "compare")?;
    let write = |name: &str, text: String| {
        let path = staging.path().join(name);
        std::fs::write(&path, text).map_err(|source| {
            OutputError::Folder(crate::folder::FolderError::Io {
                what: "cannot write",
                path: path.display().to_string(),
                source,
            })
        })
    };
    write("compare.json", json_text(&document(c)))?;
    write("compare.md", c.markdown())?;
    write("compare.csv", csv(c))?;
    write("scenario.toml", checked.scenario().to_toml())?;
    for r in &c.tuning {
        crate::tunings::write_tuning(&staging.path().join("tunings"), &r.tuned)?;
    }
    for (stem, fig) in overlays(c) {
        fig.draw(&staging.path().join(format!("{stem}.png")), Format::Png)?;
    }
    if let Some(fig) = delay_margin_figure(c) {
        fig.draw(&staging.path().join("delay_margin.png"), Format::Png)?;
    }
    Ok(staging.commit(replace)?)
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn every_overlay_variant_has_its_own_colour_and_stroke() {
        let n = PALETTE_LEN * Dash::ALL.len();
        let styles: Vec<(usize, Dash)> = (0..n).map(style).collect();
        for i in 0..n {
            for j in 0..i {
                assert_ne!(styles[i], styles[j], "variants {j} and {i} look alike");
            }
        }
        // Neighbours in the legend differ in both colour and stroke.
        for w in styles.windows(2) {
            assert!(w[0].0 != w[1].0 && w[0].1 != w[1].1, "{w:?}");
        }
    }
}
