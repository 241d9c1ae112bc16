//! Pictures as PNG files: line charts (the servo plot, learning curves),
//! heat maps ([`heat_maps`]: a rate over a grid of start parameters) and
//! the replay's top-down view of the field ([`TopDown`]).
//!
//! A small, generic layer over `plotters`: a chart is one or more stacked
//! [`Panel`]s sharing the x axis, each holding [`Series`] of `(x, y)` points
//! with an optional shaded band (`x, lo, hi`, e.g. a min–max or a confidence
//! interval over seeds). The chart is drawn into an RGB buffer and written
//! atomically with [`crate::io::save_png`], so a reader never sees a partial
//! file.
//!
//! Text (title, axis descriptions, tick labels, legend) needs a system font
//! (`sans-serif` through fontconfig; DejaVu on the reference machine). Where
//! no font can be loaded, the chart is drawn again without any text rather
//! than failing: the lines are what matters.
//!
//! Non-finite y values (NaN, ±∞) break a line: a series is drawn as the runs
//! of consecutive finite points, e.g. the ball radius of frames where the
//! ball was not seen is NaN and leaves a gap.

use std::path::Path;

mod heatmap;
mod topdown;

pub use heatmap::{EMPTY_CELL, HeatMap, heat_maps, rate_colour};

pub use topdown::{
    BALL_PATH_COLOUR, CAPTION_HEIGHT, HEADING_COLOUR, MIN_TOPDOWN_HEIGHT, PANEL_GAP, ROBOT_PATH_COLOUR,
    TOPDOWN_MARGIN_PX, TOPDOWN_SCALE_STRIP_PX, TopDown, compose, fonts_available,
};

use image::RgbImage;
use plotters::prelude::*;

/// Default size of a single-panel chart (px).
pub const CHART_SIZE: (u32, u32) = (800, 500);
/// Height of one panel of a stacked chart (px); the width is [`CHART_SIZE`]'s.
pub const PANEL_HEIGHT: u32 = 320;

/// What can go wrong while plotting.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum PlotError {
    /// There is nothing to draw: no panel, or no finite point in any series.
    #[error("nothing to plot in \"{title}\": no finite data point")]
    NoData {
        /// The chart's title.
        title: String,
    },
    /// The drawing backend failed (also without text).
    #[error("cannot draw chart \"{title}\": {message}")]
    Draw {
        /// The chart's title.
        title: String,
        /// The backend's message.
        message: String,
    },
    /// Drawing a picture (the top-down view, a caption) failed.
    #[error("cannot draw the {what}: {message}")]
    Picture {
        /// What was being drawn.
        what: &'static str,
        /// The backend's message.
        message: String,
    },
    /// The PNG could not be written.
    #[error(transparent)]
    Io(#[from] crate::io::IoError),
}

/// One line of a chart.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Series {
    /// Legend entry.
    pub label: String,
    /// The line's points `(x, y)`, in drawing order; non-finite `y` breaks the line.
    pub points: Vec<(f64, f64)>,
    /// Optional shaded band `(x, lo, hi)` around the line, in the line's colour.
    pub band: Option<Vec<(f64, f64, f64)>>,
}

impl Series {
    /// A line without a band.
    pub fn new(label: impl Into<String>, points: Vec<(f64, f64)>) -> Self {
        Self { label: label.into(), points, band: None }
    }

    /// The same line with a shaded band `(x, lo, hi)`.
    pub fn with_band(mut self, band: Vec<(f64, f64, f64)>) -> Self {
        self.band = Some(band);
        self
    }
}

/// One panel of a stacked chart: its y axis and its lines.
#[derive(Debug, Clone, PartialEq, Default)]
pub struct Panel {
    /// Description of the y axis, with its unit, e.g. `"focal length (mm)"`.
    pub y_label: String,
    /// The lines, drawn in order with the colours of [`COLOURS`].
    pub series: Vec<Series>,
    /// Where the legend goes (default: upper right).
    pub legend: Corner,
}

/// A corner of a panel, for its legend.
#[derive(Debug, Clone, Copy, PartialEq, Eq, Default)]
pub enum Corner {
    UpperLeft,
    #[default]
    UpperRight,
    LowerLeft,
    LowerRight,
}

/// Line colours, in series order (repeating).
pub const COLOURS: [RGBColor; 6] = [
    RGBColor(31, 119, 180),
    RGBColor(214, 39, 40),
    RGBColor(44, 160, 44),
    RGBColor(255, 127, 14),
    RGBColor(148, 103, 189),
    RGBColor(90, 90, 90),
];

/// A single-panel line chart of `series`, written to `path` as PNG
/// ([`CHART_SIZE`]).
pub fn line_chart(path: &Path, title: &str, x_label: &str, y_label: &str, series: &[Series]) -> Result<(), PlotError> {
    let panel = Panel { y_label: y_label.to_string(), series: series.to_vec(), ..Panel::default() };
    let img = draw_chart(title, x_label, std::slice::from_ref(&panel), CHART_SIZE)?;
    save(path, &img)
}

