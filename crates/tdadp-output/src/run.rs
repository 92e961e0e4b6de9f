//! A run's folder: `scenario.toml` (the resolved scenario: rerunning it repeats the run byte
//! for byte), `trajectory.csv`, `summary.json`, `weights.json` (a learning controller's
//! weights) and the figures, written atomically.

use crate::folder::{FolderError, Staging};
use crate::trajectory::{TrajectoryError, write_trajectory};
use crate::{OutputError, SCHEMA_VERSION, tool};
use serde_json::json;
use std::fs;
use std::path::{Path, PathBuf};
use tdadp::scenario::CheckedScenario;
use tdadp::sim::RunResult;

/// The `summary.json` of a run.
pub fn summary(checked: &CheckedScenario, result: &RunResult) -> serde_json::Value {
    let s = checked.scenario();
    let mut summary = json!({
        "schema_version": SCHEMA_VERSION,
        "tool": tool(),
        "scenario": s.name,
        "description": s.description,
        "controller": s.controller.kind(),
        "model_knowledge": s.controller.knowledge().label(),
        "seed": s.seed,
        "steps": s.steps,
        "steps_run": result.termination.steps_run(),
        "dt_s": s.dt_s,
        "termination": result.termination,
        "metrics": result.metrics,
        "warnings": checked.warnings(),
        "controller_report": result.report,
    });
    let facts = s.plant.facts(s.dt_s);
    if let (Some(out), false) = (summary.as_object_mut(), facts.is_empty()) {
        out.insert("plant_facts".into(), serde_json::Value::Object(facts));
    }
    if let (Some(out), Some(learning)) = (summary.as_object_mut(), &result.learning) {
        out.insert("learning".into(), json!(learning));
    }
    summary
}

/// The `weights.json` of a run whose controller has weights.
pub fn weights_document(
    checked: &CheckedScenario,
    result: &RunResult,
) -> Option<serde_json::Value> {
    result.weights.as_ref().map(|w| {
        json!({
            "schema_version": SCHEMA_VERSION,
            "tool": tool(),
            "controller": checked.scenario().controller.kind(),
            "weights": w,
        })
    })
}

/// Pretty JSON with a final newline.
pub fn json_text(value: &serde_json::Value) -> String {
    serde_json::to_string_pretty(value).expect("JSON values serialize") + "\n"
}

fn io(path: &Path) -> impl FnOnce(std::io::Error) -> OutputError + use<> {
    let path = path.display().to_string();
    move |source| {
        OutputError::Folder(FolderError::Io {
            what: "cannot write",
            path,
            source,
        })
    }
}

/// Writes `scenario.toml`, `trajectory.csv`, `summary.json` and `weights.json` into `dir`.
pub fn write_run_files(
    dir: &Path,
    checked: &CheckedScenario,
    result: &RunResult,
) -> Result<(), OutputError> {
    let s = checked.scenario();
    let header = format!(
        "# The fully resolved scenario of this run (tdadp {}).\n# Run it again with: tdadp run scenario.toml\n",
        env!("CARGO_PKG_VERSION"),
    );
    let path = dir.join("scenario.toml");
    fs::write(&path, header + &s.to_toml()).map_err(io(&path))?;
    if let Some(traj) = &result.trajectory {
        write_trajectory(&dir.join("trajectory.csv"), traj).map_err(OutputError::Trajectory)?;
    }
    if let Some(doc) = weights_document(checked, result) {
        let path = dir.join("weights.json");
        fs::write(&path, json_text(&doc)).map_err(io(&path))?;
    }
    let path = dir.join("summary.json");
    fs::write(&path, json_text(&summary(checked, result))).map_err(io(&path))?;
    Ok(())
}

/// Writes a run's whole folder at `target` atomically (files and figures; SVG figures too if
/// `svg`), replacing a folder tdadp wrote if `replace`. Returns the folder.
pub fn write_run(
    target: &Path,
    checked: &CheckedScenario,
    result: &RunResult,
    svg: bool,
    replace: bool,
) -> Result<PathBuf, OutputError> {
    crate::folder::check_target(target, replace)?;
    let staging = Staging::new(target, "run")?;
    write_run_files(staging.path(), checked, result)?;
    if let Some(traj) = &result.trajectory {
        crate::figures::draw_run(traj, staging.path(), &checked.scenario().name, svg)?;
    }
    Ok(staging.commit(replace)?)
}

impl From<TrajectoryError> for OutputError {
    fn from(e: TrajectoryError) -> Self {
        OutputError::Trajectory(e)
    }
}
