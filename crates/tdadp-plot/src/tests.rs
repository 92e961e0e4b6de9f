use super::*;

/// A scratch directory removed when dropped (kept if `TDADP_PLOT_KEEP` is set, to look at the
/// figures).
struct Scratch(std::path::PathBuf);

impl Scratch {
    fn new(name: &str) -> Self {
        let dir = std::env::temp_dir().join(format!("tdadp-plot-{name}-{}", std::process::id()));
        std::fs::create_dir_all(&dir).unwrap();
        Scratch(dir)
    }
    /// Draws `fig` as PNG and SVG; returns the SVG text (after checking the PNG is not blank).
    fn draw_both(&self, fig: &Figure, stem: &str) -> String {
        let (png, svg) = (
            self.0.join(format!("{stem}.png")),
            self.0.join(format!("{stem}.svg")),
        );
        fig.draw(&png, Format::Png).unwrap();
        fig.draw(&svg, Format::Svg).unwrap();
        // A PNG with drawn text and lines is far larger than the ~100 bytes of a blank one.
        assert!(
            std::fs::metadata(&png).unwrap().len() > 10_000,
            "{stem}.png is blank"
        );
        std::fs::read_to_string(svg).unwrap()
    }
}

impl Drop for Scratch {
    fn drop(&mut self) {
        if std::env::var_os("TDADP_PLOT_KEEP").is_none() {
            let _ = std::fs::remove_dir_all(&self.0);
        }
    }
}

/// The text of every `<text>` element of an SVG drawn by plotters (on the line after the tag).
fn svg_texts(svg: &str) -> Vec<String> {
    let lines: Vec<&str> = svg.lines().collect();
    lines
        .windows(2)
        .filter(|w| w[0].trim_start().starts_with("<text"))
        .map(|w| w[1].trim().to_string())
        .collect()
}

fn wave(phase: f64, n: usize) -> Vec<(f64, f64)> {
    (0..n)
        .map(|i| {
            let t = i as f64 * 1e-2;
            (t, (t + phase).sin())
        })
        .collect()
}

#[test]
fn draws_png_and_svg_with_the_bundled_font() {
    let dir = Scratch::new("font");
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
    let svg = dir.draw_both(&fig, "t");
    assert!(svg.contains("t (s)"), "axis label must be written as text");
}

#[test]
fn constructors_set_the_style() {
    assert_eq!(Series::solid("a", vec![], 0).dash, Dash::Solid);
    assert_eq!(Series::dashed("a", vec![], 0).dash, Dash::Dashed);
    assert_eq!(
        Series::styled("a", vec![], 3, Dash::DashDot).dash,
        Dash::DashDot
    );
    assert_eq!(Dash::default(), Dash::Solid);
    let s = Series::solid("a", vec![], 0).with_band(vec![(0.0, -1.0, 1.0)]);
    assert_eq!(s.band.as_deref().map(<[_]>::len), Some(1));
    let p = Panel::new("", "x", "y", vec![]);
    assert!(!p.log_y && p.clone().log_y().log_y);
}

