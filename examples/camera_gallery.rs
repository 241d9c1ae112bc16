//! The same pose through the calibrated cameras of docs/design.md §10.1
//! (the scene files `assets/scenes/camera-*.toml` and their calibration
//! files in `assets/cameras/`), side by side, each at the scene's focal
//! length, with the ball's analytic image size printed per camera.
//!
//! `cargo run --release --example camera_gallery [OUT.png]`
//! (default `assets/readme/cameras.png`; README's gallery).

use omni_keeper::geometry::Pose;
use omni_keeper::gpu::GpuContext;
use omni_keeper::labels::frame_labels;
use omni_keeper::render::{FrameSpec, Renderer};
use omni_keeper::scene::Scene;

fn main() -> anyhow::Result<()> {
    let out = std::env::args().nth(1).unwrap_or_else(|| "assets/readme/cameras.png".into());
    let ctx = GpuContext::new()?;
    let (w, h) = (320u32, 240u32);
    let cameras = ["camera-kalibr-omni", "camera-kalibr-ds", "camera-opencv-omnidir", "camera-fisheye-up"];
    let mut gallery = image::RgbImage::new(w * cameras.len() as u32, h);
    let (pose, ball) = (Pose::new(0.0, 500.0, 90f64.to_radians()), [600.0, 1800.0]);
    let dir = std::path::Path::new(env!("CARGO_MANIFEST_DIR")).join("assets/scenes");
    for (k, name) in cameras.iter().enumerate() {
        let scene = Scene::load(&dir.join(format!("{name}.toml")))?.resized(w, h)?;
        let spec = FrameSpec { pose, ball, focal_mm: scene.camera.focal_mm, noise_seed: 0 };
        let frame = Renderer::new(&ctx, &scene)?.render_one(&spec)?;
        image::imageops::replace(&mut gallery, &frame.rgb, (k as u32 * w) as i64, 0);
        let l = frame_labels(&scene, &pose, ball, spec.focal_mm)?;
        println!("{name:<24} ball at r = {:>5.1} px, {:>3} px in its mask", l.ball.r_px, l.ball_mask.area_px);
    }
    gallery.save(&out)?;
    println!("wrote {out}");
    Ok(())
}
