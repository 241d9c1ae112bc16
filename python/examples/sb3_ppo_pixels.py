"""PPO from pixels on OmniKeeper-v0 with Stable-Baselines3 (needs torch and
stable-baselines3; neither is a dependency of the package).

    pip install stable-baselines3 torch
    python python/examples/sb3_ppo_pixels.py --steps 1000000 --max-minutes 25 --out runs/ppo

The environment is one frame (1/30 s) per step at 80x60 px with attention
control on (the zoom servo closes on the ball); the agent holds each action
for --repeat frames (rewards summed), as pixel agents on Atari do, so one
agent step is --repeat frames. The policy is SB3's `CnnPolicy` (NatureCNN)
with the usual Atari PPO settings. Every --eval-every agent steps the greedy
policy is run once from each of the first --eval-trials fixed evaluation
starts of `train` (`omni_keeper.eval_starts`: the starts the tabular
learners' curves use) and the success rate (blocked trials) is appended to
OUT/learning_curve.csv (`steps,frames,trials,success_rate`: agent steps,
simulation frames and training trials so far) and plotted against training
trials into OUT/learning_curve.png; at the end the greedy policy is run on
the first --final-trials starts (those of `omnikeeper eval --trials N`) into
OUT/final_eval.json, so both can be set beside the tabular learners'.
"""

from __future__ import annotations

import argparse
import csv
import json
import time
from pathlib import Path

import gymnasium as gym
import numpy as np

# Torch first: its CUDA wheels bring triton, whose bundled LLVM crashes
# (segfault) when it is loaded after the software Vulkan driver's LLVM
# (llvmpipe), which omni_keeper's first environment loads; torch imports
# triton lazily (the optimiser's first torch._dynamo import), so import it
# now, before any environment exists.
import torch
import torch._dynamo  # noqa: F401, I001
from stable_baselines3 import PPO
from stable_baselines3.common.callbacks import BaseCallback
from stable_baselines3.common.env_util import make_vec_env

import omni_keeper  # registers OmniKeeper-v0


class ActionRepeat(gym.Wrapper):
    """Holds each action for `k` frames, summing the rewards; stops early
    when the trial ends (the last frame's observation and info)."""

    def __init__(self, env: gym.Env, k: int):
        super().__init__(env)
        self.k = k

    def step(self, action):
        total = 0.0
        for _ in range(self.k):
            obs, reward, terminated, truncated, info = self.env.step(action)
            total += reward
            if terminated or truncated:
                break
        return obs, total, terminated, truncated, info


class CountTrials(BaseCallback):
    """Training trials ended so far (all environments)."""

    def __init__(self):
        super().__init__()
        self.trials = 0

    def _on_step(self) -> bool:
        self.trials += int(np.sum(self.locals["dones"]))
        return True


def greedy_outcomes(model, env_kwargs: dict, repeat: int, starts: list[int], batch: int = 100) -> list[str]:
    """The outcome of one greedy trial from each start (a reset seed), `batch`
    starts at a time in one GPU vector environment (one render dispatch and
    one batched policy call per frame), each action held `repeat` frames as
    in training."""
    venv = gym.make_vec("OmniKeeper-v0", num_envs=min(batch, len(starts)), vectorization_mode="vector_entry_point",
                        **env_kwargs)
    outcomes: list[str] = []
    for at in range(0, len(starts), venv.num_envs):
        seeds = starts[at:at + venv.num_envs]
        seeds += seeds[-1:] * (venv.num_envs - len(seeds))  # pad the last batch (ignored)
        obs, _ = venv.reset(seed=seeds)
        ended: list[str | None] = [None] * venv.num_envs
        while any(e is None for e in ended):
            actions, _ = model.predict(obs, deterministic=True)
            for _ in range(repeat):
                # After its trial ends an environment restarts (autoreset);
                # what it does then is not counted.
                obs, _, term, trunc, info = venv.step(actions)
                for k in np.flatnonzero(term | trunc):
                    if ended[k] is None:
                        ended[k] = str(info["outcome"][k])
                if all(e is not None for e in ended):
                    break
        outcomes += ended[:min(venv.num_envs, len(starts) - at)]
    venv.close()
    return outcomes


def plot(out: Path, curve: list[tuple[int, int, int, float]], eval_trials: int) -> Path:
    """OUT/learning_curve.png: greedy success against training trials."""
    path = out / "learning_curve.png"
    pts = [(float(t), r) for _, _, t, r in curve]
    omni_keeper.line_chart(path, "PPO from pixels (80x60, attention on): greedy success", "training trials",
                           f"success rate ({eval_trials} fixed starts)", [("PPO, CnnPolicy", pts, None)])
    return path


