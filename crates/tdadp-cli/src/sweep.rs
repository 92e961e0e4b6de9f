//! `tdadp sweep` and `tdadp merge`: many seeded runs of one scenario, in parallel, durable
//! and resumable, on one machine or as a Slurm job array.
//!
//! A sweep file names a base scenario, parameters and optionally controllers:
//!
//! ```toml
//! base = "paper"                 # a preset or a scenario file (relative to this file)
//! samples = 4                    # random draws per grid point (default 1)
//! sweep_seed = 0                 # seeds the random draws
//! trajectories = false           # also write every run's trajectory.csv
//! [parameters]
//! "plant.delay.state_max" = [18, 20, 24]           # a grid
//! "plant.soil.k_rc" = { uniform = [0.06, 0.2] }    # a random draw per run
//! seed = { range = [0, 10] }                       # integers 0 ..= 9, a grid
//! [controllers]                                    # optional; default: the base's own
//! adp = "paper"                                    # a preset or file whose [controller] is used
//! pid = "paper-pid"
//! ```
//!
//! Runs are numbered in a fixed order (controllers × grid points × samples), and everything
//! about run i, its random draws included, depends only on i: results are identical whatever
//! `--jobs`, the shard, or an interruption. Each finished run is appended (and flushed to
//! disk) to `progress-I-of-N.csv` as it completes; a sweep started again with the same command
//! skips the runs already there. At the end each shard writes `shard-I-of-N.csv` (its rows in
//! run order) and a single-machine sweep also `results.csv`; `tdadp merge` joins shard files
//! into the same `results.csv`.

use crate::{Failure, output};
use anyhow::{Context, anyhow};
use indicatif::{ProgressBar, ProgressStyle};
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use rayon::prelude::*;
use std::collections::BTreeMap;
use std::fs::{self, File, OpenOptions};
use std::io::{BufRead, BufReader, IsTerminal, Write};
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use tdadp::scenario::{Scenario, presets};
use tdadp::sim::{RunResult, Termination};
use toml::{Table, Value};

/// One swept parameter.
#[derive(Debug, Clone)]
enum Param {
    /// Grid values.
    Grid(Vec<Value>),
    /// A uniform random draw in [lo, hi].
    Uniform(f64, f64),
}

/// A parsed sweep definition.
#[derive(Debug, Clone)]
pub struct Sweep {
    base_text: String,
    keys: Vec<String>,
    params: Vec<Param>,
    controllers: Vec<(String, Value)>,
    samples: usize,
    sweep_seed: u64,
    trajectories: bool,
    /// A fingerprint of the definition, checked by resume and merge.
    fingerprint: String,
}

fn bad(key: &str, msg: impl std::fmt::Display) -> Failure {
    Failure::input(anyhow!("sweep: `{key}`: {msg}"))
}

fn collect_params(
    prefix: &str,
    table: &Table,
    out: &mut Vec<(String, Param)>,
) -> Result<(), Failure> {
    for (k, v) in table {
        let key = if prefix.is_empty() {
            k.clone()
        } else {
            format!("{prefix}.{k}")
        };
        match v {
            Value::Array(values) if !values.is_empty() => {
                out.push((key, Param::Grid(values.clone())))
            }
            Value::Array(_) => return Err(bad(&key, "an empty list of values")),
            Value::Table(t) if t.contains_key("uniform") || t.contains_key("range") => {
                let pair = |name: &str| -> Result<(f64, f64), Failure> {
                    let arr = t[name]
                        .as_array()
                        .filter(|a| a.len() == 2)
                        .ok_or_else(|| bad(&key, format!("{name} = [low, high]")))?;
                    let num = |v: &Value| v.as_float().or_else(|| v.as_integer().map(|i| i as f64));
                    match (num(&arr[0]), num(&arr[1])) {
                        (Some(a), Some(b)) if a.is_finite() && b.is_finite() && a < b => Ok((a, b)),
                        _ => Err(bad(
                            &key,
                            format!("{name} = [low, high] with finite low < high"),
                        )),
                    }
                };
                if t.len() != 1 {
                    return Err(bad(
                        &key,
                        "exactly one of { uniform = [a, b] } or { range = [a, b] }",
                    ));
                }
                if t.contains_key("uniform") {
                    let (a, b) = pair("uniform")?;
                    out.push((key, Param::Uniform(a, b)));
                } else {
                    let (a, b) = pair("range")?;
                    if a.fract() != 0.0 || b.fract() != 0.0 || b - a > 1e6 {
                        return Err(bad(
                            &key,
                            "range = [a, b] with integers a < b (b excluded), at most 1e6 values",
                        ));
                    }
                    out.push((
                        key,
                        Param::Grid((a as i64..b as i64).map(Value::Integer).collect()),
                    ));
                }
            }
            Value::Table(t) => collect_params(&key, t, out)?,
            other => {
                return Err(bad(
                    &key,
                    format!(
                        "a list of values, {{ uniform = [a, b] }} or {{ range = [a, b] }}, not {}",
                        other.type_str()
                    ),
                ));
            }
        }
    }
    Ok(())
}

