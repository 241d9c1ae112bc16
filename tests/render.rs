//! The GPU renderer held against the analytic model of docs/design.md §2 (never against
//! itself): ball masks, horizon and rim radii, orientation, the single
//! viewpoint, determinism.

mod common;

use omni_keeper::geometry::Pose;
use omni_keeper::labels::{ball_mask, goal_mask, mask_stats};
use omni_keeper::render::{FrameSpec, RenderedFrame, Renderer, object_id};
use omni_keeper::scene::Scene;

fn scene_1spp() -> Scene {
    let mut s = Scene::default();
    s.camera.supersampling = 1;
    s
}

/// Ball-red pixels of a rendered frame, by colour: red clearly dominant.
/// At one sample per pixel a ball pixel is the pure ball albedo times a shade
/// in [ambient, 1], so R ≥ 1.5·max(G, B) holds everywhere on it and nowhere
/// on the green, grey, white or blue surfaces.
fn red_pixels(f: &RenderedFrame) -> Vec<bool> {
    f.rgb.pixels().map(|p| p[0] > 30 && p[0] as f32 >= 1.5 * p[1].max(p[2]) as f32).collect()
}

fn ball_at(pose: &Pose, dist: f64, azimuth_deg: f64) -> [f64; 2] {
    let a = pose.heading + azimuth_deg.to_radians();
    [pose.x + dist * a.cos(), pose.y + dist * a.sin()]
}

fn save_failure(name: &str, f: &RenderedFrame, expected: &[bool]) {
    let dir = common::output_dir();
    f.rgb.save(dir.join(format!("{name}-actual.png"))).unwrap();
    let red = red_pixels(f);
    let (w, h) = f.rgb.dimensions();
    let diff = image::RgbImage::from_fn(w, h, |i, j| {
        let k = (j * w + i) as usize;
        image::Rgb(match (red[k], expected[k]) {
            (true, true) => [255, 255, 255],
            (true, false) => [255, 0, 0],
            (false, true) => [0, 0, 255],
            _ => [0, 0, 0],
        })
    });
    diff.save(dir.join(format!("{name}-difference.png"))).unwrap();
}

#[test]
fn ball_masks_match_the_analytic_model() {
    let Some(ctx) = common::gpu() else { return };
    let scene = scene_1spp();
    let mut r = Renderer::new(&ctx, &scene).unwrap();
    let mut cases = 0;
    let mut worst_centroid: f64 = 0.0;
    for heading in [0.0f64, 2.1] {
        let pose = Pose::new(0.0, 2000.0, heading);
        for f in [6.0, 10.0, 20.0] {
            for dist in [300.0, 700.0, 1500.0, 2500.0, 4000.0] {
                // Ahead, ahead-left, left, behind, behind-right, right-ahead:
                // one batch per distance.
                let azimuths = [0.0, 45.0, 90.0, 180.0, -135.0, -60.0];
                let specs: Vec<FrameSpec> = azimuths
                    .iter()
                    .map(|&az| FrameSpec { pose, ball: ball_at(&pose, dist, az), focal_mm: f, noise_seed: 0 })
                    .collect();
                let frames = r.render(&specs).unwrap();
                for ((az, spec), frame) in azimuths.iter().zip(&specs).zip(&frames) {
                    let cam = scene.camera_at(f).unwrap();
                    let expected = ball_mask(&scene, &cam, &pose, spec.ball);
                    let e = mask_stats(&expected, 640, 480);
                    let red = red_pixels(frame);
                    let got = mask_stats(&red, 640, 480);
                    // The object ids agree with the colour test.
                    let by_id: Vec<bool> = frame.ids.pixels().map(|p| p[0] == object_id::BALL).collect();
                    assert_eq!(by_id, red, "ids vs colour, f {f} d {dist} az {az} h {heading}");
                    let differ = red.iter().zip(&expected).filter(|(a, b)| a != b).count();
                    // Bound: pixel centres within f32 rounding of the ball's
                    // outline may flip; 2 % of the area plus 2 px covers that.
                    let allowed = (0.02 * e.area_px as f64).floor() as usize + 2;
                    let name = format!("mask-f{f}-d{dist}-az{az}-h{heading}");
                    if differ > allowed {
                        save_failure(&name, frame, &expected);
                        panic!("{name}: {differ} pixels differ (allowed {allowed}, area {})", e.area_px);
                    }
                    if e.area_px > 0 {
                        let dc = (got.centroid_u - e.centroid_u).hypot(got.centroid_v - e.centroid_v);
                        worst_centroid = worst_centroid.max(dc);
                        if dc > 0.5 {
                            save_failure(&name, frame, &expected);
                            panic!("{name}: centroid off by {dc:.3} px");
                        }
                        cases += 1;
                    }
                }
            }
        }
    }
    eprintln!("{cases} visible-ball cases, worst centroid difference {worst_centroid:.4} px");
    assert!(cases >= 20, "only {cases} cases had the ball in view");
}

