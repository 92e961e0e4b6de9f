//! `tdadp soil curve`: a wheel–soil curve (sinkage, DP/W, T/(W r_s) and the resistance
//! coefficient against slip, the single-wheel test-bed plot) as `soil_curve.csv` and a figure.

use crate::OutputError;
use crate::folder::{Staging, check_target};
use std::fmt::Write as _;
use std::path::{Path, PathBuf};
use tdadp::plant::terramechanics::{CurvePoint, CurveSettings};
use tdadp_plot::{Figure, Format, Panel, Series};

/// The CSV header of `soil_curve.csv`.
pub const CSV_HEADER: &str =
    "slip,sinkage_m,drawbar_per_load,torque_per_load_radius,resistance_coefficient";

/// The curve as CSV text (a `#` comment line naming the wheel and soil, then the header).
pub fn curve_csv(settings: &CurveSettings, points: &[CurvePoint]) -> String {
    let mut out = format!(
        "# soil {}, wheel r = {} m, b = {} m, lugs {} m × {}, load {} N, g = {} m/s²\n{CSV_HEADER}\n",
        settings.soil,
        settings.radius_m,
        settings.width_m,
        settings.lug_height_m,
        settings.lug_ratio,
        settings.load_n,
        settings.gravity_m_s2
    );
    for p in points {
        let _ = writeln!(
            out,
            "{:?},{:?},{:?},{:?},{:?}",
            p.slip,
            p.sinkage_m,
            p.drawbar_per_load,
            p.torque_per_load_radius,
            p.resistance_coefficient
        );
    }
    out
}

/// The figure: sinkage (mm) in one panel, DP/W, T/(W r_s) and R_C in the other.
pub fn curve_figure(settings: &CurveSettings, points: &[CurvePoint]) -> Figure {
    let line = |f: fn(&CurvePoint) -> f64| points.iter().map(|p| (p.slip, f(p))).collect();
    Figure::new(
        format!(
            "{}: wheel {} m × {} m at {} N (Wong–Reece)",
            settings.soil, settings.radius_m, settings.width_m, settings.load_n
        ),
        vec![
            Panel::new(
                "sinkage",
                "slip s",
                "z (mm)",
                vec![Series::solid("z", line(|p| 1e3 * p.sinkage_m), 0)],
            ),
            Panel::new(
                "forces",
                "slip s",
                "normalized",
                vec![
                    Series::solid("DP/W", line(|p| p.drawbar_per_load), 0),
                    Series::solid("T/(W r_s)", line(|p| p.torque_per_load_radius), 1),
                    Series::dashed(
                        "R_C = T/(W r_s) − DP/W",
                        line(|p| p.resistance_coefficient),
                        2,
                    ),
                ],
            ),
        ],
    )
}

/// Writes `soil_curve.csv` and `soil_curve.png` (and `.svg` if `svg`) into the folder
/// `target`, atomically, replacing a folder tdadp wrote if `replace`.
pub fn write_curve(
    target: &Path,
    settings: &CurveSettings,
    points: &[CurvePoint],
    svg: bool,
    replace: bool,
) -> Result<PathBuf, OutputError> {
    check_target(target, replace)?;
    let staging = Staging::new(target, "soil-curve")?;
    let csv = staging.path().join("soil_curve.csv");
    std::fs::write(&csv, curve_csv(settings, points))
        .map_err(|e| OutputError::Invalid(format!("cannot write {}: {e}", csv.display())))?;
    let figure = curve_figure(settings, points);
    figure.draw(&staging.path().join("soil_curve.png"), Format::Png)?;
    if svg {
        figure.draw(&staging.path().join("soil_curve.svg"), Format::Svg)?;
    }
    Ok(staging.commit(replace)?)
}
