//! Ground truth for a frame, from the analytic model (never from the renderer):
//! where the ball and the goal-mouth centre project (docs/design.md §2 eq. 1), whether
//! they are in view, and the **analytic masks** of the ball and the goal
//! (docs/design.md §5): every pixel centre back-projected through the inverse of eq. 1,
//! intersected with the ball sphere (the robot body occluding) or the goal's
//! painted inside faces (floor, ball and robot occluding).

use nalgebra::{Vector2, Vector3};
use serde::{Deserialize, Serialize};

use crate::geometry::{Pose, image_polar, ray_cylinder, ray_sphere, wrap_pi};
use crate::optics::{Optics, ray_to_world};
use crate::scene::Scene;

/// Projection of one scene point.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PointLabel {
    /// Column (px, continuous; pixel `i` covers `[i, i+1)`).
    pub u: f64,
    /// Row (px, continuous).
    pub v: f64,
    /// Distance from the image centre (px).
    pub r_px: f64,
    /// Angle counter-clockwise from image-up (deg), in (−180, 180].
    pub theta_deg: f64,
    /// Inside the image and within the mirror rim.
    pub in_frame: bool,
    /// The line of sight from the mirror focus is blocked by the robot body.
    pub hidden_by_robot: bool,
    /// `in_frame && !hidden_by_robot`.
    pub visible: bool,
}

/// The analytic ball mask, summarised.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct MaskStats {
    /// Pixels whose centre ray hits the ball (px).
    pub area_px: u32,
    /// Centroid of those pixel centres (px); (0, 0) when empty.
    pub centroid_u: f64,
    pub centroid_v: f64,
    /// Polar form of the centroid about the image centre (px, deg).
    pub centroid_r_px: f64,
    pub centroid_theta_deg: f64,
}

/// Robot pose in the labels file.
#[derive(Debug, Clone, Copy, PartialEq, Serialize, Deserialize)]
pub struct PoseLabel {
    pub x_mm: f64,
    pub y_mm: f64,
    pub heading_deg: f64,
}

/// Everything known about a rendered frame.
#[derive(Debug, Clone, PartialEq, Serialize, Deserialize)]
pub struct FrameLabels {
    pub width_px: u32,
    pub height_px: u32,
    pub focal_mm: f64,
    pub robot: PoseLabel,
    /// Ball centre on the floor, world (mm).
    pub ball_world_mm: [f64; 2],
    /// Ground distance robot centre → ball centre (mm).
    pub ball_distance_mm: f64,
    /// Projection of the ball centre.
    pub ball: PointLabel,
    /// The ball's analytic mask (compare blob centroids with this, not with `ball`).
    pub ball_mask: MaskStats,
    /// Projection of the goal-mouth centre `(0, 0, goal height / 2)`.
    pub goal: PointLabel,
    /// The goal's analytic mask (its painted inside, the ball and the robot
    /// occluding): compare goal-blob centroids with this; its direction is
    /// not `goal`'s off the goal's axis.
    pub goal_mask: MaskStats,
}

/// An angle (rad) in degrees, folded into (−180, 180].
fn wrap_deg(t: f64) -> f64 {
    wrap_pi(t).to_degrees()
}

/// Whether the straight line from `o` (the mirror focus, or the mirror
/// point that sees `p`; world mm) to `p` passes through the robot body first.
fn hidden_by_robot(scene: &Scene, o: Vector3<f64>, pose: &Pose, p: Vector3<f64>) -> bool {
    let d = p - o;
    let dist = d.norm();
    let d = d / dist;
    ray_cylinder(o, d, Vector2::new(pose.x, pose.y), scene.robot.radius_mm, scene.robot.height_mm)
        .is_some_and(|t| t < dist)
}

