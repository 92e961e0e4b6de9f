//! Output folders written atomically: everything goes into a hidden staging folder beside
//! the target, which is renamed into place at the end, so a crash, a signal or a bad input
//! never leaves a half-written or clobbered result.
//!
//! Every folder tdadp writes holds a marker file ([`MARKER`]). Replacing an existing target
//! (`--force`) is allowed only for a folder with that marker: a file, a device node, a link or
//! a folder tdadp did not write is never moved or removed. If the target appears while a run
//! is being written (another process), the finished results stay in the staging folder and the
//! error says where.
//!
//! Staging folders are registered while they exist, so that a signal handler can remove them
//! ([`remove_staging_folders`]) before the process exits.

use std::fs;
use std::io;
use std::path::{Path, PathBuf};
use std::sync::Mutex;

/// The marker file in every folder tdadp writes.
pub const MARKER: &str = ".tdadp-output";

/// An output folder problem.
#[derive(Debug, thiserror::Error)]
pub enum FolderError {
    /// The target exists and may not be replaced.
    #[error("{target}: {reason}")]
    Occupied {
        /// The target.
        target: String,
        /// Why it may not be replaced.
        reason: String,
    },
    /// The target appeared while the results were written: they are kept in the staging folder.
    #[error("{target} appeared while writing; the results are kept in {kept}")]
    Raced {
        /// The target.
        target: String,
        /// Where the results are.
        kept: String,
    },
    /// A file operation failed.
    #[error("{what} {path}: {source}")]
    Io {
        /// What was done.
        what: &'static str,
        /// On which path.
        path: String,
        /// The error.
        source: io::Error,
    },
}

fn io_error(what: &'static str, path: &Path) -> impl FnOnce(io::Error) -> FolderError + use<> {
    let path = path.display().to_string();
    move |source| FolderError::Io { what, path, source }
}

/// What is at `path`: nothing, an empty folder, a folder tdadp wrote, or something else.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Occupant {
    /// Nothing.
    Nothing,
    /// An empty folder (may be used).
    EmptyFolder,
    /// A folder with tdadp's marker (may be replaced with `--force`).
    Ours,
    /// A file, a device, a link, or a folder tdadp did not write (never replaced).
    Foreign,
}

/// What is at `path`.
pub fn occupant(path: &Path) -> Occupant {
    match fs::symlink_metadata(path) {
        Err(_) => Occupant::Nothing,
        Ok(m) if m.is_dir() => {
            if path.join(MARKER).is_file() {
                Occupant::Ours
            } else if fs::read_dir(path)
                .map(|mut d| d.next().is_none())
                .unwrap_or(false)
            {
                Occupant::EmptyFolder
            } else {
                Occupant::Foreign
            }
        }
        Ok(_) => Occupant::Foreign,
    }
}

/// Whether `dir` is a sweep folder of tdadp's (its marker says so): its progress files are
/// results that a `--force` of a run or a comparison must not delete.
fn is_sweep_folder(dir: &Path) -> bool {
    tdadp::budget::read_file(&dir.join(MARKER), 4096)
        .is_ok_and(|t| t.contains("\"kind\": \"sweep\""))
}

/// Checks that results may be written to `target` (`force`: replacing a folder tdadp wrote).
pub fn check_target(target: &Path, force: bool) -> Result<(), FolderError> {
    let reason = match (occupant(target), force) {
        (Occupant::Ours, true) if is_sweep_folder(target) => {
            "a sweep folder (its progress would be lost): it is never replaced (choose another --out)"
        }
        (Occupant::Nothing | Occupant::EmptyFolder, _) | (Occupant::Ours, true) => return Ok(()),
        (Occupant::Ours, false) => "the folder exists (use --force to replace it)",
        (Occupant::Foreign, _) if target.is_dir() => {
            "the folder exists and was not written by tdadp: it is never replaced (choose another --out)"
        }
        (Occupant::Foreign, _) => {
            "this is not a folder: it is never replaced (choose another --out)"
        }
    };
    Err(FolderError::Occupied {
        target: target.display().to_string(),
        reason: reason.into(),
    })
}

/// `runs/NAME`, or `runs/NAME-2`, `runs/NAME-3`, … if taken.
pub fn free_folder(root: &Path, name: &str) -> PathBuf {
    let base = root.join(name);
    if occupant(&base) == Occupant::Nothing {
        return base;
    }
    (2u64..)
        .map(|i| root.join(format!("{name}-{i}")))
        .find(|p| occupant(p) == Occupant::Nothing)
        .expect("some name is free")
}

/// Staging folders that exist now (removed by [`remove_staging_folders`] on a signal).
static LIVE: Mutex<Vec<PathBuf>> = Mutex::new(Vec::new());

fn live() -> std::sync::MutexGuard<'static, Vec<PathBuf>> {
    LIVE.lock().unwrap_or_else(|e| e.into_inner())
}

