//! Figures for tdadp runs: stacked line panels drawn to PNG or SVG with a bundled font
//! (DejaVu Sans), so labels render on machines with no system fonts.
//!
//! The crate knows nothing about controllers: it draws [`Figure`]s of named [`Series`]. The
//! command line builds the seed paper's Figs. 2–5 from a run's `trajectory.csv`.
//!
//! A series is a line in one of [`PALETTE_LEN`] colours and one of four [`Dash`] styles, with
//! an optional translucent band (e.g. min–max or mean ± std over seeds). A [`Panel`] may have
//! a logarithmic y axis; with more than eight labelled series its legend moves out of the
//! axes to a column on the right.
//!
//! ```no_run
//! use tdadp_plot::{Dash, Figure, Format, Panel, Series};
//! let t: Vec<f64> = (0..100).map(|i| i as f64 * 0.1).collect();
//! let sine = Series::solid("sin t", t.iter().map(|&t| (t, t.sin())).collect(), 0)
//!     .with_band(t.iter().map(|&t| (t, t.sin() - 0.2, t.sin() + 0.2)).collect());
//! let decay = Series::styled("e^-t", t.iter().map(|&t| (t, (-t).exp())).collect(), 1, Dash::DashDot);
//! let fig = Figure::new("A sine and a decay", vec![
//!     Panel::new("", "t (s)", "y (-)", vec![sine]),
//!     Panel::new("", "t (s)", "y (-)", vec![decay]).log_y(),
//! ]);
//! fig.draw(std::path::Path::new("sine.png"), Format::Png).unwrap();
//! ```
//!
//! Values that cannot be drawn never panic: non-finite points (NaN, ±∞) — and, on a log
//! panel, points ≤ 0 — are left out and break the line (or band) into separate pieces there;
//! every axis range is finite and non-empty whatever the data (even ±1.7e308).

#![deny(missing_docs)]

use plotters::coord::Shift;
use plotters::coord::ranged1d::{KeyPointHint, NoDefaultFormatting, Ranged, ValueFormatter};
use plotters::coord::types::RangedCoordf64;
use plotters::element::{ComposedElement, DashedPathElement, DottedPathElement};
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

/// The stroke pattern of a line (all at stroke width 2; lengths in pixels, continued across
/// the points of a line so dense data keeps its pattern).
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Dash {
    /// Unbroken.
    #[default]
    Solid,
    /// 8 px dashes, 5 px gaps.
    Dashed,
    /// Round dots every 5 px.
    Dotted,
    /// 10 px dashes with a dot in the middle of each 8 px gap.
    DashDot,
}

impl Dash {
    /// Every style, in the order a caller may cycle through them.
    pub const ALL: [Dash; 4] = [Dash::Solid, Dash::Dashed, Dash::Dotted, Dash::DashDot];
}

/// One line of a panel.
#[derive(Debug, Clone)]
pub struct Series {
    /// Legend text (empty: no legend entry).
    pub label: String,
    /// (x, y) points.
    pub points: Vec<(f64, f64)>,
    /// Stroke pattern.
    pub dash: Dash,
    /// Index into the palette (taken modulo [`PALETTE_LEN`]).
    pub color: usize,
    /// A band (x, lower, upper) filled in the line's colour at 20 % opacity under all lines;
    /// not in the legend.
    pub band: Option<Vec<(f64, f64, f64)>>,
}

