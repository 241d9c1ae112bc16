use omni_keeper::{
    geometry::Pose,
    gpu::GpuContext,
    render::{FrameSpec, Renderer},
    scene::Scene,
};
fn main() {
    let ctx = GpuContext::new().unwrap();
    let mut scene = Scene::default();
    let spec = FrameSpec {
        pose: Pose::new(0.0, 600.0, std::f64::consts::FRAC_PI_2),
        ball: [500.0, 1400.0],
        focal_mm: 10.0,
        noise_seed: 0,
    };
    let mut r = Renderer::new(&ctx, &scene).unwrap();
    r.render_one(&spec).unwrap();
    let t = std::time::Instant::now();
    for _ in 0..5 {
        r.render_one(&spec).unwrap();
    }
    println!("640x480x4 img {:?}/frame", t.elapsed() / 5);
    let t = std::time::Instant::now();
    for _ in 0..5 {
        r.render_moments(&[spec]).unwrap();
    }
    println!("640x480x4 moments {:?}/frame", t.elapsed() / 5);
    scene = scene.resized(160, 120).unwrap();
    scene.camera.supersampling = 1;
    r.set_scene(&scene).unwrap();
    for b in [1usize, 16, 256] {
        let specs = vec![spec; b];
        r.render_moments(&specs).unwrap();
        let t = std::time::Instant::now();
        let n = 2000 / b + 2;
        for _ in 0..n {
            r.render_moments(&specs).unwrap();
        }
        let el = t.elapsed().as_secs_f64();
        println!("160x120x1 B={b}: {:.0} frames/s", (n * b) as f64 / el);
    }
}
