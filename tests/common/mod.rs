//! Shared test helpers: the GPU context (skip or fail when there is none) and
//! the path of the built binary.
#![allow(dead_code)]

use std::process::{Command, Output};

use omni_keeper::geometry::Pose;
use omni_keeper::gpu::GpuContext;
use omni_keeper::render::FrameSpec;
use omni_keeper::scene::Scene;
use omni_keeper::sim::{Action, Field};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

/// Set to 1 (as `.ci/run` does) to make a missing adapter a test failure.
pub const REQUIRE_GPU_VAR: &str = "OMNI_KEEPER_REQUIRE_GPU";

/// The GPU context, or `None` (test skipped) where no adapter exists, unless
/// `OMNI_KEEPER_REQUIRE_GPU=1`, which turns that into a failure.
pub fn gpu() -> Option<GpuContext> {
    match GpuContext::new() {
        Ok(ctx) => Some(ctx),
        Err(e) => {
            if std::env::var(REQUIRE_GPU_VAR).is_ok_and(|v| v == "1") {
                panic!("{REQUIRE_GPU_VAR}=1 but no GPU adapter: {e}");
            }
            eprintln!("skipping GPU test: {e}");
            None
        }
    }
}

/// Folder for images written by failing tests (ignored by git).
pub fn output_dir() -> std::path::PathBuf {
    let d = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("test-output");
    std::fs::create_dir_all(&d).unwrap();
    d
}

/// `n` random worlds from the docs/design.md §7 start distribution, each advanced by
/// up to 60 random-policy steps, seen at focal lengths uniform in
/// `[camera.zoom_min_mm, max_focal_mm)` (mm).
pub fn random_frames(scene: &Scene, n: usize, seed: u64, max_focal_mm: f64) -> Vec<FrameSpec> {
    let field = Field::new(scene).unwrap();
    let mut rng = StdRng::seed_from_u64(seed);
    (0..n)
        .map(|k| {
            let mut w = field.reset(&mut rng).unwrap();
            for _ in 0..rng.random_range(0..60) {
                let a = Action::from_index(rng.random_range(0..9)).unwrap();
                if field.step(&mut w, a).unwrap().outcome.is_terminal() {
                    break;
                }
            }
            FrameSpec {
                pose: w.robot,
                ball: [w.ball.x, w.ball.y],
                focal_mm: rng.random_range(scene.camera.zoom_min_mm..max_focal_mm),
                noise_seed: k as u32,
            }
        })
        .collect()
}

/// The real binary with `args`.
pub fn omnikeeper(args: &[&str]) -> Output {
    Command::new(env!("CARGO_BIN_EXE_omnikeeper")).args(args).output().expect("the binary runs")
}

/// The error line, after checking the run failed cleanly.
pub fn fails(out: &Output) -> String {
    let stderr = String::from_utf8_lossy(&out.stderr);
    assert!(!out.status.success(), "expected failure, got success: {stderr}");
    assert!(!stderr.contains("panicked") && !stderr.contains("RUST_BACKTRACE"), "panic: {stderr}");
    // The Vulkan loader may print its own warnings; ours is the line we emit.
    let ours: Vec<&str> = stderr.lines().filter(|l| l.starts_with("omnikeeper: error:")).collect();
    assert_eq!(ours.len(), 1, "want exactly one error line: {stderr}");
    ours[0].to_string()
}

/// Renders `scene` at each `(pose, ball, focal_mm)` and checks its ball and
/// goal ids against the labels' masks, which trace the exact camera in f64:
/// within 2 + n/200 of a mask's n pixels (pixel centres within rounding of
/// an outline, f32 against f64). Checks that at least three masks are not
/// empty.
pub fn ids_match_labels(ctx: &GpuContext, name: &str, scene: &Scene, cases: &[(Pose, [f64; 2], f64)]) {
    use omni_keeper::labels::{ball_mask, goal_mask};
    use omni_keeper::render::{Renderer, object_id};
    let mut r = Renderer::new(ctx, scene).unwrap();
    let mut seen = 0;
    for (k, &(pose, ball, f)) in cases.iter().enumerate() {
        let frame = r.render_one(&FrameSpec { pose, ball, focal_mm: f, noise_seed: 0 }).unwrap();
        let cam = scene.optics(f).unwrap();
        for (what, id, mask) in [
            ("ball", object_id::BALL, ball_mask(scene, &cam, &pose, ball)),
            ("goal", object_id::GOAL, goal_mask(scene, &cam, &pose, Some(ball))),
        ] {
            let got: Vec<bool> = frame.ids.pixels().map(|p| p[0] == id).collect();
            let n = mask.iter().filter(|m| **m).count();
            let wrong = got.iter().zip(&mask).filter(|(a, b)| a != b).count();
            assert!(wrong <= 2 + n / 200, "{name} case {k} {what}: {wrong} of {n} pixels differ");
            seen += usize::from(n > 0);
        }
    }
    assert!(seen >= 3, "{name}: the ball or the goal is seen in only {seen} masks");
}