/// Label of a world point (mm).
pub fn point_label(scene: &Scene, cam: &impl Optics, pose: &Pose, p: Vector3<f64>) -> Option<PointLabel> {
    let (ip, from) = cam.project_world(pose, p)?;
    let (w, h) = cam.size();
    let in_frame = ip.within_rim && ip.in_frame(w, h);
    let hidden = hidden_by_robot(scene, from, pose, p);
    Some(PointLabel {
        u: ip.u,
        v: ip.v,
        r_px: ip.r_px,
        theta_deg: wrap_deg(ip.theta),
        in_frame,
        hidden_by_robot: hidden,
        visible: in_frame && !hidden,
    })
}

/// Calls `f(i, j, o, d)` for every pixel centre of the box `[i0, i1) × [j0, j1)`
/// that sees the mirror, with its world-frame ray (origin, unit direction):
/// from the mirror focus along the inverse of eq. 1 where eq. 1 holds.
fn for_each_ray(
    cam: &impl Optics,
    pose: &Pose,
    bbox: (u32, u32, u32, u32),
    mut f: impl FnMut(u32, u32, Vector3<f64>, Vector3<f64>),
) {
    let (i0, i1, j0, j1) = bbox;
    let sc = pose.heading.sin_cos();
    for j in j0..j1 {
        for i in i0..i1 {
            if let Some(ray) = cam.robot_ray(i as f64 + 0.5, j as f64 + 0.5) {
                let (o, d) = ray_to_world(pose, sc, ray);
                f(i, j, o, d);
            }
        }
    }
}

/// Whether the ray `o + t d` (world mm) meets the ball before the robot body.
fn ball_first(scene: &Scene, pose: &Pose, o: Vector3<f64>, d: Vector3<f64>, centre: Vector3<f64>) -> bool {
    let Some(tb) = ray_sphere(o, d, centre, scene.ball.radius_mm) else {
        return false;
    };
    !ray_cylinder(o, d, Vector2::new(pose.x, pose.y), scene.robot.radius_mm, scene.robot.height_mm)
        .is_some_and(|tr| tr < tb)
}

/// Whether the ray `o + t d` (world mm) first meets a painted (inside) face of
/// the goal, before the floor, the ball, the robot body or an outside face.
pub(crate) fn goal_inside_first(
    scene: &Scene,
    pose: &Pose,
    o: Vector3<f64>,
    d: Vector3<f64>,
    ball: Option<Vector3<f64>>,
) -> bool {
    let (gw, gd, gh) = (scene.goal.width_mm / 2.0, scene.goal.depth_mm, scene.goal.height_mm);
    // Nearest goal face and whether it shows its inside.
    let mut best: Option<(f64, bool)> = None;
    let mut consider = |t: f64, inside: bool| {
        if t > 0.0 && best.is_none_or(|(bt, _)| t < bt) {
            best = Some((t, inside));
        }
    };
    if d.y.abs() > 1e-12 {
        let t = (-gd - o.y) / d.y;
        let p = o + t * d;
        if p.x.abs() <= gw && (0.0..=gh).contains(&p.z) {
            consider(t, o.y > -gd);
        }
    }
    if d.x.abs() > 1e-12 {
        // Each side wall shows its inside to a viewer on the axis side of its
        // own plane (from beside the goal, the far wall's inside is seen
        // through the mouth).
        for (xw, inside) in [(-gw, o.x > -gw), (gw, o.x < gw)] {
            let t = (xw - o.x) / d.x;
            let p = o + t * d;
            if (-gd..=0.0).contains(&p.y) && (0.0..=gh).contains(&p.z) {
                consider(t, inside);
            }
        }
    }
    if d.z.abs() > 1e-12 {
        let t = (gh - o.z) / d.z;
        let p = o + t * d;
        if p.x.abs() <= gw && (-gd..=0.0).contains(&p.y) {
            consider(t, o.z < gh);
        }
    }
    let Some((tg, inside)) = best else {
        return false;
    };
    if !inside {
        return false;
    }
    let floor = d.z < 0.0 && -o.z / d.z < tg;
    let by_ball = ball.is_some_and(|c| ray_sphere(o, d, c, scene.ball.radius_mm).is_some_and(|t| t < tg));
    let by_robot = ray_cylinder(o, d, Vector2::new(pose.x, pose.y), scene.robot.radius_mm, scene.robot.height_mm)
        .is_some_and(|t| t < tg);
    !(floor || by_ball || by_robot)
}

