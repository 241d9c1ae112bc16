//! Where the goal mouth is, from the goal's blue pixels and the camera model.
//!
//! The goal feature of the paper is the direction of the blue blob's
//! centroid, and that is not the direction of the goal-mouth centre: the
//! blob is the inside seen through the mouth, and off the goal's axis its
//! centroid leans towards the farther side wall (a median 7.4° over the
//! keeper's area on the default field). With the camera model and the goal's
//! size known (the scene), the mouth itself can be found:
//!
//! - The blue region's angular extent is bounded by the two posts, the only
//!   way into the goal, so its ends are the posts' azimuths. The angle `Δ`
//!   between them puts the robot on a circular arc through both posts (the
//!   inscribed-angle locus), and for each point of that arc the heading
//!   follows from the posts' azimuths: one unknown is left, the place `t` on
//!   the arc (how obliquely the goal is seen).
//! - For each `t` the analytic goal mask of that pose (pixel centres
//!   back-projected, docs/design.md §5) is compared with the blue pixels; the `t` with
//!   the fewest disagreeing pixels wins (pixels of the ball's colour, which
//!   may hide the goal, are left out of the count).
//!
//! The answer is the mouth centre's direction in the image (docs/design.md §5
//! convention), its ground distance, and the robot's pose in the goal's
//! frame. Where the frame cuts the goal at one end of its extent, the post
//! there is searched for beyond the frame (up to 60° further); the mirror's
//! rim, which cuts the top of a near goal, is part of the masks.
//!
//! Image angles are bearings only for a radial camera (a coaxial mirror).
//! For any other (a misaligned mirror) the posts' first bearings are read
//! from the rays of the region's end pixels, and the search runs on
//! bearings; the masks compared are the camera's own ([`Optics`]) either way.

use std::f64::consts::{PI, TAU};
use std::path::Path;

use serde::Serialize;

use crate::geometry::{Pose, image_polar, wrap_pi as wrap};
use crate::labels::goal_inside_first;
use crate::optics::{Optics, ray_to_world};
use crate::perception::{Colour, Features, ImageView, PerceptionError, Segmenter};
use crate::scene::Scene;

