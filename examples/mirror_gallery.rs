//! The same pose through every camera of docs/design.md §10, side by side:
//! the default hyperboloid, the same mirror offset and tilted, the sphere,
//! the cone, the paraboloid with its telecentric lens, a turned profile and
//! the same profile offset and tilted (the scene files of `assets/scenes/`),
//! each at its own start focal length, with the
//! ball's analytic image size from the labels printed per camera.
//!
//! `cargo run --release --example mirror_gallery [OUT.png]`
//! (default `assets/readme/mirrors.png`; README's gallery).

use omni_keeper::geometry::Pose;
use omni_keeper::gpu::GpuContext;
use omni_keeper::labels::frame_labels;
use omni_keeper::render::{FrameSpec, Renderer};
use omni_keeper::scene::{DEFAULT_SCENE_TOML, EXAMPLE_SCENES, Scene};

fn main() -> anyhow::Result<()> {
    let out = std::env::args().nth(1).unwrap_or_else(|| "assets/readme/mirrors.png".into());
    let ctx = GpuContext::new()?;
    let (w, h) = (320u32, 240u32);
    let cameras = std::iter::once(("default", DEFAULT_SCENE_TOML)).chain(EXAMPLE_SCENES);
    let order = ["default", "hyperbolic-tilted", "spherical", "conic", "parabolic", "profile", "profile-tilted"];
    let mut cameras: Vec<_> = cameras.collect();
    cameras.sort_by_key(|(name, _)| order.iter().position(|o| o == name));
    // Each panel the square about the image centre that holds the mirror.
    let side = h;
    let mut gallery = image::RgbImage::new(side * cameras.len() as u32, side);
    let (pose, ball) = (Pose::new(0.0, 500.0, 90f64.to_radians()), [600.0, 1800.0]);
    for (k, (name, text)) in cameras.iter().enumerate() {
        let scene = Scene::from_toml(text, name)?.resized(w, h)?;
        let spec = FrameSpec { pose, ball, focal_mm: scene.camera.focal_mm, noise_seed: 0 };
        let frame = Renderer::new(&ctx, &scene)?.render_one(&spec)?;
        let panel = image::imageops::crop_imm(&frame.rgb, (w - side) / 2, 0, side, side).to_image();
        image::imageops::replace(&mut gallery, &panel, (k as u32 * side) as i64, 0);
        let l = frame_labels(&scene, &pose, ball, spec.focal_mm)?;
        println!(
            "{name:<18} f = {:>4} mm: ball at r = {:>5.1} px, {:>3} px in its mask",
            spec.focal_mm, l.ball.r_px, l.ball_mask.area_px
        );
    }
    gallery.save(&out)?;
    println!("wrote {out}");
    Ok(())
}