fn read_scenario_text(what: &str, dir: &Path) -> Result<String, Failure> {
    let path = dir.join(what);
    if path.is_file() {
        return fs::read_to_string(&path)
            .map_err(|e| Failure::input(anyhow!("cannot read {}: {e}", path.display())));
    }
    match presets::find(what) {
        Some(p) => Ok(p.load().map_err(Failure::input)?.to_toml()),
        None => Err(Failure::input(anyhow!(
            "sweep: `base`: no file or preset called `{what}`"
        ))),
    }
}

impl Sweep {
    /// Parses a sweep file.
    pub fn load(path: &Path) -> Result<Self, Failure> {
        let text = fs::read_to_string(path)
            .map_err(|e| Failure::input(anyhow!("cannot read {}: {e}", path.display())))?;
        let mut t: Table = text.parse().map_err(|e: toml::de::Error| {
            Failure::input(anyhow!("{}: {}", path.display(), e.message()))
        })?;
        let dir = path.parent().unwrap_or(Path::new("."));
        const KEYS: [&str; 6] = [
            "base",
            "samples",
            "sweep_seed",
            "trajectories",
            "parameters",
            "controllers",
        ];
        if let Some(k) = t.keys().find(|k| !KEYS.contains(&k.as_str())) {
            return Err(bad(
                k,
                format!("unknown key (expected one of {})", KEYS.join(", ")),
            ));
        }
        let base_name = t
            .remove("base")
            .and_then(|v| v.as_str().map(str::to_string))
            .ok_or_else(|| bad("base", "a preset name or scenario file is required"))?;
        let base = Scenario::from_toml(&read_scenario_text(&base_name, dir)?, &base_name, &[])
            .map_err(Failure::input)?;
        let base_text = base.to_toml();
        let int = |t: &mut Table, k: &str, d: i64| -> Result<i64, Failure> {
            match t.remove(k) {
                None => Ok(d),
                Some(Value::Integer(i)) if i >= 0 => Ok(i),
                Some(v) => Err(bad(k, format!("a non-negative integer, not {v}"))),
            }
        };
        let samples = int(&mut t, "samples", 1)? as usize;
        if samples == 0 {
            return Err(bad("samples", "≥ 1"));
        }
        let sweep_seed = int(&mut t, "sweep_seed", 0)? as u64;
        let trajectories = match t.remove("trajectories") {
            None => false,
            Some(Value::Boolean(b)) => b,
            Some(v) => return Err(bad("trajectories", format!("true or false, not {v}"))),
        };
        let mut params = Vec::new();
        match t.remove("parameters") {
            Some(Value::Table(p)) => collect_params("", &p, &mut params)?,
            None => {}
            Some(_) => return Err(bad("parameters", "a table")),
        }
        let mut controllers = Vec::new();
        match t.remove("controllers") {
            Some(Value::Table(c)) => {
                for (name, v) in c {
                    let source = v.as_str().ok_or_else(|| {
                        bad(
                            &format!("controllers.{name}"),
                            "a preset name or scenario file",
                        )
                    })?;
                    let s = Scenario::from_toml(&read_scenario_text(source, dir)?, source, &[])
                        .map_err(Failure::input)?;
                    let table: Table = s.to_toml().parse().expect("a scenario serializes to TOML");
                    controllers.push((name, table["controller"].clone()));
                }
            }
            None => {}
            Some(_) => return Err(bad("controllers", "a table of name = preset or file")),
        }
        if controllers.is_empty() {
            let table: Table = base_text.parse().expect("a scenario serializes to TOML");
            controllers.push((
                base.controller.kind().to_string(),
                table["controller"].clone(),
            ));
        }
        let (keys, params): (Vec<String>, Vec<Param>) = params.into_iter().unzip();
        let fingerprint = format!(
            "{:016x}",
            fnv1a(
                format!("{base_text}|{keys:?}|{params:?}|{controllers:?}|{samples}|{sweep_seed}")
                    .as_bytes()
            )
        );
        let sweep = Sweep {
            base_text,
            keys,
            params,
            controllers,
            samples,
            sweep_seed,
            trajectories,
            fingerprint,
        };
        // Every parameter key must be a real scenario key: check on run 0's overrides.
        if sweep.total() > 0 {
            let o = sweep.overrides(0);
            if let Err(tdadp::error::ConfigError::Parse { message }) =
                Scenario::from_toml(&sweep.base_text, "sweep", &o)
                && message.contains("unknown")
            {
                return Err(Failure::input(anyhow!("sweep: {message}")));
            }
        }
        Ok(sweep)
    }

