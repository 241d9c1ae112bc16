//! The GPU moments pass against its plain-Rust twin (`omni_keeper::moments`):
//! on random rendered frames the counts, fixed-point sums and smallest blue
//! radius are equal exactly, not within a tolerance; both with the
//! moments-only pass and with the pass that also writes the frames.

mod common;

use omni_keeper::moments::frame_moments;
use omni_keeper::render::{BlobMoments, Params, Renderer};
use omni_keeper::scene::Scene;

/// Bit-for-bit equality (a count of 0 gives NaN centroids on both sides).
fn same(a: &BlobMoments, b: &BlobMoments) -> bool {
    let bits = |m: &BlobMoments| {
        [m.red_centroid.0, m.red_centroid.1, m.blue_centroid.0, m.blue_centroid.1, m.blue_min_radius].map(f64::to_bits)
    };
    a.red_count == b.red_count && a.blue_count == b.blue_count && bits(a) == bits(b)
}

#[test]
fn gpu_moments_equal_the_rust_twin_on_random_frames() {
    let Some(ctx) = common::gpu() else { return };
    // Noise on (holder pixels may then pass a rule too) and off, at two sizes.
    for (size, noise, seed) in [((160, 120), 10.0, 1), ((160, 120), 0.0, 2), ((320, 240), 10.0, 3)] {
        let mut scene = Scene::default().resized(size.0, size.1).unwrap();
        scene.camera.supersampling = 1;
        scene.camera.noise_sigma = noise;
        let params = Params::from_scene(&scene).unwrap();
        let mut r = Renderer::new(&ctx, &scene).unwrap();
        let frames = common::random_frames(&scene, 64, seed, scene.camera.zoom_max_mm);
        let images = r.render(&frames).unwrap();
        let gpu = r.render_moments(&frames).unwrap().to_vec();
        // Frames and moments from one dispatch: the same frames, the same moments.
        let px = (size.0 * size.1 * 3) as usize;
        let mut rgb = vec![0u8; frames.len() * px];
        let both = r.render_rgb_with_moments(&frames, &mut rgb).unwrap().to_vec();
        let (mut red, mut blue) = (0, 0);
        for (k, (img, g)) in images.iter().zip(&gpu).enumerate() {
            let cpu = frame_moments(&img.rgb, &params);
            assert!(same(&cpu, g), "{size:?} σ = {noise}, frame {k}: GPU {g:?}, twin {cpu:?}");
            assert!(
                same(&cpu, &both[k]),
                "{size:?} σ = {noise}, frame {k}: with the frame {:?}, twin {cpu:?}",
                both[k]
            );
            assert!(img.rgb.as_raw()[..] == rgb[k * px..(k + 1) * px], "{size:?} σ = {noise}, frame {k}: colours");
            red += usize::from(g.red_count > 0);
            blue += usize::from(g.blue_count > 0);
        }
        // The frames must show both colours often, or equality says little.
        assert!(red >= 16 && blue >= 16, "{size:?}: ball in {red}, goal in {blue} of 64 frames");
    }
}
