//! Writing a run's folder: atomically (a staging folder renamed into place at the end), so a
//! crash or a bad input never leaves a half-written or clobbered result.

use crate::Failure;
use anyhow::{Context, Result, anyhow};
use serde_json::json;
use std::fs;
use std::io::{BufWriter, Write};
use std::path::{Path, PathBuf};
use tdadp::scenario::{CheckedScenario, SCHEMA_VERSION};
use tdadp::sim::{RunResult, Trajectory};

/// The output folder: `--out` if given (refusing a non-empty existing one without `--force`),
/// otherwise `runs/NAME`, or `runs/NAME-2`, `runs/NAME-3`, … if taken.
pub fn choose_out_dir(out: Option<PathBuf>, name: &str, force: bool) -> Result<PathBuf, Failure> {
    match out {
        Some(dir) => {
            let occupied = dir.exists()
                && fs::read_dir(&dir)
                    .map(|mut d| d.next().is_some())
                    .unwrap_or(true);
            if occupied && !force {
                return Err(Failure::input(anyhow!(
                    "--out {}: the folder exists and is not empty (use --force to replace it)",
                    dir.display()
                )));
            }
            Ok(dir)
        }
        None => {
            let base = PathBuf::from("runs").join(name);
            if !base.exists() {
                return Ok(base);
            }
            Ok((2..)
                .map(|i| PathBuf::from("runs").join(format!("{name}-{i}")))
                .find(|p| !p.exists())
                .expect("some name is free"))
        }
    }
}

/// A hidden sibling folder the run is written into, renamed to its final name by
/// [`Staging::commit`]; removed if dropped uncommitted.
pub struct Staging {
    staging: PathBuf,
    target: PathBuf,
    committed: bool,
}

impl Staging {
    /// Creates the staging folder beside `target`.
    pub fn new(target: &Path) -> Result<Self> {
        let parent = target
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        fs::create_dir_all(parent)
            .with_context(|| format!("cannot create {}", parent.display()))?;
        let name = target.file_name().and_then(|n| n.to_str()).unwrap_or("run");
        let staging = parent.join(format!(".{name}.partial-{}", std::process::id()));
        if staging.exists() {
            fs::remove_dir_all(&staging).ok();
        }
        fs::create_dir(&staging).with_context(|| format!("cannot create {}", staging.display()))?;
        Ok(Staging {
            staging,
            target: target.to_path_buf(),
            committed: false,
        })
    }

    /// Where to write.
    pub fn path(&self) -> &Path {
        &self.staging
    }

    /// Moves the staging folder to the target (replacing an existing target if `replace`).
    pub fn commit(mut self, replace: bool) -> Result<()> {
        if self.target.exists() {
            if !replace
                && fs::read_dir(&self.target)
                    .map(|mut d| d.next().is_some())
                    .unwrap_or(true)
            {
                return Err(anyhow!(
                    "{} appeared while running; results left in {}",
                    self.target.display(),
                    self.staging.display()
                ));
            }
            let old = self.staging.with_extension("old");
            fs::rename(&self.target, &old)
                .with_context(|| format!("cannot move {} aside", self.target.display()))?;
            fs::rename(&self.staging, &self.target)
                .with_context(|| format!("cannot create {}", self.target.display()))?;
            fs::remove_dir_all(&old).ok();
        } else {
            fs::rename(&self.staging, &self.target)
                .with_context(|| format!("cannot create {}", self.target.display()))?;
        }
        self.committed = true;
        Ok(())
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.committed {
            fs::remove_dir_all(&self.staging).ok();
        }
    }
}

/// Writes a trajectory as CSV (shortest round-trip decimal form of every number).
pub fn write_trajectory(path: &Path, traj: &Trajectory) -> Result<()> {
    let file =
        fs::File::create(path).with_context(|| format!("cannot create {}", path.display()))?;
    let mut w = BufWriter::new(file);
    writeln!(w, "{}", traj.columns.join(","))?;
    let mut line = String::new();
    for i in 0..traj.len() {
        line.clear();
        for (j, v) in traj.row(i).iter().enumerate() {
            if j > 0 {
                line.push(',');
            }
            use std::fmt::Write as _;
            write!(line, "{v}").expect("writing to a String");
        }
        writeln!(w, "{line}")?;
    }
    w.flush()?;
    Ok(())
}

/// The tool's identity for summaries.
pub fn tool() -> serde_json::Value {
    json!({ "name": "tdadp", "version": env!("CARGO_PKG_VERSION"), "commit": env!("TDADP_COMMIT") })
}

/// The `summary.json` of a run.
pub fn summary(checked: &CheckedScenario, result: &RunResult) -> serde_json::Value {
    let s = checked.scenario();
    let steps_run = match &result.termination {
        tdadp::sim::Termination::Completed { steps } => *steps,
        tdadp::sim::Termination::Diverged { step, .. } => *step,
    };
    let mut summary = json!({
        "schema_version": SCHEMA_VERSION,
        "tool": tool(),
        "scenario": s.name,
        "description": s.description,
        "controller": s.controller.kind(),
        "seed": s.seed,
        "steps": s.steps,
        "steps_run": steps_run,
        "dt_s": s.dt_s,
        "termination": result.termination,
        "metrics": result.metrics,
        "warnings": checked.warnings(),
    });
    if let Some(out) = summary.as_object_mut() {
        out.insert("controller_report".into(), json!(result.report));
        if let Some(learning) = &result.learning {
            out.insert("learning".into(), json!(learning));
        }
    }
    summary
}

/// Writes `scenario.toml`, `trajectory.csv` and `summary.json` into `dir`.
pub fn write_run(dir: &Path, checked: &CheckedScenario, result: &RunResult) -> Result<()> {
    let s = checked.scenario();
    let header = format!(
        "# The fully resolved scenario of this run (tdadp {}, commit {}).\n# Run it again with: tdadp run scenario.toml\n",
        env!("CARGO_PKG_VERSION"),
        env!("TDADP_COMMIT")
    );
    fs::write(dir.join("scenario.toml"), header + &s.to_toml())
        .context("cannot write scenario.toml")?;
    if let Some(traj) = &result.trajectory {
        write_trajectory(&dir.join("trajectory.csv"), traj)?;
    }
    if let Some(weights) = &result.weights {
        let doc = json!({
            "schema_version": SCHEMA_VERSION,
            "controller": s.controller.kind(),
            "weights": weights,
        });
        let text = serde_json::to_string_pretty(&doc)? + "\n";
        fs::write(dir.join("weights.json"), text).context("cannot write weights.json")?;
    }
    let text = serde_json::to_string_pretty(&summary(checked, result))? + "\n";
    fs::write(dir.join("summary.json"), text).context("cannot write summary.json")?;
    Ok(())
}