impl Series {
    /// A line in a given colour and stroke pattern.
    pub fn styled(
        label: impl Into<String>,
        points: Vec<(f64, f64)>,
        color: usize,
        dash: Dash,
    ) -> Self {
        Series {
            label: label.into(),
            points,
            dash,
            color,
            band: None,
        }
    }
    /// A solid line.
    pub fn solid(label: impl Into<String>, points: Vec<(f64, f64)>, color: usize) -> Self {
        Self::styled(label, points, color, Dash::Solid)
    }
    /// A dashed line.
    pub fn dashed(label: impl Into<String>, points: Vec<(f64, f64)>, color: usize) -> Self {
        Self::styled(label, points, color, Dash::Dashed)
    }
    /// The same line with a band of (x, lower, upper) samples.
    pub fn with_band(mut self, band: Vec<(f64, f64, f64)>) -> Self {
        self.band = Some(band);
        self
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
    /// Same scale on both axes (for planar paths; ignored on a log panel).
    pub equal_aspect: bool,
    /// Logarithmic y axis: only y values (and band bounds) that are finite and > 0 are drawn,
    /// the others break the line there; with no such value the panel is drawn linear.
    pub log_y: bool,
    /// A fixed y range `(lo, hi)` on a linear axis, in place of the data's (lines beyond it
    /// are cut at the axes' edge; a caller says so in the title). Ignored unless finite with
    /// lo < hi.
    pub y_limits: Option<(f64, f64)>,
}

impl Panel {
    /// A panel with free, linear axis scales.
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
            log_y: false,
            y_limits: None,
        }
    }

    /// The same panel with a logarithmic y axis (see [`Panel::log_y`](Panel#structfield.log_y)).
    pub fn log_y(mut self) -> Self {
        self.log_y = true;
        self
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
const PALETTE: [RGBColor; PALETTE_LEN] = [
    RGBColor(0, 114, 178),
    RGBColor(213, 94, 0),
    RGBColor(0, 158, 115),
    RGBColor(204, 121, 167),
    RGBColor(230, 159, 0),
    RGBColor(86, 180, 233),
    RGBColor(0, 0, 0),
    RGBColor(240, 228, 66),
];

/// Number of distinct colours; [`Series::color`] wraps around after it (combine with a
/// [`Dash`] to tell more series apart).
pub const PALETTE_LEN: usize = 8;

/// Opacity of a band's fill.
const BAND_OPACITY: f64 = 0.2;

/// Panels with more labelled series than this get their legend outside the axes.
const LEGEND_INSIDE_MAX: usize = 8;

/// Gap between the axes and a legend outside them, in pixels.
const LEGEND_GAP: u32 = 16;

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

/// Every `stride`-th item of `items` and its last one.
fn thin<T: Copy>(items: &[T], stride: usize) -> Vec<T> {
    let stride = stride.max(1);
    let mut out: Vec<T> = items.iter().step_by(stride).copied().collect();
    if !items.is_empty() && !(items.len() - 1).is_multiple_of(stride) {
        out.push(items[items.len() - 1]);
    }
    out
}

/// The maximal runs of items that pass `keep`, each thinned so the whole series keeps about
/// [`MAX_POINTS`] items.
fn runs<T: Copy>(items: &[T], keep: impl Fn(&T) -> bool) -> Vec<Vec<T>> {
    let stride = items.len().div_ceil(MAX_POINTS).max(1);
    items
        .split(|item| !keep(item))
        .filter(|run| !run.is_empty())
        .map(|run| thin(run, stride))
        .collect()
}

/// A finite, non-empty range: bounds clamped to ±f64::MAX, an empty or inverted one replaced.
fn finite_range(lo: f64, hi: f64) -> (f64, f64) {
    let (lo, hi) = (lo.clamp(-f64::MAX, f64::MAX), hi.clamp(-f64::MAX, f64::MAX));
    if lo < hi { (lo, hi) } else { (0.0, 1.0) }
}

/// A padded range spanning the finite `values` ((0, 1) if none): always finite with lo < hi,
/// even for values near ±f64::MAX (the span is computed in halves so it cannot overflow).
fn range(values: impl Iterator<Item = f64>) -> (f64, f64) {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite()) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return (0.0, 1.0);
    }
    let magnitude = lo.abs().max(hi.abs());
    let half_span = 0.5 * hi - 0.5 * lo;
    let pad = if half_span > 0.5e-12 && half_span > 0.5e-9 * magnitude {
        0.1 * half_span
    } else {
        0.5 * magnitude.max(1e-3)
    };
    // Near ±f64::MAX the padding is clamped away; the range still holds every value.
    finite_range(lo - pad, hi + pad)
}

/// log10 of the smallest positive subnormal and of the largest finite f64.
const LOG10_MIN: f64 = -323.3;
const LOG10_MAX: f64 = 308.25;

/// A log-axis range (as log10 bounds) spanning the positive finite `values` with a factor
/// 1.5 of padding each side, or None if there is no such value.
fn log_range(values: impl Iterator<Item = f64>) -> Option<(f64, f64)> {
    let (mut lo, mut hi) = (f64::INFINITY, f64::NEG_INFINITY);
    for v in values.filter(|v| v.is_finite() && *v > 0.0) {
        lo = lo.min(v);
        hi = hi.max(v);
    }
    if !lo.is_finite() {
        return None;
    }
    let pad = 1.5f64.log10();
    let (l, h) = (
        (lo.log10() - pad).max(LOG10_MIN),
        (hi.log10() + pad).min(LOG10_MAX),
    );
    Some(if l < h {
        (l, h)
    } else {
        (LOG10_MIN, LOG10_MAX)
    })
}

