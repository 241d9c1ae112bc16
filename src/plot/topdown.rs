//! The top-down view of the half field and the side-by-side picture of the
//! replay (omni frame | top-down map | caption).

use image::{Rgb, RgbImage};
use plotters::prelude::*;

use super::PlotError;
use crate::geometry::Pose;
use crate::scene::Scene;

/// Smallest height of the top-down panel (px).
pub const MIN_TOPDOWN_HEIGHT: u32 = 240;
/// Height of the caption strip under the panels (px), present when a font loads.
pub const CAPTION_HEIGHT: u32 = 22;
/// Gap between the two panels (px).
pub const PANEL_GAP: u32 = 4;
/// Whether plotters can load the `sans-serif` font (fontconfig); without one
/// the pictures are drawn without text.
pub fn fonts_available() -> bool {
    static OK: std::sync::OnceLock<bool> = std::sync::OnceLock::new();
    *OK.get_or_init(|| ("sans-serif", 14).into_font().box_size("Ag").is_ok())
}

fn draw_err(what: &'static str) -> impl Fn(&dyn std::fmt::Display) -> PlotError {
    move |e| PlotError::Picture { what, message: e.to_string() }
}

/// Puts the omni frame and the top-down map side by side, with the caption
/// (if any) in a strip below.
pub fn compose(omni: &RgbImage, map: &RgbImage, caption: Option<&str>) -> Result<RgbImage, PlotError> {
    let strip = if caption.is_some() { CAPTION_HEIGHT } else { 0 };
    let (w, h) = (omni.width() + PANEL_GAP + map.width(), omni.height().max(map.height()) + strip);
    let mut img = RgbImage::from_pixel(w, h, Rgb([24, 24, 28]));
    image::imageops::replace(&mut img, omni, 0, ((h - strip - omni.height()) / 2) as i64);
    image::imageops::replace(&mut img, map, (omni.width() + PANEL_GAP) as i64, 0);
    if let Some(text) = caption {
        let err = draw_err("caption");
        let root = BitMapBackend::with_buffer(img.as_mut(), (w, h)).into_drawing_area();
        let style = ("sans-serif", 13).into_font().color(&RGBColor(235, 235, 235));
        root.draw(&Text::new(text, (6, (h - strip + 4) as i32), style)).map_err(|e| err(&e))?;
        root.present().map_err(|e| err(&e))?;
    }
    Ok(img)
}

/// The top-down view of the half field: world `x` to the right, `y` up (the
/// goal at the bottom), uniform scale, with a strip at the top for a 1 m
/// scale bar.
#[derive(Debug, Clone, PartialEq)]
pub struct TopDown {
    /// Image size (px).
    pub width_px: u32,
    pub height_px: u32,
    /// Pixels per millimetre.
    pub scale: f64,
    /// Pixel position (continuous, pixel `i` covers `[i, i+1)`) of the world
    /// point `(−half width, field length)`: the far left field corner.
    pub origin_px: (f64, f64),
    half_width: f64,
    length: f64,
    line_w: f64,
    goal_half: f64,
    goal_depth: f64,
    area_half: f64,
    area_depth: f64,
    ball_r: f64,
    robot_r: f64,
    colours: Colours,
}

#[derive(Debug, Clone, PartialEq)]
struct Colours {
    carpet: RGBColor,
    line: RGBColor,
    floor: RGBColor,
    goal: RGBColor,
    ball: RGBColor,
    robot: RGBColor,
}

/// Margin around the field and goal in the top-down view (px).
pub const TOPDOWN_MARGIN_PX: f64 = 6.0;
/// Height of the scale-bar strip above the field (px).
pub const TOPDOWN_SCALE_STRIP_PX: f64 = 22.0;
/// Colour of the robot's heading tick.
pub const HEADING_COLOUR: [u8; 3] = [255, 215, 0];
/// Colour of the robot's path.
pub const ROBOT_PATH_COLOUR: [u8; 3] = [10, 10, 10];
/// Colour of the ball's path.
pub const BALL_PATH_COLOUR: [u8; 3] = [255, 140, 0];

impl TopDown {
    /// A view `height_px` high of `scene`'s half field and goal; the width
    /// follows from the field's aspect ratio.
    pub fn new(scene: &Scene, height_px: u32) -> Self {
        let (f, g) = (&scene.field, &scene.goal);
        let half_width = f.width_mm / 2.0;
        let span_y = f.length_mm + g.depth_mm;
        let scale = (height_px as f64 - TOPDOWN_SCALE_STRIP_PX - TOPDOWN_MARGIN_PX).max(1.0) / span_y;
        let width_px = (f.width_mm * scale + 2.0 * TOPDOWN_MARGIN_PX).ceil() as u32;
        let c = |c: [u8; 3]| RGBColor(c[0], c[1], c[2]);
        Self {
            width_px,
            height_px,
            scale,
            origin_px: (TOPDOWN_MARGIN_PX, TOPDOWN_SCALE_STRIP_PX),
            half_width,
            length: f.length_mm,
            line_w: f.line_width_mm,
            goal_half: g.width_mm / 2.0,
            goal_depth: g.depth_mm,
            area_half: f.goal_area_width_mm / 2.0,
            area_depth: f.goal_area_depth_mm,
            ball_r: scene.ball.radius_mm,
            robot_r: scene.robot.radius_mm,
            colours: Colours {
                carpet: c(f.carpet_color),
                line: c(f.line_color),
                floor: c(f.floor_color),
                goal: c(g.color),
                ball: c(scene.ball.color),
                robot: c(scene.robot.color),
            },
        }
    }

