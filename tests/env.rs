//! The environment and the learning loop end to end: GPU features against the
//! CPU segmenter, image-mode states against oracle states, determinism, and a
//! trained keeper against the baselines.

mod common;

use nalgebra::Vector2;
use omni_keeper::env::{EnvError, ObsMode, VecEnv, features_from_moments, features_from_segmenter};
use omni_keeper::episode::{EpisodeRunner, Episodes, Next};
use omni_keeper::learn::{Learner, LearnerSnapshot, Percept, QLearner, restore_learner};
use omni_keeper::oracle::mask_features;
use omni_keeper::perception::{PerceptionConfig, Segmenter};
use omni_keeper::quantize::{ImageFeatures, Quantizer};
use omni_keeper::render::Renderer;
use omni_keeper::scene::Scene;
use omni_keeper::sim::Step;
use omni_keeper::train::{
    Checkpoint, Policy, Progress, Silent, TrainError, TrainMonitor, TrainOptions, Trained, eval_starts, evaluate, train,
};
use rand::rngs::StdRng;
use rand::{Rng, SeedableRng};

fn small_scene() -> Scene {
    let mut s = Scene::default().resized(160, 120).unwrap();
    s.camera.supersampling = 1;
    s
}

#[test]
fn gpu_features_agree_with_the_cpu_segmenter() {
    let Some(ctx) = common::gpu() else { return };
    let scene = small_scene();
    let mut r = Renderer::new(&ctx, &scene).unwrap();
    // The GPU applies the colour rule alone; the CPU segmenter's outline
    // refinement moves the odd outline pixel, so the pixel-set comparison
    // uses the rule alone and the state comparison the refined default.
    let mut seg = Segmenter::new(&PerceptionConfig { refine_edges: false, ..scene.perception.clone() }).unwrap();
    let mut refined = Segmenter::new(&scene.perception).unwrap();
    assert!(scene.perception.refine_edges);
    let frames = common::random_frames(&scene, 256, 7, scene.camera.zoom_max_mm / 2.0);
    let images = r.render(&frames).unwrap();
    let moments = r.render_moments(&frames).unwrap().to_vec();
    let centre = scene.sensor().centre();
    let q = Quantizer::new(&scene.state, false).unwrap();
    let (mut same_state, mut same_refined, mut one_component, mut worst) = (0, 0, 0, 0.0f64);
    for (img, m) in images.iter().zip(&moments) {
        let cpu = seg.segment((&img.rgb).into(), None).unwrap();
        // Where the CPU's largest component holds every red pixel the GPU
        // counted, both centroids are means over the same pixel set: they
        // agree to the shader's fixed point (1/16 px).
        if cpu.ball.visible && cpu.ball.area_px == m.red_count {
            one_component += 1;
            let d = (cpu.ball.u_px - m.red_centroid.0).hypot(cpu.ball.v_px - m.red_centroid.1);
            worst = worst.max(d);
            assert!(d < 0.5, "ball centroid {d} px apart");
        }
        let fg = q.quantize(&features_from_moments(m, centre, scene.perception.min_area_px), None);
        if fg == q.quantize(&features_from_segmenter(&cpu), None) {
            same_state += 1;
        }
        if fg == q.quantize(&features_from_segmenter(&refined.segment((&img.rgb).into(), None).unwrap()), None) {
            same_refined += 1;
        }
    }
    let share = same_state as f64 / frames.len() as f64;
    let share_refined = same_refined as f64 / frames.len() as f64;
    eprintln!(
        "GPU vs CPU features: {one_component} one-component balls, worst centroid {worst:.4} px, same state \
         {share:.3} (rule alone), {share_refined:.3} (refined outline)"
    );
    assert!(one_component > 50, "only {one_component} frames had a single-component ball");
    assert!(share >= 0.99, "same quantized state on only {share:.3} of frames");
    // Refinement moves the goal's nearest radius or the ball's centroid by a
    // few hundredths of a pixel, which crosses a state threshold now and
    // then: measured 0.996.
    assert!(share_refined >= 0.97, "same quantized state as the refined segmenter on only {share_refined:.3}");
}

