//! Scratch timing and checking program for the renderer.
//!
//! `quick time MODE N [B]`: median over N batches, MODE = img640 | img160 | mom640 | mom160.
//! `quick dump DIR`: renders a fixed set of random frames and moments into DIR (raw files).
use omni_keeper::{
    geometry::Pose,
    gpu::GpuContext,
    render::{FrameSpec, Renderer},
    scene::Scene,
};
use std::io::Write;

struct Lcg(u64);
impl Lcg {
    fn next(&mut self) -> f64 {
        self.0 = self.0.wrapping_mul(6364136223846793005).wrapping_add(1442695040888963407);
        (self.0 >> 11) as f64 / (1u64 << 53) as f64
    }
    fn range(&mut self, a: f64, b: f64) -> f64 {
        a + (b - a) * self.next()
    }
}

fn random_specs(n: usize, seed: u64) -> Vec<FrameSpec> {
    let mut g = Lcg(seed);
    (0..n)
        .map(|k| {
            let near_goal = k % 3 == 0;
            let (x, y) = if near_goal {
                (g.range(-1200.0, 1200.0), g.range(250.0, 900.0))
            } else {
                (g.range(-2000.0, 2000.0), g.range(250.0, 3800.0))
            };
            let heading = g.range(-3.2, 3.2);
            let dist = g.range(310.0, 3000.0);
            let az = g.range(-3.2, 3.2);
            let focal = if k % 4 == 0 { g.range(5.0, 40.0) } else { g.range(6.0, 14.0) };
            FrameSpec {
                pose: Pose::new(x, y, heading),
                ball: [x + dist * az.cos(), y + dist * az.sin()],
                focal_mm: focal,
                noise_seed: k as u32,
            }
        })
        .collect()
}

fn time(mode: &str, n: usize, b: usize) {
    let ctx = GpuContext::new().unwrap();
    let mut scene = Scene::default();
    if mode.ends_with("160") {
        scene = scene.resized(160, 120).unwrap();
        scene.camera.supersampling = 1;
    }
    let specs: Vec<FrameSpec> = (0..b)
        .map(|i| FrameSpec {
            pose: Pose::new(-300.0 + i as f64, 600.0, std::f64::consts::FRAC_PI_2 + 0.01 * i as f64),
            ball: [500.0, 1400.0],
            focal_mm: 10.0,
            noise_seed: 0,
        })
        .collect();
    let mut r = Renderer::new(&ctx, &scene).unwrap();
    let img = mode.starts_with("img");
    let run = |r: &mut Renderer| {
        if img {
            r.render(&specs).unwrap();
        } else {
            r.render_moments(&specs).unwrap();
        }
    };
    run(&mut r);
    let mut times = Vec::new();
    for _ in 0..n {
        let t = std::time::Instant::now();
        run(&mut r);
        times.push(t.elapsed().as_secs_f64());
    }
    times.sort_by(f64::total_cmp);
    let med = times[times.len() / 2];
    println!(
        "{mode} B={b}: median {:.3} ms/batch, {:.0} frames/s (min {:.3} ms)",
        med * 1e3,
        b as f64 / med,
        times[0] * 1e3
    );
}

fn dump(dir: &str) {
    std::fs::create_dir_all(dir).unwrap();
    let ctx = GpuContext::new().unwrap();
    let base = Scene::default();
    // (name, width, height, supersampling, noise σ, shadows)
    let configs: [(&str, u32, u32, u32, f64, bool); 7] = [
        ("640s2", 640, 480, 2, 0.0, true),
        ("640s1", 640, 480, 1, 0.0, true),
        ("160s1", 160, 120, 1, 0.0, true),
        ("640s2n", 640, 480, 2, 10.0, true),
        ("160s1n", 160, 120, 1, 8.0, true),
        ("320s3", 320, 240, 3, 0.0, true),
        ("160s2x", 160, 120, 2, 0.0, false),
    ];
    let mut r = Renderer::new(&ctx, &base).unwrap();
    for (k, (name, w, h, ss, sigma, shadows)) in configs.into_iter().enumerate() {
        let mut scene = if w == 640 { base.clone() } else { base.resized(w, h).unwrap() };
        scene.camera.supersampling = ss;
        scene.camera.noise_sigma = sigma;
        scene.light.shadows = shadows;
        r.set_scene(&scene).unwrap();
        let specs = random_specs(24, 1000 + k as u64);
        let mut f = std::fs::File::create(format!("{dir}/{name}.frames")).unwrap();
        let mut m = std::fs::File::create(format!("{dir}/{name}.moments")).unwrap();
        for chunk in specs.chunks(8) {
            for fr in r.render(chunk).unwrap() {
                f.write_all(fr.rgb.as_raw()).unwrap();
                f.write_all(fr.ids.as_raw()).unwrap();
            }
            for mo in r.render_moments(chunk).unwrap() {
                writeln!(
                    m,
                    "{} {:.6} {:.6} {} {:.6} {:.6} {:.6}",
                    mo.red_count,
                    mo.red_centroid.0,
                    mo.red_centroid.1,
                    mo.blue_count,
                    mo.blue_centroid.0,
                    mo.blue_centroid.1,
                    mo.blue_min_radius
                )
                .unwrap();
            }
        }
    }
}

fn main() {
    let args: Vec<String> = std::env::args().collect();
    match args.get(1).map(String::as_str) {
        Some("dump") => dump(&args[2]),
        Some("time") => {
            let mode = args.get(2).map(String::as_str).unwrap_or("mom160");
            let n: usize = args.get(3).and_then(|s| s.parse().ok()).unwrap_or(10);
            let b: usize = args.get(4).and_then(|s| s.parse().ok()).unwrap_or(1);
            time(mode, n, b);
        }
        _ => eprintln!("usage: quick time MODE N [B] | quick dump DIR"),
    }
}