/// Radius (px) along image direction `theta` (rad, CCW from up) where the
/// object id first changes from one of `inner` to something else, scanned
/// outwards in 0.05 px steps at pixel-centre resolution.
fn transition_radius(f: &RenderedFrame, theta: f64, inner: &[u8]) -> f64 {
    let (w, h) = f.ids.dimensions();
    let (cx, cy) = (w as f64 / 2.0, h as f64 / 2.0);
    let mut r = 60.0;
    let mut last_in = r;
    while r < 300.0 {
        let u = cx - r * theta.sin();
        let v = cy - r * theta.cos();
        let (i, j) = (u.floor() as i64, v.floor() as i64);
        if i < 0 || j < 0 || i >= w as i64 || j >= h as i64 {
            break;
        }
        let id = f.ids.get_pixel(i as u32, j as u32)[0];
        if inner.contains(&id) {
            last_in = r;
        } else if r - last_in > 3.0 {
            break;
        }
        r += 0.05;
    }
    last_in
}

#[test]
fn horizon_and_rim_radii_at_10mm() {
    let Some(ctx) = common::gpu() else { return };
    let scene = scene_1spp();
    let cam = scene.camera_at(10.0).unwrap();
    let mut r = Renderer::new(&ctx, &scene).unwrap();
    // Facing into the field from its middle: ahead, the floor runs to the horizon.
    let pose = Pose::new(0.0, 1500.0, std::f64::consts::FRAC_PI_2);
    let frame = r.render_one(&FrameSpec { pose, ball: [2000.0, 300.0], focal_mm: 10.0, noise_seed: 0 }).unwrap();
    // docs/design.md §3: horizon ≈ 125 px, rim ≈ 158 px; the analytic values are the reference.
    let (hz, rim) = (cam.horizon_radius_px(), cam.rim_radius_px());
    assert!((hz - 124.7).abs() < 0.1 && (rim - 157.7).abs() < 0.2, "analytic {hz} {rim}");
    for theta in [0.0f64, 0.3, -0.3] {
        let horizon = transition_radius(&frame, theta, &[object_id::FLOOR, object_id::LINE, object_id::ROBOT]);
        // Pixel-centre sampling resolves the edge to ±0.5 px along the scan.
        assert!((horizon - hz).abs() < 1.0, "horizon at θ {theta}: {horizon:.2} px vs {hz:.2}");
    }
    for theta in [0.0f64, 1.0, 2.0, 3.0, -1.5] {
        let not_holder = [0u8, 2, 3, 4, 5, 6, 7];
        let rr = transition_radius(&frame, theta, &not_holder);
        assert!((rr - rim).abs() < 1.0, "rim at θ {theta}: {rr:.2} px vs {rim:.2}");
    }
}

fn red_centroid_polar(f: &RenderedFrame) -> (f64, f64) {
    let s = mask_stats(&red_pixels(f), f.rgb.width(), f.rgb.height());
    assert!(s.area_px > 0, "no ball pixels");
    (s.centroid_r_px, s.centroid_theta_deg)
}

#[test]
fn orientation_ahead_left_is_upper_left_and_rotation_turns_the_image() {
    let Some(ctx) = common::gpu() else { return };
    let scene = scene_1spp();
    let mut r = Renderer::new(&ctx, &scene).unwrap();
    let pose = Pose::new(0.0, 2000.0, 0.3);
    let ball = ball_at(&pose, 1200.0, 40.0);
    let f = r.render_one(&FrameSpec { pose, ball, focal_mm: 10.0, noise_seed: 0 }).unwrap();
    let s = mask_stats(&red_pixels(&f), 640, 480);
    assert!(s.centroid_u < 320.0 && s.centroid_v < 240.0, "ahead-left ball at ({}, {})", s.centroid_u, s.centroid_v);
    let (_, t0) = red_centroid_polar(&f);
    assert!((t0 - 40.0).abs() < 1.0, "θ {t0}");
    // Rotating the robot by +90° turns the ball's image angle by −90°.
    let turned = Pose::new(pose.x, pose.y, pose.heading + std::f64::consts::FRAC_PI_2);
    let f2 = r.render_one(&FrameSpec { pose: turned, ball, focal_mm: 10.0, noise_seed: 0 }).unwrap();
    let (_, t1) = red_centroid_polar(&f2);
    assert!((t1 - (t0 - 90.0)).abs() < 0.5, "θ {t0} → {t1}");
}

