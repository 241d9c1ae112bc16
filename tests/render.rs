//! The GPU renderer held against the analytic model of SPEC §2 (never against
//! itself): ball masks, horizon and rim radii, orientation, the single
//! viewpoint, determinism.

mod common;

use omni_keeper::geometry::Pose;
use omni_keeper::labels::{ball_mask, mask_stats};
use omni_keeper::render::{Frame, FrameSpec, Renderer, object_id};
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
fn red_pixels(f: &Frame) -> Vec<bool> {
    f.rgb.pixels().map(|p| p[0] > 30 && p[0] as f32 >= 1.5 * p[1].max(p[2]) as f32).collect()
}

fn ball_at(pose: &Pose, dist: f64, azimuth_deg: f64) -> [f64; 2] {
    let a = pose.heading + azimuth_deg.to_radians();
    [pose.x + dist * a.cos(), pose.y + dist * a.sin()]
}

fn save_failure(name: &str, f: &Frame, expected: &[bool]) {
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
fn transition_radius(f: &Frame, theta: f64, inner: &[u8]) -> f64 {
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
    // SPEC §3: horizon ≈ 125 px, rim ≈ 158 px; the analytic values are the reference.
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

fn red_centroid_polar(f: &Frame) -> (f64, f64) {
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
}
