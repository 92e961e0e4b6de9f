//! The rows of a sweep's `results.csv` (CSV quoting and splitting, a run's metric fields) and
//! their aggregate per controller and parameter point.

use super::{RunSummary, SweepRow};
use crate::sim::Termination;
use std::collections::BTreeMap;
use toml::Value;

/// A CSV field, quoted if it needs to be (newlines become spaces).
pub fn csv_quote(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\"").replace(['\n', '\r'], " "))
    } else {
        s.to_string()
    }
}

pub(super) fn value_text(v: &Value) -> String {
    match v {
        Value::String(s) => csv_quote(s),
        Value::Float(f) => format!("{f}"),
        other => csv_quote(&other.to_string()),
    }
}

/// The fields of a CSV line.
pub fn split_csv(line: &str) -> Option<Vec<String>> {
    let mut r = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_reader(line.as_bytes());
    r.records()
        .next()
        .and_then(|x| x.ok())
        .map(|rec| rec.iter().map(str::to_string).collect())
}

pub(super) fn metric_fields(s: &RunSummary) -> Vec<String> {
    let f = |x: Option<f64>| x.map_or(String::new(), |v| format!("{v}"));
    let (status, step) = match &s.termination {
        Termination::Completed { .. } => ("completed".to_string(), String::new()),
        Termination::Diverged { step, signal, .. } => {
            (csv_quote(&format!("diverged: {signal}")), step.to_string())
        }
    };
    let mut out = vec![status, step, s.termination.steps_run().to_string()];
    out.extend(s.tail_rms.iter().map(|x| f(*x)));
    out.extend(s.tail_max.iter().map(|x| f(*x)));
    out.extend(s.rms.iter().map(|x| f(Some(*x))));
    out.extend(s.iae.iter().map(|x| f(Some(*x))));
    out.push(format!("{}", s.peak_input));
    out.push(format!("{}", s.rms_input));
    out.push(crate::scenario::SCHEMA_VERSION.to_string());
    out
}

/// Mean, median and worst of every tail metric and the peak input, per controller, as a
/// markdown table.
pub fn aggregate<'a>(header: &str, rows: impl Iterator<Item = &'a SweepRow>) -> String {
    let cols = split_csv(header).unwrap_or_default();
    let metric_cols: Vec<usize> = cols
        .iter()
        .enumerate()
        .filter(|(_, c)| c.starts_with("tail_") || *c == "peak_input")
        .map(|(i, _)| i)
        .collect();
    let term = cols.iter().position(|c| c == "termination").unwrap_or(0);
    let mut by: BTreeMap<String, (Vec<Vec<f64>>, usize, usize)> = BTreeMap::new();
    for r in rows {
        let fields = split_csv(&r.line).unwrap_or_default();
        let entry = by
            .entry(fields.get(1).cloned().unwrap_or_default())
            .or_insert_with(|| (vec![Vec::new(); metric_cols.len()], 0, 0));
        entry.2 += 1;
        if fields.get(term).is_some_and(|t| t != "completed") {
            entry.1 += 1;
            continue;
        }
        for (j, c) in metric_cols.iter().enumerate() {
            if let Some(v) = fields.get(*c).and_then(|s| s.parse::<f64>().ok()) {
                entry.0[j].push(v);
            }
        }
    }
    let mut out = String::from(
        "| controller | metric | mean | median | worst | runs | not completed |\n|---|---|---|---|---|---|---|\n",
    );
    for (name, (vals, failed, runs)) in &by {
        for (j, c) in metric_cols.iter().enumerate() {
            let mut v = vals[j].clone();
            v.sort_by(f64::total_cmp);
            let (mean, median, worst) = if v.is_empty() {
                ("–".into(), "–".into(), "–".into())
            } else {
                (
                    format!("{:.3e}", v.iter().sum::<f64>() / v.len() as f64),
                    format!("{:.3e}", v[v.len() / 2]),
                    format!("{:.3e}", v[v.len() - 1]),
                )
            };
            out.push_str(&format!(
                "| {name} | {} | {mean} | {median} | {worst} | {runs} | {failed} |\n",
                cols[*c]
            ));
        }
    }
    out
}