def final_eval(model, a, env_kwargs: dict) -> dict:
    """Greedy success on the first --final-trials fixed starts (the ones
    `omnikeeper eval --trials N` uses) into OUT/final_eval.json."""
    outcomes = greedy_outcomes(model, env_kwargs, a.repeat, omni_keeper.eval_starts(a.final_trials))
    k, n = outcomes.count("blocked"), len(outcomes)
    result = {"trials": n, "blocked": k, "success_rate": k / n, "success_ci95": omni_keeper.wilson(k, n),
              "outcomes": {o: outcomes.count(o) for o in sorted(set(outcomes))}}
    (a.out / "final_eval.json").write_text(json.dumps(result, indent=2) + "\n")
    print(f"final greedy success on {n} fixed starts: {k / n:.3f} (95 % CI {result['success_ci95'][0]:.3f}-"
          f"{result['success_ci95'][1]:.3f})", flush=True)
    return result


def main(argv: list[str] | None = None) -> list[tuple[int, int, int, float]]:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=300_000, help="agent steps (each --repeat frames)")
    p.add_argument("--max-minutes", type=float, default=None,
                   help="stop after the evaluation that follows this much wall time")
    p.add_argument("--eval-every", type=int, default=20_000, help="agent steps")
    p.add_argument("--eval-trials", type=int, default=200)
    p.add_argument("--envs", type=int, default=8)
    p.add_argument("--repeat", type=int, default=4, help="frames per agent step")
    p.add_argument("--size", type=int, nargs=2, default=(80, 60))
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--torch-threads", type=int, default=1,
                   help="torch's CPU threads; more than the free cores makes small batches far slower")
    p.add_argument("--final-trials", type=int, default=1000,
                   help="fixed starts of the final greedy evaluation (0: none)")
    p.add_argument("--eval-model", type=Path, default=None,
                   help="only run the final evaluation of this saved model (no training)")
    p.add_argument("--out", type=Path, required=True)
    a = p.parse_args(argv)
    torch.set_num_threads(a.torch_threads)
    env_kwargs = {"obs": "image", "attention": True, "size": tuple(a.size), "render_mode": None}
    curve_starts = omni_keeper.eval_starts(a.eval_trials)

    def success_rate(model) -> float:
        return greedy_outcomes(model, env_kwargs, a.repeat, curve_starts).count("blocked") / a.eval_trials

    a.out.mkdir(parents=True, exist_ok=True)
    if a.eval_model is not None:
        final_eval(PPO.load(a.eval_model), a, env_kwargs)
        return []
    venv = make_vec_env("OmniKeeper-v0", n_envs=a.envs, seed=a.seed, env_kwargs=env_kwargs,
                        wrapper_class=ActionRepeat, wrapper_kwargs={"k": a.repeat})
    # The Atari settings of PPO (Schulman et al. 2017; rl-baselines3-zoo).
    model = PPO("CnnPolicy", venv, n_steps=128, n_epochs=4, batch_size=256, learning_rate=2.5e-4,
                clip_range=0.1, ent_coef=0.01, vf_coef=0.5, gamma=0.99, seed=a.seed, verbose=0)
    trials = CountTrials()
    start = time.perf_counter()
    curve = [(0, 0, 0, success_rate(model))]

    def write() -> None:
        with (a.out / "learning_curve.csv").open("w", newline="") as f:
            w = csv.writer(f)
            w.writerow(["steps", "frames", "trials", "success_rate"])
            w.writerows(curve)

    write()
    done = 0
    while done < a.steps:
        chunk = min(a.eval_every, a.steps - done)
        model.learn(total_timesteps=chunk, reset_num_timesteps=False, callback=trials)
        done = model.num_timesteps
        curve.append((done, done * a.repeat, trials.trials, success_rate(model)))
        write()  # after every evaluation: an interrupted run keeps its curve
        minutes = (time.perf_counter() - start) / 60
        print(f"{done} steps, {trials.trials} trials, {minutes:.1f} min: greedy success {curve[-1][3]:.3f}",
              flush=True)
        if a.max_minutes is not None and minutes >= a.max_minutes:
            break
    model.save(a.out / "ppo_omnikeeper")
    plot(a.out, curve, a.eval_trials)
    if a.final_trials > 0:
        final_eval(model, a, env_kwargs)
    return curve


if __name__ == "__main__":
    main()
