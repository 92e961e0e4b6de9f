//! Files and figures of tdadp's runs, comparisons and sweeps: what the `tdadp` command and the
//! Python package write, reachable from Rust without either.
//!
//! - [`folder`]: output folders written atomically, never replacing what tdadp did not write;
//! - [`run`]: a run's folder (`scenario.toml`, `trajectory.csv`, `summary.json`,
//!   `weights.json`, figures);
//! - [`trajectory`]: `trajectory.csv` written and read back;
//! - [`figures`]: the seed paper's Figs. 2–5 from a trajectory;
//! - [`compare`]: a comparison's folder (`compare.md`, `compare.json`, `compare.csv`,
//!   overlays);
//! - [`sweep`]: a sweep's folder (progress files appended and resumed, shards, merge);
//! - [`tunings`]: stored tunings of the baselines, reused by later comparisons;
//! - [`results`]: docs/results.md, every comparison of the built-in scenarios;
//! - [`soil`]: a wheel–soil curve of the field plant's terramechanics (`tdadp soil curve`).
//!
//! Every JSON and CSV file carries [`SCHEMA_VERSION`] (the CSV files in `manifest.json`).
//!
//! ```no_run
//! let checked = tdadp::scenario::presets::find("paper").unwrap().checked_with(&[]).unwrap();
//! let mut sim = checked.build(true).unwrap();
//! sim.run();
//! let result = sim.finish();
//! tdadp_output::run::write_run("runs/paper".as_ref(), &checked, &result, false, false).unwrap();
//! ```

#![deny(missing_docs)]

pub mod compare;
pub mod figures;
pub mod folder;
pub mod results;
pub mod run;
pub mod soil;
pub mod sweep;
pub mod trajectory;
pub mod tunings;

pub use tdadp_plot::{Figure, Format};

/// Version of the layout of every file written here (`summary.json`, `weights.json`,
/// `compare.json`, `results.csv` through its `manifest.json`), the same as the scenario
/// format's.
pub const SCHEMA_VERSION: u32 = tdadp::scenario::SCHEMA_VERSION;

/// Writing results failed.
#[derive(Debug, thiserror::Error)]
pub enum OutputError {
    /// An output folder problem.
    #[error(transparent)]
    Folder(#[from] folder::FolderError),
    /// A trajectory file problem.
    #[error(transparent)]
    Trajectory(trajectory::TrajectoryError),
    /// A figure could not be drawn.
    #[error(transparent)]
    Plot(#[from] tdadp_plot::PlotError),
    /// A file is not what it should be (a sweep's progress, a manifest).
    #[error("{0}")]
    Invalid(String),
}

/// The tool's identity for the files it writes.
pub fn tool() -> serde_json::Value {
    serde_json::json!({
        "name": "tdadp",
        "version": env!("CARGO_PKG_VERSION"),
        "commit": env!("TDADP_COMMIT"),
    })
}
