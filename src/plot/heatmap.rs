//! Heat maps: a rate (0 to 1) over a grid of two start parameters, several
//! maps side by side with one colour scale, e.g. the success rate of two
//! keepers over ball start angle × robot start distance.

use std::path::Path;

use image::RgbImage;
use plotters::prelude::*;

use super::{PlotError, save, tick_label};

/// One map: `rates[row][col]` over `cols` bins of x and `rows` bins of y;
/// `None` where a cell holds no trial (drawn grey).
#[derive(Debug, Clone, PartialEq)]
pub struct HeatMap {
    /// Panel title.
    pub title: String,
    /// Values in [0, 1], row 0 at the bottom (lowest y).
    pub rates: Vec<Vec<Option<f64>>>,
}

/// Colour of a rate: dark red at 0 through yellow to green at 1.
pub fn rate_colour(v: f64) -> RGBColor {
    let v = v.clamp(0.0, 1.0);
    let lerp = |a: u8, b: u8, t: f64| (a as f64 + (b as f64 - a as f64) * t).round() as u8;
    let (c0, c1, t) =
        if v < 0.5 { ((150, 20, 20), (240, 220, 60), v * 2.0) } else { ((240, 220, 60), (30, 140, 50), v * 2.0 - 1.0) };
    RGBColor(lerp(c0.0, c1.0, t), lerp(c0.1, c1.1, t), lerp(c0.2, c1.2, t))
}

/// Grey of an empty cell.
pub const EMPTY_CELL: RGBColor = RGBColor(200, 200, 200);

/// Draws `maps` side by side over x in `x_range` and y in `y_range` (all
/// maps the same grid) with a colour key, and writes the PNG to `path`.
pub fn heat_maps(
    path: &Path,
    title: &str,
    (x_label, x_range): (&str, (f64, f64)),
    (y_label, y_range): (&str, (f64, f64)),
    maps: &[HeatMap],
) -> Result<(), PlotError> {
    let img = match draw(title, (x_label, x_range), (y_label, y_range), maps, true) {
        Err(PlotError::Draw { .. }) => draw(title, (x_label, x_range), (y_label, y_range), maps, false)?,
        r => r?,
    };
    save(path, &img)
}

