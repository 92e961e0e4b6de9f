//! Shared by the CLI tests: running the built `tdadp` binary.

use std::path::Path;
use std::process::{Command, Output};

/// Runs `tdadp ARGS` in `cwd` and waits for it.
pub fn tdadp(args: &[&str], cwd: &Path) -> Output {
    Command::new(env!("CARGO_BIN_EXE_tdadp"))
        .args(args)
        .current_dir(cwd)
        .output()
        .expect("the binary runs")
}
