//! Study of the `tiles` keeper: trains it in oracle mode (the
//! image features without rendering) and evaluates it greedily on *tuning*
//! starts drawn from their own seed, never the fixed evaluation starts.
//!
//! `cargo run --release --example keeper_study -- [trials=N] [seeds=0,1]
//! [attention=on|off] [eval=N] [envs=B] [every=N] [KEY=VALUE …] [drop=INPUT]`
//!
//! `KEY` is a [`TileConfig`] field (alpha, gamma, lambda, hold_frames,
//! rate_frames, tilings, trace_cutoff) or epsilon_start / epsilon_end of the
//! scene's `[learning]` schedule;
//! `drop=INPUT` removes one input (a name of `cues::INPUT_NAMES`) from every
//! group, for the ablation. Prints one line per evaluation point and seed.

use std::time::Instant;

use omni_keeper::app::load_scene;
use omni_keeper::env::{EnvError, ObsMode, VecEnv};
use omni_keeper::episode::{EpisodeRunner, Episodes, Next};
use omni_keeper::learn::tiles::cues::INPUT_NAMES;
use omni_keeper::learn::tiles::{TileConfig, TileKeeper};
use omni_keeper::learn::{LearnConfig, Learner, Percept};
use omni_keeper::sim::Step;
use omni_keeper::train::{Policy, evaluate};
use rand::SeedableRng;
use rand::rngs::StdRng;

/// Seed of the tuning starts: not `train::EVAL_SEED`.
const TUNE_SEED: u64 = 0x7a11_5eed_0016;

fn tune_starts(n: usize) -> Vec<u64> {
    (0..n as u64).map(|k| TUNE_SEED.wrapping_add(k.wrapping_mul(0x9e37_79b9_7f4a_7c15))).collect()
}

struct Train<'a> {
    keeper: &'a mut TileKeeper,
    epsilon: &'a LearnConfig,
    rng: StdRng,
    done: u64,
    total: u64,
    stop_at: u64,
    steps: u64,
}

impl Episodes for Train<'_> {
    type Error = EnvError;
    fn act(&mut self, _: &VecEnv, i: usize, frame: &Percept) -> usize {
        let eps = self.epsilon.epsilon(self.done, self.total);
        self.keeper.act(i, frame, eps, &mut self.rng)
    }
    fn stepped(&mut self, env: &mut VecEnv, i: usize, step: &Step) -> Result<Next, EnvError> {
        self.steps += 1;
        let done = step.outcome.is_terminal();
        self.keeper.observe(i, step.reward, done);
        if !done {
            return Ok(Next::Continue);
        }
        self.done += 1;
        env.reset(i, &mut self.rng)?;
        Ok(if self.done >= self.stop_at { Next::Stop } else { Next::Continue })
    }
}

fn main() -> anyhow::Result<()> {
    let (mut trials, mut seeds, mut attention, mut n_eval, mut envs, mut every) =
        (20_000u64, vec![0u64], true, 500usize, 64usize, 0u64);
    let mut config = TileConfig::default();
    let mut scene = load_scene(None)?.resized(160, 120)?;
    for arg in std::env::args().skip(1) {
        let (k, v) = arg.split_once('=').ok_or_else(|| anyhow::anyhow!("argument {arg:?} is not KEY=VALUE"))?;
        let f = || v.parse::<f64>().map_err(|e| anyhow::anyhow!("{k}={v}: {e}"));
        match k {
            "trials" => trials = v.parse()?,
            "seeds" => seeds = v.split(',').map(str::parse).collect::<Result<_, _>>()?,
            "attention" => attention = v == "on",
            "eval" => n_eval = v.parse()?,
            "envs" => envs = v.parse()?,
            "every" => every = v.parse()?,
            "alpha" => config.alpha = f()?,
            "gamma" => config.gamma = f()?,
            "lambda" => config.lambda = f()?,
            "hold_frames" => config.hold_frames = v.parse()?,
            "rate_frames" => config.rate_frames = v.parse()?,
            "tilings" => config.tilings = v.parse()?,
            "trace_cutoff" => config.trace_cutoff = f()?,
            "epsilon_start" => scene.learning.epsilon_start = f()?,
            "epsilon_end" => scene.learning.epsilon_end = f()?,
            "drop" => {
                let i = INPUT_NAMES.iter().position(|n| *n == v).ok_or_else(|| anyhow::anyhow!("no input {v}"))?;
                for g in &mut config.groups {
                    if let Some(p) = g.inputs.iter().position(|&j| j == i) {
                        g.inputs.remove(p);
                        g.intervals.remove(p);
                    }
                }
                config.groups.retain(|g| !g.inputs.is_empty());
            }
            _ => anyhow::bail!("unknown key {k}"),
        }
    }
    if every == 0 {
        every = trials;
    }
    let starts = tune_starts(n_eval);
    println!(
        "# {} attention={attention} trials={trials} eval={n_eval} (tuning starts)",
        std::env::args().skip(1).collect::<Vec<_>>().join(" ")
    );
    for &seed in &seeds {
        let mut keeper = TileKeeper::new(config.clone(), &scene)?;
        let mut env = VecEnv::new(None, &scene, ObsMode::Oracle, attention, envs)?;
        let mut eval_env = VecEnv::new(None, &scene, ObsMode::Oracle, attention, envs.min(n_eval))?;
        let t0 = Instant::now();
        let mut rng = StdRng::seed_from_u64(seed);
        for i in 0..env.len() {
            env.reset(i, &mut rng)?;
        }
        let mut runner = EpisodeRunner::new(&env)?;
        keeper.set_slots(env.len());
        let epsilon = &scene.learning;
        let mut t = Train { keeper: &mut keeper, epsilon, rng, done: 0, total: trials, stop_at: 0, steps: 0 };
        let mut train_s = 0.0;
        while t.done < trials {
            t.stop_at = (t.done + every).min(trials);
            let t1 = Instant::now();
            while t.done < t.stop_at {
                runner.round(&mut env, &mut t)?;
            }
            train_s += t1.elapsed().as_secs_f64();
            let r = evaluate(&mut eval_env, Some(&*t.keeper), Policy::Greedy, &starts)?;
            println!(
                "seed {seed} trial {:>7} success {:.3} goal {:.3} out {:.3} steps {:>9} train {:>6.1}s total {:>6.1}s",
                t.done,
                r.success_rate(),
                r.goal_rate(),
                r.out_rate(),
                t.steps,
                train_s,
                t0.elapsed().as_secs_f64()
            );
        }
    }
    Ok(())
}
