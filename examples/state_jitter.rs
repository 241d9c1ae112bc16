//! Feature jitter and state flicker of the paper's state space, per training
//! resolution: how much of the per-frame change substates ("ball direction
//! change", "ball distance change") is pixel noise rather than motion.
//!
//! For B random docs/design.md §7 starts per setting, image mode (rendered frames,
//! 1 sample per pixel, GPU colour moments), the keeper driven by a policy
//! (random actions, or standing still so that only the ball moves), every
//! frame in which the ball is seen now and one frame before gives:
//!
//! - the measured per-frame change of the ball's image radius `Δr` and
//!   direction `Δθ`, and the same change of the **analytic projection of the
//!   ball's centre** (eq. 1, no pixels): the motion without the sampling;
//! - jitter: the spread (sd) of measured − analytic, in px (the direction
//!   as the arc `Δθ·r` the centroid moves through), and
//!   the spread of the analytic change itself (the signal);
//! - flicker: the share of frames whose change substate read from the
//!   measured features differs from the one read from the analytic motion
//!   at the scene's bands;
//! - decision rate: the share of frames whose full quantized state differs
//!   from the previous frame's, from the measured features and from the
//!   analytic ball (the goal as measured in both), which is what the
//!   action-hold rule (docs/design.md §9) sees.
//!
//! `cargo run --release --example state_jitter [B] [FRAMES]` (defaults 256, 150).

use nalgebra::Vector3;
use omni_keeper::env::{ObsMode, VecEnv};
use omni_keeper::geometry::wrap_pi;
use omni_keeper::gpu::GpuContext;
use omni_keeper::labels::point_label;
use omni_keeper::quantize::{ImageFeatures, Polar, Quantizer};
use omni_keeper::scene::Scene;
use omni_keeper::sim::Action;
use rand::{Rng, SeedableRng, rngs::StdRng};

#[derive(Default)]
struct Acc {
    n: f64,
    s: f64,
    s2: f64,
}

impl Acc {
    fn add(&mut self, x: f64) {
        self.n += 1.0;
        self.s += x;
        self.s2 += x * x;
    }
    fn sd(&self) -> f64 {
        let m = self.s / self.n.max(1.0);
        (self.s2 / self.n.max(1.0) - m * m).max(0.0).sqrt()
    }
}