/// Every dash style, a band, a log panel (with points ≤ 0 and a band) and 15 series.
fn showcase() -> Figure {
    let styles: Vec<Series> = Dash::ALL
        .iter()
        .enumerate()
        .map(|(i, &dash)| Series::styled(format!("style {dash:?}"), wave(i as f64, 600), i, dash))
        .collect();
    let mut styles = styles;
    let band: Vec<(f64, f64, f64)> = wave(0.0, 600)
        .into_iter()
        .map(|(t, y)| (t, y - 0.3, y + 0.3))
        .collect();
    styles[0] = styles[0].clone().with_band(band);
    let decay: Vec<(f64, f64)> = (0..600)
        .map(|i| (i as f64, 1e-1 * (-(i as f64) / 60.0).exp()))
        .collect();
    let decay_band = decay.iter().map(|&(t, y)| (t, 0.5 * y, 2.0 * y)).collect();
    // Zero at first ("not computed yet"), then negative in the middle: both left out.
    let gappy: Vec<(f64, f64)> = (0..600)
        .map(|i| {
            (
                i as f64,
                if i < 50 || (300..320).contains(&i) {
                    -(i as f64)
                } else {
                    1e-3
                },
            )
        })
        .collect();
    let log = Panel::new(
        "log",
        "t (s)",
        "error (-)",
        vec![
            Series::solid("decay", decay, 0).with_band(decay_band),
            Series::styled("gappy", gappy, 1, Dash::Dotted),
        ],
    )
    .log_y();
    let many: Vec<Series> = (0..15)
        .map(|i| {
            let dash = Dash::ALL[i / PALETTE_LEN % Dash::ALL.len()];
            Series::styled(
                format!("variant {i:02}"),
                wave(0.4 * i as f64, 600),
                i,
                dash,
            )
        })
        .collect();
    Figure::new(
        "Showcase",
        vec![
            Panel::new("styles", "t (s)", "y (-)", styles),
            log,
            Panel::new("", "t (s)", "y (-)", many),
        ],
    )
}

#[test]
fn draws_every_style_a_band_a_log_panel_and_fifteen_series() {
    let dir = Scratch::new("showcase");
    let svg = dir.draw_both(&showcase(), "showcase");
    for dash in Dash::ALL {
        assert!(
            svg.contains(&format!("style {dash:?}")),
            "legend label of {dash:?}"
        );
    }
    for i in 0..15 {
        assert!(svg.contains(&format!("variant {i:02}")), "legend label {i}");
    }
    assert!(svg.contains("decay") && svg.contains("gappy"));
    // Bands: filled polygons at the band opacity.
    let bands = svg
        .lines()
        .filter(|l| l.contains("<polygon") && l.contains("opacity=\"0.2\""))
        .count();
    assert!(bands >= 2, "two bands expected, found {bands}");
    // Log axis: decades in scientific notation.
    let texts = svg_texts(&svg);
    assert!(
        texts.iter().any(|t| t == "1e-2"),
        "log tick labels: {texts:?}"
    );
    for dash in Dash::ALL {
        assert!(
            texts.contains(&format!("style {dash:?}")),
            "legend label of {dash:?}"
        );
    }
    // Dots (dotted, dash-dot) are circles; no legend label was cut.
    assert!(svg.contains("<circle"));
    assert!(!svg.contains('…'));
}

#[test]
fn many_series_put_the_legend_outside_and_few_keep_it_inside() {
    let many = &showcase().panels[2];
    let legend = legend_layout(many, (1000, 360));
    assert!(legend.outside && legend.reserve > 100 && legend.reserve <= 400);
    assert!(legend.font_size <= 15 && legend.font_size >= 10);
    let labels: Vec<&str> = legend.labels.iter().map(String::as_str).collect();
    assert!(text_block(&labels, legend.font_size).1 + 20 <= 360 - 24 - 46);
    let few = &showcase().panels[0];
    let legend = legend_layout(few, (1000, 360));
    assert!(!legend.outside && legend.reserve == 0 && legend.font_size == 15);
    // Over-long labels are cut to the reserved column.
    let mut long = many.clone();
    long.series[3].label = "a very long variant label ".repeat(8);
    let legend = legend_layout(&long, (1000, 360));
    assert!(legend.reserve <= 400 + 16, "reserve {}", legend.reserve);
    assert!(legend.labels[3].ends_with('…') && legend.labels[2] == "variant 02");
}