/// Removes every staging folder of this process (for a signal handler, before it exits).
/// Holds the registry's lock, so no staging folder is being renamed into place meanwhile.
pub fn remove_staging_folders() {
    let mut folders = live();
    for f in folders.drain(..) {
        let _ = fs::remove_dir_all(&f);
    }
    // Keep the lock: the process is about to exit, and nothing may commit after the cleanup.
    std::mem::forget(folders);
}

/// A hidden sibling folder results are written into, renamed to its final name by
/// [`Staging::commit`]; removed if dropped uncommitted.
pub struct Staging {
    staging: PathBuf,
    target: PathBuf,
    done: bool,
}

impl Staging {
    /// Creates the staging folder beside `target` (its parent is created if needed), with
    /// tdadp's marker of kind `kind` (`run`, `compare`).
    pub fn new(target: &Path, kind: &str) -> Result<Self, FolderError> {
        let parent = target
            .parent()
            .filter(|p| !p.as_os_str().is_empty())
            .unwrap_or(Path::new("."));
        fs::create_dir_all(parent).map_err(io_error("cannot create", parent))?;
        let name = target
            .file_name()
            .map(|n| n.to_string_lossy().into_owned())
            .unwrap_or_else(|| "out".into());
        let mut registry = live();
        let staging = (0u32..)
            .map(|i| parent.join(format!(".{name}.partial-{}-{i}", std::process::id())))
            .find(|p| occupant(p) == Occupant::Nothing)
            .expect("some name is free");
        fs::create_dir(&staging).map_err(io_error("cannot create", &staging))?;
        fs::write(
            staging.join(MARKER),
            format!("{{\"tool\": \"tdadp\", \"kind\": \"{kind}\"}}\n"),
        )
        .map_err(io_error("cannot write", &staging))?;
        registry.push(staging.clone());
        Ok(Staging {
            staging,
            target: target.to_path_buf(),
            done: false,
        })
    }

    /// Where to write.
    pub fn path(&self) -> &Path {
        &self.staging
    }

    /// Moves the staging folder to the target, replacing a folder tdadp wrote if `replace`.
    /// If the target is occupied by anything else (or appeared meanwhile), the results are
    /// kept in the staging folder and the error names it.
    pub fn commit(mut self, replace: bool) -> Result<PathBuf, FolderError> {
        let mut registry = live();
        registry.retain(|p| p != &self.staging);
        let kept = |s: &Self| FolderError::Raced {
            target: s.target.display().to_string(),
            kept: s.staging.display().to_string(),
        };
        let result = match occupant(&self.target) {
            Occupant::Nothing => fs::rename(&self.staging, &self.target).map_err(|_| kept(&self)),
            Occupant::EmptyFolder => {
                // rename(2) replaces an empty folder atomically.
                fs::rename(&self.staging, &self.target).map_err(|_| kept(&self))
            }
            Occupant::Ours if replace && !is_sweep_folder(&self.target) => self.replace_ours(),
            _ => Err(kept(&self)),
        };
        // Whatever happened, the staging folder now holds nothing to clean up, or results the
        // error message points to: it is not removed on drop.
        self.done = true;
        result.map(|()| self.target.clone())
    }

    /// Replaces a folder of ours: move it aside, move the new one in, remove the old one.
    fn replace_ours(&self) -> Result<(), FolderError> {
        let old = self.staging.with_extension("old");
        fs::rename(&self.target, &old).map_err(|_| FolderError::Raced {
            target: self.target.display().to_string(),
            kept: self.staging.display().to_string(),
        })?;
        if fs::rename(&self.staging, &self.target).is_err() {
            // Put the old results back; the new ones stay where the message says.
            let _ = fs::rename(&old, &self.target);
            return Err(FolderError::Raced {
                target: self.target.display().to_string(),
                kept: self.staging.display().to_string(),
            });
        }
        let _ = fs::remove_dir_all(&old);
        Ok(())
    }
}

impl Drop for Staging {
    fn drop(&mut self) {
        if !self.done {
            live().retain(|p| p != &self.staging);
            let _ = fs::remove_dir_all(&self.staging);
        }
    }
}

/// Writes `text` to `path` through a temporary sibling renamed into place (never half
/// written). The temporary file is created exclusively (`O_EXCL`, so nothing already on disk
/// — a file, a planted symlink — is opened or followed) under a random name in `path`'s
/// folder, and renamed over `path`: a symlink at `path` is replaced, never written through.
pub fn write_atomic(path: &Path, text: &[u8]) -> Result<(), FolderError> {
    use std::io::Write;
    let parent = path
        .parent()
        .filter(|p| !p.as_os_str().is_empty())
        .unwrap_or(Path::new("."));
    let prefix = format!(
        ".{}.",
        path.file_name()
            .map_or(String::from("out"), |n| n.to_string_lossy().into_owned())
    );
    let mut tmp = tempfile::Builder::new()
        .prefix(&prefix)
        .suffix(".tmp")
        .tempfile_in(parent)
        .map_err(io_error("cannot create a temporary file in", parent))?;
    tmp.write_all(text)
        .and_then(|()| tmp.as_file().sync_data())
        .map_err(io_error("cannot write", tmp.path()))?;
    // On failure the temporary file is removed when `persist`'s error is dropped.
    tmp.persist(path).map_err(|e| FolderError::Io {
        what: "cannot write",
        path: path.display().to_string(),
        source: e.error,
    })?;
    Ok(())
}