    /// Pixel position (continuous: `u` right, `v` down, pixel `i` covers
    /// `[i, i+1)`) of the world point `(x, y)` (mm).
    pub fn to_px(&self, x: f64, y: f64) -> (f64, f64) {
        (self.origin_px.0 + (x + self.half_width) * self.scale, self.origin_px.1 + (self.length - y) * self.scale)
    }

    /// The pixel (column, row) that contains the world point `(x, y)` (mm).
    pub fn pixel(&self, x: f64, y: f64) -> (i32, i32) {
        let (u, v) = self.to_px(x, y);
        (u.floor() as i32, v.floor() as i32)
    }

    /// Radius (px) drawn for a length `r` (mm), at least 2 px.
    fn radius(&self, r: f64) -> i32 {
        ((r * self.scale).round() as i32).max(2)
    }

    /// Draws the field with the robot and ball at the last entries of their
    /// paths (poses in mm and rad, ball centres in mm) and the paths so far as
    /// polylines; with `text`, the scale bar is labelled.
    pub fn draw(&self, robot_path: &[Pose], ball_path: &[[f64; 2]], text: bool) -> Result<RgbImage, PlotError> {
        let (w, h) = (self.width_px, self.height_px);
        let mut img = RgbImage::new(w, h);
        let err = draw_err("top-down view");
        let c = &self.colours;
        {
            let root = BitMapBackend::with_buffer(img.as_mut(), (w, h)).into_drawing_area();
            root.fill(&c.floor).map_err(|e| err(&e))?;
            let p = |x: f64, y: f64| self.pixel(x, y);
            // A filled world rectangle [x0, x1] × [y0, y1] (mm), at least 1 px thick.
            let rect = |x0: f64, x1: f64, y0: f64, y1: f64, col: &RGBColor| {
                let (a, b) = (p(x0, y1), p(x1, y0));
                let b = (b.0.max(a.0 + 1), b.1.max(a.1 + 1));
                root.draw(&Rectangle::new([a, b], col.filled())).map_err(|e| err(&e))
            };
            rect(-self.half_width, self.half_width, 0.0, self.length, &c.carpet)?;
            let lw = self.line_w.max(1.0 / self.scale);
            let hl = lw / 2.0;
            let (hw, len) = (self.half_width, self.length);
            // Boundary (both touch lines, the far end), the goal line and the goal area.
            rect(-hw, -hw + lw, 0.0, len, &c.line)?;
            rect(hw - lw, hw, 0.0, len, &c.line)?;
            rect(-hw, hw, len - lw, len, &c.line)?;
            rect(-hw, hw, -hl, hl, &c.line)?;
            rect(-self.area_half - hl, -self.area_half + hl, 0.0, self.area_depth, &c.line)?;
            rect(self.area_half - hl, self.area_half + hl, 0.0, self.area_depth, &c.line)?;
            rect(-self.area_half, self.area_half, self.area_depth - hl, self.area_depth + hl, &c.line)?;
            // The goal, painted blue inside, behind the line.
            rect(-self.goal_half, self.goal_half, -self.goal_depth, -hl, &c.goal)?;
            // 1 m scale bar in the top strip, with end ticks.
            let (u0, v0) = (self.origin_px.0.round() as i32, (self.origin_px.1 * 0.7).round() as i32);
            let u1 = u0 + (1000.0 * self.scale).round() as i32;
            let white = ShapeStyle::from(&WHITE).stroke_width(2);
            root.draw(&PathElement::new(vec![(u0, v0), (u1, v0)], white)).map_err(|e| err(&e))?;
            for u in [u0, u1] {
                root.draw(&PathElement::new(vec![(u, v0 - 4), (u, v0 + 3)], white)).map_err(|e| err(&e))?;
            }
            if text {
                let style = ("sans-serif", 12).into_font().color(&WHITE);
                root.draw(&Text::new("1000 mm", (u1 + 6, v0 - 7), style)).map_err(|e| err(&e))?;
            }
            let col = |c: [u8; 3]| RGBColor(c[0], c[1], c[2]);
            let path = |pts: Vec<(i32, i32)>, colour: RGBColor| {
                if pts.len() < 2 {
                    return Ok(());
                }
                root.draw(&PathElement::new(pts, ShapeStyle::from(&colour).stroke_width(2))).map_err(|e| err(&e))
            };
            path(ball_path.iter().map(|b| p(b[0], b[1])).collect(), col(BALL_PATH_COLOUR))?;
            path(robot_path.iter().map(|r| p(r.x, r.y)).collect(), col(ROBOT_PATH_COLOUR))?;
            if let Some(r) = robot_path.last() {
                let centre = p(r.x, r.y);
                let rad = self.radius(self.robot_r);
                root.draw(&Circle::new(centre, rad, c.robot.filled())).map_err(|e| err(&e))?;
                // Heading tick from half the radius to beyond the rim; the centre stays robot-coloured.
                let (dx, dy) = (r.heading.cos(), -r.heading.sin());
                let at = |k: f64| (centre.0 + (k * dx).round() as i32, centre.1 + (k * dy).round() as i32);
                let tick = ShapeStyle::from(&col(HEADING_COLOUR)).stroke_width(2);
                root.draw(&PathElement::new(vec![at(0.5 * rad as f64), at(rad as f64 + 5.0)], tick))
                    .map_err(|e| err(&e))?;
            }
            if let Some(b) = ball_path.last() {
                root.draw(&Circle::new(p(b[0], b[1]), self.radius(self.ball_r), c.ball.filled()))
                    .map_err(|e| err(&e))?;
            }
            root.present().map_err(|e| err(&e))?;
        }
        Ok(img)
    }
}