    fn grid_sizes(&self) -> Vec<usize> {
        self.params
            .iter()
            .map(|p| match p {
                Param::Grid(v) => v.len(),
                Param::Uniform(..) => 1,
            })
            .collect()
    }

    /// Number of runs.
    pub fn total(&self) -> usize {
        self.controllers.len() * self.grid_sizes().iter().product::<usize>() * self.samples
    }

    /// The controller name and parameter values of run i.
    fn point(&self, i: usize) -> (usize, Vec<Value>) {
        let sizes = self.grid_sizes();
        let per_controller = sizes.iter().product::<usize>() * self.samples;
        let controller = i / per_controller;
        let mut rest = (i % per_controller) / self.samples;
        let mut rng =
            ChaCha8Rng::seed_from_u64(tdadp::seed::stream_seed(self.sweep_seed, i as u64));
        let mut values = Vec::with_capacity(self.params.len());
        // Last parameter varies fastest.
        let mut idx = vec![0; sizes.len()];
        for (d, size) in sizes.iter().enumerate().rev() {
            idx[d] = rest % size;
            rest /= size;
        }
        for (d, p) in self.params.iter().enumerate() {
            values.push(match p {
                Param::Grid(v) => v[idx[d]].clone(),
                Param::Uniform(a, b) => Value::Float(rng.random_range(*a..*b)),
            });
        }
        (controller, values)
    }

    fn overrides(&self, i: usize) -> Vec<(String, Value)> {
        let (c, values) = self.point(i);
        let mut o = vec![("controller".to_string(), self.controllers[c].1.clone())];
        o.extend(self.keys.iter().cloned().zip(values));
        o
    }

    fn header(&self) -> String {
        let mut cols = vec!["run".to_string(), "controller".to_string()];
        cols.extend(self.keys.iter().cloned());
        cols.extend(METRICS.iter().map(|m| m.to_string()));
        cols.join(",")
    }

    /// Runs run i and returns its CSV row (an invalid scenario is a row; a failed write an error).
    fn run(&self, i: usize, out_dir: &Path) -> anyhow::Result<String> {
        let (c, values) = self.point(i);
        let mut fields = vec![i.to_string(), self.controllers[c].0.clone()];
        fields.extend(values.iter().map(value_text));
        let result = Scenario::from_toml(&self.base_text, "sweep", &self.overrides(i))
            .and_then(|s| s.check())
            .and_then(|c| {
                let mut sim = c.build(self.trajectories)?;
                sim.run();
                Ok(sim.finish())
            });
        match result {
            Ok(r) => {
                if let (true, Some(t)) = (self.trajectories, &r.trajectory) {
                    let dir = out_dir.join("runs");
                    fs::create_dir_all(&dir)
                        .with_context(|| format!("cannot create {}", dir.display()))?;
                    output::write_trajectory(&dir.join(format!("run-{i}.csv")), t)?;
                }
                fields.extend(metric_fields(&r));
            }
            Err(e) => {
                fields.push(csv_quote(&format!("invalid: {e}")));
                fields.extend(std::iter::repeat_n(String::new(), METRICS.len() - 1));
            }
        }
        Ok(fields.join(","))
    }
}

