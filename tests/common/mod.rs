//! Shared test helpers: the GPU context (skip or fail when there is none) and
//! the path of the built binary.
#![allow(dead_code)]

use omni_keeper::gpu::GpuContext;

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