/// Panels stacked top to bottom sharing the x axis (e.g. the servo's focal
/// length above the ball's image radius), written to `path` as PNG,
/// [`CHART_SIZE`] wide and [`PANEL_HEIGHT`] per panel high.
pub fn stacked_chart(path: &Path, title: &str, x_label: &str, panels: &[Panel]) -> Result<(), PlotError> {
    let size = (CHART_SIZE.0, PANEL_HEIGHT * panels.len().max(1) as u32 + 40);
    let img = draw_chart(title, x_label, panels, size)?;
    save(path, &img)
}

/// Writes a chart PNG atomically ([`crate::io::write_atomic`]), with the
/// encoder's best compression: a chart is mostly flat colour, so the best
/// level keeps the file small at little cost.
fn save(path: &Path, img: &RgbImage) -> Result<(), PlotError> {
    use image::ImageEncoder;
    use image::codecs::png::{CompressionType, FilterType, PngEncoder};
    let mut bytes = Vec::new();
    PngEncoder::new_with_quality(&mut bytes, CompressionType::Best, FilterType::Adaptive)
        .write_image(img.as_raw(), img.width(), img.height(), image::ExtendedColorType::Rgb8)
        .map_err(|source| crate::io::IoError::Encode { path: path.display().to_string(), source })?;
    crate::io::write_atomic(path, &bytes)?;
    Ok(())
}

/// Draws the chart into an image of `size` (px) without writing it: with
/// text when a font loads, else without any text.
pub fn draw_chart(title: &str, x_label: &str, panels: &[Panel], size: (u32, u32)) -> Result<RgbImage, PlotError> {
    match draw(title, x_label, panels, size, true) {
        Ok(img) => Ok(img),
        Err(PlotError::Draw { .. }) => draw(title, x_label, panels, size, false),
        Err(e) => Err(e),
    }
}

/// Data range of all panels' x values, and of each panel's y values,
/// widened so that no range is empty and lines do not touch the frame.
/// A closed interval `(lo, hi)`; empty while `lo > hi`.
type Range = (f64, f64);

fn ranges(panels: &[Panel]) -> Option<(Range, Vec<Range>)> {
    let mut x = (f64::INFINITY, f64::NEG_INFINITY);
    let grow = |r: &mut Range, v: f64| {
        if v.is_finite() {
            r.0 = r.0.min(v);
            r.1 = r.1.max(v);
        }
    };
    let mut ys = Vec::with_capacity(panels.len());
    for p in panels {
        let mut y = (f64::INFINITY, f64::NEG_INFINITY);
        for s in &p.series {
            for &(px, py) in s.points.iter().filter(|(px, py)| px.is_finite() && py.is_finite()) {
                grow(&mut x, px);
                grow(&mut y, py);
            }
            for &(bx, lo, hi) in s.band.iter().flatten().filter(|(bx, ..)| bx.is_finite()) {
                grow(&mut y, lo);
                grow(&mut y, hi);
                if lo.is_finite() || hi.is_finite() {
                    grow(&mut x, bx);
                }
            }
        }
        ys.push(y);
    }
    // Only finite values are grown into a range, so `lo > hi` means empty.
    if x.0 > x.1 || ys.iter().all(|y| y.0 > y.1) {
        return None;
    }
    let pad = |r: Range, frac: f64| {
        if r.0 > r.1 {
            return (0.0, 1.0); // an empty panel
        }
        let span = r.1 - r.0;
        let m = if span > 0.0 { span * frac } else { r.0.abs().max(1.0) * 0.05 };
        (r.0 - m, r.1 + m)
    };
    let x = if x.1 > x.0 { x } else { pad(x, 0.0) };
    Some((x, ys.into_iter().map(|y| pad(y, 0.06)).collect()))
}

/// Splits `points` into runs of consecutive finite points.
fn finite_runs(points: &[(f64, f64)]) -> Vec<Vec<(f64, f64)>> {
    let mut runs = vec![];
    let mut cur = vec![];
    for &(x, y) in points {
        if x.is_finite() && y.is_finite() {
            cur.push((x, y));
        } else if !cur.is_empty() {
            runs.push(std::mem::take(&mut cur));
        }
    }
    if !cur.is_empty() {
        runs.push(cur);
    }
    runs
}

/// An axis tick's text: whole numbers without a decimal point (trial counts
/// print as "2000", not "2000.0"), others with at most three decimals and no
/// trailing zeros.
fn tick_label(x: &f64) -> String {
    if (x - x.round()).abs() <= 1e-9 * x.abs().max(1.0) {
        format!("{}", x.round() as i64)
    } else {
        let s = format!("{x:.3}");
        s.trim_end_matches('0').trim_end_matches('.').to_string()
    }
}