#[test]
fn a_log_panel_with_no_positive_value_draws_linear() {
    let dir = Scratch::new("nonpositive");
    let pts: Vec<(f64, f64)> = (0..100).map(|i| (i as f64, -(i as f64))).collect();
    let panel = Panel::new(
        "",
        "t",
        "y",
        vec![
            Series::solid("negative", pts, 0).with_band(vec![(0.0, -1.0, 0.0), (1.0, -2.0, 0.0)]),
            Series::dashed("zero", vec![(0.0, 0.0), (50.0, 0.0)], 1),
        ],
    )
    .log_y();
    let (_, y) = axes(&panel, (900.0, 280.0));
    assert!(!y.log && y.lo < -99.0 && y.hi > 0.0);
    let svg = dir.draw_both(
        &Figure::new("no positive value", vec![panel]),
        "nonpositive",
    );
    assert!(svg.contains("negative"));
}

fn assert_valid(axis: Axis, what: &str) {
    assert!(
        axis.lo.is_finite() && axis.hi.is_finite() && axis.lo < axis.hi,
        "{what}: {axis:?}"
    );
    for v in [
        axis.lo,
        axis.hi,
        0.0,
        1.0,
        f64::NAN,
        f64::INFINITY,
        -f64::MAX,
    ] {
        assert!(axis.fraction(v).is_finite(), "{what}: fraction of {v}");
    }
}

#[test]
fn extreme_and_non_finite_values_give_valid_ranges_and_draw() {
    let dir = Scratch::new("extreme");
    let nasty = vec![
        (0.0, 1.7e308),
        (1.0, -1.7e308),
        (2.0, f64::NAN),
        (f64::NAN, 1.0),
        (3.0, f64::INFINITY),
        (4.0, f64::NEG_INFINITY),
        (1.7e308, 5.0),
        (-1.7e308, 1e-300),
        (5.0, 2.0),
    ];
    let band = vec![
        (0.0, f64::NAN, 1.0),
        (1.0, -1.7e308, 1.7e308),
        (2.0, 1.0, 2.0),
        (3.0, 1.0, 3.0),
    ];
    let series = || {
        vec![
            Series::solid("nasty", nasty.clone(), 0).with_band(band.clone()),
            Series::dashed("nan only", vec![(f64::NAN, f64::NAN); 3], 1),
            Series::styled("empty", vec![], 2, Dash::DashDot),
        ]
    };
    let linear = Panel::new("linear", "x", "y", series());
    let log = Panel::new("log", "x", "y", series()).log_y();
    let mut square = Panel::new("equal", "x", "y", series());
    square.equal_aspect = true;
    for p in [&linear, &log, &square] {
        let (x, y) = axes(p, (900.0, 280.0));
        assert_valid(x, &p.title);
        assert_valid(y, &p.title);
        assert!(x.key_points(10).iter().all(|v| v.is_finite()));
        assert!(y.key_points(10).iter().all(|v| v.is_finite()));
    }
    let (_, y) = axes(&log, (900.0, 280.0));
    assert!(y.log && y.lo < -300.0 && y.hi > 308.0);
    // The range helper on its own.
    for values in [
        vec![1.7e308, -1.7e308, f64::NAN],
        vec![f64::MAX, f64::MAX],
        vec![-f64::MAX],
        vec![f64::NAN, f64::INFINITY],
        vec![],
        vec![1e6, 1e6 + 1e-10],
        vec![3.0],
    ] {
        let (lo, hi) = range(values.iter().copied());
        assert!(
            lo.is_finite() && hi.is_finite() && lo < hi,
            "{values:?} -> ({lo}, {hi})"
        );
        for v in values.iter().filter(|v| v.is_finite()) {
            assert!(lo <= *v && *v <= hi, "{v} outside ({lo}, {hi})");
        }
    }
    let fig = Figure::new("extreme", vec![linear, log, square]);
    dir.draw_both(&fig, "extreme");
}