#[test]
fn doubling_focal_length_doubles_image_radius() {
    let Some(ctx) = common::gpu() else { return };
    let scene = scene_1spp();
    let mut r = Renderer::new(&ctx, &scene).unwrap();
    let pose = Pose::new(-300.0, 1800.0, 1.0);
    let ball = ball_at(&pose, 900.0, 120.0);
    let (r6, t6) = red_centroid_polar(&r.render_one(&FrameSpec { pose, ball, focal_mm: 6.0, noise_seed: 0 }).unwrap());
    let (r12, t12) =
        red_centroid_polar(&r.render_one(&FrameSpec { pose, ball, focal_mm: 12.0, noise_seed: 0 }).unwrap());
    // Single viewpoint: the image at 2f is the image at f scaled by 2. The
    // centroids of the sampled masks agree to sub-pixel sampling error.
    assert!((r12 - 2.0 * r6).abs() < 0.5, "r {r6} → {r12}");
    assert!((t12 - t6).abs() < 0.5);
    let cam = scene.camera_at(6.0).unwrap();
    let p = cam.project_world(&pose, nalgebra::Vector3::new(ball[0], ball[1], 100.0)).unwrap();
    let cam2 = scene.camera_at(12.0).unwrap();
    let p2 = cam2.project_world(&pose, nalgebra::Vector3::new(ball[0], ball[1], 100.0)).unwrap();
    assert!((p2.r_px - 2.0 * p.r_px).abs() < 1e-9);
}

fn png_bytes(img: &image::RgbImage) -> Vec<u8> {
    let mut v = Vec::new();
    img.write_to(&mut std::io::Cursor::new(&mut v), image::ImageFormat::Png).unwrap();
    v
}

#[test]
fn same_inputs_same_bytes_and_noise_follows_its_seed() {
    let Some(ctx) = common::gpu() else { return };
    let mut scene = Scene::default();
    let spec = FrameSpec { pose: Pose::new(200.0, 900.0, 1.2), ball: [700.0, 2000.0], focal_mm: 10.0, noise_seed: 5 };
    let mut r = Renderer::new(&ctx, &scene).unwrap();
    let a = png_bytes(&r.render_one(&spec).unwrap().rgb);
    let b = png_bytes(&Renderer::new(&ctx, &scene).unwrap().render_one(&spec).unwrap().rgb);
    assert_eq!(a, b);
    scene.camera.noise_sigma = 10.0;
    let mut r = Renderer::new(&ctx, &scene).unwrap();
    let n1 = r.render_one(&spec).unwrap().rgb;
    let n2 = r.render_one(&spec).unwrap().rgb;
    let n3 = r.render_one(&FrameSpec { noise_seed: 6, ..spec }).unwrap().rgb;
    assert_eq!(png_bytes(&n1), png_bytes(&n2));
    assert_ne!(png_bytes(&n1), png_bytes(&n3));
    // The noise has the asked-for spread: σ of (noisy − clean) over pixels
    // away from clipping is 10 levels within sampling error.
    let clean = image::load_from_memory(&a).unwrap().to_rgb8();
    let (mut s, mut s2, mut n) = (0.0, 0.0, 0.0);
    for (p, q) in n1.pixels().zip(clean.pixels()) {
        for c in 0..3 {
            if (30..225).contains(&q[c]) {
                let d = p[c] as f64 - q[c] as f64;
                s += d;
                s2 += d * d;
                n += 1.0;
            }
        }
    }
    let mean = s / n;
    let sd = (s2 / n - mean * mean).sqrt();
    assert!(mean.abs() < 0.2 && (sd - 10.0).abs() < 0.3, "noise mean {mean}, σ {sd}");
}

