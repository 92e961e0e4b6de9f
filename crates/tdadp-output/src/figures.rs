//! The seed paper's figures from a run's trajectory: Fig. 2 (`states`), Fig. 3 (`path`, for a
//! plant with a planar pose), Fig. 4 (`torques`, the inputs) and Fig. 5 (`weights`, when the
//! controller reports weight norms), for any number of channels.

use std::path::Path;
use tdadp::control::diagnostics::{DiagnosticKind, channel_of, kind_of};
use tdadp::sim::Trajectory;
use tdadp_plot::{Figure, Format, Panel, PlotError, Series};

/// A readable label and unit for a state name.
pub fn label(name: &str) -> (String, &'static str) {
    match name {
        "v" => ("v".into(), "m/s"),
        "omega" => ("ω".into(), "rad/s"),
        other => (other.to_string(), "-"),
    }
}

/// (x, y) points of two columns.
pub fn points(traj: &Trajectory, x: &str, y: &str) -> Option<Vec<(f64, f64)>> {
    let (xs, ys) = (traj.column(x)?, traj.column(y)?);
    Some(xs.into_iter().zip(ys).collect())
}

/// The state names of a trajectory (from its `e_*` columns).
pub fn state_names(traj: &Trajectory) -> Vec<String> {
    traj.columns
        .iter()
        .filter_map(|c| c.strip_prefix("e_").map(str::to_string))
        .collect()
}

/// Fig. 2: desired and actual states.
fn states_figure(traj: &Trajectory, name: &str) -> Figure {
    let panels: Vec<Panel> = state_names(traj)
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
    Figure::new(
        format!("{name}: desired (solid) and actual (dashed) states"),
        panels,
    )
}

/// Fig. 3: the desired and actual planar path, if the trajectory has a pose. The controllers
/// track the velocities (v, ω), not the position: the panel's title says so, since the small
/// velocity errors (the start-up's most) integrate into a position error nobody corrects. The figure's
/// height follows the path's aspect ratio, so a long, flat path does not leave most of the
/// picture empty.
fn path_figure(traj: &Trajectory, name: &str) -> Option<Figure> {
    let desired = points(traj, "x_d_m", "y_d_m")?;
    let actual = points(traj, "x_m", "y_m")?;
    let span = |f: fn(&(f64, f64)) -> f64| {
        let (lo, hi) = desired
            .iter()
            .chain(&actual)
            .map(f)
            .filter(|v| v.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), v| {
                (lo.min(v), hi.max(v))
            });
        (hi - lo).max(0.0)
    };
    let (x_span, y_span) = (span(|p| p.0), span(|p| p.1));
    let mut panel = Panel::new(
        "v and ω are tracked, not the position: position errors add up and are never corrected",
        "x (m)",
        "y (m)",
        vec![
            Series::solid("desired path", desired, 0),
            Series::dashed("actual path", actual, 1),
        ],
    );
    panel.equal_aspect = true;
    let mut fig = Figure::new(format!("{name}: desired and actual position"), vec![panel]);
    fig.size = (1000, path_height(x_span, y_span));
    Some(fig)
}

/// The height in pixels of Fig. 3 for a path of these spans at 1000 px width: the axes'
/// height at the path's aspect ratio (the axes are ≈ 900 px wide; 10 % margin), plus the
/// caption, the panel's title and the axis labels (≈ 190 px), within 400 ..= 1000 px.
fn path_height(x_span: f64, y_span: f64) -> u32 {
    let aspect = if x_span > 0.0 && y_span.is_finite() {
        y_span / x_span
    } else {
        1.0
    };
    (190.0 + 900.0 * 1.1 * aspect).clamp(400.0, 1000.0) as u32
}