/// What can go wrong in the goal fit.
#[derive(Debug, thiserror::Error)]
#[non_exhaustive]
pub enum GoalFitError {
    /// The segmenter had no frame to take the goal's pixels from.
    #[error(transparent)]
    Perception(#[from] PerceptionError),
    /// A mask does not hold one value per pixel of the camera's image.
    #[error("goal fit: a mask of {got} values for a {width}x{height} px image; give one value per pixel")]
    MaskSize {
        /// Values given.
        got: usize,
        /// Image width (px).
        width: u32,
        /// Image height (px).
        height: u32,
    },
    /// The scene does not fit the image or the focal length.
    #[error(transparent)]
    Scene(#[from] crate::scene::SceneError),
    /// A fit about a centre other than the image middle.
    #[error("--focal and --centre together: the camera model's principal point is the image middle; drop --centre")]
    CentreWithFocal,
}

/// The fitted goal mouth.
#[derive(Debug, Clone, Copy, PartialEq, Serialize)]
pub struct GoalFit {
    /// Direction of the goal-mouth centre about the image centre,
    /// counter-clockwise from image-up, in (−180, 180] (deg): for a camera
    /// that is not radial, where the mouth's centre at half the goal's
    /// height is seen.
    pub centre_theta_deg: f64,
    /// Ground distance robot centre → goal-mouth centre (mm).
    pub centre_distance_mm: f64,
    /// The robot's pose in the goal's frame (docs/design.md §1 world frame):
    /// x (mm), y (mm), heading (deg, counter-clockwise from +x, in (−180, 180]).
    pub robot: [f64; 3],
    /// Disagreeing pixels of the best fit over the blue pixels (0 is a
    /// perfect fit, at most [`MAX_MISFIT`]; unitless).
    pub misfit: f64,
}

/// Fewest blue pixels the fit works with.
const MIN_PIXELS: usize = 8;
/// Largest misfit of an answer: above it no goal pose explains the blue
/// pixels (measured on rendered frames: ≤ 0.31 for fits within 5°, σ = 10
/// and goals cut by the frame included).
pub const MAX_MISFIT: f64 = 0.5;
/// Largest angle (rad, 2°) by which a post is put beyond its outermost pixel
/// centre, so that a blue pixel next to the image centre cannot widen the
/// extent much.
const MAX_HALF_PIXEL: f64 = 2.0 * PI / 180.0;
/// Places tried along the arc at first.
const COARSE: usize = 96;
/// Values tried per parameter and round of the refinement, and the rounds.
const FINE: usize = 12;
const ROUNDS: usize = 4;
/// How far beyond the blue region's end a post may be hidden (rad, 8°), and
/// how far out of the frame where the frame cuts that end (rad, 60°).
const HIDDEN: f64 = 8.0 * PI / 180.0;
const CUT: f64 = 60.0 * PI / 180.0;

/// One candidate: the bearings (robot frame; the image angles for a radial
/// camera) of the posts at x = +w/2 (`theta_a`) and x = −w/2 (`theta_b`,
/// rad, `theta_a > theta_b`), and the place `t` (rad) on the arc where the
/// posts are that far apart (0: on the goal's axis).
#[derive(Debug, Clone, Copy)]
struct Params {
    t: f64,
    theta_a: f64,
    theta_b: f64,
}

impl Params {
    fn delta(&self) -> f64 {
        self.theta_a - self.theta_b
    }
}

/// A candidate's misfit (px), parameters and pose.
type Candidate = (usize, Params, Pose);

/// The robot pose of a candidate (goal mouth posts at (±gw, 0) mm), `None`
/// off the arc's part in front of the goal line.
fn pose_at(gw: f64, p: Params) -> Option<Pose> {
    let delta = p.delta();
    if !(delta > 0.0 && delta < PI) {
        return None;
    }
    let (rho, yc) = (gw / delta.sin(), gw / delta.tan());
    let (x, y) = (rho * p.t.sin(), yc + rho * p.t.cos());
    if y.is_nan() || y <= 0.0 {
        return None; // behind the goal line (the posts' order would flip), or a NaN size
    }
    // Heading: world azimuth of each post minus its bearing.
    let ha = (-y).atan2(gw - x) - p.theta_a;
    let hb = (-y).atan2(-gw - x) - p.theta_b;
    Some(Pose::new(x, y, wrap(hb + wrap(ha - hb) / 2.0)))
}

/// Fits the goal mouth to the image's goal-coloured pixels `blue` (row-major,
/// one per pixel of `cam`'s sensor), not counting pixels where `ignore` is
/// true (the ball's colour). `Ok(None)` when there are fewer than 8 blue
/// pixels, when they span half a turn or more about the image centre, or when
/// no pose explains them (misfit above [`MAX_MISFIT`]).
pub fn fit_goal(
    scene: &Scene,
    cam: &impl Optics,
    blue: &[bool],
    ignore: &[bool],
) -> Result<Option<GoalFit>, GoalFitError> {
    let (w, h) = cam.size();
    let n = (w * h) as usize;
    for m in [blue, ignore] {
        if m.len() != n {
            return Err(GoalFitError::MaskSize { got: m.len(), width: w, height: h });
        }
    }
    let (cx, cy) = cam.centre();

    // The blue pixel centres: (θ, r), those on the image border, and their
    // bounding box.
    let (mut polar, mut on_border) = (Vec::new(), Vec::new());
    let (mut u0, mut u1, mut v0, mut v1) = (w, 0, h, 0);
    for (k, _) in blue.iter().enumerate().filter(|(_, b)| **b) {
        let (i, j) = (k as u32 % w, k as u32 / w);
        let (dx, dy) = (f64::from(i) + 0.5 - cx, f64::from(j) + 0.5 - cy);
        let (r, theta) = image_polar(dx, dy);
        // The mirror's rim may cut the goal's top (a near goal rises above
        // the mirror's view): the masks model that. The frame may cut the
        // goal too, and with it a post: noted per end below.
        if i == 0 || j == 0 || i == w - 1 || j == h - 1 {
            on_border.push((theta, r));
        }
        polar.push((theta, r));
        (u0, u1, v0, v1) = (u0.min(i), u1.max(i), v0.min(j), v1.max(j));
    }
    if polar.len() < MIN_PIXELS {
        return Ok(None);
    }
    let Some(ends) = extent(&mut polar) else {
        return Ok(None);
    };
    // Where the frame cuts the blue region at one of its ends, the post there
    // may be anywhere beyond, out of the frame: up to `CUT` further.
    let cut = |end: f64, slack: f64| on_border.iter().any(|&(t, _): &(f64, f64)| wrap(t - end).abs() <= 2.0 * slack);
    let (mut out_a, mut out_b) = (
        if cut(ends.theta_a, ends.slack_a) { CUT } else { HIDDEN },
        if cut(ends.theta_b, ends.slack_b) { CUT } else { HIDDEN },
    );
    let radial = cam.radial();
    let ends = if radial { Some((ends, false)) } else { to_bearings(cam, ends) };
    let Some((ends, mirrored)) = ends else {
        return Ok(None);
    };
    if mirrored {
        (out_a, out_b) = (out_b, out_a);
    }

    // The window compared: the blue box grown by a third of its size, where
    // a wrong pose's goal would spill over.
    let (gu, gv) = ((u1 - u0) / 3 + 4, (v1 - v0) / 3 + 4);
    let (i0, i1, j0, j1) = (u0.saturating_sub(gu), (u1 + gu + 1).min(w), v0.saturating_sub(gv), (v1 + gv + 1).min(h));
    // Rays of the window's pixel centres in the robot frame (origin on the
    // mirror, or its focus; direction), with whether the pixel is blue;
    // ignored pixels are left out.
    let mut rays = Vec::new();
    for j in j0..j1 {
        for i in i0..i1 {
            let k = (j * w + i) as usize;
            if ignore[k] {
                continue;
            }
            let ray = cam.robot_ray(f64::from(i) + 0.5, f64::from(j) + 0.5);
            rays.push((ray, blue[k]));
        }
    }

    let gw = scene.goal.width_mm / 2.0;
    let misfit = |pose: &Pose| -> usize {
        let sc = pose.heading.sin_cos();
        rays.iter()
            .filter(|(ray, is_blue)| {
                let hit = ray.is_some_and(|ray| {
                    let (o, d) = ray_to_world(pose, sc, ray);
                    goal_inside_first(scene, pose, o, d, None)
                });
                hit != *is_blue
            })
            .count()
    };
    let eval = |p: Params| pose_at(gw, p).map(|pose| (misfit(&pose), p, pose));
    let better = |a: Option<Candidate>, b: Option<Candidate>| match (a, b) {
        (Some(a), Some(b)) => Some(if b.0 < a.0 { b } else { a }),
        (a, b) => a.or(b),
    };
    // Coarse: along the arc the measured post angles give.
    let p0 = Params { t: 0.0, theta_a: ends.theta_a, theta_b: ends.theta_b };
    let t_max = PI - p0.delta();
    let step = 2.0 * t_max / COARSE as f64;
    let mut best = (0..COARSE).map(|k| eval(Params { t: -t_max + (k as f64 + 0.5) * step, ..p0 })).fold(None, better);
    // Then in turn, in rounds of shrinking steps: each post angle, and the
    // place on the arc. A post may lie up to `HIDDEN` beyond the blue
    // region's end (a side wall seen edge-on leaves a sliver thinner than a
    // pixel), never more than 1.5 px inside it; where the frame cuts it, up
    // to `CUT` beyond (above).
    let a_range = (ends.theta_a - ends.slack_a, ends.theta_a + out_a);
    let b_range = (ends.theta_b - out_b, ends.theta_b + ends.slack_b);
    let mut half = [out_a, out_b, step];
    for _ in 0..ROUNDS {
        let Some((_, p, _)) = best else { break };
        // Samples clamped onto a bound are tried once.
        let around = |x: f64, half: f64, (lo, hi): (f64, f64)| {
            let mut v: Vec<f64> =
                (0..=FINE).map(|k| (x - half + 2.0 * half * k as f64 / FINE as f64).clamp(lo, hi)).collect();
            v.dedup();
            v.into_iter()
        };
        let unbounded = (f64::NEG_INFINITY, f64::INFINITY);
        best = around(p.theta_a, half[0], a_range).map(|theta_a| eval(Params { theta_a, ..p })).fold(best, better);
        let p = best.map_or(p, |b| b.1);
        best = around(p.theta_b, half[1], b_range).map(|theta_b| eval(Params { theta_b, ..p })).fold(best, better);
        let p = best.map_or(p, |b| b.1);
        best = around(p.t, half[2], unbounded).map(|t| eval(Params { t, ..p })).fold(best, better);
        half = half.map(|x| x / 3.0);
    }
    let Some((m, _, pose)) = best else {
        return Ok(None);
    };
    let misfit = m as f64 / polar.len() as f64;
    if misfit > MAX_MISFIT {
        return Ok(None);
    }
    let (mx, my) = (-pose.x, -pose.y); // robot → mouth centre (0, 0), world
    let mut centre = wrap(my.atan2(mx) - pose.heading);
    if !radial {
        let mid = nalgebra::Vector3::new(0.0, 0.0, scene.goal.height_mm / 2.0);
        if let Some((ip, _)) = cam.project_world(&pose, mid) {
            centre = image_polar(ip.u - cx, ip.v - cy).1;
        }
    }
    Ok(Some(GoalFit {
        centre_theta_deg: centre.to_degrees(),
        centre_distance_mm: mx.hypot(my),
        robot: [pose.x, pose.y, pose.heading.to_degrees()],
        misfit,
    }))
}

/// [`fit_goal`] on the last frame of `seg` (whose features are `f`): the goal's
/// pixels are its components of at least a quarter of the kept one's area
/// (both halves where the robot body cuts the goal in two, not the specks
/// that noise makes on the bluish robot body), and ball-coloured pixels are
/// left out. `Ok(None)` also when no goal is visible.
pub fn fit_segmented(
    scene: &Scene,
    cam: &impl Optics,
    seg: &Segmenter,
    f: &Features,
) -> Result<Option<GoalFit>, GoalFitError> {
    if !f.goal.blob.visible {
        return Ok(None);
    }
    let min = (f.goal.blob.area_px / 4).max(seg.config().min_area_px);
    let blue = seg.colour_mask(Colour::Goal, min)?;
    let red = seg.colour_mask(Colour::Ball, 1)?;
    fit_goal(scene, cam, &blue, &red)
}

/// Where the posts are seen: the blue region's angular extent.
#[derive(Debug, Clone, Copy)]
struct Ends {
    /// Counter-clockwise end (rad): the post at x = +w/2.
    theta_a: f64,
    /// Clockwise end (rad, < `theta_a`): the post at x = −w/2.
    theta_b: f64,
    /// The angle of 1.5 px at each end's radius (rad).
    slack_a: f64,
    slack_b: f64,
    /// The outermost pixel centre at each end, `(θ, r)` (rad, px).
    pixel_a: (f64, f64),
    pixel_b: (f64, f64),
}

/// `ends` as the posts' bearings (robot frame, rad) through `cam`: each end
/// pixel's ray's horizontal direction (its mirror point lies millimetres
/// from the axis, a post decimetres away), moved out by the same half pixel
/// as the image angle; the slacks stay (the image is near radial over a few
/// pixels). With whether the image is the bearings' mirror image (a camera
/// looking up): its ends then swap. `None` where an end pixel has no ray,
/// or the posts are half a turn apart or more.
fn to_bearings(cam: &impl Optics, ends: Ends) -> Option<(Ends, bool)> {
    let (cx, cy) = cam.centre();
    let at = |(theta, r): (f64, f64)| -> Option<f64> {
        let (s, c) = theta.sin_cos();
        let (_, d) = cam.robot_ray(cx - r * s, cy - r * c)?;
        Some(d.y.atan2(d.x))
    };
    let (ba, bb) = (at(ends.pixel_a)?, at(ends.pixel_b)?);
    // Each end's half pixel beyond its outermost centre, outwards.
    let (ea, eb) = (wrap(ends.theta_a - ends.pixel_a.0), wrap(ends.theta_b - ends.pixel_b.0));
    // A camera whose image is the mirror image of the bearings (one looking
    // up) turns the image's counter-clockwise end into the clockwise one.
    let mirrored = wrap(ba - bb) < 0.0;
    let (a, theta_b, ends) = if mirrored {
        let swapped =
            Ends { slack_a: ends.slack_b, slack_b: ends.slack_a, pixel_a: ends.pixel_b, pixel_b: ends.pixel_a, ..ends };
        (bb - eb, ba - ea, swapped)
    } else {
        (ba + ea, bb + eb, ends)
    };
    // Unwrapped above the clockwise end, as the extent's angles are.
    let theta_a = theta_b + (a - theta_b).rem_euclid(TAU);
    (theta_a - theta_b < PI).then_some((Ends { theta_a, theta_b, ..ends }, mirrored))
}

/// The blue region's angular extent as the complement of the largest empty
/// gap between pixel centres, each end moved out by half a pixel (the posts
/// lie beyond the outermost pixel centres). `None` when it is not under π
/// (the robot would be inside the goal's mouth).
fn extent(polar: &mut [(f64, f64)]) -> Option<Ends> {
    polar.sort_by(|a, b| a.0.total_cmp(&b.0));
    let n = polar.len();
    // Gap after pixel k (to pixel k + 1, wrapping round).
    let gap = |k: usize| {
        let next = if k + 1 == n { polar[0].0 + TAU } else { polar[k + 1].0 };
        next - polar[k].0
    };
    let k = (0..n).max_by(|&a, &b| gap(a).total_cmp(&gap(b)))?;
    let (end, start) = (polar[k], polar[(k + 1) % n]);
    let half = |r: f64| (0.5 / r).min(MAX_HALF_PIXEL);
    let start_t = start.0 - half(start.1);
    let mut end_t = end.0 + half(end.1);
    while end_t <= start_t {
        end_t += TAU;
    }
    (end_t - start_t < PI).then_some(Ends {
        theta_a: end_t,
        theta_b: start_t,
        slack_a: 3.0 * half(end.1),
        slack_b: 3.0 * half(start.1),
        pixel_a: end,
        pixel_b: start,
    })
}

/// What `perceive` found: the segmenter's features and, with `--focal`,
/// the goal fit (JSON: the features' keys plus `goal_fit`).
#[derive(Debug, Clone, Serialize)]
pub struct Perception {
    #[serde(flatten)]
    pub features: Features,
    #[serde(skip_serializing_if = "Option::is_none")]
    pub goal_fit: Option<GoalFit>,
}

/// What `perceive` computes, on an image already in memory (any size, RGB
/// or RGBA): the segmenter with `scene`'s `[perception]` settings about
/// `centre` (px; the image middle when `None`), the mask PNG written to
/// `mask` when given, and with `focal` (mm) the goal-mouth fit.
pub fn perceive_image(
    scene: &Scene,
    img: ImageView<'_>,
    centre: Option<(f64, f64)>,
    focal: Option<f64>,
    mask: Option<&Path>,
) -> Result<Perception, GoalFitError> {
    check_centre_focal(centre, focal)?;
    let camera = match focal {
        Some(f) => Some(scene.check_focal(f).map(|()| f)?),
        None => None,
    };
    let mut seg = Segmenter::new(&scene.perception)?;
    // A calibrated camera's principal point, at the image's width.
    let centre = centre.or_else(|| scene.principal_point(img.width()));
    let features = seg.segment(img, centre)?;
    if let Some(m) = mask {
        seg.write_mask(m)?;
    }
    let goal_fit = match camera {
        Some(f) => {
            let cam = scene.resized(features.width_px, features.height_px)?.optics(f)?;
            fit_segmented(scene, &cam, &seg, &features)?
        }
        None => None,
    };
    Ok(Perception { features, goal_fit })
}

/// Refuses a goal fit (`focal`) about a centre other than the image middle.
pub fn check_centre_focal(centre: Option<(f64, f64)>, focal: Option<f64>) -> Result<(), GoalFitError> {
    if focal.is_some() && centre.is_some() {
        return Err(GoalFitError::CentreWithFocal);
    }
    Ok(())
}

#[cfg(test)]
mod tests {
    use super::*;
    use nalgebra::Vector3;

    use crate::labels::{goal_mask, point_label};

    fn label_theta(scene: &Scene, cam: &crate::geometry::OmniCamera, pose: &Pose) -> f64 {
        point_label(scene, cam, pose, Vector3::new(0.0, 0.0, scene.goal.height_mm / 2.0)).unwrap().theta_deg
    }

    /// The analytic goal mask itself as the observation: the fit recovers the
    /// pose it was made from, near and oblique included.
    #[test]
    fn recovers_the_pose_of_an_analytic_mask() {
        let scene = Scene::default().resized(320, 240).unwrap();
        let cam = scene.camera_at(10.0).unwrap();
        let none = vec![false; 320 * 240];
        for (x, y, hd) in [(0.0, 1500.0, 90.0), (-600.0, 700.0, 30.0), (500.0, 300.0, -20.0), (1800.0, 1200.0, 200.0)] {
            let pose = Pose::new(x, y, f64::to_radians(hd));
            let mask = goal_mask(&scene, &cam, &pose, None);
            let fit = fit_goal(&scene, &cam, &mask, &none).unwrap().expect("goal in view");
            let want = label_theta(&scene, &cam, &pose);
            let d = wrap((fit.centre_theta_deg - want).to_radians()).to_degrees();
            let dist = x.hypot(y);
            eprintln!(
                "({x}, {y}): θ {d:+.2}°, distance {:.0} vs {dist:.0} mm, misfit {:.3}",
                fit.centre_distance_mm, fit.misfit
            );
            assert!(d.abs() < 2.0, "({x}, {y}): centre direction off by {d:.2}°");
            assert!(
                (fit.centre_distance_mm - dist).abs() < 0.1 * dist,
                "({x}, {y}): distance {}",
                fit.centre_distance_mm
            );
            // The pose itself, heading folded into (−180, 180].
            let h = fit.robot[2];
            assert!(h > -180.0 && h <= 180.0, "heading {h}");
            let dh = wrap((h - hd).to_radians()).to_degrees();
            assert!(dh.abs() < 2.0 && (fit.robot[0] - x).hypot(fit.robot[1] - y) < 0.1 * dist, "{:?}", fit.robot);
        }
    }

    /// The shipped tilted mirror (1 mm off the axis, 2° tilt): its own
    /// analytic masks give back the poses they were made from, and the image
    /// angle at which the mouth's centre is seen, though its image angles
    /// are not its bearings.
    #[test]
    fn recovers_the_pose_through_a_misaligned_mirror() {
        let text = crate::scene::EXAMPLE_SCENES.iter().find(|(n, _)| *n == "hyperbolic-tilted").unwrap().1;
        let scene = Scene::from_toml(text, "hyperbolic-tilted").unwrap().resized(320, 240).unwrap();
        let cam = scene.optics(10.0).unwrap();
        assert!(!cam.radial());
        let none = vec![false; 320 * 240];
        let mut skew: f64 = 0.0;
        for (x, y, hd) in [(0.0, 1500.0, 90.0), (-600.0, 700.0, 30.0), (500.0, 300.0, -20.0), (1800.0, 1200.0, 200.0)] {
            let pose = Pose::new(x, y, f64::to_radians(hd));
            let mask = goal_mask(&scene, &cam, &pose, None);
            let fit = fit_goal(&scene, &cam, &mask, &none).unwrap().expect("goal in view");
            let mid = Vector3::new(0.0, 0.0, scene.goal.height_mm / 2.0);
            let want = point_label(&scene, &cam, &pose, mid).unwrap().theta_deg;
            // How far the image angle is from the bearing here.
            let bearing = wrap((-y).atan2(-x) - pose.heading).to_degrees();
            skew = skew.max(wrap((want - bearing).to_radians()).to_degrees().abs());
            let d = wrap((fit.centre_theta_deg - want).to_radians()).to_degrees();
            let dist = x.hypot(y);
            let dh = wrap((fit.robot[2] - hd).to_radians()).to_degrees();
            let off = (fit.robot[0] - x).hypot(fit.robot[1] - y);
            eprintln!(
                "({x}, {y}): θ {d:+.2}°, heading {dh:+.2}°, place off {off:.0} mm, misfit {:.3}, bearing vs image {:.2}°",
                fit.misfit,
                wrap((want - bearing).to_radians()).to_degrees()
            );
            // The coaxial test's bounds (`recovers_the_pose_of_an_analytic_mask`).
            assert!(d.abs() < 2.0, "({x}, {y}): centre direction off by {d:.2}°");
            assert!(dh.abs() < 2.0 && off < 0.1 * dist, "({x}, {y}): {:?}", fit.robot);
            assert!((fit.centre_distance_mm - dist).abs() < 0.1 * dist, "({x}, {y}): {}", fit.centre_distance_mm);
        }
        // The mirror's misalignment is seen: image angles are not bearings.
        assert!(skew > 0.5, "largest image-angle skew {skew:.2}°");
    }

    /// Zoomed in, the frame cuts the goal: the post beyond the frame is
    /// searched for, and the centre is still found.
    #[test]
    fn fits_a_goal_the_frame_cuts() {
        let scene = Scene::default().resized(320, 240).unwrap();
        let cam = scene.camera_at(17.0).unwrap();
        let pose = Pose::new(0.0, 1500.0, 90f64.to_radians());
        let mask = goal_mask(&scene, &cam, &pose, None);
        let on_border = (0..240).any(|j| mask[j * 320] || mask[j * 320 + 319])
            || mask[..320].iter().any(|b| *b)
            || mask[320 * 239..].iter().any(|b| *b);
        assert!(on_border, "the test wants a goal the frame cuts");
        let fit = fit_goal(&scene, &cam, &mask, &vec![false; 320 * 240]).unwrap().expect("a fit");
        let d = wrap((fit.centre_theta_deg - label_theta(&scene, &cam, &pose)).to_radians()).to_degrees();
        assert!(d.abs() < 2.0, "centre direction off by {d:.2}°");
    }

    /// Blue that no goal pose explains (a small square, a thin column) gets
    /// no answer rather than a confident-looking one.
    #[test]
    fn no_answer_for_blue_that_is_no_goal() {
        let scene = Scene::default().resized(320, 240).unwrap();
        let cam = scene.camera_at(10.0).unwrap();
        let none = vec![false; 320 * 240];
        let block = |u0: usize, v0: usize, w: usize, h: usize| {
            let mut m = vec![false; 320 * 240];
            for v in v0..v0 + h {
                m[v * 320 + u0..v * 320 + u0 + w].fill(true);
            }
            m
        };
        for (name, blue) in [("square", block(200, 30, 3, 3)), ("column", block(250, 60, 1, 40))] {
            let fit = fit_goal(&scene, &cam, &blue, &none).unwrap();
            assert!(fit.is_none(), "{name}: {fit:?}");
        }
    }

    #[test]
    fn too_few_pixels_or_masks_of_the_wrong_size() {
        let scene = Scene::default().resized(160, 120).unwrap();
        let cam = scene.camera_at(10.0).unwrap();
        let mut blue = vec![false; 160 * 120];
        blue[200..205].fill(true);
        assert!(fit_goal(&scene, &cam, &blue, &vec![false; 160 * 120]).unwrap().is_none());
        let e = fit_goal(&scene, &cam, &blue, &[false; 3]).unwrap_err();
        assert!(e.to_string().contains("160x120"), "{e}");
    }
}