fn draw(
    title: &str,
    (x_label, xr): (&str, (f64, f64)),
    (y_label, yr): (&str, (f64, f64)),
    maps: &[HeatMap],
    text: bool,
) -> Result<RgbImage, PlotError> {
    let rows = maps.first().map_or(0, |m| m.rates.len());
    let cols = maps.first().and_then(|m| m.rates.first()).map_or(0, Vec::len);
    if rows == 0 || cols == 0 || maps.iter().any(|m| m.rates.len() != rows || m.rates.iter().any(|r| r.len() != cols)) {
        return Err(PlotError::NoData { title: title.to_string() });
    }
    let (w, h) = (440 * maps.len() as u32 + 90, 430);
    let mut buf = vec![0u8; (w * h * 3) as usize];
    let err = |e: &dyn std::fmt::Display| PlotError::Draw { title: title.to_string(), message: e.to_string() };
    {
        let root = BitMapBackend::with_buffer(&mut buf, (w, h)).into_drawing_area();
        root.fill(&WHITE).map_err(|e| err(&e))?;
        let body = if text { root.titled(title, ("sans-serif", 20)).map_err(|e| err(&e))? } else { root.clone() };
        let (panels, key) = body.split_horizontally(w - 90);
        for (map, area) in maps.iter().zip(panels.split_evenly((1, maps.len()))) {
            let mut b = ChartBuilder::on(&area);
            b.margin(10);
            if text {
                b.caption(&map.title, ("sans-serif", 16)).x_label_area_size(40).y_label_area_size(60);
            }
            let mut chart = b.build_cartesian_2d(xr.0..xr.1, yr.0..yr.1).map_err(|e| err(&e))?;
            let (dx, dy) = ((xr.1 - xr.0) / cols as f64, (yr.1 - yr.0) / rows as f64);
            let cells = map.rates.iter().enumerate().flat_map(|(r, row)| {
                row.iter().enumerate().map(move |(c, v)| {
                    let (x0, y0) = (xr.0 + c as f64 * dx, yr.0 + r as f64 * dy);
                    let colour = v.map_or(EMPTY_CELL, rate_colour);
                    Rectangle::new([(x0, y0), (x0 + dx, y0 + dy)], colour.filled())
                })
            });
            chart.draw_series(cells).map_err(|e| err(&e))?;
            let mut mesh = chart.configure_mesh();
            mesh.disable_mesh();
            if text {
                mesh.x_desc(x_label)
                    .y_desc(y_label)
                    .label_style(("sans-serif", 13))
                    .x_label_formatter(&tick_label)
                    .y_label_formatter(&tick_label);
            } else {
                mesh.x_labels(0).y_labels(0);
            }
            mesh.draw().map_err(|e| err(&e))?;
        }
        // The colour key: 0 at the bottom, 1 at the top.
        let mut b = ChartBuilder::on(&key);
        b.margin_top(40).margin_bottom(50).margin_right(10);
        if text {
            b.y_label_area_size(40);
        }
        let mut chart = b.build_cartesian_2d(0.0..1.0, 0.0..1.0).map_err(|e| err(&e))?;
        let n = 50;
        let strips = (0..n).map(|k| {
            let (y0, y1) = (k as f64 / n as f64, (k + 1) as f64 / n as f64);
            Rectangle::new([(0.0, y0), (1.0, y1)], rate_colour((y0 + y1) / 2.0).filled())
        });
        chart.draw_series(strips).map_err(|e| err(&e))?;
        let mut mesh = chart.configure_mesh();
        mesh.disable_mesh().x_labels(0);
        if text {
            mesh.y_desc("success").label_style(("sans-serif", 13)).y_label_formatter(&tick_label);
        } else {
            mesh.y_labels(0);
        }
        mesh.draw().map_err(|e| err(&e))?;
        root.present().map_err(|e| err(&e))?;
    }
    Ok(RgbImage::from_raw(w, h, buf).expect("buffer is w × h × 3"))
}

#[cfg(test)]
mod tests {
    use super::*;

    fn count(img: &RgbImage, c: RGBColor) -> usize {
        img.pixels().filter(|p| p.0 == [c.0, c.1, c.2]).count()
    }

    #[test]
    fn cells_take_their_rate_colour() {
        // A 2 × 2 map: three rates and one empty cell, each a quarter of the plot.
        let m = HeatMap { title: "m".into(), rates: vec![vec![Some(0.0), Some(1.0)], vec![None, Some(0.5)]] };
        for text in [true, false] {
            let img = draw("t", ("x", (0.0, 180.0)), ("y", (0.0, 2000.0)), &[m.clone(), m.clone()], text).unwrap();
            // Each panel is about 400 × 380 px less axes: a cell is well over 5000 px.
            for c in [rate_colour(0.0), rate_colour(1.0), EMPTY_CELL] {
                assert!(count(&img, c) > 2 * 5000, "text {text}: {c:?} {}", count(&img, c));
            }
        }
        assert_eq!(rate_colour(0.5), RGBColor(240, 220, 60));
        assert_ne!(rate_colour(0.2), rate_colour(0.8));
    }

    #[test]
    fn ragged_or_empty_grids_are_refused() {
        let m = HeatMap { title: "m".into(), rates: vec![vec![Some(0.0)], vec![]] };
        assert!(matches!(draw("t", ("x", (0.0, 1.0)), ("y", (0.0, 1.0)), &[m], false), Err(PlotError::NoData { .. })));
        assert!(matches!(draw("t", ("x", (0.0, 1.0)), ("y", (0.0, 1.0)), &[], false), Err(PlotError::NoData { .. })));
    }
}
