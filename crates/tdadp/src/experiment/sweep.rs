//! Parameter sweeps: many seeded runs of one scenario over a grid, zipped axes and random
//! draws, numbered so that everything about run i depends on i alone.
//!
//! A sweep file names a base scenario, parameters and optionally controllers:
//!
//! ```toml
//! base = "paper"                 # a preset or a scenario file (relative to this file)
//! samples = 4                    # random draws per grid point (default 1)
//! sweep_seed = 0                 # seeds the random draws
//! trajectories = false           # also write every run's trajectory.csv
//! [parameters]
//! "plant.delay.state_max" = [18, 20, 24]           # a grid axis
//! "plant.soil.k_rc" = { uniform = [0.06, 0.2] }    # a random draw per run
//! seed = { range = [0, 10] }                       # integers 0 ..= 9, a grid axis
//! [zip.input-delay]                                # keys that vary together: one axis
//! "plant.delay.input_max" = [12, 14, 16]
//! "controller.input_delay_estimate" = [12, 14, 16]
//! [controllers]                                    # optional; default: the base's own
//! adp = "paper"                                    # a preset or file whose [controller] is used
//! pid = "paper-pid"
//! ```
//!
//! Runs are numbered controllers × axes × samples (the last axis varying fastest; the
//! `[parameters]` axes in file order, then the zipped ones). Every run is built and checked
//! before the first one starts ([`Sweep::validate`]); rows of progress files are read back
//! only when they are exactly what this sweep's run would write ([`Sweep::parse_rows`]).

use super::{ControllerSource, RunOptions, RunSummary, fnv1a};
use crate::config::{parse_table, truncated};
use crate::error::ConfigError;
use crate::scenario::{CheckedScenario, Scenario};
use crate::sim::{Termination, Trajectory};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;
use toml::{Table, Value};

/// The most runs a sweep may have (each is checked before the first one starts).
pub const MAX_RUNS: usize = 1_000_000;

/// One axis of a sweep.
#[derive(Debug, Clone, PartialEq)]
enum Axis {
    /// One key over a list of values.
    Grid(Vec<Value>),
    /// One key, a uniform random draw in [lo, hi] per run.
    Uniform(f64, f64),
    /// Several keys that vary together, one list of values each (equal lengths).
    Zip(Vec<Vec<Value>>),
}

impl Axis {
    fn len(&self) -> usize {
        match self {
            Axis::Grid(v) => v.len(),
            Axis::Uniform(..) => 1,
            Axis::Zip(v) => v.first().map_or(1, Vec::len),
        }
    }
}

/// A parsed sweep definition.
#[derive(Debug, Clone)]
pub struct Sweep {
    base: Scenario,
    /// The keys of each axis (one, or several for a zipped axis).
    axis_keys: Vec<Vec<String>>,
    axes: Vec<Axis>,
    controllers: Vec<(String, Value)>,
    samples: usize,
    sweep_seed: u64,
    trajectories: bool,
    fingerprint: String,
}

fn bad(key: &str, msg: impl std::fmt::Display) -> ConfigError {
    ConfigError::Parse {
        key: Some(key.to_string()),
        message: format!("sweep: `{}`: {msg}", truncated(key)),
    }
}