/// One axis: linear over [lo, hi], or logarithmic over [10^lo, 10^hi].
#[derive(Debug, Clone, Copy)]
struct Axis {
    lo: f64,
    hi: f64,
    log: bool,
}

impl Axis {
    /// Position of `v` along the axis, 0 at lo and 1 at hi (clamped to [-1, 2] so stray
    /// values stay near the plot).
    fn fraction(&self, v: f64) -> f64 {
        let t = if self.log {
            (v.log10() - self.lo) / (self.hi - self.lo)
        } else {
            // In halves: no overflow for any finite bounds and value.
            (0.5 * v - 0.5 * self.lo) / (0.5 * self.hi - 0.5 * self.lo)
        };
        if t.is_nan() { 0.0 } else { t.clamp(-1.0, 2.0) }
    }

    fn linear_ticks<H: KeyPointHint>(lo: f64, hi: f64, hint: H) -> Vec<f64> {
        if (hi - lo).is_finite() {
            RangedCoordf64::from(lo..hi).key_points(hint)
        } else {
            let half = RangedCoordf64::from(0.5 * lo..0.5 * hi).key_points(hint);
            half.into_iter().map(|v| 2.0 * v).collect()
        }
    }
}

/// Tick sets of a log axis, finest first.
#[derive(Debug, Clone, Copy)]
enum LogLevel {
    Mantissas(&'static [u32]),
    Decades(i32),
}

const LOG_LEVELS: [LogLevel; 11] = [
    LogLevel::Mantissas(&[1, 2, 3, 4, 5, 6, 7, 8, 9]),
    LogLevel::Mantissas(&[1, 2, 5]),
    LogLevel::Decades(1),
    LogLevel::Decades(2),
    LogLevel::Decades(5),
    LogLevel::Decades(10),
    LogLevel::Decades(20),
    LogLevel::Decades(50),
    LogLevel::Decades(100),
    LogLevel::Decades(200),
    LogLevel::Decades(500),
];

/// The ticks of `level` within the log10 range [lo, hi].
fn log_ticks(lo: f64, hi: f64, level: LogLevel) -> Vec<f64> {
    let (k0, k1) = (lo.floor() as i32, hi.ceil() as i32);
    let mut out = Vec::new();
    for k in k0..=k1 {
        let mantissas: &[u32] = match level {
            LogLevel::Mantissas(m) => m,
            LogLevel::Decades(step) if k.rem_euclid(step) == 0 => &[1],
            LogLevel::Decades(_) => &[],
        };
        for m in mantissas {
            // Parsing gives the correctly rounded value (2e-4, not 2.0000000000000004e-4).
            let v: f64 = format!("{m}e{k}").parse().unwrap_or(f64::NAN);
            let l = v.log10();
            if v.is_finite() && v > 0.0 && l >= lo - 1e-9 && l <= hi + 1e-9 {
                out.push(v);
            }
        }
    }
    out
}

impl Axis {
    /// Key points of a log axis: labelled decades (every 2, 5, … decades on a wide range),
    /// 1-2-5 or 1…9 mantissas on a range of less than two decades; light lines at the finest
    /// level that fits (1…9 per decade on a few decades).
    fn log_key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        let (lo, hi) = (self.lo, self.hi);
        let n_bold = hint.bold_points().max(1);
        let fits = |t: &Vec<f64>, n: usize| t.len() >= 2 && t.len() <= n;
        let bold = if log_ticks(lo, hi, LogLevel::Decades(1)).len() >= 2 {
            (2..LOG_LEVELS.len())
                .map(|i| (i, log_ticks(lo, hi, LOG_LEVELS[i])))
                .find(|(_, t)| t.len() <= n_bold)
        } else {
            (0..2)
                .rev()
                .map(|i| (i, log_ticks(lo, hi, LOG_LEVELS[i])))
                .find(|(_, t)| fits(t, n_bold))
        };
        let Some((level, bold)) = bold else {
            return Axis::linear_ticks(10f64.powf(lo), 10f64.powf(hi), hint);
        };
        if !hint.weight().allow_light_points() {
            return bold;
        }
        (0..=level)
            .map(|i| log_ticks(lo, hi, LOG_LEVELS[i]))
            .find(|t| t.len() <= hint.max_num_points())
            .unwrap_or(bold)
    }
}

