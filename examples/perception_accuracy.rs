//! Measures the segmenter against the analytic model; prints the figures the
//! README quotes under "Perception".
//!
//! 1. Ball area on 300 random rendered frames per image size and noise
//!    level, balls fully in view and clear of the robot: the blob's pixel
//!    count and sub-pixel area against the ball's image area (the analytic
//!    mask at 4 × 4 samples per pixel), with and without outline refinement.
//! 2. Goal direction over the keeper's area (robot on a 100 mm grid inside
//!    the docs/design.md §7 half circle): the direction of the analytic goal mask's
//!    centroid (which the blob's matches, `tests/perception.rs`) against the
//!    goal-mouth centre's. Pure geometry, no rendering.
//!
//! 3. The camera-model goal fit (`goal_fit`) on 300 random rendered frames
//!    per setting, robot in the keeper's area, random heading and zoom:
//!    its goal-centre direction against the label's, where the label has the
//!    goal centre in view.
//!
//! `cargo run --release --example perception_accuracy [area] [direction] [fit]`
//! (all parts when none is named; parts 1 and 3 need a GPU adapter or
//! lavapipe).

use nalgebra::Vector3;
use omni_keeper::geometry::Pose;
use omni_keeper::goal_fit::fit_segmented;
use omni_keeper::gpu::GpuContext;
use omni_keeper::labels::{ball_mask, frame_labels, goal_moments, mask_stats, point_label};
use omni_keeper::perception::{PerceptionConfig, Segmenter};
use omni_keeper::render::{FrameSpec, Renderer};
use omni_keeper::scene::Scene;
use rand::{Rng, SeedableRng, rngs::StdRng};

fn main() -> anyhow::Result<()> {
    // Parts by name (`area`, `direction`, `fit`); all when none is given.
    let parts: Vec<String> = std::env::args().skip(1).collect();
    let want = |p: &str| parts.is_empty() || parts.iter().any(|a| a == p);
    if want("area") {
        ball_area()?;
    }
    if want("direction") {
        goal_direction()?;
    }
    if want("fit") {
        goal_fit()?;
    }
    Ok(())
}

/// Mean and standard deviation.
fn mean_sd(e: &[f64]) -> (f64, f64) {
    let n = e.len() as f64;
    let mean = e.iter().sum::<f64>() / n;
    (mean, (e.iter().map(|x| (x - mean).powi(2)).sum::<f64>() / n).sqrt())
}