#[test]
fn batch_equals_single_frames() {
    let Some(ctx) = common::gpu() else { return };
    let scene = Scene::default().resized(160, 120).unwrap();
    let mut r = Renderer::new(&ctx, &scene).unwrap();
    let specs: Vec<FrameSpec> = (0..5)
        .map(|k| FrameSpec {
            pose: Pose::new(-500.0 + 200.0 * k as f64, 1000.0, 0.4 * k as f64),
            ball: [300.0, 2200.0 - 100.0 * k as f64],
            focal_mm: 6.0 + 3.0 * k as f64,
            noise_seed: k,
        })
        .collect();
    let batch = r.render(&specs).unwrap();
    for (spec, b) in specs.iter().zip(&batch) {
        let one = r.render_one(spec).unwrap();
        assert_eq!(one.rgb, b.rgb);
        assert_eq!(one.ids, b.ids);
    }
    // Rendering into frames handed back (more of them than the batch, some
    // of another size, all holding another batch's pixels) writes the same
    // frames, and only as many.
    let mut reused = r.render(&specs[1..]).unwrap();
    reused.extend(r.render(&specs[..3]).unwrap());
    reused[0] = RenderedFrame { rgb: image::RgbImage::new(7, 3), ids: image::GrayImage::new(7, 3) };
    r.render_into(&specs, &mut reused).unwrap();
    assert_eq!(reused.len(), specs.len());
    for (a, b) in reused.iter().zip(&batch) {
        assert_eq!(a.rgb, b.rgb);
        assert_eq!(a.ids, b.ids);
    }
}

/// The world-frame direction (unit) of pixel `(i, j)`'s centre ray from the
/// mirror focus: the inverse of eq. 1, rotated by the heading; `None` outside
/// the rim.
fn pixel_ray(cam: &omni_keeper::geometry::OmniCamera, pose: &Pose, i: i64, j: i64) -> Option<nalgebra::Vector3<f64>> {
    let (s, c) = pose.heading.sin_cos();
    let dm = cam.back_project(i as f64 + 0.5, j as f64 + 0.5)?;
    Some(nalgebra::Vector3::new(c * dm.x - s * dm.y, s * dm.x + c * dm.y, dm.z))
}

/// What a pixel-centre ray must show of the goal, decided without the
/// renderer's (or the labels') inside/outside face logic: only from where the
/// ray crosses the mouth rectangle and where it meets the goal box's four
/// thin faces, the floor, the ball and the robot body (all in f64).
#[derive(Debug, Clone, Copy, PartialEq, Eq)]
enum GoalTruth {
    /// Through the mouth, then a goal face before anything else: painted inside.
    Inside,
    /// Through the mouth, then the floor under the goal: carpet.
    FloorInGoal,
    /// A goal face without crossing the mouth first: an outside face.
    Outside,
    /// Nothing of the goal (or hidden before it): not judged here.
    Other,
}

/// Nearest `t > 0` where `o + t d` meets the axis-aligned rectangle in the
/// plane `coord[axis] = at` with the other two coordinates in the ranges.
fn hit_rect(
    o: nalgebra::Vector3<f64>,
    d: nalgebra::Vector3<f64>,
    axis: usize,
    at: f64,
    ranges: [(usize, f64, f64); 2],
) -> Option<f64> {
    if d[axis].abs() < 1e-12 {
        return None;
    }
    let t = (at - o[axis]) / d[axis];
    let p = o + t * d;
    (t > 1e-9 && ranges.iter().all(|&(k, lo, hi)| p[k] >= lo && p[k] <= hi)).then_some(t)
}

/// Where `o + t d` meets each of the goal's four faces (back wall, left and
/// right side walls, roof; thin rectangles), with each face's inward normal.
fn goal_face_hits(
    scene: &Scene,
    o: nalgebra::Vector3<f64>,
    d: nalgebra::Vector3<f64>,
) -> [(Option<f64>, nalgebra::Vector3<f64>); 4] {
    use nalgebra::Vector3;
    let (gw, gd, gh) = (scene.goal.width_mm / 2.0, scene.goal.depth_mm, scene.goal.height_mm);
    [
        (hit_rect(o, d, 1, -gd, [(0, -gw, gw), (2, 0.0, gh)]), Vector3::y()),
        (hit_rect(o, d, 0, -gw, [(1, -gd, 0.0), (2, 0.0, gh)]), Vector3::x()),
        (hit_rect(o, d, 0, gw, [(1, -gd, 0.0), (2, 0.0, gh)]), -Vector3::x()),
        (hit_rect(o, d, 2, gh, [(0, -gw, gw), (1, -gd, 0.0)]), -Vector3::z()),
    ]
}