/// Moments of an analytic mask, accumulated without a per-pixel image.
#[derive(Debug, Clone, Copy, PartialEq, Default)]
pub struct MaskMoments {
    /// Pixels in the mask (px).
    pub count: u32,
    /// Centroid of their pixel centres (px); (0, 0) when empty.
    pub centroid: (f64, f64),
    /// Smallest distance of a pixel centre from the image centre (px); 0 when empty.
    pub min_radius: f64,
}

fn moments(
    cam: &impl Optics,
    pose: &Pose,
    bbox: (u32, u32, u32, u32),
    mut hit: impl FnMut(Vector3<f64>, Vector3<f64>) -> bool,
) -> MaskMoments {
    let (cx, cy) = cam.centre();
    let (mut n, mut su, mut sv, mut rmin) = (0u32, 0.0, 0.0, f64::INFINITY);
    for_each_ray(cam, pose, bbox, |i, j, o, d| {
        if hit(o, d) {
            let (u, v) = (i as f64 + 0.5, j as f64 + 0.5);
            n += 1;
            su += u;
            sv += v;
            rmin = rmin.min((u - cx).hypot(v - cy));
        }
    });
    if n == 0 {
        return MaskMoments::default();
    }
    MaskMoments { count: n, centroid: (su / n as f64, sv / n as f64), min_radius: rmin }
}

/// Moments of the analytic ball mask (see [`ball_mask`]).
pub fn ball_moments(scene: &Scene, cam: &impl Optics, pose: &Pose, ball: [f64; 2]) -> MaskMoments {
    let centre = Vector3::new(ball[0], ball[1], scene.ball.radius_mm);
    let (w, h) = cam.size();
    let bbox = ball_bbox(cam, pose, centre, scene.ball.radius_mm).unwrap_or((0, w, 0, h));
    moments(cam, pose, bbox, |o, d| ball_first(scene, pose, o, d, centre))
}

/// Moments of the analytic goal mask: pixels whose centre ray first meets a
/// painted inside face of the goal (the floor, ball, robot and the goal's
/// outside faces occlude).
pub fn goal_moments(scene: &Scene, cam: &impl Optics, pose: &Pose, ball: [f64; 2]) -> MaskMoments {
    let centre = Vector3::new(ball[0], ball[1], scene.ball.radius_mm);
    let (w, h) = cam.size();
    let bbox = goal_bbox(scene, cam, pose).unwrap_or((0, w, 0, h));
    moments(cam, pose, bbox, |o, d| goal_inside_first(scene, pose, o, d, Some(centre)))
}

/// The analytic goal mask: `mask[j * W + i]` is true where pixel `(i, j)`'s
/// centre ray first meets a painted inside face of the goal (see
/// [`goal_moments`]); the ball occludes when given.
pub fn goal_mask(scene: &Scene, cam: &impl Optics, pose: &Pose, ball: Option<[f64; 2]>) -> Vec<bool> {
    let (w, h) = cam.size();
    let ball = ball.map(|b| Vector3::new(b[0], b[1], scene.ball.radius_mm));
    let bbox = goal_bbox(scene, cam, pose).unwrap_or((0, w, 0, h));
    mask(cam, pose, bbox, |o, d| goal_inside_first(scene, pose, o, d, ball))
}