fn ball_area() -> anyhow::Result<()> {
    let ctx = GpuContext::new()?;
    println!("ball area error vs the ball's image area (mean ± sd, share over 10 %)");
    for (w, h, sigma) in [(160u32, 120u32, 10.0), (320, 240, 0.0), (320, 240, 10.0), (640, 480, 0.0)] {
        let mut scene = Scene::default().resized(w, h)?;
        scene.camera.noise_sigma = sigma;
        let mut renderer = Renderer::new(&ctx, &scene)?;
        let mut rng = StdRng::seed_from_u64(5);
        let mut specs = vec![];
        while specs.len() < 300 {
            let pose = Pose::new(
                rng.random_range(-1500.0..1500.0),
                rng.random_range(300.0..2500.0),
                rng.random_range(-3.1..3.1),
            );
            let (d, a) = (rng.random_range(350.0..2500.0), rng.random_range(-3.1f64..3.1));
            let ball = [pose.x + d * a.cos(), pose.y + d * a.sin()];
            if scene.check_ball(&pose, ball).is_ok() {
                let focal_mm = rng.random_range(8.0..20.0);
                specs.push(FrameSpec { pose, ball, focal_mm, noise_seed: specs.len() as u32 });
            }
        }
        let frames: Vec<_> = specs.chunks(50).map(|c| renderer.render(c)).collect::<Result<Vec<_>, _>>()?;
        let fine = scene.resized(4 * w, 4 * h)?;
        let mut bare = scene.clone();
        bare.robot.radius_mm = 1e-3;
        bare.robot.height_mm = 1e-3;
        // (true area, [count, sub-pixel] error) per frame and setting.
        let mut errors: [Vec<(f64, [f64; 2])>; 2] = [vec![], vec![]];
        let mut segs = [false, true].map(|refine_edges| {
            Segmenter::new(&PerceptionConfig { refine_edges, ..PerceptionConfig::default() }).unwrap()
        });
        for (s, frame) in specs.iter().zip(frames.iter().flatten()) {
            let cam = scene.camera_at(s.focal_mm)?;
            let mask = ball_mask(&scene, &cam, &s.pose, s.ball);
            let area = mask_stats(&mask, w, h).area_px;
            let cut = mask.iter().enumerate().any(|(k, &on)| {
                let (i, j) = (k as u32 % w, k as u32 / w);
                on && (i == 0 || j == 0 || i == w - 1 || j == h - 1)
            });
            let hidden = mask_stats(&ball_mask(&bare, &cam, &s.pose, s.ball), w, h).area_px > area;
            if area < 8 || cut || hidden {
                continue;
            }
            let fine_cam = fine.camera_at(s.focal_mm)?;
            let truth =
                f64::from(mask_stats(&ball_mask(&fine, &fine_cam, &s.pose, s.ball), 4 * w, 4 * h).area_px) / 16.0;
            for (seg, out) in segs.iter_mut().zip(errors.iter_mut()) {
                let b = seg.segment((&frame.rgb).into(), None)?.ball;
                out.push((truth, [(f64::from(b.area_px) - truth) / truth, (b.coverage_px - truth) / truth]));
            }
        }
        for (refine, errs) in errors.iter().enumerate() {
            for (lo, hi) in [(8.0, 30.0), (30.0, 100.0), (100.0, f64::INFINITY)] {
                let pick: Vec<_> = errs.iter().filter(|e| (lo..hi).contains(&e.0)).collect();
                if pick.is_empty() {
                    continue;
                }
                let mut line = format!(
                    "{w}×{h} σ {sigma:>2}, {:<12} balls {lo:>3}–{hi:<4} px (n {:>3}):",
                    if refine == 1 { "refined" } else { "rule alone" },
                    pick.len()
                );
                for (k, name) in [(0, "count"), (1, "sub-pixel")] {
                    if refine == 0 && k == 1 {
                        continue; // the same as the count without refinement
                    }
                    let e: Vec<f64> = pick.iter().map(|p| p.1[k]).collect();
                    let (m, sd) = mean_sd(&e);
                    let over = e.iter().filter(|x| x.abs() > 0.10).count() as f64 / e.len() as f64;
                    line +=
                        &format!("  {name} {:+.1} ± {:.1} % ({:.0} % over 10 %)", 100.0 * m, 100.0 * sd, 100.0 * over);
                }
                println!("{line}");
            }
        }
    }
    Ok(())
}

fn goal_direction() -> anyhow::Result<()> {
    let scene = Scene::default().resized(320, 240)?;
    let cam = scene.camera_at(10.0)?;
    let (cx, cy) = cam.sensor.centre();
    let radius = 2287.5; // docs/design.md §7: the ball's start circle
    let mut devs = vec![];
    for yi in 0..23 {
        for xi in -23..=23 {
            let (x, y) = (f64::from(xi) * 100.0, 300.0 + f64::from(yi) * 100.0);
            if x.hypot(y) > radius {
                continue;
            }
            let pose = Pose::new(x, y, 0.7);
            let centre = point_label(&scene, &cam, &pose, Vector3::new(0.0, 0.0, scene.goal.height_mm / 2.0));
            let mask = goal_moments(&scene, &cam, &pose, [1e5, 1e5]); // ball far away
            let Some(centre) = centre.filter(|c| c.visible && mask.count >= scene.perception.min_area_px) else {
                continue;
            };
            let theta = (cx - mask.centroid.0).atan2(cy - mask.centroid.1).to_degrees();
            let d = (theta - centre.theta_deg).rem_euclid(360.0);
            devs.push(if d > 180.0 { 360.0 - d } else { d });
        }
    }
    devs.sort_by(f64::total_cmp);
    let n = devs.len();
    let over = devs.iter().filter(|&&d| d > 5.0).count();
    println!(
        "goal centroid vs mouth-centre direction over {n} keeper positions: median {:.1}°, 90th percentile {:.1}°, \
         max {:.1}°, over 5° at {:.0} %",
        devs[n / 2],
        devs[n * 9 / 10],
        devs[n - 1],
        100.0 * over as f64 / n as f64
    );
    Ok(())
}