/// The y range of a panel that leaves the start-up out: the range of every line over the
/// last 95 % of the run, padded by 5 %, when the first 5 % reaches more than twice as far
/// from it as its own span (a start-up spike that would flatten the rest); `None` otherwise.
/// Returns the range and the extreme value it cuts off.
fn clip_startup(series: &[&[(f64, f64)]]) -> Option<((f64, f64), f64)> {
    let t_end = series
        .iter()
        .flat_map(|s| s.iter().map(|p| p.0))
        .filter(|t| t.is_finite())
        .fold(f64::NEG_INFINITY, f64::max);
    let t_start = series
        .iter()
        .flat_map(|s| s.iter().map(|p| p.0))
        .filter(|t| t.is_finite())
        .fold(f64::INFINITY, f64::min);
    if t_end.partial_cmp(&t_start) != Some(std::cmp::Ordering::Greater) {
        return None;
    }
    let cut = t_start + 0.05 * (t_end - t_start);
    let range = |keep: &dyn Fn(f64) -> bool| {
        series
            .iter()
            .flat_map(|s| s.iter())
            .filter(|p| keep(p.0) && p.1.is_finite())
            .fold((f64::INFINITY, f64::NEG_INFINITY), |(lo, hi), p| {
                (lo.min(p.1), hi.max(p.1))
            })
    };
    let (lo, hi) = range(&|t| t >= cut);
    let (all_lo, all_hi) = range(&|_| true);
    if lo.partial_cmp(&hi) != Some(std::cmp::Ordering::Less) {
        return None;
    }
    let span = hi - lo;
    let beyond = (lo - all_lo).max(all_hi - hi);
    if beyond <= 2.0 * span {
        return None;
    }
    let peak = if all_hi - hi >= lo - all_lo {
        all_hi
    } else {
        all_lo
    };
    Some(((lo - 0.05 * span, hi + 0.05 * span), peak))
}

/// Fig. 4: commanded and applied inputs.
fn inputs_figure(traj: &Trajectory, name: &str) -> Figure {
    let inputs: Vec<String> = traj
        .columns
        .iter()
        .filter_map(|c| c.strip_suffix("_cmd").map(str::to_string))
        .collect();
    // The WMR's inputs are wheel torques; other plants' inputs carry their own units.
    let unit = if traj.column_index("omega").is_some() {
        "N·m"
    } else {
        "-"
    };
    let panels: Vec<Panel> = inputs
        .iter()
        .filter_map(|u| {
            let pretty = u.replace("tau", "τ");
            let commanded = points(traj, "t_s", &format!("{u}_cmd"))?;
            let applied = points(traj, "t_s", &format!("{u}_applied"))?;
            let clip = clip_startup(&[&commanded, &applied]);
            let title = clip.map_or_else(String::new, |(_, peak)| {
                format!("the start-up (peak {peak:.1} {unit}) is off the scale, which fits the last 95 % of the run")
            });
            let mut panel = Panel::new(
                title,
                "time (s)",
                format!("{pretty} ({unit})"),
                vec![
                    Series::solid(format!("{pretty} commanded"), commanded, 2),
                    Series::dashed(format!("{pretty} applied (delayed, saturated)"), applied, 3),
                ],
            );
            panel.y_limits = clip.map(|(range, _)| range);
            Some(panel)
        })
        .collect();
    Figure::new(format!("{name}: control inputs"), panels)
}

/// Which panel of Fig. 5 a diagnostic goes to: (panel key, axis label, log scale).
fn panel_of(kind: DiagnosticKind<'_>) -> Option<(String, String, bool)> {
    match kind {
        DiagnosticKind::WeightNorm { network } => Some((
            format!("norm_{network}"),
            format!("‖W‖ {network} (-)"),
            false,
        )),
        DiagnosticKind::BellmanResidual | DiagnosticKind::BellmanResidualInitial => {
            Some(("residual".into(), "log10 Bellman residual RMS".into(), true))
        }
        DiagnosticKind::Excitation => Some((
            "excitation".into(),
            "log10 excitation λmin/‖ΔΦΔΦᵀ+I‖".into(),
            true,
        )),
        DiagnosticKind::IdentifierError => {
            Some(("identifier".into(), "log10 identifier error".into(), true))
        }
        DiagnosticKind::Other => None,
    }
}