impl Ranged for Axis {
    type FormatOption = NoDefaultFormatting;
    type ValueType = f64;

    fn map(&self, value: &f64, limit: (i32, i32)) -> i32 {
        // As plotters maps its own linear axes.
        let span = f64::from(limit.1) - f64::from(limit.0);
        limit.0 + (span * self.fraction(*value) + 1e-3).floor() as i32
    }

    fn key_points<H: KeyPointHint>(&self, hint: H) -> Vec<f64> {
        if self.log {
            self.log_key_points(hint)
        } else {
            Axis::linear_ticks(self.lo, self.hi, hint)
        }
    }

    fn range(&self) -> std::ops::Range<f64> {
        if self.log {
            10f64.powf(self.lo)..10f64.powf(self.hi)
        } else {
            self.lo..self.hi
        }
    }
}

/// `v` in scientific notation with at most `digits` decimals, trailing zeros dropped (1e-4,
/// 2.5e3).
fn scientific(v: f64, digits: usize) -> String {
    let s = format!("{v:.digits$e}");
    match s.split_once('e') {
        Some((mantissa, exponent)) if mantissa.contains('.') => {
            format!(
                "{}e{exponent}",
                mantissa.trim_end_matches('0').trim_end_matches('.')
            )
        }
        _ => s,
    }
}

impl ValueFormatter<f64> for Axis {
    fn format(value: &f64) -> String {
        <RangedCoordf64 as ValueFormatter<f64>>::format(value)
    }

