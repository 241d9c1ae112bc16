use omni_keeper::{
    geometry::Pose,
    gpu::GpuContext,
    render::{FrameSpec, Renderer},
    scene::Scene,
};
fn main() {
    let ctx = GpuContext::new().unwrap();
    println!("{}", ctx.summary());
    let scene = Scene::default();
    let mut r = Renderer::new(&ctx, &scene).unwrap();
    let spec = FrameSpec {
        pose: Pose::new(0.0, 600.0, std::f64::consts::FRAC_PI_2),
        ball: [500.0, 1400.0],
        focal_mm: 10.0,
        noise_seed: 0,
    };
    let t = std::time::Instant::now();
    let f = r.render_one(&spec).unwrap();
    println!("first {:?}", t.elapsed());
    let t = std::time::Instant::now();
    for _ in 0..10 {
        r.render_one(&spec).unwrap();
    }
    println!("10x {:?}", t.elapsed());
    f.rgb.save("/tmp/quick.png").unwrap();
    let m = r.render_moments(&[spec]).unwrap();
    println!("{:?}", m);
}