/// Fig. 5: one panel of weight norms per network (their scales differ by decades), then the
/// learning diagnostics on log axes; None if the controller reports no weight norms.
fn learning_figure(traj: &Trajectory, name: &str) -> Option<Figure> {
    let mut panels: Vec<(String, Panel, bool)> = Vec::new();
    for column in &traj.columns {
        let kind = kind_of(column);
        let Some((key, y_label, log)) = panel_of(kind) else {
            continue;
        };
        let Some(mut pts) = points(traj, "t_s", column) else {
            continue;
        };
        if log {
            // Zero means "not computed yet" (or exactly zero): leave it out of a log axis.
            pts.retain(|p| p.1 > 0.0);
            for p in &mut pts {
                p.1 = p.1.log10();
            }
        }
        if pts.is_empty() {
            continue;
        }
        let channel = channel_of(column).map_or(String::new(), |c| format!("channel {c}"));
        let label = match kind {
            DiagnosticKind::BellmanResidualInitial => format!("{channel} (initial critic)"),
            _ if channel.is_empty() => column.clone(),
            _ => channel,
        };
        let at = match panels.iter().position(|(k, _, _)| *k == key) {
            Some(i) => i,
            None => {
                panels.push((key, Panel::new("", "time (s)", y_label, Vec::new()), log));
                panels.len() - 1
            }
        };
        let panel = &mut panels[at].1;
        let color = panel.series.len();
        panel
            .series
            .push(if kind == DiagnosticKind::BellmanResidualInitial {
                Series::dashed(label, pts, color)
            } else {
                Series::solid(label, pts, color)
            });
    }
    if !panels.iter().any(|(k, _, _)| k.starts_with("norm_")) {
        return None;
    }
    Some(Figure::new(
        format!("{name}: learning (weight norms and diagnostics)"),
        panels.into_iter().map(|(_, p, _)| p).collect(),
    ))
}

/// The figures the trajectory has data for, as (file stem, figure).
pub fn run_figures(traj: &Trajectory, name: &str) -> Vec<(&'static str, Figure)> {
    let mut out = vec![("states", states_figure(traj, name))];
    if let Some(f) = path_figure(traj, name) {
        out.push(("path", f));
    }
    out.push(("torques", inputs_figure(traj, name)));
    if let Some(f) = learning_figure(traj, name) {
        out.push(("weights", f));
    }
    out
}

/// Draws `figures` into `dir` as PNG (and SVG if asked).
pub fn draw(figures: &[(&str, Figure)], dir: &Path, svg: bool) -> Result<(), PlotError> {
    for (stem, fig) in figures {
        fig.draw(&dir.join(format!("{stem}.png")), Format::Png)?;
        if svg {
            fig.draw(&dir.join(format!("{stem}.svg")), Format::Svg)?;
        }
    }
    Ok(())
}

/// Draws every figure of a run's trajectory into `dir`.
pub fn draw_run(traj: &Trajectory, dir: &Path, name: &str, svg: bool) -> Result<(), PlotError> {
    draw(&run_figures(traj, name), dir, svg)
}