/// A list of values, or a random draw / integer range given as a table.
fn read_axis(key: &str, value: &Value) -> Result<Option<Axis>, ConfigError> {
    Ok(Some(match value {
        Value::Array(values) if !values.is_empty() => Axis::Grid(values.clone()),
        Value::Array(_) => return Err(bad(key, "an empty list of values")),
        Value::Table(t) if t.contains_key("uniform") || t.contains_key("range") => {
            if t.len() != 1 {
                return Err(bad(
                    key,
                    "exactly one of { uniform = [a, b] } or { range = [a, b] }",
                ));
            }
            let name = if t.contains_key("uniform") {
                "uniform"
            } else {
                "range"
            };
            let pair = t[name]
                .as_array()
                .filter(|a| a.len() == 2)
                .ok_or_else(|| bad(key, format!("{name} = [low, high]")))?;
            let num = |v: &Value| v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
            let (a, b) = match (num(&pair[0]), num(&pair[1])) {
                (Some(a), Some(b))
                    if a.is_finite() && b.is_finite() && a < b && (b - a).is_finite() =>
                {
                    (a, b)
                }
                _ => {
                    return Err(bad(
                        key,
                        format!("{name} = [low, high] with finite low < high (and a finite span)"),
                    ));
                }
            };
            if name == "uniform" {
                Axis::Uniform(a, b)
            } else {
                // Integers beyond 2^53 are not exact in the file's numbers (and beyond i64
                // the range was cut to nothing: an empty sweep).
                const EXACT: f64 = (1u64 << 53) as f64;
                if a.fract() != 0.0
                    || b.fract() != 0.0
                    || b - a > 1e6
                    || a.abs() > EXACT
                    || b.abs() > EXACT
                {
                    return Err(bad(
                        key,
                        "range = [a, b] with integers a < b (b excluded) within ±2^53, at most 1e6 values",
                    ));
                }
                Axis::Grid((a as i64..b as i64).map(Value::Integer).collect())
            }
        }
        Value::Table(_) => return Ok(None),
        other => {
            return Err(bad(
                key,
                format!(
                    "a list of values, {{ uniform = [a, b] }} or {{ range = [a, b] }}, not {}",
                    other.type_str()
                ),
            ));
        }
    }))
}

/// Collects the axes of `[parameters]` (nested tables are dotted keys).
fn collect_axes(
    prefix: &str,
    table: &Table,
    out: &mut Vec<(Vec<String>, Axis)>,
) -> Result<(), ConfigError> {
    for (k, value) in table {
        let key = crate::config::join(prefix, k);
        match read_axis(&key, value)? {
            Some(axis) => out.push((vec![key], axis)),
            None => collect_axes(&key, value.as_table().expect("a table"), out)?,
        }
    }
    Ok(())
}

/// The zipped axes of `[zip.NAME]` tables.
fn collect_zips(table: &Table, out: &mut Vec<(Vec<String>, Axis)>) -> Result<(), ConfigError> {
    for (name, group) in table {
        let group = group.as_table().ok_or_else(|| {
            bad(
                &format!("zip.{name}"),
                "a table of keys with lists of values",
            )
        })?;
        let mut keys = Vec::new();
        let mut lists = Vec::new();
        for (k, values) in group {
            let key = format!("zip.{name}.{k}");
            match values {
                Value::Array(v) if !v.is_empty() => {
                    keys.push(k.clone());
                    lists.push(v.clone());
                }
                _ => return Err(bad(&key, "a non-empty list of values")),
            }
        }
        if lists.is_empty() {
            return Err(bad(&format!("zip.{name}"), "at least one key"));
        }
        if lists.iter().any(|l| l.len() != lists[0].len()) {
            return Err(bad(
                &format!("zip.{name}"),
                format!(
                    "lists of equal length (the keys vary together), not {:?}",
                    lists.iter().map(Vec::len).collect::<Vec<_>>()
                ),
            ));
        }
        out.push((keys, Axis::Zip(lists)));
    }
    Ok(())
}

/// The `[controllers]` of a sweep (name → the `[controller]` table of a preset or file), or the
/// base scenario's own controller.
fn read_controllers(
    value: Option<Value>,
    base: &Scenario,
    load: &dyn Fn(&str) -> Result<Scenario, ConfigError>,
) -> Result<Vec<(String, Value)>, ConfigError> {
    let mut controllers = Vec::new();
    match value {
        Some(Value::Table(c)) => {
            for (name, v) in c {
                let source = v.as_str().ok_or_else(|| {
                    bad(
                        &format!("controllers.{name}"),
                        "a preset name or scenario file",
                    )
                })?;
                let table = load(source)?.to_table();
                controllers.push((name, table["controller"].clone()));
            }
        }
        None => {}
        Some(_) => return Err(bad("controllers", "a table of name = preset or file")),
    }
    if controllers.is_empty() {
        controllers.push((
            base.controller.kind().to_string(),
            base.to_table()["controller"].clone(),
        ));
    }
    Ok(controllers)
}

/// A CSV field, quoted if it needs to be (newlines become spaces).
pub fn csv_quote(s: &str) -> String {
    if s.contains([',', '"', '\n', '\r']) {
        format!("\"{}\"", s.replace('"', "\"\"").replace(['\n', '\r'], " "))
    } else {
        s.to_string()
    }
}