#[test]
fn log_range_pads_by_a_factor_of_one_and_a_half() {
    let (lo, hi) = log_range([1e-4, 1e-1, 0.0, -3.0, f64::NAN].into_iter()).unwrap();
    assert!((10f64.powf(lo) - 1e-4 / 1.5).abs() < 1e-12);
    assert!((10f64.powf(hi) - 1e-1 * 1.5).abs() < 1e-12);
    // A constant series still spans a factor 2.25.
    let (lo, hi) = log_range([5.0, 5.0].into_iter()).unwrap();
    assert!((hi - lo - 2.0 * 1.5f64.log10()).abs() < 1e-12);
    assert!(log_range([0.0, -1.0, f64::INFINITY].into_iter()).is_none());
    let (lo, hi) = log_range([f64::MAX, 5e-324].into_iter()).unwrap();
    assert!(lo >= LOG10_MIN && hi <= LOG10_MAX && (10f64.powf(hi)).is_finite());
}

#[test]
fn log_ticks_are_decades_or_finer_on_short_ranges() {
    let axis = |lo: f64, hi: f64| Axis { lo, hi, log: true };
    let bold = axis(-4.2, -0.8).key_points(plotters::coord::ranged1d::BoldPoints(10));
    let labels: Vec<String> = bold
        .iter()
        .map(|v| axis(-4.2, -0.8).format_ext(v))
        .collect();
    assert_eq!(labels, ["1e-4", "1e-3", "1e-2", "1e-1"]);
    // Less than two decades: 1-2-5.
    let short = axis(0.1, 1.2).key_points(plotters::coord::ranged1d::BoldPoints(10));
    let labels: Vec<String> = short.iter().map(|v| axis(0.1, 1.2).format_ext(v)).collect();
    assert_eq!(labels, ["2e0", "5e0", "1e1"]);
    // Very wide: every few decades, never more than asked.
    let wide = axis(-300.0, 300.0).key_points(plotters::coord::ranged1d::BoldPoints(10));
    assert!((2..=10).contains(&wide.len()), "{wide:?}");
    // Light lines on a three-decade range: 1…9 per decade.
    let light = axis(-3.0, 0.0).key_points(plotters::coord::ranged1d::LightPoints::new(10, 100));
    assert_eq!(light.len(), 28);
}

#[test]
fn non_finite_and_non_positive_points_break_lines() {
    let s = Series::solid(
        "s",
        vec![
            (0.0, 1.0),
            (1.0, 2.0),
            (2.0, f64::NAN),
            (3.0, 3.0),
            (4.0, -1.0),
            (5.0, 4.0),
            (6.0, 5.0),
        ],
        0,
    )
    .with_band(vec![(0.0, 1.0, 2.0), (1.0, 0.0, 2.0), (2.0, 1.0, 2.0)]);
    let lin = pieces(&s, false);
    assert_eq!(lin.lines.iter().map(Vec::len).collect::<Vec<_>>(), [2, 4]);
    assert_eq!(lin.bands.len(), 1);
    let log = pieces(&s, true);
    assert_eq!(
        log.lines.iter().map(Vec::len).collect::<Vec<_>>(),
        [2, 1, 2]
    );
    assert_eq!(log.bands.iter().map(Vec::len).collect::<Vec<_>>(), [1, 1]);
    // Thinning keeps every run's last point.
    let long: Vec<(f64, f64)> = (0..10_001).map(|i| (i as f64, 1.0)).collect();
    let thinned = runs(&long, |_| true);
    assert_eq!(thinned.len(), 1);
    assert!(thinned[0].len() <= MAX_POINTS + 1);
    assert_eq!(thinned[0].last(), long.last());
}

#[test]
fn scientific_labels_are_short() {
    assert_eq!(scientific(1e-4, 3), "1e-4");
    assert_eq!(scientific(2.5e3, 3), "2.5e3");
    assert_eq!(scientific(-1.7e308, 1), "-1.7e308");
    let huge = Axis {
        lo: -1.7e308,
        hi: 1.7e308,
        log: false,
    };
    assert!(
        huge.format_ext(&1e308).len() <= 8,
        "{}",
        huge.format_ext(&1e308)
    );
    let normal = Axis {
        lo: 0.0,
        hi: 10.0,
        log: false,
    };
    assert_eq!(normal.format_ext(&2.5), "2.5");
}