/// Runs random-policy trials in image mode and quantizes, at every step, both
/// the image features (the episode loop's state) and the oracle's features of
/// the same world at the same focal length.
fn state_agreement(ctx: &omni_keeper::gpu::GpuContext, attention: bool) -> (usize, usize) {
    let scene = small_scene();
    let mut env = VecEnv::new(Some(ctx), &scene, ObsMode::Image, attention, 32).unwrap();
    let mut rng = StdRng::seed_from_u64(11);
    for i in 0..env.len() {
        env.reset(i, &mut rng).unwrap();
    }
    let mut runner = EpisodeRunner::new(&env).unwrap();
    let mut agreement = Agreement {
        q: Quantizer::new(&scene.state, attention).unwrap(),
        scene,
        rng,
        prev_orc: vec![None; env.len()],
        same: 0,
        total: 0,
    };
    for _ in 0..150 {
        runner.round(&mut env, &mut agreement).unwrap();
    }
    (agreement.same, agreement.total)
}

/// The hooks of [`state_agreement`]: random actions, oracle states beside.
struct Agreement {
    scene: Scene,
    q: Quantizer,
    rng: StdRng,
    prev_orc: Vec<Option<ImageFeatures>>,
    same: usize,
    total: usize,
}

impl Episodes for Agreement {
    type Error = EnvError;

    fn act(&mut self, env: &VecEnv, i: usize, frame: &Percept) -> usize {
        let w = env.world(i);
        let orc = mask_features(&self.scene, &w.robot, Vector2::new(w.ball.x, w.ball.y), frame.focal_mm).unwrap();
        if frame.state == self.q.quantize(&orc, self.prev_orc[i].as_ref()) {
            self.same += 1;
        }
        self.total += 1;
        self.prev_orc[i] = Some(orc);
        self.rng.random_range(0..9)
    }

    fn stepped(&mut self, env: &mut VecEnv, i: usize, step: &Step) -> Result<Next, EnvError> {
        if step.outcome.is_terminal() {
            env.reset(i, &mut self.rng)?;
            self.prev_orc[i] = None;
        }
        Ok(Next::Continue)
    }
}

#[test]
fn image_and_oracle_states_agree() {
    let Some(ctx) = common::gpu() else { return };
    for attention in [false, true] {
        let (same, total) = state_agreement(&ctx, attention);
        let share = same as f64 / total as f64;
        eprintln!("attention {attention}: image and oracle states agree on {share:.3} of {total} steps");
        assert!(share >= 0.95, "attention {attention}: agreement {share:.3} < 0.95");
    }
}

fn paper_agent(scene: &Scene, attention: bool) -> Box<dyn Learner> {
    Box::new(QLearner::new(scene.state.num_states(attention), scene.learning.clone()).unwrap())
}

fn short_run(seed: u64) -> Trained {
    let scene = small_scene();
    let mut env = VecEnv::new(None, &scene, ObsMode::Oracle, true, 8).unwrap();
    let mut eval = VecEnv::new(None, &scene, ObsMode::Oracle, true, 8).unwrap();
    let opts = TrainOptions { trials: 200, seed, eval_every: 100, eval_trials: 50 };
    train(&mut env, &mut eval, &opts, paper_agent(&scene, true), None, &mut Silent).unwrap()
}

#[test]
fn training_is_deterministic_for_a_seed() {
    let a = short_run(3);
    let b = short_run(3);
    assert_eq!(a.curve, b.curve);
    assert_eq!(a.learner.snapshot(), b.learner.snapshot());
    assert_eq!(a.steps, b.steps);
    let c = short_run(4);
    assert_ne!(a.learner.snapshot().body, c.learner.snapshot().body);
    assert_eq!(a.curve.len(), 3, "evaluations at 0, 100 and 200 trials");
}

/// Keeps every checkpoint a run hands out.
#[derive(Default)]
struct Keep(Vec<(Progress, LearnerSnapshot)>);

impl TrainMonitor for Keep {
    fn checkpoint(&mut self, c: &Checkpoint<'_>) -> Result<(), TrainError> {
        self.0.push((c.progress.clone(), c.learner.snapshot()));
        Ok(())
    }
}