fn goal_fit() -> anyhow::Result<()> {
    let ctx = GpuContext::new()?;
    println!("goal fit: fitted goal-centre direction vs the label's (goal centre in view)");
    for (w, h, sigma, f_max) in
        [(320u32, 240u32, 0.0, 12.0), (320, 240, 10.0, 12.0), (320, 240, 0.0, 20.0), (160, 120, 0.0, 12.0)]
    {
        let mut scene = Scene::default().resized(w, h)?;
        scene.camera.noise_sigma = sigma;
        let mut renderer = Renderer::new(&ctx, &scene)?;
        let mut rng = StdRng::seed_from_u64(9);
        let mut specs = vec![];
        while specs.len() < 300 {
            let (r, a) = (rng.random_range(300.0..2287.5), rng.random_range(0.05..std::f64::consts::PI - 0.05));
            let pose = Pose::new(r * f64::cos(a), r * f64::sin(a), rng.random_range(-3.1..3.1));
            let (d, b) = (rng.random_range(400.0..2500.0), rng.random_range(-3.1f64..3.1));
            let ball = [pose.x + d * b.cos(), pose.y + d * b.sin()];
            if scene.check_robot(&pose).is_ok() && scene.check_ball(&pose, ball).is_ok() {
                let focal_mm = rng.random_range(8.0..f_max);
                specs.push(FrameSpec { pose, ball, focal_mm, noise_seed: specs.len() as u32 });
            }
        }
        let frames: Vec<_> = specs.chunks(50).map(|c| renderer.render(c)).collect::<Result<Vec<_>, _>>()?;
        let mut seg = Segmenter::new(&scene.perception)?;
        let (mut errs, mut centroid_errs, mut in_view, mut no_fit) = (vec![], vec![], 0, 0);
        let mut worst_right_misfit = 0.0f64;
        for (s, frame) in specs.iter().zip(frames.iter().flatten()) {
            let label = frame_labels(&scene, &s.pose, s.ball, s.focal_mm)?.goal;
            if !label.visible {
                continue;
            }
            in_view += 1;
            let cam = scene.camera_at(s.focal_mm)?;
            let features = seg.segment((&frame.rgb).into(), None)?;
            let diff = |a: f64| {
                let d = (a - label.theta_deg).rem_euclid(360.0);
                if d > 180.0 { 360.0 - d } else { d }
            };
            match fit_segmented(&scene, &cam, &seg, &features)? {
                Some(fit) => {
                    if diff(fit.centre_theta_deg) <= 5.0 {
                        worst_right_misfit = worst_right_misfit.max(fit.misfit);
                    }
                    errs.push(diff(fit.centre_theta_deg));
                    centroid_errs.push(diff(features.goal.blob.theta_deg));
                }
                None => no_fit += 1,
            }
        }
        errs.sort_by(f64::total_cmp);
        centroid_errs.sort_by(f64::total_cmp);
        let n = errs.len().max(1);
        let q = |e: &[f64], p: f64| {
            e.get(((e.len() as f64 * p) as usize).min(e.len().saturating_sub(1))).copied().unwrap_or(f64::NAN)
        };
        println!(
            "{w}×{h} σ {sigma:>2}, f 8–{f_max} mm: goal centre in view {in_view}, fitted {} ({no_fit} without a fit); \
             error median {:.2}°, 95th percentile {:.2}°, max {:.2}°, over 5° {:.1} % (centroid: median {:.2}°, over 5° {:.0} %); \
             largest misfit of a fit within 5°: {worst_right_misfit:.3}",
            errs.len(),
            q(&errs, 0.5),
            q(&errs, 0.95),
            errs.last().copied().unwrap_or(f64::NAN),
            100.0 * errs.iter().filter(|&&e| e > 5.0).count() as f64 / n as f64,
            q(&centroid_errs, 0.5),
            100.0 * centroid_errs.iter().filter(|&&e| e > 5.0).count() as f64 / n as f64,
        );
    }
    Ok(())
}