/// FNV-1a, for a stable fingerprint of a sweep definition.
fn fnv1a(bytes: &[u8]) -> u64 {
    bytes.iter().fold(0xcbf2_9ce4_8422_2325u64, |h, b| {
        (h ^ *b as u64).wrapping_mul(0x0100_0000_01b3)
    })
}

fn csv_quote(s: &str) -> String {
    if s.contains([',', '"', '\n']) {
        format!("\"{}\"", s.replace('"', "\"\"").replace('\n', " "))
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

const METRICS: [&str; 13] = [
    "termination",
    "diverged_step",
    "steps_run",
    "tail_rms_1",
    "tail_rms_2",
    "tail_max_1",
    "tail_max_2",
    "rms_1",
    "rms_2",
    "iae_1",
    "iae_2",
    "peak_input",
    "rms_input",
];

fn metric_fields(r: &RunResult) -> Vec<String> {
    let f = |x: Option<f64>| x.map_or(String::new(), |v| format!("{v}"));
    let (status, step, steps) = match &r.termination {
        Termination::Completed { steps } => ("completed".to_string(), String::new(), *steps),
        Termination::Diverged { step, signal, .. } => (
            csv_quote(&format!("diverged: {signal}")),
            step.to_string(),
            *step,
        ),
    };
    let tr = &r.metrics.tracking;
    let ch = |i: usize| tr.get(i);
    let peak = r.metrics.effort.iter().map(|e| e.peak).fold(0.0, f64::max);
    let rms = (r.metrics.effort.iter().map(|e| e.rms * e.rms).sum::<f64>()
        / r.metrics.effort.len().max(1) as f64)
        .sqrt();
    vec![
        status,
        step,
        steps.to_string(),
        f(ch(0).and_then(|c| c.tail).map(|t| t.rms)),
        f(ch(1).and_then(|c| c.tail).map(|t| t.rms)),
        f(ch(0).and_then(|c| c.tail).map(|t| t.max_abs)),
        f(ch(1).and_then(|c| c.tail).map(|t| t.max_abs)),
        f(ch(0).map(|c| c.whole.rms)),
        f(ch(1).map(|c| c.whole.rms)),
        f(ch(0).map(|c| c.whole.iae)),
        f(ch(1).map(|c| c.whole.iae)),
        format!("{peak}"),
        format!("{rms}"),
    ]
}

/// The shard of this process: `--shard I/N`, else SLURM_ARRAY_TASK_ID / SLURM_ARRAY_TASK_COUNT,
/// else 0/1.
pub fn shard_of(arg: Option<&str>) -> Result<(usize, usize), Failure> {
    let parse = |s: &str, what: &str| -> Result<(usize, usize), Failure> {
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| Failure::input(anyhow!("{what} `{s}`: expected I/N, e.g. 0/4")))?;
        let (i, n): (usize, usize) = (
            i.trim()
                .parse()
                .map_err(|_| Failure::input(anyhow!("{what} `{s}`: I is not a number")))?,
            n.trim()
                .parse()
                .map_err(|_| Failure::input(anyhow!("{what} `{s}`: N is not a number")))?,
        );
        if n == 0 || i >= n {
            return Err(Failure::input(anyhow!("{what} `{s}`: need 0 ≤ I < N")));
        }
        Ok((i, n))
    };
    if let Some(s) = arg {
        return parse(s, "--shard");
    }
    match (
        std::env::var("SLURM_ARRAY_TASK_ID"),
        std::env::var("SLURM_ARRAY_TASK_COUNT"),
    ) {
        (Ok(i), Ok(n)) => parse(
            &format!("{i}/{n}"),
            "SLURM_ARRAY_TASK_ID/SLURM_ARRAY_TASK_COUNT",
        ),
        _ => Ok((0, 1)),
    }
}

/// The contiguous block of runs of shard I of N.
fn shard_range(total: usize, shard: (usize, usize)) -> std::ops::Range<usize> {
    let per = total.div_ceil(shard.1);
    (shard.0 * per).min(total)..((shard.0 + 1) * per).min(total)
}

/// Reads the complete rows of a progress file (a torn last line from a crash is dropped and
/// cut off), keyed by run.
fn read_progress(path: &Path, header: &str) -> anyhow::Result<BTreeMap<usize, String>> {
    let mut rows = BTreeMap::new();
    if !path.exists() {
        return Ok(rows);
    }
    let text = fs::read_to_string(path)?;
    let complete = text.rfind('\n').map_or(0, |p| p + 1);
    if complete < text.len() {
        // The process died while writing: keep only whole lines.
        OpenOptions::new()
            .write(true)
            .open(path)?
            .set_len(complete as u64)?;
    }
    let mut lines = text[..complete].lines();
    if lines.next().is_some_and(|h| h != header) {
        return Err(anyhow!(
            "{} belongs to a different sweep (its header differs)",
            path.display()
        ));
    }
    for line in lines {
        if let Some(run) = line.split(',').next().and_then(|r| r.parse::<usize>().ok()) {
            rows.insert(run, line.to_string());
        }
    }
    Ok(rows)
}

/// `tdadp sweep`.
pub fn sweep(
    file: &Path,
    out: Option<PathBuf>,
    jobs: Option<usize>,
    shard: Option<&str>,
    slurm: bool,
    runs_per_task: usize,
) -> Result<u8, Failure> {
    let sweep = Sweep::load(file)?;
    let total = sweep.total();
    let stem = file
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("sweep")
        .to_string();
    let out_dir = out.unwrap_or_else(|| PathBuf::from("runs").join(format!("sweep-{stem}")));
    fs::create_dir_all(&out_dir)
        .map_err(|e| Failure::other(anyhow!("cannot create {}: {e}", out_dir.display())))?;
    let manifest = serde_json::json!({ "fingerprint": sweep.fingerprint, "runs": total, "header": sweep.header() });
    let manifest_path = out_dir.join("manifest.json");
    if let Ok(old) = fs::read_to_string(&manifest_path) {
        let old: serde_json::Value = serde_json::from_str(&old).unwrap_or_default();
        if old["fingerprint"] != manifest["fingerprint"] {
            return Err(Failure::input(anyhow!(
                "{} holds a different sweep (use another --out)",
                out_dir.display()
            )));
        }
    } else {
        fs::write(
            &manifest_path,
            serde_json::to_string_pretty(&manifest).expect("json") + "\n",
        )
        .map_err(Failure::other)?;
    }
    if slurm {
        return write_sbatch(file, &out_dir, total, runs_per_task).map(|()| 0);
    }
    let shard = shard_of(shard)?;
    let range = shard_range(total, shard);
    let tag = format!("{}-of-{}", shard.0, shard.1);
    let progress_path = out_dir.join(format!("progress-{tag}.csv"));
    let header = sweep.header();
    let done = read_progress(&progress_path, &header).map_err(Failure::other)?;
    let todo: Vec<usize> = range.clone().filter(|i| !done.contains_key(i)).collect();
    let mut progress = OpenOptions::new()
        .create(true)
        .append(true)
        .open(&progress_path)
        .map_err(Failure::other)?;
    if done.is_empty() && progress.metadata().map(|m| m.len()).unwrap_or(0) == 0 {
        writeln!(progress, "{header}")
            .and_then(|_| progress.sync_data())
            .map_err(Failure::other)?;
    }
    eprintln!(
        "sweep {stem}: {total} runs, shard {}/{} has {} ({} done, {} to run)",
        shard.0,
        shard.1,
        range.len(),
        range.len() - todo.len(),
        todo.len()
    );
    let bar = if std::io::stderr().is_terminal() && !todo.is_empty() {
        let b = ProgressBar::new(todo.len() as u64);
        b.set_style(
            ProgressStyle::with_template("[{bar:40}] {pos}/{len} runs, {per_sec}, ETA {eta}")
                .expect("template")
                .progress_chars("=> "),
        );
        b
    } else {
        ProgressBar::hidden()
    };
    let writer = Mutex::new(progress);
    let pool = rayon::ThreadPoolBuilder::new()
        .num_threads(jobs.unwrap_or(0))
        .build()
        .map_err(Failure::other)?;
    pool.install(|| {
        todo.par_iter().try_for_each(|&i| -> anyhow::Result<()> {
            let row = sweep.run(i, &out_dir)?;
            // The row and its newline in one write: a kill between two writes would leave a
            // complete-looking row without its end (resume keeps whole lines only).
            let line = format!("{row}\n");
            let mut f = writer.lock().map_err(|_| anyhow!("a worker panicked"))?;
            f.write_all(line.as_bytes())?;
            f.sync_data()?;
            bar.inc(1);
            Ok(())
        })
    })
    .map_err(Failure::other)?;
    bar.finish_and_clear();
    let rows = read_progress(&progress_path, &header).map_err(Failure::other)?;
    let shard_file = out_dir.join(format!("shard-{tag}.csv"));
    write_rows(&shard_file, &header, rows.values()).map_err(Failure::other)?;
    if shard.1 == 1 {
        write_rows(&out_dir.join("results.csv"), &header, rows.values()).map_err(Failure::other)?;
        say_text!("{}", aggregate(&header, rows.values()));
        say!("wrote {}", out_dir.join("results.csv").display());
    } else {
        say!(
            "shard {}/{} done: {} (join the shards with `tdadp merge {}`)",
            shard.0,
            shard.1,
            shard_file.display(),
            out_dir.display()
        );
    }
    Ok(0)
}

/// Writes rows atomically (temporary file, then rename).
fn write_rows<'a>(
    path: &Path,
    header: &str,
    rows: impl Iterator<Item = &'a String>,
) -> anyhow::Result<()> {
    let tmp = path.with_extension("csv.tmp");
    {
        let mut f = std::io::BufWriter::new(
            File::create(&tmp).with_context(|| format!("cannot create {}", tmp.display()))?,
        );
        writeln!(f, "{header}")?;
        for r in rows {
            writeln!(f, "{r}")?;
        }
        f.flush()?;
        f.get_ref().sync_all()?;
    }
    fs::rename(&tmp, path)?;
    Ok(())
}

