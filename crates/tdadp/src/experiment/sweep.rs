//! Parameter sweeps: many seeded runs of one scenario over a grid, zipped axes and random
//! draws, numbered so that everything about run i depends on i alone.
//!
//! A sweep file names a base scenario, parameters and optionally controllers:
//!
//! ```toml
//! base = "paper"                 # a preset or a scenario file (relative to this file)
//! samples = 4                    # random draws per grid point (default 1)
//! sweep_seed = 0                 # seeds the random draws
//! paired_draws = true            # every controller gets the same draws (default true)
//! trajectories = false           # also write every run's trajectory.csv
//! [parameters]
//! "plant.delay.state_max" = [18, 20, 24]           # a grid axis
//! "plant.soil.k_rc" = { uniform = [0.06, 0.2] }    # a random draw per run
//! seed = { range = [0, 10] }                       # integers 0 ..= 9 (10 excluded), a grid axis
//! [zip.input-delay]                                # keys that vary together: one axis
//! "plant.delay.input_max" = [12, 14, 16]
//! "controller.input_delay_estimate" = [12, 14, 16]
//! [controllers]                                    # optional; default: the base's own
//! adp = "paper"                                    # a preset or file whose [controller] is used
//! pid = "paper-pid"
//! ```
//!
//! Runs are numbered controllers × axes × samples (the last axis varying fastest; the
//! `[parameters]` axes in file order, then the zipped ones). The random draws are common random
//! numbers by default: run i of one controller and run i of another (the same grid point and
//! sample) draw the same values, so a comparison of controllers is paired (`paired_draws =
//! false`: every run draws its own). Every run is built and checked
//! before the first one starts ([`Sweep::validate`]); rows of progress files are read back
//! only when they are exactly what this sweep's run would write ([`Sweep::parse_rows`]).

use super::{ControllerSource, RunOptions, RunSummary, fnv1a};
use crate::config::{parse_table, truncated};
use crate::error::ConfigError;
use crate::scenario::{CheckedScenario, Scenario};
use crate::sim::Trajectory;
use rand::{RngExt, SeedableRng};
use rand_chacha::ChaCha8Rng;
use std::collections::BTreeMap;
use toml::{Table, Value};

/// The most runs a sweep may have (each is checked before the first one starts).
pub const MAX_RUNS: usize = 1_000_000;

mod axes;
mod results;

pub use results::{aggregate, csv_quote, split_csv};

use axes::{Axis, bad, collect_axes, collect_zips, read_controllers};
use results::{metric_fields, value_text};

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
    /// The controllers share their random draws (common random numbers).
    paired_draws: bool,
    trajectories: bool,
    fingerprint: String,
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
        const KEYS: [&str; 8] = [
            "base",
            "samples",
            "sweep_seed",
            "paired_draws",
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
        let flag = |t: &mut Table, k: &str, default: bool| match t.remove(k) {
            None => Ok(default),
            Some(Value::Boolean(b)) => Ok(b),
            Some(v) => Err(bad(
                k,
                format!("true or false, not {}", truncated(&v.to_string())),
            )),
        };
        let paired_draws = flag(&mut t, "paired_draws", true)?;
        let trajectories = flag(&mut t, "trajectories", false)?;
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
        // Paired draws change the runs only when there are several controllers; the
        // fingerprint says so then (one controller, or independent draws: as before).
        let pairing = if paired_draws && controllers.len() > 1 {
            "|paired"
        } else {
            ""
        };
        let fingerprint = format!(
            "{:016x}",
            fnv1a(
                format!(
                    "{}|{axis_keys:?}|{axes:?}|{controllers:?}|{samples}|{sweep_seed}{pairing}",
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
            paired_draws,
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
        // Common random numbers: the stream of run i within its controller's block.
        let stream = if self.paired_draws {
            i % per_controller
        } else {
            i
        };
        let mut rng =
            ChaCha8Rng::seed_from_u64(crate::seed::stream_seed(self.sweep_seed, stream as u64));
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

#[cfg(test)]
mod tests;
