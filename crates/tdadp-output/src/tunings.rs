//! Stored tunings of the baselines: one JSON file per tuning, `NAME-FINGERPRINT.json`, in a
//! folder that comparisons read before tuning and write after (docs/results/tunings holds the
//! ones behind docs/results.md).

use crate::folder::write_atomic;
use crate::run::json_text;
use crate::{OutputError, SCHEMA_VERSION, tool};
use std::path::{Path, PathBuf};
use tdadp::experiment::tuning::Tuned;

/// The largest tuning file read (a record is a few kB).
const MAX_BYTES: u64 = tdadp::budget::TUNING_FILE_BYTES;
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

/// A stored tuning's file, typed: nothing but the record is kept (no generic JSON value).
#[derive(serde::Deserialize)]
struct Document {
    schema_version: u32,
    tuning: Tuned,
}

fn read_one(path: &Path) -> Result<Tuned, OutputError> {
    let text = tdadp::budget::read_file(path, MAX_BYTES)
        .map_err(|e| OutputError::Invalid(e.to_string()))?;
    let doc: Document = serde_json::from_str(&text)
        .map_err(|e| invalid(path, format!("not a tuning record: {e}")))?;
    if doc.schema_version != SCHEMA_VERSION {
        return Err(invalid(
            path,
            format!(
                "schema_version {} (this tdadp reads {SCHEMA_VERSION})",
                doc.schema_version
            ),
        ));
    }
    Ok(doc.tuning)
}

/// The stored tuning of `name` with `fingerprint` in `dir`: only its file,
/// `NAME-FINGERPRINT.json`, is read (None if there is none). A file there that is not that
/// tuning record is an error naming it.
pub fn find_tuning(
    dir: &Path,
    name: &str,
    fingerprint: &str,
) -> Result<Option<Tuned>, OutputError> {
    let safe = |s: &str| {
        !s.is_empty()
            && s.chars()
                .all(|c| c.is_ascii_alphanumeric() || c == '-' || c == '_')
    };
    if !safe(name) || !safe(fingerprint) {
        return Ok(None);
    }
    let path = dir.join(format!("{name}-{fingerprint}.json"));
    match std::fs::symlink_metadata(&path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => return Ok(None),
        _ => {}
    }
    let t = read_one(&path)?;
    if t.name != name || t.fingerprint != fingerprint {
        return Err(invalid(
            &path,
            format!(
                "holds the tuning {}-{}, not its name's",
                t.name, t.fingerprint
            ),
        ));
    }
    Ok(Some(t))
}

/// A look-up of the stored tunings in `dir` for [`tdadp::experiment::compare::CompareOptions`]:
/// each (name, fingerprint) reads that one file ([`find_tuning`]); a missing or unusable
/// file is no tuning (the baseline is tuned again and its file rewritten).
pub fn lookup(dir: &Path) -> tdadp::experiment::compare::TuningLookup {
    let dir = dir.to_path_buf();
    std::sync::Arc::new(move |name, fingerprint| {
        find_tuning(&dir, name, fingerprint).ok().flatten()
    })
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
