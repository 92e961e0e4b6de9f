//! `tdadp sweep` and `tdadp merge`: the library's sweeps (`tdadp::experiment::sweep`) on
//! this machine's cores, or as a Slurm job array, with the folder of `tdadp_output::sweep`.
//!
//! Every run of the shard is built and checked before the first one starts; each finished run
//! is appended (and flushed to disk) to `progress-I-of-N.csv` as it completes, and a sweep
//! started again with the same command skips the runs already there.

use crate::progress::Bar;
use crate::{Failure, load};
use anyhow::anyhow;
use std::path::{Path, PathBuf};
use tdadp::experiment::Progress;
use tdadp::experiment::sweep::{Sweep, aggregate};

/// The shard of this process: `--shard I/N`, else SLURM_ARRAY_TASK_ID / SLURM_ARRAY_TASK_COUNT,
/// else 0/1.
pub fn shard_of(arg: Option<&str>) -> Result<(usize, usize), Failure> {
    let parse = |s: &str, what: &str| -> Result<(usize, usize), Failure> {
        let shown = tdadp::config::truncated(s);
        let (i, n) = s
            .split_once('/')
            .ok_or_else(|| Failure::input(anyhow!("{what} `{shown}`: expected I/N, e.g. 0/4")))?;
        let (i, n): (usize, usize) = (
            i.trim()
                .parse()
                .map_err(|_| Failure::input(anyhow!("{what} `{shown}`: I is not a number")))?,
            n.trim()
                .parse()
                .map_err(|_| Failure::input(anyhow!("{what} `{shown}`: N is not a number")))?,
        );
        if n == 0 || i >= n {
            return Err(Failure::input(anyhow!("{what} `{shown}`: need 0 ≤ I < N")));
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

/// The options of `tdadp sweep`.
pub struct SweepArgs<'a> {
    /// The sweep file.
    pub file: &'a Path,
    /// `--out`.
    pub out: Option<PathBuf>,
    /// `--jobs`.
    pub jobs: Option<usize>,
    /// `--shard`.
    pub shard: Option<&'a str>,
    /// `--slurm`.
    pub slurm: bool,
    /// `--runs-per-task`.
    pub runs_per_task: usize,
    /// `--dry-run`.
    pub dry_run: bool,
}

/// `tdadp sweep`.
pub fn sweep(args: SweepArgs<'_>) -> Result<u8, Failure> {
    let jobs = args.jobs.unwrap_or(0);
    tdadp::budget::check_jobs("--jobs", jobs).map_err(Failure::input)?;
    let text = load::read_text(args.file, load::MAX_SCENARIO_BYTES)?;
    let dir = args.file.parent().unwrap_or(Path::new("."));
    let origin = args.file.display().to_string();
    let sweep =
        Sweep::from_toml(&text, &origin, &load::sweep_loader(dir)).map_err(Failure::input)?;
    let shard = shard_of(args.shard)?;
    let range = sweep.shard_range(shard);
    // Every run of the shard is valid before anything is written or run.
    sweep.validate(range.clone()).map_err(Failure::input)?;
    if args.dry_run {
        say!(
            "{} runs; shard {}/{} has {}:",
            sweep.total(),
            shard.0,
            shard.1,
            range.len()
        );
        for i in range {
            say!("{i}: {}", sweep.describe(i));
        }
        return Ok(0);
    }
    let stem = args
        .file
        .file_stem()
        .and_then(|s| s.to_str())
        .unwrap_or("sweep")
        .to_string();
    let out_dir = args
        .out
        .unwrap_or_else(|| PathBuf::from("runs").join(format!("sweep-{stem}")));
    tdadp_output::sweep::prepare_folder(&out_dir, &sweep).map_err(Failure::input)?;
    if args.slurm {
        return write_sbatch(args.file, &out_dir, sweep.total(), args.runs_per_task).map(|()| 0);
    }
    // Held until the shard's files are written (to the end of this function).
    let _lock =
        tdadp_output::sweep::FolderLock::acquire(&out_dir, shard).map_err(Failure::input)?;
    let (progress, done) =
        tdadp_output::sweep::ProgressFile::open(&out_dir, shard, &sweep).map_err(Failure::input)?;
    let todo: Vec<usize> = range.clone().filter(|i| !done.contains_key(i)).collect();
    tell!(
        "sweep {stem}: {} runs, shard {}/{} has {} ({} done, {} to run)",
        sweep.total(),
        shard.0,
        shard.1,
        range.len(),
        range.len() - todo.len(),
        todo.len()
    );
    let bar = Bar::new(format!("sweep {stem}"), "runs");
    bar.start(todo.len() as u64);
    sweep
        .execute(&todo, jobs, &|row, traj| {
            if let Some(t) = traj {
                tdadp_output::sweep::write_run_trajectory(&out_dir, row.run, &t)
                    .map_err(|e| e.to_string())?;
            }
            progress.append(&row).map_err(|e| e.to_string())?;
            bar.advance(1);
            Ok(())
        })
        .map_err(|e| Failure::other(anyhow!(e)))?;
    bar.finish();
    let text = std::fs::read_to_string(progress.path()).map_err(Failure::other)?;
    let (rows, _) = sweep
        .parse_rows(&text)
        .map_err(|e| Failure::other(anyhow!(e)))?;
    let header = sweep.header();
    let tag = format!("{}-of-{}", shard.0, shard.1);
    let shard_file = out_dir.join(format!("shard-{tag}.csv"));
    tdadp_output::sweep::write_rows(&shard_file, &header, rows.values()).map_err(Failure::other)?;
    if shard.1 == 1 {
        let results = out_dir.join("results.csv");
        tdadp_output::sweep::write_rows(&results, &header, rows.values())
            .map_err(Failure::other)?;
        say_text!("{}", aggregate(&header, rows.values()));
        say!("wrote {}", results.display());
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

/// `path` as one word of a POSIX shell, in single quotes (a `'` inside as `'\''`): nothing in
/// it is expanded or run. A path that is not UTF-8 or holds a control character (a newline
/// would end the comment or directive it is written in) is refused.
pub fn shell_quoted(path: &Path) -> Result<String, Failure> {
    let text = path
        .to_str()
        .filter(|t| !t.chars().any(char::is_control))
        .ok_or_else(|| {
            Failure::input(anyhow!(
                "{}: a path for a generated script must be UTF-8 text without control characters",
                tdadp::config::truncated(&path.display().to_string())
            ))
        })?;
    Ok(format!("'{}'", text.replace('\'', "'\\''")))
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
    let abs = |p: &Path| std::fs::canonicalize(p).unwrap_or_else(|_| p.to_path_buf());
    let out = abs(out_dir);
    let script = format!(
        "#!/bin/bash\n# tdadp sweep as a Slurm job array: {total} runs in {tasks} tasks of up to {per} runs each.\n# Submit: sbatch {script_path}   Then join: tdadp merge {out_q}\n#SBATCH --job-name=tdadp-sweep\n#SBATCH --array=0-{last}\n#SBATCH --ntasks=1\n#SBATCH --cpus-per-task=1\n#SBATCH --output={log}\nset -euo pipefail\ncd {cwd}\n# Each task runs shard $SLURM_ARRAY_TASK_ID of $SLURM_ARRAY_TASK_COUNT (read by tdadp itself).\nexec {exe} sweep {file} --out {out_q} --jobs 1\n",
        script_path = shell_quoted(&out.join("sweep.sbatch"))?,
        last = tasks - 1,
        out_q = shell_quoted(&out)?,
        log = shell_quoted(&out.join("slurm-%A_%a.out"))?,
        cwd = shell_quoted(&std::env::current_dir().map_err(Failure::other)?)?,
        exe = shell_quoted(&exe)?,
        file = shell_quoted(&abs(file))?,
    );
    let path = out_dir.join("sweep.sbatch");
    tdadp_output::folder::write_atomic(&path, script.as_bytes()).map_err(Failure::other)?;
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
    let (header, rows) = tdadp_output::sweep::merge(dirs).map_err(Failure::input)?;
    say_text!("{}", aggregate(&header, rows.values()));
    say!(
        "merged {} runs into {}",
        rows.len(),
        dirs[0].join("results.csv").display()
    );
    Ok(0)
}

#[cfg(test)]
mod tests {
    use super::*;

    /// Issue 21: `--out 'o$(touch INJECTED)'` ran the command when the generated script
    /// ran. A quoted path is one word that the shell gives back unchanged, whatever it holds.
    #[test]
    fn a_quoted_path_is_one_shell_word_that_runs_nothing() {
        let dir = tempfile::tempdir().unwrap();
        for raw in [
            "o$(touch INJECTED)",
            "it's `touch INJECTED` ; x",
            "a b\\c\"d",
        ] {
            let quoted = shell_quoted(Path::new(raw)).unwrap();
            let out = std::process::Command::new("bash")
                .current_dir(dir.path())
                .arg("-c")
                .arg(format!("printf '%s' {quoted}"))
                .output()
                .unwrap();
            assert_eq!(String::from_utf8_lossy(&out.stdout), raw);
            assert!(
                !dir.path().join("INJECTED").exists(),
                "{quoted} ran a command"
            );
        }
        assert!(shell_quoted(Path::new("a\nb")).is_err());
    }
}