/// The analytic ball mask: `mask[j * W + i]` is true where pixel `(i, j)`'s
/// centre ray hits the ball before the robot body.
pub fn ball_mask(scene: &Scene, cam: &impl Optics, pose: &Pose, ball: [f64; 2]) -> Vec<bool> {
    let (w, h) = cam.size();
    let centre = Vector3::new(ball[0], ball[1], scene.ball.radius_mm);
    let bbox = ball_bbox(cam, pose, centre, scene.ball.radius_mm).unwrap_or((0, w, 0, h));
    mask(cam, pose, bbox, |o, d| ball_first(scene, pose, o, d, centre))
}

/// The full-image mask (`[j * W + i]`) of the pixels in `bbox` whose centre
/// ray `hit` accepts; the sibling of [`moments`].
fn mask(
    cam: &impl Optics,
    pose: &Pose,
    bbox: (u32, u32, u32, u32),
    mut hit: impl FnMut(Vector3<f64>, Vector3<f64>) -> bool,
) -> Vec<bool> {
    let (w, h) = cam.size();
    let mut mask = vec![false; (w * h) as usize];
    for_each_ray(cam, pose, bbox, |i, j, o, d| mask[(j * w + i) as usize] = hit(o, d));
    mask
}

/// Image bounding box of the goal box: projections of points along its 12
/// edges (its silhouette is made of them), grown by 2 px. `None` when a point
/// has no image.
fn goal_bbox(scene: &Scene, cam: &impl Optics, pose: &Pose) -> Option<(u32, u32, u32, u32)> {
    let (gw, gd, gh) = (scene.goal.width_mm / 2.0, scene.goal.depth_mm, scene.goal.height_mm);
    let corner = |k: u32| {
        Vector3::new(
            if k & 1 == 0 { -gw } else { gw },
            if k & 2 == 0 { -gd } else { 0.0 },
            if k & 4 == 0 { 0.0 } else { gh },
        )
    };
    const STEPS: usize = 16;
    // The 12 edges: corner pairs that differ in one coordinate bit.
    let edges =
        (0..8u32).flat_map(|a| [1u32, 2, 4].into_iter().filter(move |bit| a & bit == 0).map(move |bit| (a, a | bit)));
    let points = edges.flat_map(move |(a, b)| {
        let (p, q) = (corner(a), corner(b));
        (0..=STEPS).map(move |k| p + (q - p) * (k as f64 / STEPS as f64))
    });
    bbox_of(cam, pose, points)
}

/// Pixel box `[i0, i1) × [j0, j1)` around the projections of `points`
/// (world mm), grown by 2 px and clipped to the image; `None` when a point
/// has no image.
fn bbox_of(cam: &impl Optics, pose: &Pose, points: impl Iterator<Item = Vector3<f64>>) -> Option<(u32, u32, u32, u32)> {
    let (mut u0, mut u1, mut v0, mut v1) = (f64::MAX, f64::MIN, f64::MAX, f64::MIN);
    for p in points {
        let (ip, _) = cam.project_world(pose, p)?;
        u0 = u0.min(ip.u);
        u1 = u1.max(ip.u);
        v0 = v0.min(ip.v);
        v1 = v1.max(ip.v);
    }
    let (w, h) = cam.size();
    let (w, h) = (w as f64, h as f64);
    let clamp = |x: f64, hi: f64| x.clamp(0.0, hi) as u32;
    Some((clamp(u0 - 2.0, w), clamp(u1 + 3.0, w), clamp(v0 - 2.0, h), clamp(v1 + 3.0, h)))
}

/// Pixel bounding box `[i0, i1) × [j0, j1)` that holds the ball's image:
/// the projections of a dense set of points on the sphere, grown by 2 px
/// (the largest gap between neighbouring projected samples is well under
/// that at any focal length in range). `None` when a point has no image.
fn ball_bbox(cam: &impl Optics, pose: &Pose, centre: Vector3<f64>, radius: f64) -> Option<(u32, u32, u32, u32)> {
    const N: usize = 12;
    let points = (0..=N).flat_map(move |a| {
        let polar = std::f64::consts::PI * a as f64 / N as f64;
        (0..2 * N).map(move |b| {
            let az = std::f64::consts::PI * b as f64 / N as f64;
            centre + radius * Vector3::new(polar.sin() * az.cos(), polar.sin() * az.sin(), polar.cos())
        })
    });
    bbox_of(cam, pose, points)
}

