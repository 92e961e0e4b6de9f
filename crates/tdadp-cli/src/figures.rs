//! The seed paper's figures from a run's trajectory: Fig. 2 (`states.png`), Fig. 3
//! (`path.png`), Fig. 4 (`torques.png`) and Fig. 5 (`weights.png`, when the controller has
//! weights).

use crate::Failure;
use anyhow::{Context, Result, anyhow};
use std::path::Path;
use tdadp::sim::Trajectory;
use tdadp_plot::{Figure, Format, Panel, Series};

/// A readable label and unit for a state or signal name.
fn label(name: &str) -> (String, &'static str) {
    match name {
        "v" => ("v".into(), "m/s"),
        "omega" => ("ω".into(), "rad/s"),
        other => (other.to_string(), "-"),
    }
}

fn points(traj: &Trajectory, x: &str, y: &str) -> Option<Vec<(f64, f64)>> {
    let (xs, ys) = (traj.column(x)?, traj.column(y)?);
    Some(xs.into_iter().zip(ys).collect())
}

fn state_names(traj: &Trajectory) -> Vec<String> {
    traj.columns
        .iter()
        .filter(|c| c.starts_with("e_"))
        .map(|c| c.trim_start_matches("e_").to_string())
        .collect()
}

/// Builds the figures that the trajectory has data for, as (file stem, figure).
pub fn figures(traj: &Trajectory, name: &str) -> Vec<(&'static str, Figure)> {
    let mut out = Vec::new();
    let states = state_names(traj);
    let panels: Vec<Panel> = states
        .iter()
        .filter_map(|s| {
            let (pretty, unit) = label(s);
            Some(Panel::new(
                "",
                "time (s)",
                format!("{pretty} ({unit})"),
                vec![
                    Series::solid(
                        format!("desired {pretty}_d"),
                        points(traj, "t_s", &format!("{s}_d"))?,
                        0,
                    ),
                    Series::dashed(format!("actual {pretty}"), points(traj, "t_s", s)?, 1),
                ],
            ))
        })
        .collect();
    out.push((
        "states",
        Figure::new(
            format!("{name}: desired (solid) and actual (dashed) states"),
            panels,
        ),
    ));
    if let (Some(desired), Some(actual)) =
        (points(traj, "x_d_m", "y_d_m"), points(traj, "x_m", "y_m"))
    {
        let mut panel = Panel::new(
            "",
            "x (m)",
            "y (m)",
            vec![
                Series::solid("desired path", desired, 0),
                Series::dashed("actual path", actual, 1),
            ],
        );
        panel.equal_aspect = true;
        let mut fig = Figure::new(format!("{name}: desired and actual position"), vec![panel]);
        fig.size = (900, 800);
        out.push(("path", fig));
    }
    let inputs: Vec<String> = traj
        .columns
        .iter()
        .filter_map(|c| c.strip_suffix("_cmd").map(str::to_string))
        .collect();
    let panels: Vec<Panel> = inputs
        .iter()
        .filter_map(|u| {
            let pretty = u.replace("tau", "τ");
            Some(Panel::new(
                "",
                "time (s)",
                format!("{pretty} (N·m)"),
                vec![
                    Series::solid(
                        format!("{pretty} commanded"),
                        points(traj, "t_s", &format!("{u}_cmd"))?,
                        2,
                    ),
                    Series::dashed(
                        format!("{pretty} applied (delayed, saturated)"),
                        points(traj, "t_s", &format!("{u}_applied"))?,
                        3,
                    ),
                ],
            ))
        })
        .collect();
    out.push((
        "torques",
        Figure::new(format!("{name}: control inputs"), panels),
    ));
    // Fig. 5: one panel of weight norms per network (their scales differ by decades), then the
    // learning diagnostics. (column prefix, axis label, log10 scale)
    let mut groups: Vec<(String, String, bool)> = Vec::new();
    for c in traj.columns.iter().filter(|c| c.starts_with("norm_")) {
        let network = c
            .trim_start_matches("norm_")
            .trim_end_matches(|ch: char| ch.is_ascii_digit() || ch == '_');
        let prefix = format!("norm_{network}");
        if !groups.iter().any(|g| g.0 == prefix) {
            groups.push((prefix, format!("‖W‖ {network} (-)"), false));
        }
    }
    groups.push((
        "residual_".into(),
        "log10 Bellman residual RMS".into(),
        true,
    ));
    groups.push((
        "excitation_".into(),
        "log10 excitation λmin/‖ΔΦΔΦᵀ+I‖".into(),
        true,
    ));
    groups.push(("ident_".into(), "log10 identifier error".into(), true));
    let panels: Vec<Panel> = groups
        .iter()
        .filter_map(|(prefix, ylabel, log)| {
            let series: Vec<Series> = traj
                .columns
                .iter()
                .filter(|c| c.starts_with(prefix.as_str()))
                .enumerate()
                .filter_map(|(i, c)| {
                    let mut pts = points(traj, "t_s", c)?;
                    if *log {
                        // Zero means "not computed yet" (or exactly zero): leave it out of a
                        // log axis, and the series out if nothing is left.
                        pts.retain(|p| p.1 > 0.0);
                        for p in &mut pts {
                            p.1 = p.1.log10();
                        }
                    }
                    if pts.is_empty() {
                        return None;
                    }
                    let label = c
                        .trim_start_matches(prefix.as_str())
                        .trim_start_matches('_')
                        .replace('_', " ");
                    let label = if prefix.starts_with("norm_") {
                        format!("channel {label}")
                    } else {
                        label
                    };
                    Some(Series::solid(
                        if label.is_empty() { c.clone() } else { label },
                        pts,
                        i,
                    ))
                })
                .collect();
            (!series.is_empty()).then(|| Panel::new("", "time (s)", ylabel.clone(), series))
        })
        .collect();
    if panels.iter().any(|p| p.y_label.starts_with('‖')) {
        out.push((
            "weights",
            Figure::new(
                format!("{name}: learning (weight norms and diagnostics)"),
                panels,
            ),
        ));
    }
    out
}