fn value_text(v: &Value) -> String {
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

/// One run's row of `results.csv`.
#[derive(Debug, Clone, PartialEq)]
pub struct SweepRow {
    /// Run number.
    pub run: usize,
    /// The CSV line (without newline).
    pub line: String,
}

impl Sweep {
    /// Parses a sweep file. `load(name)` returns the TOML text of a base or controller
    /// scenario named in it (a preset, or a file the caller reads).
    pub fn from_toml(
        text: &str,
        origin: &str,
        load: &dyn Fn(&str) -> Result<Scenario, ConfigError>,
    ) -> Result<Self, ConfigError> {
        let mut t = parse_table(text, origin)?;
        const KEYS: [&str; 7] = [
            "base",
            "samples",
            "sweep_seed",
            "trajectories",
            "parameters",
            "zip",
            "controllers",
        ];
        if let Some(k) = t.keys().find(|k| !KEYS.contains(&k.as_str())) {
            return Err(bad(
                k,
                format!("unknown key (keys valid here: {})", KEYS.join(", ")),
            ));
        }
        let base_name = t
            .remove("base")
            .and_then(|v| v.as_str().map(str::to_string))
            .ok_or_else(|| bad("base", "a preset name or scenario file is required"))?;
        let base = load(&base_name)?;
        let int = |t: &mut Table, k: &str, d: i64| -> Result<i64, ConfigError> {
            match t.remove(k) {
                None => Ok(d),
                Some(Value::Integer(i)) if i >= 0 => Ok(i),
                Some(v) => Err(bad(
                    k,
                    format!("a non-negative integer, not {}", truncated(&v.to_string())),
                )),
            }
        };
        let samples = int(&mut t, "samples", 1)?;
        if samples == 0 || samples as u64 > MAX_RUNS as u64 {
            return Err(bad("samples", format!("an integer in 1 ..= {MAX_RUNS}")));
        }
        let sweep_seed = int(&mut t, "sweep_seed", 0)? as u64;
        let trajectories = match t.remove("trajectories") {
            None => false,
            Some(Value::Boolean(b)) => b,
            Some(v) => return Err(bad("trajectories", format!("true or false, not {v}"))),
        };
        let mut axes = Vec::new();
        match t.remove("parameters") {
            Some(Value::Table(p)) => collect_axes("", &p, &mut axes)?,
            None => {}
            Some(_) => return Err(bad("parameters", "a table")),
        }
        match t.remove("zip") {
            Some(Value::Table(z)) => collect_zips(&z, &mut axes)?,
            None => {}
            Some(_) => return Err(bad("zip", "a table of [zip.NAME] groups")),
        }
        let controllers = read_controllers(t.remove("controllers"), &base, load)?;
        let (axis_keys, axes): (Vec<Vec<String>>, Vec<Axis>) = axes.into_iter().unzip();
        // A key on two axes ([parameters] and a zip, or two zips) would be set twice per run
        // and labelled by the one that lost.
        let mut seen = std::collections::BTreeSet::new();
        if let Some(k) = axis_keys
            .iter()
            .flatten()
            .find(|k| !seen.insert(k.as_str()))
        {
            return Err(bad(
                k,
                "swept on two axes ([parameters] and a [zip.*], or two zips)",
            ));
        }
        let fingerprint = format!(
            "{:016x}",
            fnv1a(
                format!(
                    "{}|{axis_keys:?}|{axes:?}|{controllers:?}|{samples}|{sweep_seed}",
                    base.to_toml()
                )
                .as_bytes()
            )
        );
        let sweep = Sweep {
            base,
            axis_keys,
            axes,
            controllers,
            samples: samples as usize,
            sweep_seed,
            trajectories,
            fingerprint,
        };
        sweep.total_checked()?;
        Ok(sweep)
    }

    fn total_checked(&self) -> Result<usize, ConfigError> {
        let total = self
            .axes
            .iter()
            .try_fold(self.controllers.len(), |acc, a| acc.checked_mul(a.len()))
            .and_then(|t| t.checked_mul(self.samples))
            .filter(|t| *t <= MAX_RUNS);
        total.ok_or_else(|| {
            bad(
                "parameters",
                format!("at most {MAX_RUNS} runs (controllers × grid points × samples)"),
            )
        })
    }

    /// Number of runs.
    pub fn total(&self) -> usize {
        self.total_checked().unwrap_or(0)
    }

    /// The fingerprint of the definition (resume and merge refuse another sweep's files).
    pub fn fingerprint(&self) -> &str {
        &self.fingerprint
    }

    /// Whether every run's trajectory is kept.
    pub fn trajectories(&self) -> bool {
        self.trajectories
    }

    /// The base scenario.
    pub fn base(&self) -> &Scenario {
        &self.base
    }

    /// The swept keys, in column order.
    pub fn keys(&self) -> Vec<String> {
        self.axis_keys.iter().flatten().cloned().collect()
    }

    /// The controller index and parameter values of run i (in [`Sweep::keys`] order).
    fn point(&self, i: usize) -> (usize, Vec<Value>) {
        let sizes: Vec<usize> = self.axes.iter().map(Axis::len).collect();
        let per_controller = sizes.iter().product::<usize>() * self.samples;
        let controller = i / per_controller;
        let mut rest = (i % per_controller) / self.samples;
        let mut rng =
            ChaCha8Rng::seed_from_u64(crate::seed::stream_seed(self.sweep_seed, i as u64));
        // Last axis varies fastest.
        let mut idx = vec![0; sizes.len()];
        for (d, size) in sizes.iter().enumerate().rev() {
            idx[d] = rest % size;
            rest /= size;
        }
        let mut values = Vec::new();
        for (d, axis) in self.axes.iter().enumerate() {
            match axis {
                Axis::Grid(v) => values.push(v[idx[d]].clone()),
                Axis::Uniform(a, b) => values.push(Value::Float(rng.random_range(*a..*b))),
                Axis::Zip(lists) => values.extend(lists.iter().map(|l| l[idx[d]].clone())),
            }
        }
        (controller, values)
    }

    /// The scenario of run i, checked.
    pub fn scenario(&self, i: usize) -> Result<CheckedScenario, ConfigError> {
        let (c, values) = self.point(i);
        let mut overrides = vec![("controller".to_string(), self.controllers[c].1.clone())];
        overrides.extend(self.keys().into_iter().zip(values));
        let checked = self.base.with_overrides(&overrides)?.check()?;
        checked.cold_start_only("a sweep")?;
        Ok(checked)
    }

    /// Builds and checks every run of `runs` before any runs: the first invalid one is an error
    /// naming the run and the key.
    pub fn validate(&self, runs: std::ops::Range<usize>) -> Result<(), ConfigError> {
        for i in runs {
            self.scenario(i).map_err(|e| ConfigError::Parse {
                key: e.key().map(str::to_string),
                message: format!("sweep run {i} ({}): {e}", self.describe(i)),
            })?;
        }
        Ok(())
    }

    /// Run i's controller and parameter values, in words.
    pub fn describe(&self, i: usize) -> String {
        let (c, values) = self.point(i);
        let mut parts = vec![format!("controller {}", self.controllers[c].0)];
        parts.extend(
            self.keys()
                .iter()
                .zip(&values)
                .map(|(k, v)| format!("{k} = {}", truncated(&v.to_string()))),
        );
        parts.join(", ")
    }

    /// The columns of `results.csv`: `run`, `controller`, the swept keys, then the metrics
    /// (per state channel of the base plant).
    pub fn header(&self) -> String {
        let mut cols = vec!["run".to_string(), "controller".to_string()];
        cols.extend(self.keys());
        cols.extend(self.metric_columns());
        cols.iter()
            .map(|c| csv_quote(c))
            .collect::<Vec<_>>()
            .join(",")
    }

    fn metric_columns(&self) -> Vec<String> {
        let channels = self.base.plant.build(self.base.dt_s).state_names();
        let mut cols = vec![
            "termination".to_string(),
            "diverged_step".into(),
            "steps_run".into(),
        ];
        for metric in ["tail_rms", "tail_max", "rms", "iae"] {
            cols.extend(channels.iter().map(|c| format!("{metric}_{c}")));
        }
        cols.push("peak_input".into());
        cols.push("rms_input".into());
        // The layout's version, on every row, so that a results.csv read alone says it.
        cols.push("schema_version".into());
        cols
    }

    /// The fields run i writes before its metrics.
    fn leading_fields(&self, i: usize) -> Vec<String> {
        let (c, values) = self.point(i);
        let mut fields = vec![i.to_string(), csv_quote(&self.controllers[c].0)];
        fields.extend(values.iter().map(value_text));
        fields
    }

    /// Runs run i (checked by [`Sweep::validate`]); its row, and its trajectory if the sweep
    /// keeps them.
    pub fn run(&self, i: usize) -> Result<(SweepRow, Option<Trajectory>), ConfigError> {
        let checked = self.scenario(i)?;
        let options = RunOptions {
            record: self.trajectories,
            weights: None,
        };
        let out = super::run(&checked, &ControllerSource::Scenario, &options)?;
        let mut fields = self.leading_fields(i);
        fields.extend(metric_fields(&out.summary));
        Ok((
            SweepRow {
                run: i,
                line: fields.join(","),
            },
            out.result.trajectory,
        ))
    }

    /// The well-formed rows of this sweep in a progress or shard file's text (after its
    /// header line, which must be this sweep's): a row is kept only if it is complete (ends
    /// with a newline), has every column, names a run of this sweep with exactly the
    /// controller and values that run has, and comes once. Returns the rows by run and the
    /// byte length of the text's complete lines (a torn last line is left out).
    pub fn parse_rows(&self, text: &str) -> Result<(BTreeMap<usize, SweepRow>, usize), String> {
        let complete = text.rfind('\n').map_or(0, |p| p + 1);
        let mut lines = text[..complete].lines();
        let header = self.header();
        match lines.next() {
            Some(h) if h == header => {}
            Some(_) => return Err("its header belongs to a different sweep".into()),
            None => return Ok((BTreeMap::new(), complete)),
        }
        let columns = split_csv(&header).map_or(0, |c| c.len());
        let total = self.total();
        let lead = 2 + self.keys().len();
        let mut rows = BTreeMap::new();
        for line in lines {
            let Some(fields) = split_csv(line).filter(|f| f.len() == columns) else {
                continue;
            };
            let Some(run) = fields[0].parse::<usize>().ok().filter(|r| *r < total) else {
                continue;
            };
            let expected = self.leading_fields(run);
            let same = expected
                .iter()
                .zip(&fields[..lead])
                .all(|(want, got)| split_csv(want).is_some_and(|w| w.first() == Some(got)));
            let status_ok = fields[lead] == "completed" || fields[lead].starts_with("diverged");
            if same && status_ok {
                rows.entry(run).or_insert(SweepRow {
                    run,
                    line: line.to_string(),
                });
            }
        }
        Ok((rows, complete))
    }

    /// Runs every run of `runs` on `jobs` worker threads (0: one per core), handing each
    /// finished run to `done` as it completes (in completion order; the rows themselves
    /// depend on the run number alone). Stops at the first error of a run or of `done`.
    pub fn execute(
        &self,
        runs: &[usize],
        jobs: usize,
        done: &(dyn Fn(SweepRow, Option<Trajectory>) -> Result<(), String> + Sync),
    ) -> Result<(), String> {
        use rayon::prelude::*;
        crate::budget::check_jobs("jobs", jobs).map_err(|e| e.to_string())?;
        let pool = rayon::ThreadPoolBuilder::new()
            .num_threads(jobs)
            .build()
            .map_err(|e| e.to_string())?;
        pool.install(|| {
            runs.par_iter().try_for_each(|&i| {
                super::cancel::check().map_err(|e| e.to_string())?;
                let (row, traj) = self
                    .run(i)
                    .map_err(|e| format!("sweep run {i} ({}): {e}", self.describe(i)))?;
                done(row, traj)
            })
        })
    }

    /// The contiguous block of runs of shard I of N.
    pub fn shard_range(&self, shard: (usize, usize)) -> std::ops::Range<usize> {
        let total = self.total();
        let per = total.div_ceil(shard.1.max(1));
        (shard.0 * per).min(total)..((shard.0 + 1) * per).min(total)
    }
}

fn metric_fields(s: &RunSummary) -> Vec<String> {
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
