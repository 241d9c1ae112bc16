//! Oracle-mode speed (criterion; `cargo bench --bench oracle`), no GPU:
//!
//! - `oracle_env_step`: whole environment steps at B = 1 on one thread
//!   (closed-form features, quantizer, ε-greedy Q-update, simulation), as
//!   `omnikeeper bench` times them, attention off and on;
//! - `oracle_features`: [`Oracle::features`] alone on fixed random-start
//!   frames at 160×120, closed form and the ray-traced mask oracle.
//!
//! `cargo bench --bench oracle -- --profile N` instead runs N environment
//! steps (attention off) untimed, for a profiler (`perf record`,
//! `valgrind --tool=callgrind`).

use std::time::Duration;

use criterion::{Criterion, Throughput};
use nalgebra::Vector2;
use omni_keeper::app::bench::{oracle_run, oracle_scene};
use omni_keeper::env::ObsMode;
use omni_keeper::oracle::{Oracle, mask_features};
use omni_keeper::scene::Scene;
use omni_keeper::sim::Field;
use rand::SeedableRng;
use rand::rngs::StdRng;

fn main() {
    let scene = oracle_scene(&Scene::default()).expect("default scene");
    let args: Vec<String> = std::env::args().collect();
    if let Some(i) = args.iter().position(|a| a == "--profile") {
        let n = args.get(i + 1).and_then(|s| s.parse().ok()).unwrap_or(1_000_000);
        oracle_run(&scene, ObsMode::Oracle, false, n, 3).expect("oracle run");
        return;
    }
    let quick = std::env::var_os("CI").is_some();
    let mut c = Criterion::default()
        .configure_from_args()
        .measurement_time(Duration::from_secs(if quick { 1 } else { 5 }))
        .warm_up_time(Duration::from_millis(500));
    let mut g = c.benchmark_group("oracle_env_step");
    const STEPS: u64 = 10_000;
    g.throughput(Throughput::Elements(STEPS));
    for attention in [false, true] {
        let name = if attention { "attention_on" } else { "attention_off" };
        g.bench_function(name, |b| b.iter(|| oracle_run(&scene, ObsMode::Oracle, attention, STEPS, 3).unwrap()));
    }
    g.finish();

    let field = Field::new(&scene).expect("field");
    let mut rng = StdRng::seed_from_u64(7);
    let frames: Vec<_> = (0..256).map(|_| field.reset(&mut rng).expect("start")).collect();
    let oracle = Oracle::new(&scene).expect("oracle");
    let mut g = c.benchmark_group("oracle_features");
    g.throughput(Throughput::Elements(frames.len() as u64));
    g.bench_function("closed_form", |b| {
        b.iter(|| {
            for w in &frames {
                std::hint::black_box(oracle.features(&w.robot, w.ball, 10.0).unwrap());
            }
        })
    });
    g.bench_function("mask_oracle", |b| {
        b.iter(|| {
            for w in &frames {
                let ball = Vector2::new(w.ball.x, w.ball.y);
                std::hint::black_box(mask_features(&scene, &w.robot, ball, 10.0).unwrap());
            }
        })
    });
    g.finish();
    c.final_summary();
}