#[test]
fn a_run_resumed_from_any_checkpoint_ends_exactly_as_the_uninterrupted_one() {
    // Attention on and off; evaluation points every 40 trials fall in the
    // middle of rounds of 7 environments, with trials in flight everywhere.
    for attention in [true, false] {
        let scene = small_scene();
        let opts = TrainOptions { trials: 200, seed: 9, eval_every: 40, eval_trials: 20 };
        let envs = |n| VecEnv::new(None, &scene, ObsMode::Oracle, attention, n).unwrap();
        let mut keep = Keep::default();
        let whole = train(&mut envs(7), &mut envs(7), &opts, paper_agent(&scene, attention), None, &mut keep).unwrap();
        assert_eq!(keep.0.len(), 6, "a checkpoint after the first round and the evaluations at 40 … 200");
        for (k, (progress, learner)) in keep.0.iter().enumerate().take(5) {
            // The first round's checkpoint comes before any trial could end.
            let first = if k == 0 { 0 } else { 40 * k as u64 };
            assert!(!progress.finished && progress.trials_done >= first, "checkpoint {k}");
            assert!(k > 0 || progress.curve.len() == 1, "the first checkpoint holds the trial-0 evaluation");
            let learner = restore_learner(learner, &scene).unwrap();
            let resumed = train(&mut envs(7), &mut envs(7), &opts, learner, Some(progress), &mut Silent).unwrap();
            assert_eq!(resumed.curve, whole.curve, "attention {attention}, resumed at checkpoint {k}");
            assert_eq!(resumed.steps, whole.steps, "attention {attention}, resumed at checkpoint {k}");
            assert_eq!(resumed.learner.snapshot(), whole.learner.snapshot(), "resumed at checkpoint {k}");
        }
        assert!(keep.0[5].0.finished);
    }
}

#[test]
fn a_stopped_run_checkpoints_where_it_stopped() {
    struct StopAt(u64, Keep, std::cell::Cell<u64>);
    impl TrainMonitor for StopAt {
        fn trial_done(&mut self, trials: u64, _: u64) {
            self.2.set(trials);
        }
        fn checkpoint(&mut self, c: &Checkpoint<'_>) -> Result<(), TrainError> {
            self.1.checkpoint(c)
        }
        fn should_stop(&self) -> bool {
            self.2.get() >= self.0
        }
    }
    let scene = small_scene();
    let opts = TrainOptions { trials: 120, seed: 2, eval_every: 1000, eval_trials: 10 };
    let envs = |n| VecEnv::new(None, &scene, ObsMode::Oracle, true, n).unwrap();
    let whole = train(&mut envs(5), &mut envs(5), &opts, paper_agent(&scene, true), None, &mut Silent).unwrap();
    let mut stop = StopAt(57, Keep::default(), Default::default());
    let e = train(&mut envs(5), &mut envs(5), &opts, paper_agent(&scene, true), None, &mut stop);
    assert!(matches!(e, Err(TrainError::Interrupted)));
    let (progress, learner) = stop.1.0.pop().expect("a checkpoint at the stop");
    assert!((57..62).contains(&progress.trials_done), "{}", progress.trials_done);
    let learner = restore_learner(&learner, &scene).unwrap();
    let resumed = train(&mut envs(5), &mut envs(5), &opts, learner, Some(&progress), &mut Silent).unwrap();
    assert_eq!(resumed.curve, whole.curve);
    assert_eq!(resumed.learner.snapshot(), whole.learner.snapshot());
}

#[test]
fn a_trained_keeper_beats_random_and_standing_still() {
    // Oracle mode, so the test needs no GPU.
    let scene = small_scene();
    let mut env = VecEnv::new(None, &scene, ObsMode::Oracle, true, 16).unwrap();
    let mut eval = VecEnv::new(None, &scene, ObsMode::Oracle, true, 16).unwrap();
    let opts = TrainOptions { trials: 3000, seed: 1, eval_every: 3000, eval_trials: 10 };
    let trained = train(&mut env, &mut eval, &opts, paper_agent(&scene, true), None, &mut Silent).unwrap();
    let starts = eval_starts(1000);
    let greedy = evaluate(&mut eval, Some(&*trained.learner), Policy::Greedy, &starts).unwrap();
    let random = evaluate(&mut eval, None, Policy::Random, &starts).unwrap();
    let still = evaluate(&mut eval, None, Policy::StandStill, &starts).unwrap();
    let intercept = evaluate(&mut eval, None, Policy::Intercept, &starts).unwrap();
    eprintln!(
        "success on 1000 starts: trained {:.3}, random {:.3}, stand still {:.3}, intercept (cheating) {:.3}",
        greedy.success_rate(),
        random.success_rate(),
        still.success_rate(),
        intercept.success_rate()
    );
    // The cheating upper reference sits far above the learner.
    assert!(intercept.success_ci95().0 > greedy.success_ci95().1, "intercept {intercept:?} vs trained {greedy:?}");
    // "Clear margin": the 95 % intervals do not overlap.
    let (lo, _) = greedy.success_ci95();
    assert!(lo > random.success_ci95().1, "trained {greedy:?} vs random {random:?}");
    assert!(lo > still.success_ci95().1, "trained {greedy:?} vs still {still:?}");
}