    /// Log axes in scientific notation; linear ones as plotters prints them, unless their
    /// magnitude is below 1e-4 or above 1e7, then in scientific notation too.
    fn format_ext(&self, value: &f64) -> String {
        if self.log {
            return scientific(*value, 3);
        }
        // A tick step is about a tenth of the span.
        let step = (0.5 * self.hi - 0.5 * self.lo) / 5.0;
        let magnitude = self.lo.abs().max(self.hi.abs());
        if (1e-4..1e7).contains(&magnitude) {
            // Rounding residue at zero would print as "-0.0".
            let value = if value.abs() < 1e-9 * step {
                0.0
            } else {
                *value
            };
            return Self::format(&value);
        }
        if value.abs() < 1e-6 * step {
            return "0".into();
        }
        // Print the digits that tell ticks apart.
        let digits = (magnitude.log10() - step.log10()).ceil().clamp(0.0, 12.0) as usize;
        scientific(*value, digits)
    }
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

/// The drawable pieces of a series on a linear or log y axis.
struct Pieces {
    lines: Vec<Vec<(f64, f64)>>,
    bands: Vec<Vec<(f64, f64, f64)>>,
}

fn pieces(s: &Series, log: bool) -> Pieces {
    let ok = |y: f64| y.is_finite() && (!log || y > 0.0);
    Pieces {
        lines: runs(&s.points, |p| p.0.is_finite() && ok(p.1)),
        bands: s.band.as_deref().map_or_else(Vec::new, |band| {
            runs(band, |b| b.0.is_finite() && ok(b.1) && ok(b.2))
        }),
    }
}

/// The x and y axes of a panel: x over every finite x (so stacked panels share their time
/// axis), y over the drawable values and band bounds.
fn axes(panel: &Panel, plot_dim: (f64, f64)) -> (Axis, Axis) {
    let xs = panel.series.iter().flat_map(|s| {
        let band = s.band.iter().flatten().map(|b| b.0);
        s.points.iter().map(|p| p.0).chain(band)
    });
    let (x_lo, x_hi) = range(xs);
    let ys = |log: bool| {
        panel.series.iter().flat_map(move |s| {
            let band = s
                .band
                .iter()
                .flatten()
                .flat_map(|b| [(b.0, b.1), (b.0, b.2)]);
            s.points
                .iter()
                .copied()
                .chain(band)
                .filter(move |p| p.0.is_finite() && (!log || p.1 > 0.0))
                .map(|p| p.1)
        })
    };
    if panel.log_y
        && let Some((lo, hi)) = log_range(ys(true))
    {
        let x = Axis {
            lo: x_lo,
            hi: x_hi,
            log: false,
        };
        return (x, Axis { lo, hi, log: true });
    }
    let fixed = panel
        .y_limits
        .filter(|(lo, hi)| lo.is_finite() && hi.is_finite() && lo < hi);
    let (mut x, mut y) = ((x_lo, x_hi), fixed.unwrap_or_else(|| range(ys(false))));
    if panel.equal_aspect {
        let (plot_w, plot_h) = plot_dim;
        // Half spans and centres: finite for any finite bounds.
        let (hx, hy) = (0.5 * x.1 - 0.5 * x.0, 0.5 * y.1 - 0.5 * y.0);
        let scale = (hx / plot_w).max(hy / plot_h);
        let (cx, cy) = (0.5 * x.0 + 0.5 * x.1, 0.5 * y.0 + 0.5 * y.1);
        x = finite_range(cx - scale * plot_w, cx + scale * plot_w);
        y = finite_range(cy - scale * plot_h, cy + scale * plot_h);
    }
    let axis = |(lo, hi): (f64, f64)| Axis { lo, hi, log: false };
    (axis(x), axis(y))
}

/// Where and how big the legend is drawn, and the labels it shows.
struct Legend {
    /// Outside the axes, to the right (else inside, upper right).
    outside: bool,
    font_size: u32,
    /// Per series; empty means no entry.
    labels: Vec<String>,
    /// Extra right margin the panel reserves for it.
    reserve: u32,
}

/// Width and height of the legend's text block at `size`, as plotters lays it out.
fn text_block(labels: &[&str], size: u32) -> (u32, u32) {
    let font = ("sans-serif", f64::from(size)).into_font();
    let mut text = MultiLineText::<(i32, i32), &str>::new((0, 0), font);
    for l in labels {
        text.push_line(*l);
    }
    let fallback = || {
        let chars = labels.iter().map(|l| l.chars().count()).max().unwrap_or(0);
        (
            (chars as f64 * 0.6 * f64::from(size)) as i32,
            (labels.len() as f64 * 1.25 * f64::from(size)) as i32,
        )
    };
    let (w, h) = text.estimate_dimension().unwrap_or_else(|_| fallback());
    (w.max(0) as u32, h.max(0) as u32)
}

/// `label` cut (with an ellipsis) to at most `max_w` pixels at `size`.
fn fit_label(label: &str, size: u32, max_w: u32) -> String {
    if text_block(&[label], size).0 <= max_w {
        return label.to_string();
    }
    let mut chars: Vec<char> = label.chars().collect();
    while !chars.is_empty() {
        chars.pop();
        let cut: String = chars.iter().collect::<String>() + "…";
        if text_block(&[&cut], size).0 <= max_w {
            return cut;
        }
    }
    "…".into()
}

/// The legend of `panel` drawn in an area of `dim` pixels: few labelled series keep the
/// in-axes box at 15 px; more get a column right of the axes, its font shrunk (down to 10 px)
/// until it fits the axes' height and its width capped at 40 % of the panel (longer labels
/// are cut with an ellipsis).
fn legend_layout(panel: &Panel, dim: (u32, u32)) -> Legend {
    let labels: Vec<String> = panel.series.iter().map(|s| s.label.clone()).collect();
    let shown: Vec<&str> = labels
        .iter()
        .map(String::as_str)
        .filter(|l| !l.is_empty())
        .collect();
    if shown.len() <= LEGEND_INSIDE_MAX {
        return Legend {
            outside: false,
            font_size: 15,
            labels,
            reserve: 0,
        };
    }
    let title_h = if panel.title.is_empty() { 0 } else { 30 };
    let avail_h = dim.1.saturating_sub(24 + 46 + title_h);
    let font_size = (10..=15)
        .rev()
        .find(|&size| text_block(&shown, size).1 + 20 <= avail_h)
        .unwrap_or(10);
    // Box = sample (30) + two margins (2 × 10) + text; plus a gap to the axes.
    let max_text_w = ((0.4 * f64::from(dim.0)) as u32)
        .saturating_sub(50 + LEGEND_GAP)
        .max(40);
    let labels: Vec<String> = labels
        .iter()
        .map(|l| {
            if l.is_empty() {
                String::new()
            } else {
                fit_label(l, font_size, max_text_w)
            }
        })
        .collect();
    let shown: Vec<&str> = labels
        .iter()
        .map(String::as_str)
        .filter(|l| !l.is_empty())
        .collect();
    let text_w = text_block(&shown, font_size).0.min(max_text_w);
    Legend {
        outside: true,
        font_size,
        labels,
        reserve: text_w + 50 + LEGEND_GAP,
    }
}

/// Length of a legend sample, in pixels (inside the 30 px plotters leaves before the text).
const SAMPLE: i32 = 24;

fn dot(c: (i32, i32), style: ShapeStyle) -> Circle<(i32, i32), i32> {
    Circle::new(c, 1, style.filled())
}

/// A legend sample: dashes plus dots in backend pixels.
type Sample<DB> = ComposedElement<
    (i32, i32),
    DB,
    DashedPathElement<std::vec::IntoIter<(i32, i32)>, i32>,
    DottedPathElement<std::vec::IntoIter<(i32, i32)>, i32, Circle<(i32, i32), i32>>,
>;

/// The legend sample of a line starting at `(x, y)`: a short stretch in its pattern, as
/// dashes plus dots (one dash as long as the sample for a solid line; no dash, or no dot,
/// where the style has none).
fn legend_sample<DB: DrawingBackend>(
    (x, y): (i32, i32),
    dash: Dash,
    style: ShapeStyle,
) -> Sample<DB> {
    // (dash, gap, first dot, dot spacing) in pixels; 1000 puts a dot beyond the sample.
    let (on, off, first, every) = match dash {
        Dash::Solid => (SAMPLE, 1, 1000, 1000),
        Dash::Dashed => (8, 5, 1000, 1000),
        Dash::Dotted => (0, 1, 0, 5),
        Dash::DashDot => (10, 8, 14, 18),
    };
    let path = vec![(0, 0), (SAMPLE, 0)];
    EmptyElement::at((x, y))
        + DashedPathElement::new(path.clone(), on, off, style)
        + DottedPathElement::new(path, first, every, move |c| dot(c, style))
}

/// A legend entry: label, pattern, stroke.
type Entry = (String, Dash, ShapeStyle);

/// Draws a legend box with its top-left corner at `(x0, y0)` of `area`, laid out as plotters
/// lays out its own (sample in the first 30 px, 10 px margins, lines 1.25 × the font size
/// apart).
fn draw_legend_box<DB: DrawingBackend>(
    area: &DrawingArea<DB, Shift>,
    (x0, y0): (i32, i32),
    entries: &[Entry],
    font_size: u32,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let labels: Vec<&str> = entries.iter().map(|e| e.0.as_str()).collect();
    let (tw, th) = text_block(&labels, font_size);
    let (w, h) = (tw as i32 + 30 + 20, th as i32 + 20);
    let corners = [(x0, y0), (x0 + w, y0 + h)];
    area.draw(&Rectangle::new(corners, WHITE.mix(0.85).filled()))?;
    area.draw(&Rectangle::new(corners, RGBColor(160, 160, 160)))?;
    let font = ("sans-serif", f64::from(font_size)).into_font();
    let line_h = 1.25 * f64::from(font_size);
    for (i, (label, dash, style)) in entries.iter().enumerate() {
        let y = y0 + 10 + (i as f64 * line_h) as i32;
        let text_h = font.box_size(label).map_or(font_size, |b| b.1) as i32;
        area.draw(&Text::new(label.as_str(), (x0 + 40, y), font.clone()))?;
        area.draw(&legend_sample((x0 + 10, y + text_h / 2), *dash, *style))?;
    }
    Ok(())
}

type Chart<'a, DB> = ChartContext<'a, DB, plotters::coord::cartesian::Cartesian2d<Axis, Axis>>;

/// Draws the line pieces of one series (and its legend entry if `label` is not empty).
fn draw_lines<'a, DB: DrawingBackend + 'a>(
    chart: &mut Chart<'a, DB>,
    lines: Vec<Vec<(f64, f64)>>,
    dash: Dash,
    style: ShapeStyle,
    label: &str,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    // A lone point has no length to stroke: mark it with a dot of the line's width.
    chart.draw_series(
        lines
            .iter()
            .filter(|l| l.len() == 1)
            .map(|l| Circle::new(l[0], 2, style.filled())),
    )?;
    let lines = lines.into_iter().filter(|l| l.len() > 1);
    let anno = match dash {
        Dash::Solid => chart.draw_series(lines.map(|l| PathElement::new(l, style)))?,
        Dash::Dashed => chart.draw_series(lines.map(|l| DashedPathElement::new(l, 8, 5, style)))?,
        Dash::Dotted => chart
            .draw_series(lines.map(|l| DottedPathElement::new(l, 0, 5, move |c| dot(c, style))))?,
        Dash::DashDot => {
            let lines: Vec<_> = lines.collect();
            // Dots at 14 + 18k px: the middle of the dashes' gaps.
            chart.draw_series(
                lines
                    .iter()
                    .map(|l| DottedPathElement::new(l.clone(), 14, 18, move |c| dot(c, style))),
            )?;
            chart.draw_series(
                lines
                    .into_iter()
                    .map(|l| DashedPathElement::new(l, 10, 8, style)),
            )?
        }
    };
    if !label.is_empty() {
        anno.label(label)
            .legend(move |c| legend_sample::<DB>(c, dash, style));
    }
    Ok(())
}

fn draw_panel<DB: DrawingBackend>(
    panel: &Panel,
    area: &DrawingArea<DB, Shift>,
) -> Result<(), DrawingAreaErrorKind<DB::ErrorType>> {
    let legend = legend_layout(panel, area.dim_in_pixel());
    let (w, h) = area.dim_in_pixel();
    let plot_dim = (
        (f64::from(w) - 100.0 - f64::from(legend.reserve)).max(1.0),
        (f64::from(h) - 80.0).max(1.0),
    );
    let (x_axis, y_axis) = axes(panel, plot_dim);
    let mut chart = ChartBuilder::on(area)
        .caption(&panel.title, ("sans-serif", 20).into_font())
        .margin(12)
        .margin_right(12 + legend.reserve)
        .x_label_area_size(46)
        .y_label_area_size(80)
        .build_cartesian_2d(x_axis, y_axis)?;
    chart
        .configure_mesh()
        .x_desc(&panel.x_label)
        .y_desc(&panel.y_label)
        .label_style(("sans-serif", 15))
        .axis_desc_style(("sans-serif", 17))
        .light_line_style(RGBColor(235, 235, 235))
        .draw()?;
    let pieces: Vec<Pieces> = panel.series.iter().map(|s| pieces(s, y_axis.log)).collect();
    let color_of = |s: &Series| PALETTE[s.color % PALETTE_LEN];
    // Bands first, so every line is drawn over every band.
    for (s, p) in panel.series.iter().zip(&pieces) {
        let fill = color_of(s).mix(BAND_OPACITY).filled();
        chart.draw_series(p.bands.iter().map(|band| {
            let upper = band.iter().map(|b| (b.0, b.2));
            let lower = band.iter().rev().map(|b| (b.0, b.1));
            Polygon::new(upper.chain(lower).collect::<Vec<_>>(), fill)
        }))?;
    }
    let mut entries: Vec<Entry> = Vec::new();
    for ((s, p), label) in panel.series.iter().zip(pieces).zip(&legend.labels) {
        let style = ShapeStyle {
            color: color_of(s).to_rgba(),
            filled: false,
            stroke_width: 2,
        };
        // Outside legends are drawn here, not by plotters (which clips to the axes).
        let in_axes = if legend.outside { "" } else { label.as_str() };
        draw_lines(&mut chart, p.lines, s.dash, style, in_axes)?;
        if !label.is_empty() {
            entries.push((label.clone(), s.dash, style));
        }
    }
    if entries.is_empty() {
        return Ok(());
    }
    if legend.outside {
        let plot = chart.plotting_area();
        let ((px, py), (ax, ay)) = (plot.get_base_pixel(), area.get_base_pixel());
        let x0 = px - ax + plot.dim_in_pixel().0 as i32 + LEGEND_GAP as i32;
        return draw_legend_box(area, (x0, py - ay), &entries, legend.font_size);
    }
    chart
        .configure_series_labels()
        .position(SeriesLabelPosition::UpperRight)
        .background_style(WHITE.mix(0.85))
        .border_style(RGBColor(160, 160, 160))
        .label_font(("sans-serif", legend.font_size))
        .draw()?;
    Ok(())
}

#[cfg(test)]
mod tests;