/// Mean, median and worst of every metric, per controller.
fn aggregate<'a>(header: &str, rows: impl Iterator<Item = &'a String>) -> String {
    let cols: Vec<&str> = header.split(',').collect();
    let metric_cols: Vec<usize> = [
        "tail_rms_1",
        "tail_rms_2",
        "tail_max_1",
        "tail_max_2",
        "peak_input",
    ]
    .iter()
    .filter_map(|m| cols.iter().position(|c| c == m))
    .collect();
    let term = cols.iter().position(|c| *c == "termination").unwrap_or(0);
    let mut by: BTreeMap<String, (Vec<Vec<f64>>, usize, usize)> = BTreeMap::new();
    for r in rows {
        let fields = split_csv(r);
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

fn split_csv(line: &str) -> Vec<String> {
    let mut r = csv::ReaderBuilder::new()
        .has_headers(false)
        .from_reader(line.as_bytes());
    r.records()
        .next()
        .and_then(|x| x.ok())
        .map(|rec| rec.iter().map(str::to_string).collect())
        .unwrap_or_default()
}

fn write_sbatch(
    file: &Path,
    out_dir: &Path,
    total: usize,
    runs_per_task: usize,
) -> Result<(), Failure> {
    let per = runs_per_task.max(1);
    let tasks = total.div_ceil(per).max(1);
    let exe = std::env::current_exe().map_err(Failure::other)?;
    let abs = |p: &Path| fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    let script = format!(
        "#!/bin/bash\n# tdadp sweep as a Slurm job array: {total} runs in {tasks} tasks of up to {per} runs each.\n# Submit: sbatch {script_path}   Then join: tdadp merge {out}\n#SBATCH --job-name=tdadp-sweep\n#SBATCH --array=0-{last}\n#SBATCH --ntasks=1\n#SBATCH --cpus-per-task=1\n#SBATCH --output={out}/slurm-%A_%a.out\nset -euo pipefail\ncd {cwd}\n# Each task runs shard $SLURM_ARRAY_TASK_ID of $SLURM_ARRAY_TASK_COUNT (read by tdadp itself).\nexec {exe} sweep {file} --out {out} --jobs 1\n",
        script_path = abs(out_dir).join("sweep.sbatch").display(),
        last = tasks - 1,
        out = abs(out_dir).display(),
        cwd = std::env::current_dir().map_err(Failure::other)?.display(),
        exe = exe.display(),
        file = abs(file).display(),
    );
    let path = out_dir.join("sweep.sbatch");
    fs::write(&path, script).map_err(Failure::other)?;
    say!(
        "wrote {} ({tasks} array tasks for {total} runs); submit it with: sbatch {}",
        path.display(),
        path.display()
    );
    Ok(())
}

/// `tdadp merge DIR…`: joins the shard files of one sweep into `results.csv` in the first
/// folder, checking that every run is present exactly once.
pub fn merge(dirs: &[PathBuf]) -> Result<u8, Failure> {
    let first = dirs
        .first()
        .ok_or_else(|| Failure::input(anyhow!("merge: name at least one sweep folder")))?;
    let mut header: Option<String> = None;
    let mut expected: Option<usize> = None;
    let mut rows: BTreeMap<usize, String> = BTreeMap::new();
    for dir in dirs {
        let manifest: serde_json::Value = fs::read_to_string(dir.join("manifest.json"))
            .ok()
            .and_then(|t| serde_json::from_str(&t).ok())
            .ok_or_else(|| {
                Failure::input(anyhow!(
                    "{}: no manifest.json (is this a sweep folder?)",
                    dir.display()
                ))
            })?;
        let h = manifest["header"].as_str().unwrap_or_default().to_string();
        if header.get_or_insert_with(|| h.clone()) != &h {
            return Err(Failure::input(anyhow!(
                "{}: a different sweep than {}",
                dir.display(),
                first.display()
            )));
        }
        expected = manifest["runs"].as_u64().map(|n| n as usize);
        let mut shards: Vec<PathBuf> = fs::read_dir(dir)
            .map_err(Failure::other)?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.starts_with("shard-") && n.ends_with(".csv"))
            })
            .collect();
        shards.sort();
        for s in shards {
            let f = BufReader::new(File::open(&s).map_err(Failure::other)?);
            for line in f.lines().skip(1) {
                let line = line.map_err(Failure::other)?;
                let run: usize = line
                    .split(',')
                    .next()
                    .and_then(|r| r.parse().ok())
                    .ok_or_else(|| {
                        Failure::input(anyhow!("{}: a row without a run number", s.display()))
                    })?;
                if let Some(old) = rows.insert(run, line.clone())
                    && old != line
                {
                    return Err(Failure::input(anyhow!(
                        "run {run} appears twice with different results ({})",
                        s.display()
                    )));
                }
            }
        }
    }
    let header = header.unwrap_or_default();
    let total = expected.unwrap_or(rows.len());
    let missing: Vec<usize> = (0..total).filter(|i| !rows.contains_key(i)).collect();
    if !missing.is_empty() {
        return Err(Failure::input(anyhow!(
            "{} of {total} runs are missing (first: {:?}); run their shards again",
            missing.len(),
            &missing[..missing.len().min(5)]
        )));
    }
    write_rows(&first.join("results.csv"), &header, rows.values()).map_err(Failure::other)?;
    say_text!("{}", aggregate(&header, rows.values()));
    say!(
        "merged {total} runs into {}",
        first.join("results.csv").display()
    );
    Ok(0)
}
