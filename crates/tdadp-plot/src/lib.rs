//! Figures for tdadp runs: stacked line panels drawn to PNG or SVG with a bundled font
//! (DejaVu Sans), so labels render on machines with no system fonts.
//!
//! The crate knows nothing about controllers: it draws [`Figure`]s of named [`Series`]. The
//! command line builds the seed paper's Figs. 2–5 from a run's `trajectory.csv`.
//!
//! ```no_run
//! use tdadp_plot::{Figure, Panel, Series, Format};
//! let fig = Figure::new("A sine", vec![Panel::new("", "t (s)", "y (-)", vec![
//!     Series::solid("sin t", (0..100).map(|i| (i as f64 * 0.1, (i as f64 * 0.1).sin())).collect(), 0),
//! ])]);
//! fig.draw(std::path::Path::new("sine.png"), Format::Png).unwrap();
//! ```

#![deny(missing_docs)]

use plotters::coord::Shift;
use plotters::prelude::*;
use std::path::Path;
use std::sync::Once;

/// Output format.
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
pub enum Format {
    /// Raster PNG.
    Png,
    /// Vector SVG.
    Svg,
}

/// A drawing failed.
#[derive(Debug, thiserror::Error)]
#[error("cannot draw {path}: {message}")]
pub struct PlotError {
    /// The file being drawn.
    pub path: String,
    /// What went wrong.
    pub message: String,
}

/// One line of a panel.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text.
    pub label: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
    /// Dashed (true) or solid.
    pub dashed: bool,
    /// Index into the palette.
    pub color: usize,
}

impl Series {
    /// A solid line.
    pub fn solid(label: impl Into<String>, points: Vec<(f64, f64)>, color: usize) -> Self {
        Series {
            label: label.into(),
            points,
            dashed: false,
            color,
        }
    }
    /// A dashed line.
    pub fn dashed(label: impl Into<String>, points: Vec<(f64, f64)>, color: usize) -> Self {
        Series {
            label: label.into(),
            points,
            dashed: true,
            color,
        }
    }
}

/// One set of axes.
#[derive(Debug, Clone)]
pub struct Panel {
    /// Title above the axes (may be empty).
    pub title: String,
    /// x-axis label with unit.
    pub x_label: String,
    /// y-axis label with unit.
    pub y_label: String,
    /// The lines.
    pub series: Vec<Series>,
    /// Same scale on both axes (for planar paths).
    pub equal_aspect: bool,
}

impl Panel {
    /// A panel with free axis scales.
    pub fn new(
        title: impl Into<String>,
        x_label: impl Into<String>,
        y_label: impl Into<String>,
        series: Vec<Series>,
    ) -> Self {
        Panel {
            title: title.into(),
            x_label: x_label.into(),
            y_label: y_label.into(),
            series,
            equal_aspect: false,
        }
    }
}

/// Panels stacked vertically under a caption.
#[derive(Debug, Clone)]
pub struct Figure {
    /// Caption at the top.
    pub caption: String,
    /// The panels, top to bottom.
    pub panels: Vec<Panel>,
    /// Size in pixels (default 1000 × 360 per panel).
    pub size: (u32, u32),
}

/// Colours that stay distinguishable in print and for common colour blindness (Okabe–Ito).
const PALETTE: [RGBColor; 8] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
    RGBColor(240, 228, 66),
];

static FONT: Once = Once::new();

fn register_font() {
    FONT.call_once(|| {
        // The bundled font is valid TrueType, so registration cannot fail.
        let _ = plotters::style::register_font(
            "sans-serif",
            FontStyle::Normal,
            dejavu::sans::regular(),
        );
        let _ = plotters::style::register_font("sans-serif", FontStyle::Bold, dejavu::sans::bold());
    });
}

/// At most this many points per series are drawn (evenly strided); enough for a smooth line
/// at the figure's resolution, small enough for a light SVG.
const MAX_POINTS: usize = 4000;

fn thin(points: &[(f64, f64)]) -> Vec<(f64, f64)> {
    let stride = points.len().div_ceil(MAX_POINTS).max(1);
    let mut out: Vec<(f64, f64)> = points.iter().step_by(stride).copied().collect();
    if let Some(last) = points.last()
        && out.last() != Some(last)
    {
        out.push(*last);
    }
    out
}

fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let span = hi - lo;
    let pad = if span > 1e-12 {
        0.05 * span
    } else {
        0.5 * lo.abs().max(1e-3)
    };
    (lo - pad, hi + pad)
}

impl Figure {
    /// A figure with the default size.
    pub fn new(caption: impl Into<String>, panels: Vec<Panel>) -> Self {
        let n = panels.len().max(1) as u32;
        Figure {
            caption: caption.into(),
            panels,
            size: (1000, 60 + 360 * n),
        }
    }