fn draw(title: &str, x_label: &str, panels: &[Panel], size: (u32, u32), text: bool) -> Result<RgbImage, PlotError> {
    let no_data = || PlotError::NoData { title: title.to_string() };
    if panels.is_empty() {
        return Err(no_data());
    }
    let (xr, yrs) = ranges(panels).ok_or_else(no_data)?;
    let (w, h) = size;
    let mut buf = vec![0u8; (w as usize) * (h as usize) * 3];
    let err = |e: &dyn std::fmt::Display| PlotError::Draw { title: title.to_string(), message: e.to_string() };
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let body = if text { root.titled(title, ("sans-serif", 22)).map_err(|e| err(&e))? } else { root.clone() };
        let areas = body.split_evenly((panels.len(), 1));
        let last = panels.len() - 1;
        for (k, ((panel, area), yr)) in panels.iter().zip(&areas).zip(&yrs).enumerate() {
            let mut builder = ChartBuilder::on(area);
            // The last x tick's label is centred on the right edge of the
            // plot area: room for half of "20000" keeps it whole.
            builder.margin(12).margin_right(28);
            if text {
                builder.x_label_area_size(if k == last { 42 } else { 28 }).y_label_area_size(64);
            } else {
                builder.x_label_area_size(4).y_label_area_size(4);
            }
            let mut chart = builder.build_cartesian_2d(xr.0..xr.1, yr.0..yr.1).map_err(|e| err(&e))?;
            {
                let mut mesh = chart.configure_mesh();
                mesh.light_line_style(TRANSPARENT).bold_line_style(RGBColor(225, 225, 225));
                if text {
                    mesh.y_desc(panel.y_label.as_str()).label_style(("sans-serif", 14)).x_label_formatter(&tick_label);
                    if k == last {
                        mesh.x_desc(x_label);
                    }
                } else {
                    mesh.x_labels(0).y_labels(0);
                }
                mesh.draw().map_err(|e| err(&e))?;
            }
            for (i, s) in panel.series.iter().enumerate() {
                let colour = COLOURS[i % COLOURS.len()];
                if let Some(band) = &s.band {
                    let band: Vec<_> =
                        band.iter().filter(|(x, lo, hi)| x.is_finite() && lo.is_finite() && hi.is_finite()).collect();
                    if band.len() >= 2 {
                        let mut poly: Vec<(f64, f64)> = band.iter().map(|(x, lo, _)| (*x, *lo)).collect();
                        poly.extend(band.iter().rev().map(|(x, _, hi)| (*x, *hi)));
                        chart
                            .draw_series(std::iter::once(Polygon::new(poly, colour.mix(0.2).filled())))
                            .map_err(|e| err(&e))?;
                    }
                }
                let style = ShapeStyle::from(&colour).stroke_width(2);
                for (j, run) in finite_runs(&s.points).into_iter().enumerate() {
                    let drawn = chart.draw_series(LineSeries::new(run, style)).map_err(|e| err(&e))?;
                    if text && j == 0 && !s.label.is_empty() {
                        drawn
                            .label(s.label.as_str())
                            .legend(move |(x, y)| PathElement::new(vec![(x, y), (x + 20, y)], style));
                    }
                }
            }
            if text && panel.series.iter().any(|s| !s.label.is_empty()) {
                chart
                    .configure_series_labels()
                    .position(match panel.legend {
                        Corner::UpperLeft => SeriesLabelPosition::UpperLeft,
                        Corner::UpperRight => SeriesLabelPosition::UpperRight,
                        Corner::LowerLeft => SeriesLabelPosition::LowerLeft,
                        Corner::LowerRight => SeriesLabelPosition::LowerRight,
                    })
                    .background_style(WHITE.mix(0.85))
                    .border_style(RGBColor(180, 180, 180))
                    .label_font(("sans-serif", 14))
                    .draw()
                    .map_err(|e| err(&e))?;
            }
        }
        root.present().map_err(|e| err(&e))?;
    }
    Ok(RgbImage::from_raw(w, h, buf).expect("buffer is w × h × 3"))
}

#[cfg(test)]
mod tests {

    #[test]
    fn tick_labels_are_whole_numbers_where_they_can_be() {
        assert_eq!(tick_label(&2000.0), "2000");
        assert_eq!(tick_label(&0.0), "0");
        assert_eq!(tick_label(&-250.0), "-250");
        assert_eq!(tick_label(&0.5), "0.5");
        assert_eq!(tick_label(&1.25), "1.25");
        assert_eq!(tick_label(&(0.1 + 0.2)), "0.3");
    }

    use super::*;