#[test]
fn observe_rgb_gives_observe_and_the_rendered_frames() {
    let Some(ctx) = common::gpu() else { return };
    let scene = small_scene();
    let mut r = Renderer::new(&ctx, &scene).unwrap();
    let n = 16;
    let px = (scene.camera.width_px * scene.camera.height_px * 3) as usize;
    for attention in [false, true] {
        // Two environments on the same worlds: one observes with the GPU
        // moments pass alone, the other reads the frames back with the
        // moments the shader counted on them.
        let mut gpu = VecEnv::new(Some(&ctx), &scene, ObsMode::Image, attention, n).unwrap();
        let mut read = VecEnv::new(Some(&ctx), &scene, ObsMode::Image, attention, n).unwrap();
        let mut rng = StdRng::seed_from_u64(11);
        for i in 0..n {
            gpu.reset(i, &mut rng).unwrap();
            read.set_world(i, gpu.world(i).clone());
        }
        let mut seen = 0;
        for _ in 0..8 {
            let a = gpu.observe().unwrap().to_vec();
            let mut rgb = vec![0u8; n * px];
            let b = read.observe_rgb(&mut rgb).unwrap().to_vec();
            assert_eq!(a, b, "attention {attention}");
            let again = r.render(read.last_frames()).unwrap();
            for (f, g) in rgb.chunks_exact(px).zip(&again) {
                assert!(f == g.rgb.as_raw().as_slice(), "the colours are the frames' bytes");
            }
            seen += b.iter().filter(|o| o.features.ball.is_some()).count();
            for i in 0..n {
                let action = omni_keeper::sim::Action::from_index(i % 9).unwrap();
                if !gpu.world(i).outcome.is_terminal() {
                    gpu.step(i, action).unwrap();
                    read.step(i, action).unwrap();
                }
            }
        }
        assert!(seen > n, "the ball is seen in {seen} of {} observations", 8 * n);
    }
    // image-cpu: the same bytes, the segmenter's features (attention off,
    // so the frames do not depend on the features).
    let mut cpu = VecEnv::new(Some(&ctx), &scene, ObsMode::ImageCpu, false, 2).unwrap();
    let mut rng = StdRng::seed_from_u64(12);
    for i in 0..2 {
        cpu.reset(i, &mut rng).unwrap();
    }
    let mut rgb = vec![0u8; 2 * px];
    let b = cpu.observe_rgb(&mut rgb).unwrap().to_vec();
    let again = r.render(cpu.last_frames()).unwrap();
    assert_eq!(b, cpu.observe().unwrap(), "image-cpu observations");
    assert!(rgb.chunks_exact(px).zip(&again).all(|(f, g)| f == g.rgb.as_raw().as_slice()), "image-cpu colours");
    // A buffer of the wrong size is refused, naming both sizes (both modes).
    for mode in [ObsMode::Image, ObsMode::ImageCpu] {
        let mut env = VecEnv::new(Some(&ctx), &scene, mode, false, 2).unwrap();
        let e = env.observe_rgb(&mut vec![0u8; px]).unwrap_err().to_string();
        assert!(e.contains(&px.to_string()) && e.contains(&(2 * px).to_string()), "{mode}: {e}");
    }
    let mut oracle = VecEnv::new(None, &scene, ObsMode::Oracle, false, 1).unwrap();
    assert!(matches!(oracle.observe_rgb(&mut []), Err(EnvError::NeedsGpu(ObsMode::Oracle))));
}
