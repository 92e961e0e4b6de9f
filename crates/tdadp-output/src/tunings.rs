//! Stored tunings of the baselines: one JSON file per tuning, `NAME-FINGERPRINT.json`, in a
//! folder that comparisons read before tuning and write after (docs/results/tunings holds the
//! ones behind docs/results.md).

use crate::folder::write_atomic;
use crate::run::json_text;
use crate::{OutputError, SCHEMA_VERSION, tool};
use std::path::{Path, PathBuf};
use tdadp::experiment::tuning::Tuned;

/// The largest tuning file read (a record is a few kB).
const MAX_BYTES: u64 = 1 << 20;
/// The most files a tunings folder may hold.
const MAX_FILES: usize = 10_000;

fn invalid(path: &Path, what: impl std::fmt::Display) -> OutputError {
    OutputError::Invalid(format!("{}: {what}", path.display()))
}

/// The file name of a tuning.
pub fn file_name(t: &Tuned) -> String {
    format!("{}-{}.json", t.name, t.fingerprint)
}

/// Every tuning in `dir` (none if it does not exist); a file that is not a tuning record of
/// this schema is an error naming it.
pub fn read_tunings(dir: &Path) -> Result<Vec<Tuned>, OutputError> {
    let entries = match std::fs::read_dir(dir) {
        Ok(e) => e,
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(Vec::new()),
        Err(e) => return Err(invalid(dir, e)),
    };
    let mut paths: Vec<PathBuf> = entries
        .filter_map(|e| e.ok().map(|e| e.path()))
        .filter(|p| p.extension().is_some_and(|x| x == "json"))
        .collect();
    if paths.len() > MAX_FILES {
        return Err(invalid(dir, format!("more than {MAX_FILES} tuning files")));
    }
    paths.sort();
    paths.iter().map(|p| read_one(p)).collect()
}

fn read_one(path: &Path) -> Result<Tuned, OutputError> {
    let meta = std::fs::metadata(path).map_err(|e| invalid(path, e))?;
    if !meta.is_file() || meta.len() > MAX_BYTES {
        return Err(invalid(
            path,
            format!("not a tuning record (a file of at most {MAX_BYTES} bytes)"),
        ));
    }
    let text = std::fs::read_to_string(path).map_err(|e| invalid(path, e))?;
    let doc: serde_json::Value =
        serde_json::from_str(&text).map_err(|e| invalid(path, format!("not JSON: {e}")))?;
    if doc["schema_version"] != SCHEMA_VERSION {
        return Err(invalid(
            path,
            format!(
                "schema_version {} (this tdadp reads {SCHEMA_VERSION})",
                doc["schema_version"]
            ),
        ));
    }
    serde_json::from_value(doc["tuning"].clone())
        .map_err(|e| invalid(path, format!("not a tuning record: {e}")))
}

/// Writes `t` into `dir` (created if needed) atomically; returns the file.
pub fn write_tuning(dir: &Path, t: &Tuned) -> Result<PathBuf, OutputError> {
    std::fs::create_dir_all(dir).map_err(|e| invalid(dir, e))?;
    let path = dir.join(file_name(t));
    let doc = serde_json::json!({
        "schema_version": SCHEMA_VERSION,
        "tool": tool(),
        "tuning": t,
    });
    write_atomic(&path, json_text(&doc).as_bytes())?;
    Ok(path)
}
