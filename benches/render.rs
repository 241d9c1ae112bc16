//! Renderer throughput (criterion; `cargo bench --bench render`).
//!
//! - `trace`: camera rays per second of the ray tracer alone: 640×480 at 2×2
//!   supersampling through `render_moments` (no frame read-back); a ray is a
//!   camera sample that reaches the mirror (inside the rim's image), each
//!   traced to the mirror, reflected, traced into the field and, where lit,
//!   on to the light.
//! - `moments_160x120_1spp`: frames per second of the batched perception at
//!   the training loop's image size, batches of 1, 16, 256, 1024.
//! - `render_readback`: frames per second of `render` (frames read back and
//!   split into RGB + ids), 640×480 2×2 and 160×120 1 spp.
//!
//! Criterion's throughput is in elements per second: rays for `trace`, frames
//! for the others; a summary table in frames/s and rays/s follows. Every
//! frame is at f = 10 mm (the rim's image 158 px in radius at 640×480), robots
//! and balls spread over the field. With `CI=true` the measurements are
//! shorter and the largest batch is left out. Without a GPU adapter the bench
//! prints why and exits successfully.

use std::cell::RefCell;
use std::time::{Duration, Instant};

use criterion::{BenchmarkId, Criterion, Throughput};
use omni_keeper::geometry::Pose;
use omni_keeper::gpu::GpuContext;
use omni_keeper::render::{FrameSpec, Renderer};
use omni_keeper::scene::Scene;

/// Focal length of every benchmark frame (mm).
const FOCAL_MM: f64 = 10.0;

/// `n` frames: robots on a grid over the half field, headings and ball
/// directions turning, the ball 0.4–2.4 m away (deterministic).
fn specs(n: usize) -> Vec<FrameSpec> {
    (0..n)
        .map(|k| {
            let kf = k as f64;
            let (x, y) = (-1800.0 + 3600.0 * ((kf * 0.618) % 1.0), 400.0 + 3200.0 * ((kf * 0.382) % 1.0));
            let heading = kf * 0.7;
            let (az, dist) = (kf * 2.3, 400.0 + 2000.0 * ((kf * 0.271) % 1.0));
            FrameSpec {
                pose: Pose::new(x, y, heading),
                ball: [x + dist * az.cos(), y + dist * az.sin()],
                focal_mm: FOCAL_MM,
                noise_seed: k as u32,
            }
        })
        .collect()
}

/// Camera samples of one frame that reach the mirror: the shader's own test
/// (f² ≥ tan²γ_rim · r_s² at the sample's sensor point).
fn mirror_rays_per_frame(scene: &Scene, focal: f64) -> u64 {
    let s = scene.sensor();
    let tg = scene.mirror().tan_gamma_rim();
    let (cx, cy) = s.centre();
    let n = scene.camera.supersampling;
    let mut rays = 0;
    for j in 0..s.height * n {
        let ys = (cy - (j as f64 + 0.5) / n as f64) * s.pitch;
        for i in 0..s.width * n {
            let xs = ((i as f64 + 0.5) / n as f64 - cx) * s.pitch;
            if focal * focal >= tg * tg * (xs * xs + ys * ys) {
                rays += 1;
            }
        }
    }
    rays
}

/// One summary row: name, elements per call, unit, seconds per call.
type Row = (String, u64, &'static str, Vec<f64>);

/// Runs `f` under criterion as `group/function/parameter` and keeps the
/// per-call times for the summary.
fn bench(
    group: &mut criterion::BenchmarkGroup<'_, criterion::measurement::WallTime>,
    rows: &RefCell<Vec<Row>>,
    (group_name, function, parameter): (&str, &str, usize),
    elements: u64,
    unit: &'static str,
    mut f: impl FnMut(),
) {
    let k = rows.borrow().len();
    rows.borrow_mut().push((format!("{group_name}/{function}/{parameter}"), elements, unit, Vec::new()));
    group.throughput(Throughput::Elements(elements));
    group.bench_function(BenchmarkId::new(function, parameter), |b| {
        b.iter_custom(|iters| {
            let t = Instant::now();
            for _ in 0..iters {
                f();
            }
            let d = t.elapsed();
            rows.borrow_mut()[k].3.push(d.as_secs_f64() / iters as f64);
            d
        })
    });
}

fn main() {
    let ctx = match GpuContext::new() {
        Ok(ctx) => ctx,
        Err(e) => {
            println!("render bench skipped: no GPU adapter ({e})");
            return;
        }
    };
    let ci = std::env::var("CI").is_ok_and(|v| v == "true");
    let (warm, measure) = if ci { (0.2, 1.0) } else { (1.0, 4.0) };
    let mut c = Criterion::default()
        .sample_size(10)
        .warm_up_time(Duration::from_secs_f64(warm))
        .measurement_time(Duration::from_secs_f64(measure))
        .without_plots()
        .configure_from_args();
    println!("adapter: {}", ctx.summary());
    let rows = RefCell::new(Vec::<Row>::new());

    let full = Scene::default();
    let mut small = full.resized(160, 120).expect("160x120 is a valid size");
    small.camera.supersampling = 1;

    // The tracer alone: 640×480, 2×2, moments only.
    {
        let mut r = Renderer::new(&ctx, &full).expect("renderer");
        let b = 4;
        let batch = specs(b);
        let rays = mirror_rays_per_frame(&full, FOCAL_MM) * b as u64;
        let mut g = c.benchmark_group("trace");
        bench(&mut g, &rows, ("trace", "640x480_2x2_rays", b), rays, "rays", || {
            r.render_moments(&batch).expect("render_moments");
        });
        g.finish();
    }

    // Batched perception at the training loop's size.
    {
        let mut r = Renderer::new(&ctx, &small).expect("renderer");
        let mut g = c.benchmark_group("moments_160x120_1spp");
        let sizes: &[usize] = if ci { &[1, 16, 256] } else { &[1, 16, 256, 1024] };
        for &b in sizes {
            let batch = specs(b);
            bench(&mut g, &rows, ("moments_160x120_1spp", "batch", b), b as u64, "frames", || {
                r.render_moments(&batch).expect("render_moments");
            });
        }
        g.finish();
    }

    // Whole frames read back.
    {
        let mut g = c.benchmark_group("render_readback");
        for (label, scene) in [("640x480_2x2", &full), ("160x120_1spp", &small)] {
            let mut r = Renderer::new(&ctx, scene).expect("renderer");
            let batch = specs(1);
            bench(&mut g, &rows, ("render_readback", label, 1), 1, "frames", || {
                r.render(&batch).expect("render");
            });
        }
        g.finish();
    }

    c.final_summary();
    println!("\nsummary ({}, median over criterion's samples):", ctx.summary().name);
    for (name, elements, unit, mut t) in rows.into_inner() {
        if t.is_empty() {
            continue;
        }
        t.sort_by(f64::total_cmp);
        let med = t[t.len() / 2];
        println!("  {name:<40} {:>12.0} {unit}/s  ({:.3} ms per call)", elements as f64 / med, med * 1e3);
    }
}
