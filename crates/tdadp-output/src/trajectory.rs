//! `trajectory.csv`: one row per recorded step, the shortest decimal form of every number (it
//! parses back to the same bits).

use std::fs;
use std::io::{BufWriter, Write};
use std::path::Path;
use tdadp::sim::Trajectory;

/// A trajectory file could not be read or written.
#[derive(Debug, thiserror::Error)]
pub enum TrajectoryError {
    /// A file operation failed.
    #[error("{path}: {source}")]
    Io {
        /// The file.
        path: String,
        /// The error.
        source: std::io::Error,
    },
    /// The file is not a trajectory.
    #[error("{path}: {message}")]
    Format {
        /// The file.
        path: String,
        /// What is wrong (row and field).
        message: String,
    },
}

/// Writes a trajectory as CSV.
pub fn write_trajectory(path: &Path, traj: &Trajectory) -> Result<(), TrajectoryError> {
    let io = |source| TrajectoryError::Io {
        path: path.display().to_string(),
        source,
    };
    let file = fs::File::create(path).map_err(io)?;
    let mut w = BufWriter::new(file);
    writeln!(w, "{}", traj.columns.join(",")).map_err(io)?;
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
        writeln!(w, "{line}").map_err(io)?;
    }
    w.flush().map_err(io)?;
    Ok(())
}

/// The largest trajectory file read back (a run of 1e7 rows of 40 columns is about 4 GB).
pub const MAX_FILE_BYTES: u64 = 4 << 30;

/// Reads a `trajectory.csv` back.
pub fn read_trajectory(path: &Path) -> Result<Trajectory, TrajectoryError> {
    let format = |message: String| TrajectoryError::Format {
        path: path.display().to_string(),
        message,
    };
    let meta = fs::metadata(path).map_err(|source| TrajectoryError::Io {
        path: path.display().to_string(),
        source,
    })?;
    if !meta.is_file() || meta.len() > MAX_FILE_BYTES {
        return Err(format(format!(
            "not a regular file of at most {MAX_FILE_BYTES} bytes"
        )));
    }
    let mut reader = csv::Reader::from_path(path).map_err(|e| format(e.to_string()))?;
    let columns: Vec<String> = reader
        .headers()
        .map_err(|e| format(e.to_string()))?
        .iter()
        .map(str::to_string)
        .collect();
    let mut traj = Trajectory::with_capacity(columns, 0);
    let mut row = Vec::new();
    for (i, record) in reader.records().enumerate() {
        let record = record.map_err(|e| format(format!("row {}: {e}", i + 2)))?;
        row.clear();
        for field in record.iter() {
            row.push(field.parse::<f64>().map_err(|_| {
                format(format!(
                    "row {}: `{}` is not a number",
                    i + 2,
                    tdadp::config::truncated(field)
                ))
            })?);
        }
        if row.len() != traj.columns.len() {
            return Err(format(format!(
                "row {} has {} fields, the header {}",
                i + 2,
                row.len(),
                traj.columns.len()
            )));
        }
        traj.push_row(&row);
    }
    Ok(traj)
}