    /// Draws the figure to `path`.
    pub fn draw(&self, path: &Path, format: Format) -> Result<(), PlotError> {
        register_font();
        let err = |message: String| PlotError {
            path: path.display().to_string(),
            message,
        };
        match format {
            Format::Png => {
                let root = BitMapBackend::new(path, self.size).into_drawing_area();
                self.draw_on(&root).map_err(err)?;
                root.present().map_err(|e| err(e.to_string()))
            }
            Format::Svg => {
                let root = SVGBackend::new(path, self.size).into_drawing_area();
                self.draw_on(&root).map_err(err)?;
                root.present().map_err(|e| err(e.to_string()))
            }
        }
    }

    fn draw_on<DB: DrawingBackend>(&self, root: &DrawingArea<DB, Shift>) -> Result<(), String> {
        let e = |x: DrawingAreaErrorKind<DB::ErrorType>| x.to_string();
        root.fill(&WHITE).map_err(e)?;
        let body = root
            .titled(&self.caption, ("sans-serif", 26).into_font())
            .map_err(e)?;
        let areas = body.split_evenly((self.panels.len().max(1), 1));
        for (panel, area) in self.panels.iter().zip(areas.iter()) {
            draw_panel(panel, area).map_err(e)?;
        }
        Ok(())
    }
}

fn draw_panel<DB: DrawingBackend>(
    panel: &Panel,
    area: &DrawingArea<DB, Shift>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let (mut x_range, mut y_range) = (
        range(
            panel
                .series
                .iter()
                .flat_map(|s| s.points.iter().map(|p| p.0)),
        ),
        range(
            panel
                .series
                .iter()
                .flat_map(|s| s.points.iter().map(|p| p.1)),
        ),
    );
    if panel.equal_aspect {
        let (w, h) = area.dim_in_pixel();
        let (plot_w, plot_h) = ((w as f64 - 100.0).max(1.0), (h as f64 - 80.0).max(1.0));
        let scale = ((x_range.1 - x_range.0) / plot_w).max((y_range.1 - y_range.0) / plot_h);
        let (cx, cy) = (0.5 * (x_range.0 + x_range.1), 0.5 * (y_range.0 + y_range.1));
        x_range = (cx - 0.5 * scale * plot_w, cx + 0.5 * scale * plot_w);
        y_range = (cy - 0.5 * scale * plot_h, cy + 0.5 * scale * plot_h);
    }
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 20).into_font())
        .margin(12)
        .x_label_area_size(46)
        .y_label_area_size(80)
        .build_cartesian_2d(x_range.0..x_range.1, y_range.0..y_range.1)?;
    chart
        .configure_mesh()
        .x_desc(&panel.x_label)
        .y_desc(&panel.y_label)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    for s in &panel.series {
        let color = PALETTE[s.color % PALETTE.len()];
        let style = ShapeStyle {
            color: color.to_rgba(),
            filled: false,
            stroke_width: 2,
        };
        let points = thin(&s.points);
        let anno = if s.dashed {
            chart.draw_series(DashedLineSeries::new(points, 8, 5, style))?
        } else {
            chart.draw_series(LineSeries::new(points, style))?
        };
        let dashed = s.dashed;
        anno.label(&s.label).legend(move |(x, y)| {
            let end = if dashed { x + 9 } else { x + 22 };
            PathElement::new(vec![(x, y), (end, y)], style)
        });
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(160, 160, 160))
        .label_font(("sans-serif", 15))
        .draw()?;
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;

    #[test]
    fn draws_png_and_svg_with_the_bundled_font() {
        let dir = std::env::temp_dir().join(format!("tdadp-plot-test-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        let pts: Vec<(f64, f64)> = (0..10_000)
            .map(|i| (i as f64 * 1e-3, (i as f64 * 1e-3).sin()))
            .collect();
        let fig = Figure::new(
            "Test",
            vec![Panel::new(
                "a",
                "t (s)",
                "y (m)",
                vec![
                    Series::solid("sin", pts.clone(), 0),
                    Series::dashed("d", pts, 1),
                ],
            )],
        );
        fig.draw(&dir.join("t.png"), Format::Png).unwrap();
        fig.draw(&dir.join("t.svg"), Format::Svg).unwrap();
        let svg = std::fs::read_to_string(dir.join("t.svg")).unwrap();
        assert!(svg.contains("t (s)"), "axis label must be written as text");
        // A PNG with drawn text and lines is far larger than the ~100 bytes of a blank one.
        assert!(std::fs::metadata(dir.join("t.png")).unwrap().len() > 10_000);
        std::fs::remove_dir_all(&dir).unwrap();
    }
}