fn goal_truth(
    scene: &Scene,
    pose: &Pose,
    ball: [f64; 2],
    o: nalgebra::Vector3<f64>,
    d: nalgebra::Vector3<f64>,
) -> GoalTruth {
    use omni_keeper::geometry::{ray_cylinder, ray_sphere};
    let (gw, gh) = (scene.goal.width_mm / 2.0, scene.goal.height_mm);
    let inf = f64::INFINITY;
    let t_box = goal_face_hits(scene, o, d).iter().filter_map(|(t, _)| *t).fold(inf, f64::min);
    let t_mouth = hit_rect(o, d, 1, 0.0, [(0, -gw, gw), (2, 0.0, gh)]).unwrap_or(inf);
    let t_floor = if d.z < 0.0 { -o.z / d.z } else { inf };
    let centre = nalgebra::Vector3::new(ball[0], ball[1], scene.ball.radius_mm);
    let t_ball = ray_sphere(o, d, centre, scene.ball.radius_mm).unwrap_or(inf);
    let axis = nalgebra::Vector2::new(pose.x, pose.y);
    let t_robot = ray_cylinder(o, d, axis, scene.robot.radius_mm, scene.robot.height_mm).unwrap_or(inf);
    let blocker = t_ball.min(t_robot);
    if t_mouth < t_box.min(t_floor).min(blocker) {
        if t_box < t_floor.min(blocker) {
            GoalTruth::Inside
        } else if t_floor < blocker {
            GoalTruth::FloorInGoal
        } else {
            GoalTruth::Other
        }
    } else if t_box < t_floor.min(blocker).min(t_mouth) {
        GoalTruth::Outside
    } else {
        GoalTruth::Other
    }
}

