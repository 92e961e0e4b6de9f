//! A comparison's folder: `compare.md` (the table), `compare.json` (everything, typed),
//! `compare.csv` (one row per variant and seed), `scenario.toml` and the overlay figures.

use crate::folder::Staging;
use crate::run::json_text;
use crate::{OutputError, SCHEMA_VERSION, tool};
use serde_json::json;
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use tdadp::experiment::compare::Comparison;
use tdadp::experiment::sweep::csv_quote;
use tdadp::scenario::CheckedScenario;
use tdadp_plot::{Figure, Format, Panel, Series};

/// The per-variant, per-seed metrics as CSV.
pub fn csv(c: &Comparison) -> String {
    let mut cols = vec![
        "variant".to_string(),
        "model".into(),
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
    for v in &c.variants {
        for (run, seed) in v.runs.iter().zip(&c.seeds) {
            let status = match &run.termination {
                tdadp::sim::Termination::Completed { .. } => "completed".to_string(),
                tdadp::sim::Termination::Diverged { step, signal, .. } => {
                    format!("diverged at {step}: {signal}")
                }
            };
            let mut fields = vec![
                csv_quote(&v.name),
                csv_quote(v.knowledge.label()),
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

/// Overlays of the first seed of every variant: the tracking errors and the applied inputs.
pub fn overlays(c: &Comparison) -> Vec<(&'static str, Figure)> {
    let series = |col: &str| -> Vec<Series> {
        c.variants
            .iter()
            .enumerate()
            .filter_map(|(i, v)| {
                let t = v.first.as_ref()?.trajectory.as_ref()?;
                let (ts, ys) = (t.column("t_s")?, t.column(col)?);
                Some(Series::solid(
                    v.name.clone(),
                    ts.into_iter().zip(ys).collect(),
                    i,
                ))
            })
            .collect()
    };
    let errors = c
        .channels
        .iter()
        .zip(&c.units)
        .map(|(ch, u)| {
            let (pretty, _) = crate::figures::label(ch);
            Panel::new(
                "",
                "time (s)",
                format!("e_{pretty} ({u})"),
                series(&format!("e_{ch}")),
            )
        })
        .collect();
    let inputs: Vec<String> = c
        .variants
        .iter()
        .find_map(|v| v.first.as_ref()?.trajectory.as_ref())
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
                series(&format!("{u}_applied")),
            )
        })
        .collect();
    vec![
        (
            "compare_errors",
            Figure::new(
                format!("{}: tracking errors of every variant", c.scenario),
                errors,
            ),
        ),
        (
            "compare_torques",
            Figure::new(
                format!("{}: applied inputs of every variant", c.scenario),
                torques,
            ),
        ),
    ]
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
    for (stem, fig) in overlays(c) {
        fig.draw(&staging.path().join(format!("{stem}.png")), Format::Png)?;
    }
    Ok(staging.commit(replace)?)
}