/// A sweep's figures from its `results.csv`: for every swept key whose values are numbers, the
/// tail RMS of each channel (log10, mean over the runs at each value) against the key, one line
/// per controller. File stems `sweep_KEY`.
pub fn sweep_figures(results_csv: &str) -> Vec<(String, Figure)> {
    use std::collections::BTreeMap;
    use tdadp::experiment::sweep::split_csv;
    let mut lines = results_csv.lines();
    let Some(header) = lines.next().and_then(split_csv) else {
        return Vec::new();
    };
    let rows: Vec<Vec<String>> = lines
        .filter_map(split_csv)
        .filter(|r| r.len() == header.len())
        .collect();
    let col = |name: &str| header.iter().position(|c| c == name);
    let (Some(controller), Some(termination)) = (col("controller"), col("termination")) else {
        return Vec::new();
    };
    let metrics: Vec<usize> = header
        .iter()
        .enumerate()
        .filter(|(_, c)| c.starts_with("tail_rms_"))
        .map(|(i, _)| i)
        .collect();
    let mut figures = Vec::new();
    for key in controller + 1..termination {
        let numeric = rows.iter().all(|r| r[key].parse::<f64>().is_ok());
        if !numeric || rows.is_empty() {
            continue;
        }
        let panels: Vec<Panel> = metrics
            .iter()
            .map(|&m| {
                // controller → x (as bits, ordered) → (sum, count) of the metric.
                let mut by: BTreeMap<&str, BTreeMap<i64, (f64, f64, usize)>> = BTreeMap::new();
                for r in rows.iter().filter(|r| r[termination] == "completed") {
                    let (Ok(x), Ok(y)) = (r[key].parse::<f64>(), r[m].parse::<f64>()) else {
                        continue;
                    };
                    if y > 0.0 && y.is_finite() && x.is_finite() {
                        let e = by
                            .entry(r[controller].as_str())
                            .or_default()
                            .entry((x * 1e9).round() as i64)
                            .or_insert((x, 0.0, 0));
                        e.1 += y;
                        e.2 += 1;
                    }
                }
                let series = by
                    .into_iter()
                    .enumerate()
                    .map(|(i, (name, points))| {
                        let pts = points
                            .values()
                            .map(|(x, sum, n)| (*x, (sum / *n as f64).log10()))
                            .collect();
                        Series::solid(name.to_string(), pts, i)
                    })
                    .collect();
                let channel = header[m].trim_start_matches("tail_rms_");
                let (pretty, unit) = label(channel);
                Panel::new(
                    "",
                    header[key].clone(),
                    format!("log10 tail RMS e_{pretty} ({unit})"),
                    series,
                )
            })
            .collect();
        figures.push((
            format!("sweep_{}", header[key].replace(['/', '\\'], "_")),
            Figure::new(
                format!(
                    "tail RMS against {} (mean over the runs at each value)",
                    header[key]
                ),
                panels,
            ),
        ));
    }
    figures
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn a_start_up_spike_is_clipped_and_named() {
        // 1000 samples over 10 s: a 40 N·m spike in the first 0.1 s, then ±1 around 1.
        let line: Vec<(f64, f64)> = (0..1000)
            .map(|k| {
                let t = k as f64 * 0.01;
                (t, if t < 0.1 { 40.0 } else { 1.0 + (t).sin() })
            })
            .collect();
        let ((lo, hi), peak) = clip_startup(&[&line]).expect("the spike is clipped");
        assert_eq!(peak.to_bits(), 40.0_f64.to_bits());
        // The rest spans [0, 2] (sin reaches ±1 within 10 s); 5 % padding of the span 2.
        assert!(
            (lo - (-0.1)).abs() < 1e-3 && (hi - 2.1).abs() < 1e-3,
            "{lo} {hi}"
        );
        // Without a spike the data's own range is kept.
        let calm: Vec<(f64, f64)> = line.iter().map(|&(t, _)| (t, t.sin())).collect();
        assert!(clip_startup(&[&calm]).is_none());
    }

    #[test]
    fn the_path_figure_is_as_tall_as_the_path_needs() {
        // The paper's path: ≈ 16 m by 3 m → 190 + 990 · 3/16 ≈ 376 → the 400 px floor.
        assert_eq!(path_height(16.0, 3.0), 400);
        // A square path: the 1000 px cap; half as tall: 190 + 495.
        assert_eq!(path_height(4.0, 4.0), 1000);
        assert_eq!(path_height(4.0, 2.0), 685);
        // Degenerate spans fall back to a square.
        assert_eq!(path_height(0.0, 0.0), 1000);
    }
}