/// Regression for "beside the goal, the far side wall's inside is drawn as its
/// outside": over random poses all around the goal (in front of it and beside
/// it, |x| > 750 mm, near and far, f = 6–20 mm), every pixel whose centre ray
/// crosses the mouth and then meets a goal face is goal-inside (id 4), one that
/// meets a goal face without crossing the mouth is an outside face (id 7), and
/// one that crosses the mouth onto the floor is floor. The truth comes from
/// `goal_truth` above, which shares no face logic with the shader or the labels.
#[test]
fn goal_ids_follow_the_mouth_from_every_side() {
    use rand::{Rng, SeedableRng};
    let Some(ctx) = common::gpu() else { return };
    let mut scene = Scene::default().resized(320, 240).unwrap();
    scene.camera.supersampling = 1;
    let mut r = Renderer::new(&ctx, &scene).unwrap();
    let mut rng = rand::rngs::StdRng::seed_from_u64(11);
    let (half_w, rr) = (scene.half_width(), scene.robot.radius_mm);
    let specs: Vec<FrameSpec> = (0..240)
        .map(|k| {
            // Half the poses beside the goal (|x| > 750 mm), half in front of it.
            let gw = scene.goal.width_mm / 2.0;
            let x = if k % 2 == 0 {
                rng.random_range(gw + 10.0..half_w - rr) * if rng.random_bool(0.5) { 1.0 } else { -1.0 }
            } else {
                rng.random_range(-gw..gw)
            };
            let y = rng.random_range(rr + 10.0..if k % 4 < 2 { 900.0 } else { 3000.0 });
            let pose = Pose::new(x, y, rng.random_range(-std::f64::consts::PI..std::f64::consts::PI));
            let ball = loop {
                let b = [rng.random_range(-half_w + 100.0..half_w - 100.0), rng.random_range(100.0..4000.0)];
                if (b[0] - x).hypot(b[1] - y) > rr + scene.ball.radius_mm + 1.0 {
                    break b;
                }
            };
            FrameSpec { pose, ball, focal_mm: rng.random_range(6.0..20.0), noise_seed: 0 }
        })
        .collect();
    let frames = r.render(&specs).unwrap();
    let (w, h) = (320u32, 240u32);
    let (mut judged, mut beside_inside, mut total_inside, mut worst) = (0usize, 0usize, 0usize, 0.0f64);
    for (k, (spec, frame)) in specs.iter().zip(&frames).enumerate() {
        let cam = scene.camera_at(spec.focal_mm).unwrap();
        let o = cam.focus_world(&spec.pose);
        let mut truth = vec![GoalTruth::Other; (w * h) as usize];
        for j in 0..h {
            for i in 0..w {
                if let Some(d) = pixel_ray(&cam, &spec.pose, i as i64, j as i64) {
                    truth[(j * w + i) as usize] = goal_truth(&scene, &spec.pose, spec.ball, o, d);
                }
            }
        }
        let inside = truth.iter().filter(|t| **t == GoalTruth::Inside).count();
        // The analytic goal mask of the labels (f64, the same rays) agrees with
        // the mouth test on every pixel it judges.
        let mask = goal_mask(&scene, &cam, &spec.pose, Some(spec.ball));
        let label_wrong = truth
            .iter()
            .zip(&mask)
            .filter(|(t, m)| match t {
                GoalTruth::Inside => !**m,
                GoalTruth::Outside | GoalTruth::FloorInGoal => **m,
                GoalTruth::Other => false,
            })
            .count();
        assert_eq!(label_wrong, 0, "pose {k}: the analytic goal mask disagrees with the mouth test");
        // A pixel whose centre lies within f32 rounding of an edge may go
        // either way: a mismatch counts only where every 8-neighbour has the
        // same truth as the pixel (an interior pixel).
        let interior = |i: u32, j: u32| {
            let t = truth[(j * w + i) as usize];
            (-1i32..=1).all(|dj| {
                (-1i32..=1).all(|di| {
                    let (a, b) = (i as i32 + di, j as i32 + dj);
                    a < 0 || b < 0 || a >= w as i32 || b >= h as i32 || truth[(b as u32 * w + a as u32) as usize] == t
                })
            })
        };
        let mut wrong = 0usize;
        let mut edge_wrong = 0usize;
        for j in 0..h {
            for i in 0..w {
                let t = truth[(j * w + i) as usize];
                let id = frame.ids.get_pixel(i, j)[0];
                let ok = match t {
                    GoalTruth::Inside => id == object_id::GOAL,
                    GoalTruth::Outside => id == object_id::GOAL_OUTER,
                    GoalTruth::FloorInGoal => id == object_id::FLOOR,
                    GoalTruth::Other => continue,
                };
                judged += 1;
                if !ok {
                    if interior(i, j) {
                        wrong += 1;
                    } else {
                        edge_wrong += 1;
                    }
                }
            }
        }
        total_inside += inside;
        if spec.pose.x.abs() > scene.goal.width_mm / 2.0 {
            beside_inside += inside;
        }
        if inside > 0 {
            worst = worst.max(edge_wrong as f64 / inside as f64);
        }
        // Bound: no interior pixel may be wrong; outline pixels within f32
        // rounding of an edge stay under 1 % of the goal's area (+ 2 px).
        let allowed = (0.01 * inside as f64).floor() as usize + 2;
        if wrong > 0 || edge_wrong > allowed {
            let dir = common::output_dir();
            frame.rgb.save(dir.join(format!("goal-ids-{k}-actual.png"))).unwrap();
            panic!(
                "pose {k} ({:.0}, {:.0}, {:.1} rad) f {:.1}: {wrong} interior and {edge_wrong} outline pixels \
                 disagree with the mouth test (goal inside {inside} px, allowed {allowed} on the outline)",
                spec.pose.x, spec.pose.y, spec.pose.heading, spec.focal_mm
            );
        }
    }
    eprintln!(
        "{judged} goal pixels judged over {} poses; {total_inside} inside, {beside_inside} of them from beside \
         the goal; worst outline disagreement {:.2} % of the goal's area",
        specs.len(),
        100.0 * worst
    );
    // The poses really exercise the case: plenty of inside pixels seen from beside the goal.
    assert!(beside_inside > 20_000 && total_inside > 50_000, "{beside_inside} / {total_inside}");
}

/// Where a pixel-centre ray that goes through the mouth lands: the hit point
/// and the normal facing the viewer (inward on the goal's faces, up on the
/// floor under it), for `GoalTruth::Inside` and `FloorInGoal` only.
fn goal_surface(
    scene: &Scene,
    pose: &Pose,
    ball: [f64; 2],
    o: nalgebra::Vector3<f64>,
    d: nalgebra::Vector3<f64>,
) -> Option<(GoalTruth, nalgebra::Vector3<f64>, nalgebra::Vector3<f64>)> {
    use nalgebra::Vector3;
    let truth = goal_truth(scene, pose, ball, o, d);
    let faces = goal_face_hits(scene, o, d);
    match truth {
        GoalTruth::Inside => {
            let (t, n) = faces.iter().filter_map(|(t, n)| t.map(|t| (t, *n))).min_by(|a, b| a.0.total_cmp(&b.0))?;
            Some((truth, o + t * d, n))
        }
        GoalTruth::FloorInGoal => Some((truth, o + (-o.z / d.z) * d, Vector3::z())),
        _ => None,
    }
}