/// Draws every figure into `dir` as PNG (and SVG if asked).
pub fn draw_all(traj: &Trajectory, dir: &Path, name: &str, svg: bool) -> Result<()> {
    for (stem, fig) in figures(traj, name) {
        fig.draw(&dir.join(format!("{stem}.png")), Format::Png)?;
        if svg {
            fig.draw(&dir.join(format!("{stem}.svg")), Format::Svg)?;
        }
    }
    Ok(())
}

/// Reads a `trajectory.csv` back.
pub fn read_trajectory(path: &Path) -> Result<Trajectory> {
    let mut reader =
        csv::Reader::from_path(path).with_context(|| format!("cannot read {}", path.display()))?;
    let columns: Vec<String> = reader.headers()?.iter().map(str::to_string).collect();
    let mut traj = Trajectory::with_capacity(columns, 0);
    let mut row = Vec::new();
    for (i, record) in reader.records().enumerate() {
        let record = record.with_context(|| format!("{}: row {}", path.display(), i + 2))?;
        row.clear();
        for field in record.iter() {
            row.push(field.parse::<f64>().with_context(|| {
                format!(
                    "{}: row {}: `{field}` is not a number",
                    path.display(),
                    i + 2
                )
            })?);
        }
        if row.len() != traj.columns.len() {
            return Err(anyhow!(
                "{}: row {} has {} fields, the header {}",
                path.display(),
                i + 2,
                row.len(),
                traj.columns.len()
            ));
        }
        traj.push_row(&row);
    }
    Ok(traj)
}

/// `tdadp plot DIR`: redraws the figures of a finished run.
pub fn replot(dir: &Path, svg: bool) -> Result<(), Failure> {
    let csv = dir.join("trajectory.csv");
    if !csv.is_file() {
        return Err(Failure::input(anyhow!(
            "{}: no trajectory.csv (is this a tdadp run folder?)",
            dir.display()
        )));
    }
    let traj = read_trajectory(&csv).map_err(Failure::input)?;
    let name = std::fs::read_to_string(dir.join("summary.json"))
        .ok()
        .and_then(|t| serde_json::from_str::<serde_json::Value>(&t).ok())
        .and_then(|v| v["scenario"].as_str().map(str::to_string))
        .unwrap_or_else(|| dir.display().to_string());
    draw_all(&traj, dir, &name, svg).map_err(Failure::other)?;
    say!("redrew the figures in {}", dir.display());
    Ok(())
}