    fn sine(n: usize, phase: f64) -> Vec<(f64, f64)> {
        (0..n).map(|i| (i as f64 * 0.1, (i as f64 * 0.1 + phase).sin())).collect()
    }

    /// Pixels of exactly `c`.
    fn count(img: &RgbImage, c: RGBColor) -> usize {
        img.pixels().filter(|p| p.0 == [c.0, c.1, c.2]).count()
    }

    #[test]
    fn draws_lines_in_their_colours_with_and_without_text() {
        let panel = Panel {
            y_label: "y (unit)".into(),
            series: vec![Series::new("a", sine(50, 0.0)), Series::new("b", sine(50, 1.0))],
            legend: Corner::LowerLeft,
        };
        for text in [true, false] {
            let img = draw("t", "x (s)", std::slice::from_ref(&panel), (400, 300), text).unwrap();
            assert_eq!(img.dimensions(), (400, 300));
            // Each 2-px line over ~370 px of width colours well over 300 pixels.
            assert!(count(&img, COLOURS[0]) > 300, "text {text}: {}", count(&img, COLOURS[0]));
            assert!(count(&img, COLOURS[1]) > 300, "text {text}");
            // Mostly white background.
            assert!(count(&img, WHITE) > 400 * 300 / 2);
        }
    }

    #[test]
    fn nan_breaks_a_line_and_bands_are_shaded() {
        let mut pts = sine(60, 0.0);
        for p in &mut pts[20..40] {
            p.1 = f64::NAN;
        }
        let band: Vec<_> = pts.iter().map(|&(x, _)| (x, -0.5, 0.5)).collect();
        let s = Series::new("gappy", pts.clone()).with_band(band);
        let img =
            draw("gap", "x", &[Panel { y_label: "y".into(), series: vec![s], ..Panel::default() }], (400, 300), false)
                .unwrap();
        // The band, COLOURS[0] at 20 % over white, covers a large area.
        let c = COLOURS[0];
        let mixed = |v: u8| (0.2 * v as f64 + 0.8 * 255.0) as i32;
        let shade = img
            .pixels()
            .filter(|p| {
                (p.0[0] as i32 - mixed(c.0)).abs() <= 1
                    && (p.0[1] as i32 - mixed(c.1)).abs() <= 1
                    && (p.0[2] as i32 - mixed(c.2)).abs() <= 1
            })
            .count();
        assert!(shade > 10_000, "{shade}");
        // The line's x range covers 0..5.9; the gap (2.0..3.9) leaves the
        // middle third of the plot area without line pixels.
        let line_cols: Vec<u32> =
            img.enumerate_pixels().filter(|(_, _, p)| p.0 == [c.0, c.1, c.2]).map(|(x, _, _)| x).collect();
        let in_gap = line_cols.iter().filter(|&&x| (170..=250).contains(&x)).count();
        assert_eq!(in_gap, 0);
        assert!(line_cols.len() > 150);
    }

    #[test]
    fn stacked_chart_is_written_atomically() {
        let dir = tempfile::tempdir().unwrap();
        let out = dir.path().join("two.png");
        let panels = [
            Panel { y_label: "f (mm)".into(), series: vec![Series::new("f", sine(30, 0.0))], ..Panel::default() },
            Panel {
                y_label: "r (px)".into(),
                series: vec![Series::new("r", sine(30, 2.0)), Series::new("r_d", vec![(0.0, 0.5), (2.9, 0.5)])],
                legend: Corner::LowerRight,
            },
        ];
        stacked_chart(&out, "servo", "t (s)", &panels).unwrap();
        let img = image::open(&out).unwrap();
        assert_eq!((img.width(), img.height()), (CHART_SIZE.0, 2 * PANEL_HEIGHT + 40));
        let names: Vec<_> = std::fs::read_dir(dir.path()).unwrap().map(|e| e.unwrap().file_name()).collect();
        assert_eq!(names, ["two.png"]);
        line_chart(&dir.path().join("one.png"), "one", "x", "y", &panels[0].series).unwrap();
    }

    #[test]
    fn empty_data_is_an_error() {
        let dir = tempfile::tempdir().unwrap();
        let e = line_chart(&dir.path().join("e.png"), "empty", "x", "y", &[]).unwrap_err();
        assert!(matches!(e, PlotError::NoData { .. }), "{e}");
        let nan = Series::new("nan", vec![(0.0, f64::NAN)]);
        assert!(matches!(
            line_chart(&dir.path().join("e.png"), "nan", "x", "y", &[nan]),
            Err(PlotError::NoData { .. })
        ));
        assert!(!dir.path().join("e.png").exists());
        // A constant series still gets a non-empty y range.
        let flat = Series::new("flat", vec![(0.0, 3.0), (1.0, 3.0)]);
        line_chart(&dir.path().join("flat.png"), "flat", "x", "y", &[flat]).unwrap();
    }
}
