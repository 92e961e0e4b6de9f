//! `tdadp plot DIR`: redraws the figures of a finished run from its files, or draws a sweep's
//! metrics against its swept keys.

use crate::{Failure, load};
use anyhow::anyhow;
use std::path::Path;

/// `tdadp plot DIR`.
pub fn plot(dir: &Path, svg: bool) -> Result<u8, Failure> {
    if dir.join("manifest.json").is_file() {
        return plot_sweep(dir, svg);
    }
    let csv = dir.join("trajectory.csv");
    if !csv.is_file() {
        return Err(Failure::input(anyhow!(
            "{}: no trajectory.csv or sweep manifest.json (is this a tdadp run or sweep folder?)",
            dir.display()
        )));
    }
    let traj = tdadp_output::trajectory::read_trajectory(&csv).map_err(Failure::input)?;
    let name = std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v["scenario"].as_str().map(str::to_string))
        .unwrap_or_else(|| dir.display().to_string());
    tdadp_output::figures::draw_run(&traj, dir, &name, svg).map_err(Failure::other)?;
    say!("redrew the figures in {}", dir.display());
    Ok(0)
}

fn plot_sweep(dir: &Path, svg: bool) -> Result<u8, Failure> {
    let results = dir.join("results.csv");
    let text = load::read_text(&results, 1 << 30).map_err(|f| {
        Failure::input(anyhow!(
            "{}: no results.csv yet (run the sweep to the end, or `tdadp merge` its shards): {}",
            dir.display(),
            f.error
        ))
    })?;
    let figures = tdadp_output::figures::sweep_figures(&text);
    if figures.is_empty() {
        return Err(Failure::input(anyhow!(
            "{}: the sweep has no numeric swept key to plot against",
            dir.display()
        )));
    }
    for (stem, fig) in &figures {
        fig.draw(&dir.join(format!("{stem}.png")), tdadp_output::Format::Png)
            .map_err(Failure::other)?;
        if svg {
            fig.draw(&dir.join(format!("{stem}.svg")), tdadp_output::Format::Svg)
                .map_err(Failure::other)?;
        }
    }
    say!("drew {} figure(s) in {}", figures.len(), dir.display());
    Ok(0)
}