fn main() -> anyhow::Result<()> {
    let args: Vec<usize> = std::env::args().skip(1).filter_map(|a| a.parse().ok()).collect();
    let b = args.first().copied().unwrap_or(256);
    let frames = args.get(1).copied().unwrap_or(150);
    let ctx = GpuContext::new()?;
    let still = Action::all().iter().position(|a| a.wheel_speeds(1.0) == (0.0, 0.0)).expect("a stop action");
    println!(
        "{:<9} {:<5} {:<6} {:>7} {:>9} {:>9} {:>9} {:>9} {:>8} {:>8} {:>9} {:>9}",
        "size",
        "attn",
        "policy",
        "frames",
        "Δr jit px",
        "Δr sig px",
        "Δθ arc jit px",
        "Δθ arc sig px",
        "r flick",
        "θ flick",
        "chg meas",
        "chg true"
    );
    for (w, h) in [(160u32, 120u32), (320, 240), (640, 480)] {
        let mut scene = Scene::default().resized(w, h)?;
        scene.camera.supersampling = 1;
        let c = scene.state.clone();
        for attention in [false, true] {
            let q = Quantizer::new(&c, attention)?;
            let changes = Quantizer::new(&c, false)?;
            for policy in ["random", "still"] {
                let mut env = VecEnv::new(Some(&ctx), &scene, ObsMode::Image, attention, b)?;
                let mut rng = StdRng::seed_from_u64(17);
                for i in 0..b {
                    env.reset(i, &mut rng)?;
                }
                let (mut jr, mut sr, mut jt, mut st) = (Acc::default(), Acc::default(), Acc::default(), Acc::default());
                let (mut n, mut r_flick, mut t_flick, mut chg_meas, mut chg_true, mut n_state) = (0, 0, 0, 0, 0, 0);
                let mut prev: Vec<Option<(ImageFeatures, ImageFeatures)>> = vec![None; b];
                let mut prev_state: Vec<Option<(usize, usize)>> = vec![None; b];
                for _ in 0..frames {
                    let obs: Vec<(ImageFeatures, f64)> =
                        env.observe()?.iter().map(|o| (o.features, o.focal_mm)).collect();
                    for i in 0..b {
                        let (meas, focal) = obs[i];
                        let world = env.world(i).clone();
                        let cam = scene.camera_at(focal)?;
                        let centre = Vector3::new(world.ball.x, world.ball.y, scene.ball.radius_mm);
                        // The measured features with the ball replaced by its
                        // centre's analytic projection (seen when measured seen).
                        let truth = ImageFeatures {
                            ball: meas.ball.and_then(|_| {
                                point_label(&scene, &cam, &world.robot, centre)
                                    .map(|p| Polar { r_px: p.r_px, theta_rad: p.theta_deg.to_radians() })
                            }),
                            goal: meas.goal,
                        };
                        if let Some((pm, pt)) = prev[i]
                            && let (Some(a), Some(pa), Some(t), Some(ptb)) = (meas.ball, pm.ball, truth.ball, pt.ball)
                        {
                            let (dr, dt) = (a.r_px - pa.r_px, wrap_pi(a.theta_rad - pa.theta_rad));
                            let (tr, tt) = (t.r_px - ptb.r_px, wrap_pi(t.theta_rad - ptb.theta_rad));
                            jr.add(dr - tr);
                            sr.add(tr);
                            // Direction as the arc the centroid moved through (px).
                            jt.add(dt * a.r_px - tt * t.r_px);
                            st.add(tt * t.r_px);
                            n += 1;
                            // The change substates as the quantizer reads them (the
                            // one without attention has both), measured and analytic.
                            let (sm, st_) = (changes.classify(&meas, Some(&pm)), changes.classify(&truth, Some(&pt)));
                            let (bm, bt) = (sm.ball.expect("seen"), st_.ball.expect("seen"));
                            r_flick += (bm.distance.map(|d| d.1) != bt.distance.map(|d| d.1)) as usize;
                            t_flick += (bm.turn != bt.turn) as usize;
                        }
                        let sm = q.quantize(&meas, prev[i].as_ref().map(|p| &p.0));
                        let stt = q.quantize(&truth, prev[i].as_ref().map(|p| &p.1));
                        if let Some((pm, pt)) = prev_state[i] {
                            n_state += 1;
                            chg_meas += (sm != pm) as usize;
                            chg_true += (stt != pt) as usize;
                        }
                        prev[i] = Some((meas, truth));
                        prev_state[i] = Some((sm, stt));
                    }
                    for i in 0..b {
                        let a = if policy == "still" { still } else { rng.random_range(0..Action::all().len()) };
                        let step = env.step(i, Action::from_index(a).expect("in range"))?;
                        if step.outcome.is_terminal() {
                            env.reset(i, &mut rng)?;
                            prev[i] = None;
                            prev_state[i] = None;
                        }
                    }
                }
                let share = |k: usize, n: usize| 100.0 * k as f64 / n.max(1) as f64;
                println!(
                    "{:<9} {:<5} {:<6} {:>7} {:>9.3} {:>9.3} {:>9.3} {:>9.3} {:>7.1}% {:>7.1}% {:>8.1}% {:>8.1}%",
                    format!("{w}x{h}"),
                    if attention { "on" } else { "off" },
                    policy,
                    n,
                    jr.sd(),
                    sr.sd(),
                    jt.sd(),
                    st.sd(),
                    share(r_flick, n),
                    share(t_flick, n),
                    share(chg_meas, n_state),
                    share(chg_true, n_state),
                );
            }
        }
    }
    println!(
        "bands: Δr {} px, arc |Δθ|·r {} px (at every size)",
        Scene::default().state.ball_radial_band_px,
        Scene::default().state.ball_turn_band_px
    );
    Ok(())
}
