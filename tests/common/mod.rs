//! Shared test helpers: the GPU context (skip or fail when there is none) and
//! the path of the built binary.
#![allow(dead_code)]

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

/// `n` random worlds from the SPEC §7 start distribution, each advanced by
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