/// Whether the point `q` (world mm) is in the shadow of the goal's faces, the
/// ball or the robot body: the ray towards the light `l` (unit) meets one.
fn in_shadow(scene: &Scene, pose: &Pose, ball: [f64; 2], q: nalgebra::Vector3<f64>, l: nalgebra::Vector3<f64>) -> bool {
    use omni_keeper::geometry::{ray_cylinder, ray_sphere};
    let goal = goal_face_hits(scene, q, l).iter().any(|(t, _)| t.is_some());
    let centre = nalgebra::Vector3::new(ball[0], ball[1], scene.ball.radius_mm);
    let by_ball = ray_sphere(q, l, centre, scene.ball.radius_mm).is_some();
    let axis = nalgebra::Vector2::new(pose.x, pose.y);
    let by_robot = ray_cylinder(q, l, axis, scene.robot.radius_mm, scene.robot.height_mm).is_some();
    goal || by_ball || by_robot
}

/// The goal casts shadows (on its own inside and on the floor under it): every
/// goal-inside and goal-floor pixel of a 1-spp frame has the colour of a
/// plain-Rust shading of the same surface point (albedo × (ambient + diffuse ×
/// Lambert), no direct light where the ray to the light meets the goal's
/// faces, the ball or the robot), computed here in f64 without the shader.
/// And the segmenter still finds the shaded blue.
#[test]
fn goal_shadows_match_a_plain_shading_and_the_segmenter_finds_them() {
    use omni_keeper::perception::{PerceptionConfig, Segmenter};
    use rand::{Rng, SeedableRng};
    let Some(ctx) = common::gpu() else { return };
    let mut scene = Scene::default().resized(320, 240).unwrap();
    scene.camera.supersampling = 1;
    assert!(scene.light.shadows, "the default scene has shadows on");
    let mut r = Renderer::new(&ctx, &scene).unwrap();
    let mut rng = rand::rngs::StdRng::seed_from_u64(12);
    let gw = scene.goal.width_mm / 2.0;
    let specs: Vec<FrameSpec> = (0..60)
        .map(|k| {
            let x = if k % 2 == 0 { rng.random_range(-1800.0..1800.0) } else { rng.random_range(-gw..gw) };
            let pose = Pose::new(
                x,
                rng.random_range(250.0..1600.0),
                rng.random_range(-std::f64::consts::PI..std::f64::consts::PI),
            );
            // The ball well away from the robot, sometimes near the mouth (its shadow falls inside).
            let ball = loop {
                let b = [rng.random_range(-1200.0..1200.0), rng.random_range(120.0..2500.0)];
                if (b[0] - pose.x).hypot(b[1] - pose.y) > 320.0 {
                    break b;
                }
            };
            FrameSpec { pose, ball, focal_mm: rng.random_range(6.0..14.0), noise_seed: 0 }
        })
        .collect();
    let frames = r.render(&specs).unwrap();
    let l = nalgebra::Vector3::from(scene.light.direction).normalize();
    let shade_of = |albedo: [u8; 3], lit: f64| {
        albedo.map(|a| (a as f64 * (scene.light.ambient + scene.light.diffuse * lit)).round().clamp(0.0, 255.0) as u8)
    };
    let mut segmenter = Segmenter::new(&PerceptionConfig::default()).unwrap();
    let mut rule_only =
        Segmenter::new(&PerceptionConfig { refine_edges: false, ..PerceptionConfig::default() }).unwrap();
    let mut worst_refined: f64 = 0.0;
    let (w, h) = (320u32, 240u32);
    let (mut judged, mut inside_px, mut inside_shaded, mut max_dark, mut floor_shaded) = (0, 0, 0, 0u8, 0);
    let mut shaded_frames = 0;
    for (k, (spec, frame)) in specs.iter().zip(&frames).enumerate() {
        let cam = scene.camera_at(spec.focal_mm).unwrap();
        let o = cam.focus_world(&spec.pose);
        let mut frame_inside = 0;
        let mut frame_shaded = 0;
        for j in 0..h {
            for i in 0..w {
                let Some(d) = pixel_ray(&cam, &spec.pose, i as i64, j as i64) else { continue };
                let Some((truth, p, n)) = goal_surface(&scene, &spec.pose, spec.ball, o, d) else { continue };
                let lambert = n.dot(&l).max(0.0);
                let q = p + 1e-6 * n;
                let shadow = in_shadow(&scene, &spec.pose, spec.ball, q, l);
                // Points within 2 mm of a shadow's edge (or a face's) may go
                // either way in f32: judged only where the neighbourhood agrees.
                let (t1, t2) = if n.z.abs() > 0.5 {
                    (nalgebra::Vector3::x(), nalgebra::Vector3::y())
                } else {
                    (nalgebra::Vector3::z(), n.cross(&nalgebra::Vector3::z()))
                };
                let steady = [t1, -t1, t2, -t2]
                    .iter()
                    .all(|t| in_shadow(&scene, &spec.pose, spec.ball, q + 2.0 * t, l) == shadow);
                let neighbours_same = [(-1i32, 0i32), (1, 0), (0, -1), (0, 1)].iter().all(|(di, dj)| {
                    let (a, b) = (i as i32 + di, j as i32 + dj);
                    if a < 0 || b < 0 || a >= w as i32 || b >= h as i32 {
                        return true;
                    }
                    pixel_ray(&cam, &spec.pose, a as i64, b as i64).is_some_and(|d| {
                        goal_surface(&scene, &spec.pose, spec.ball, o, d)
                            .is_some_and(|(t, _, nn)| t == truth && nn == n)
                    })
                });
                let (albedo, is_inside) = match truth {
                    GoalTruth::Inside => (scene.goal.color, true),
                    _ => (scene.field.carpet_color, false),
                };
                let lit_shade = shade_of(albedo, lambert);
                if is_inside {
                    frame_inside += 1;
                }
                if shadow && lambert > 0.0 {
                    if is_inside {
                        frame_shaded += 1;
                        max_dark = max_dark.max(lit_shade[2] - shade_of(albedo, 0.0)[2]);
                    } else {
                        floor_shaded += 1;
                    }
                }
                if !(steady && neighbours_same) {
                    continue;
                }
                let want = shade_of(albedo, if shadow { 0.0 } else { lambert });
                let got = frame.rgb.get_pixel(i, j).0;
                judged += 1;
                // Bound: f32 shading against f64 rounds to the same 8-bit level
                // or one off.
                assert!(
                    got.iter().zip(want).all(|(g, w)| g.abs_diff(w) <= 1),
                    "pose {k} pixel ({i}, {j}) {truth:?}: rendered {got:?}, plain shading {want:?} \
                     (shadow {shadow}, Lambert {lambert:.3})"
                );
            }
        }
        inside_px += frame_inside;
        inside_shaded += frame_shaded;
        // The segmenter keeps the shaded blue: its goal blob holds (nearly)
        // every goal-inside pixel of the frame.
        if frame_inside >= 200 && frame_shaded * 5 >= frame_inside {
            shaded_frames += 1;
            let ids = frame.ids.pixels().filter(|p| p[0] == object_id::GOAL).count() as f64;
            let rule = rule_only.segment((&frame.rgb).into(), None).unwrap().goal.blob.area_px as f64;
            let refined = segmenter.segment((&frame.rgb).into(), None).unwrap().goal.blob.area_px as f64;
            // Bound: at 1 spp every goal pixel is pure albedo × shade, which
            // the colour rule accepts lit or shaded; only where the ball or
            // the robot cuts the region in two does the largest component
            // lose a piece, so 97 % of the id count, and never more than it.
            assert!(
                rule >= 0.97 * ids && rule <= ids,
                "pose {k}: goal blob {rule} px (colour rule) vs {ids} goal-inside pixels ({frame_shaded} shaded)"
            );
            worst_refined = worst_refined.max((refined / ids - 1.0).abs());
            // Bound: outline refinement re-decides outline pixels by
            // unmixing them between the blob's colour and its background's;
            // at 1 spp there is no blend, and only where lit and shaded blue
            // meet the outline does it move a pixel (measured ≤ 1 %).
            assert!(
                (refined / ids - 1.0).abs() <= 0.02,
                "pose {k}: goal blob {refined} px (refined) vs {ids} goal-inside pixels ({frame_shaded} shaded)"
            );
        }
    }
    eprintln!(
        "{judged} goal/floor pixels held to the plain shading; goal inside: {inside_px} px, {:.0} % of them in \
         shadow (up to {max_dark} levels darker in blue); {floor_shaded} shaded floor pixels under the goal; \
         {shaded_frames} frames segmented, refined goal area within {:.2} % of the id count",
        100.0 * inside_shaded as f64 / inside_px.max(1) as f64,
        100.0 * worst_refined
    );
    assert!(judged > 50_000 && inside_shaded > 5_000 && floor_shaded > 1_000 && shaded_frames >= 10);
}