/// Writes `text` to a new file at `path`, created exclusively (`O_EXCL`): if anything is
/// already there — a file, a link, a dangling link — nothing is written and the error says so.
pub fn write_new(path: &Path, text: &[u8]) -> Result<(), FolderError> {
    use std::io::Write;
    let mut f = fs::OpenOptions::new()
        .write(true)
        .create_new(true)
        .open(path)
        .map_err(io_error("cannot create", path))?;
    f.write_all(text)
        .and_then(|()| f.sync_data())
        .map_err(io_error("cannot write", path))
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn force_replaces_only_a_folder_with_the_marker() {
        let dir = tempfile::tempdir().unwrap();
        let file = dir.path().join("file");
        fs::write(&file, "mine").unwrap();
        let foreign = dir.path().join("foreign");
        fs::create_dir(&foreign).unwrap();
        fs::write(foreign.join("precious.txt"), "data").unwrap();
        for target in [&file, &foreign] {
            assert!(check_target(target, true).is_err(), "{}", target.display());
            let staging = Staging::new(target, "run").unwrap();
            let err = staging.commit(true).unwrap_err().to_string();
            assert!(err.contains("kept in"), "{err}");
        }
        assert_eq!(fs::read_to_string(&file).unwrap(), "mine");
        assert_eq!(
            fs::read_to_string(foreign.join("precious.txt")).unwrap(),
            "data"
        );
        let ours = dir.path().join("ours");
        Staging::new(&ours, "run").unwrap().commit(false).unwrap();
        assert!(check_target(&ours, false).is_err() && check_target(&ours, true).is_ok());
        let s = Staging::new(&ours, "run").unwrap();
        fs::write(s.path().join("new.txt"), "new").unwrap();
        s.commit(true).unwrap();
        assert!(ours.join("new.txt").is_file());
    }

    /// Issue 21, defect 5: the temporary name was `FILE.tmp-PID`, and a symlink planted
    /// there was followed (a file outside the folder was overwritten). Now the name is
    /// random and created exclusively: whatever is planted at the old name stays untouched,
    /// and a symlink at the target itself is replaced, not written through.
    #[test]
    fn an_atomic_write_follows_no_planted_symlink() {
        let dir = tempfile::tempdir().unwrap();
        let outside = dir.path().join("outside.txt");
        fs::write(&outside, "precious").unwrap();
        let folder = dir.path().join("f");
        fs::create_dir(&folder).unwrap();
        let target = folder.join("t.json");
        let planted = folder.join(format!("t.json.tmp-{}", std::process::id()));
        std::os::unix::fs::symlink(&outside, &planted).unwrap();
        write_atomic(&target, b"new").unwrap();
        assert_eq!(fs::read_to_string(&outside).unwrap(), "precious");
        assert_eq!(fs::read_to_string(&target).unwrap(), "new");
        let link = folder.join("l.json");
        std::os::unix::fs::symlink(&outside, &link).unwrap();
        write_atomic(&link, b"other").unwrap();
        assert_eq!(fs::read_to_string(&outside).unwrap(), "precious");
        assert!(
            !fs::symlink_metadata(&link)
                .unwrap()
                .file_type()
                .is_symlink()
        );
        // Nothing of ours is left behind but the two files (and the planted link).
        let left: Vec<_> = fs::read_dir(&folder).unwrap().collect();
        assert_eq!(left.len(), 3, "{left:?}");
    }

    /// Issue 21: `--force` of a run onto a sweep folder deleted its progress.
    #[test]
    fn force_never_replaces_a_sweep_folder() {
        let dir = tempfile::tempdir().unwrap();
        let sweep = dir.path().join("sw");
        fs::create_dir(&sweep).unwrap();
        fs::write(
            sweep.join(MARKER),
            "{\"tool\": \"tdadp\", \"kind\": \"sweep\"}\n",
        )
        .unwrap();
        fs::write(sweep.join("progress-0-of-1.csv"), "run\n0\n").unwrap();
        let e = check_target(&sweep, true).unwrap_err().to_string();
        assert!(e.contains("sweep folder"), "{e}");
        assert!(Staging::new(&sweep, "run").unwrap().commit(true).is_err());
        assert!(sweep.join("progress-0-of-1.csv").is_file());
    }

    #[test]
    fn a_dropped_staging_folder_is_removed_and_a_kept_one_is_not() {
        let dir = tempfile::tempdir().unwrap();
        let target = dir.path().join("t");
        let s = Staging::new(&target, "run").unwrap();
        let path = s.path().to_path_buf();
        drop(s);
        assert!(!path.exists());
        fs::write(&target, "a file").unwrap();
        let s = Staging::new(&target, "run").unwrap();
        let path = s.path().to_path_buf();
        assert!(s.commit(true).is_err());
        assert!(path.is_dir(), "the results the message names must exist");
    }
}
