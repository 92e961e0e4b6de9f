//! A sweep's folder: `manifest.json` (the sweep's fingerprint, its run count and columns),
//! `progress-I-of-N.csv` (every finished run, appended and flushed as it completes),
//! `shard-I-of-N.csv` (a shard's rows in run order), `results.csv` (all rows in run order)
//! and `runs/run-I.csv` (trajectories, when kept).
//!
//! A progress file is read back with [`tdadp::experiment::sweep::Sweep::parse_rows`]: only
//! whole, well-formed rows of this sweep count, and the file is rewritten with exactly those
//! before more rows are appended.

use crate::folder::{FolderError, write_atomic};
use crate::run::json_text;
use crate::{OutputError, SCHEMA_VERSION, tool};
use serde_json::json;
use std::collections::BTreeMap;
use std::fs::{self, File, OpenOptions};
use std::io::Write;
use std::path::{Path, PathBuf};
use std::sync::Mutex;
use tdadp::experiment::sweep::{Sweep, SweepRow, split_csv};

fn io(what: &'static str, path: &Path) -> impl FnOnce(std::io::Error) -> OutputError + use<> {
    let path = path.display().to_string();
    move |source| OutputError::Folder(FolderError::Io { what, path, source })
}

/// A sweep file read back: None if nothing is at `path`; an error if something is there but
/// is not a regular file within [`tdadp::budget::SWEEP_FILE_BYTES`] (a link to a device, a
/// folder, a huge file).
fn read_sweep_file(path: &Path) -> Result<Option<String>, OutputError> {
    match fs::symlink_metadata(path) {
        Err(e) if e.kind() == std::io::ErrorKind::NotFound => Ok(None),
        _ => tdadp::budget::read_file(path, tdadp::budget::SWEEP_FILE_BYTES)
            .map(Some)
            .map_err(|e| OutputError::Invalid(e.to_string())),
    }
}

/// Creates the sweep's folder, or checks that an existing one holds the same sweep; writes
/// `manifest.json` and tdadp's marker.
pub fn prepare_folder(dir: &Path, sweep: &Sweep) -> Result<(), OutputError> {
    let manifest = dir.join("manifest.json");
    match read_sweep_file(&manifest)? {
        Some(text) => {
            let old: serde_json::Value = serde_json::from_str(&text).unwrap_or_default();
            if old["fingerprint"].as_str() != Some(sweep.fingerprint()) {
                return Err(OutputError::Invalid(format!(
                    "{} holds a different sweep (use another --out)",
                    dir.display()
                )));
            }
            Ok(())
        }
        None => {
            if crate::folder::occupant(dir) == crate::folder::Occupant::Foreign {
                return Err(OutputError::Invalid(format!(
                    "{}: a folder tdadp did not write (choose another --out)",
                    dir.display()
                )));
            }
            fs::create_dir_all(dir).map_err(io("cannot create", dir))?;
            fs::write(
                dir.join(crate::folder::MARKER),
                "{\"tool\": \"tdadp\", \"kind\": \"sweep\"}\n",
            )
            .map_err(io("cannot write", dir))?;
            let doc = json!({
                "schema_version": SCHEMA_VERSION,
                "tool": tool(),
                "fingerprint": sweep.fingerprint(),
                "runs": sweep.total(),
                "header": sweep.header(),
            });
            write_atomic(&manifest, json_text(&doc).as_bytes())?;
            Ok(())
        }
    }
}

/// An exclusive lock on a shard of a sweep folder while it is written (an advisory lock on
/// its `.lock-I-of-N` file, released when this is dropped or the process ends): a second
/// process writing the same shard into the same folder is refused at once instead of
/// interleaving its rows with the first (the shards of a sweep array lock one each).
pub struct FolderLock {
    _file: fd_lock::RwLock<File>,
}

impl FolderLock {
    /// Locks shard `shard` of `dir` (which exists), or says that another process holds it.
    pub fn acquire(dir: &Path, shard: (usize, usize)) -> Result<Self, OutputError> {
        let path = dir.join(format!(".lock-{}-of-{}", shard.0, shard.1));
        let file = OpenOptions::new()
            .create(true)
            .truncate(false)
            .write(true)
            .open(&path)
            .map_err(io("cannot open", &path))?;
        let mut lock = fd_lock::RwLock::new(file);
        match lock.try_write() {
            // The lock lives as long as the file is open: the guard is not needed.
            Ok(guard) => std::mem::forget(guard),
            Err(_) => {
                return Err(OutputError::Invalid(format!(
                    "{}: another tdadp process is writing shard {}/{} of this sweep folder (wait for it, or choose another --out)",
                    dir.display(),
                    shard.0,
                    shard.1
                )));
            }
        }
        Ok(FolderLock { _file: lock })
    }
}

/// The progress file of a shard, open for appending.
pub struct ProgressFile {
    path: PathBuf,
    file: Mutex<File>,
}

impl ProgressFile {
    /// Opens (or creates) `dir/progress-I-of-N.csv` for `sweep`: returns the rows already
    /// there (well-formed rows of this sweep only; the file is rewritten with exactly those).
    pub fn open(
        dir: &Path,
        shard: (usize, usize),
        sweep: &Sweep,
    ) -> Result<(Self, BTreeMap<usize, SweepRow>), OutputError> {
        let path = dir.join(format!("progress-{}-of-{}.csv", shard.0, shard.1));
        let header = sweep.header();
        let rows = match read_sweep_file(&path)? {
            Some(text) => {
                let (rows, _) = sweep
                    .parse_rows(&text)
                    .map_err(|e| OutputError::Invalid(format!("{}: {e}", path.display())))?;
                rows
            }
            None => BTreeMap::new(),
        };
        write_rows(&path, &header, rows.values())?;
        let file = OpenOptions::new()
            .append(true)
            .open(&path)
            .map_err(io("cannot open", &path))?;
        Ok((
            ProgressFile {
                path,
                file: Mutex::new(file),
            },
            rows,
        ))
    }