/// Area and centroid of a pixel mask.
pub fn mask_stats(mask: &[bool], width: u32, height: u32) -> MaskStats {
    let (mut n, mut su, mut sv) = (0u32, 0.0, 0.0);
    for (k, _) in mask.iter().enumerate().filter(|(_, m)| **m) {
        n += 1;
        su += (k as u32 % width) as f64 + 0.5;
        sv += (k as u32 / width) as f64 + 0.5;
    }
    let centroid = if n > 0 { (su / n as f64, sv / n as f64) } else { (0.0, 0.0) };
    MaskStats::from_moments(&MaskMoments { count: n, centroid, min_radius: 0.0 }, width, height)
}

impl MaskStats {
    /// The summary of a mask with moments `m` in an image `width`×`height`
    /// px.
    pub fn from_moments(m: &MaskMoments, width: u32, height: u32) -> Self {
        let (u, v) = if m.count > 0 { m.centroid } else { (0.0, 0.0) };
        let (r, theta) =
            if m.count > 0 { image_polar(u - width as f64 / 2.0, v - height as f64 / 2.0) } else { (0.0, 0.0) };
        MaskStats {
            area_px: m.count,
            centroid_u: u,
            centroid_v: v,
            centroid_r_px: r,
            centroid_theta_deg: theta.to_degrees(),
        }
    }
}

/// All labels of the frame a robot at `pose` sees of a ball at `ball` (mm).
pub fn frame_labels(
    scene: &Scene,
    pose: &Pose,
    ball: [f64; 2],
    focal: f64,
) -> Result<FrameLabels, crate::scene::SceneError> {
    let cam = scene.optics(focal)?;
    let masks = (ball_moments(scene, &cam, pose, ball), goal_moments(scene, &cam, pose, ball));
    frame_labels_with(scene, pose, ball, focal, &masks)
}

/// [`frame_labels`] with the ball's and the goal's mask moments given
/// (`masks`, for example from the closed-form [`crate::oracle::Oracle`],
/// which counts the same pixels): the projections are computed here.
pub fn frame_labels_with(
    scene: &Scene,
    pose: &Pose,
    ball: [f64; 2],
    focal: f64,
    masks: &(MaskMoments, MaskMoments),
) -> Result<FrameLabels, crate::scene::SceneError> {
    let cam = scene.optics(focal)?;
    let ball_p = Vector3::new(ball[0], ball[1], scene.ball.radius_mm);
    let goal_p = Vector3::new(0.0, 0.0, scene.goal.height_mm / 2.0);
    let off = PointLabel {
        u: 0.0,
        v: 0.0,
        r_px: 0.0,
        theta_deg: 0.0,
        in_frame: false,
        hidden_by_robot: false,
        visible: false,
    };
    let (w, h) = cam.size();
    Ok(FrameLabels {
        width_px: w,
        height_px: h,
        focal_mm: focal,
        robot: PoseLabel { x_mm: pose.x, y_mm: pose.y, heading_deg: pose.heading.to_degrees() },
        ball_world_mm: ball,
        ball_distance_mm: pose.ground_distance(Vector2::new(ball[0], ball[1])),
        ball: point_label(scene, &cam, pose, ball_p).unwrap_or(off),
        ball_mask: MaskStats::from_moments(&masks.0, w, h),
        goal: point_label(scene, &cam, pose, goal_p).unwrap_or(off),
        goal_mask: MaskStats::from_moments(&masks.1, w, h),
    })
}