    /// Appends a row and its newline in one write, flushed to disk: a kill leaves whole rows
    /// or a torn last line that resume leaves out.
    pub fn append(&self, row: &SweepRow) -> Result<(), OutputError> {
        let line = format!("{}\n", row.line);
        let mut f = self
            .file
            .lock()
            .map_err(|_| OutputError::Invalid("a worker panicked".into()))?;
        f.write_all(line.as_bytes())
            .and_then(|()| f.sync_data())
            .map_err(io("cannot write", &self.path))
    }

    /// The file.
    pub fn path(&self) -> &Path {
        &self.path
    }
}

/// Writes `rows` under `header` to `path` atomically.
pub fn write_rows<'a>(
    path: &Path,
    header: &str,
    rows: impl Iterator<Item = &'a SweepRow>,
) -> Result<(), OutputError> {
    let mut text = format!("{header}\n");
    for r in rows {
        text.push_str(&r.line);
        text.push('\n');
    }
    write_atomic(path, text.as_bytes())?;
    Ok(())
}

/// Writes a run's trajectory into `dir/runs/run-I.csv`.
pub fn write_run_trajectory(
    dir: &Path,
    run: usize,
    traj: &tdadp::sim::Trajectory,
) -> Result<(), OutputError> {
    let runs = dir.join("runs");
    fs::create_dir_all(&runs).map_err(io("cannot create", &runs))?;
    crate::trajectory::write_trajectory(&runs.join(format!("run-{run}.csv")), traj)?;
    Ok(())
}

/// The manifest of a sweep folder.
fn manifest(dir: &Path) -> Result<serde_json::Value, OutputError> {
    read_sweep_file(&dir.join("manifest.json"))?
        .and_then(|t| serde_json::from_str(&t).ok())
        .ok_or_else(|| {
            OutputError::Invalid(format!(
                "{}: no manifest.json (is this a sweep folder?)",
                dir.display()
            ))
        })
}

/// Joins the shard files of one sweep (folders of the same fingerprint) into `results.csv` in
/// the first folder, checking that every run is there exactly once, with one result.
/// Returns the header and the rows.
pub fn merge(dirs: &[PathBuf]) -> Result<(String, BTreeMap<usize, SweepRow>), OutputError> {
    let first = dirs
        .first()
        .ok_or_else(|| OutputError::Invalid("merge: name at least one sweep folder".into()))?;
    let m = manifest(first)?;
    let (fingerprint, header) = (
        m["fingerprint"].as_str().unwrap_or_default().to_string(),
        m["header"].as_str().unwrap_or_default().to_string(),
    );
    let total = m["runs"].as_u64().unwrap_or(0) as usize;
    let columns = split_csv(&header).map_or(0, |c| c.len());
    let mut rows: BTreeMap<usize, SweepRow> = BTreeMap::new();
    for dir in dirs {
        let mm = manifest(dir)?;
        if mm["fingerprint"].as_str() != Some(fingerprint.as_str()) {
            return Err(OutputError::Invalid(format!(
                "{}: a different sweep than {} (their fingerprints differ)",
                dir.display(),
                first.display()
            )));
        }
        let mut shards: Vec<PathBuf> = fs::read_dir(dir)
            .map_err(io("cannot read", dir))?
            .filter_map(|e| e.ok().map(|e| e.path()))
            .filter(|p| {
                p.file_name()
                    .and_then(|n| n.to_str())
                    .is_some_and(|n| n.starts_with("shard-") && n.ends_with(".csv"))
            })
            .collect();
        shards.sort();
        for s in shards {
            let text = read_sweep_file(&s)?.unwrap_or_default();
            let mut lines = text.lines();
            if lines.next() != Some(header.as_str()) {
                return Err(OutputError::Invalid(format!(
                    "{}: its header is not the sweep's",
                    s.display()
                )));
            }
            for (n, line) in lines.enumerate() {
                let run = split_csv(line)
                    .filter(|f| f.len() == columns)
                    .and_then(|f| f[0].parse::<usize>().ok())
                    .filter(|r| *r < total)
                    .ok_or_else(|| {
                        OutputError::Invalid(format!(
                            "{}: line {} is not a row of this sweep",
                            s.display(),
                            n + 2
                        ))
                    })?;
                let row = SweepRow {
                    run,
                    line: line.to_string(),
                };
                if let Some(old) = rows.insert(run, row.clone())
                    && old != row
                {
                    return Err(OutputError::Invalid(format!(
                        "run {run} appears twice with different results ({})",
                        s.display()
                    )));
                }
            }
        }
    }
    let missing: Vec<usize> = (0..total).filter(|i| !rows.contains_key(i)).collect();
    if !missing.is_empty() {
        return Err(OutputError::Invalid(format!(
            "{} of {total} runs are missing (first: {:?}); run their shards again",
            missing.len(),
            &missing[..missing.len().min(5)]
        )));
    }
    write_rows(&first.join("results.csv"), &header, rows.values())?;
    Ok((header, rows))
}
