"""PPO from pixels on OmniKeeper-v0 with Stable-Baselines3 (needs torch and
stable-baselines3; neither is a dependency of the package).

    pip install stable-baselines3 torch
    python python/examples/sb3_ppo_pixels.py --steps 200000 --out runs/ppo

One step is one frame (1/30 s) at 80x60 px with attention control on (the
zoom servo closes on the ball). Every --eval-every steps the greedy policy
is run on fixed evaluation starts (seeds 1_000_000 + k, the same every time)
and the success rate (blocked trials) is appended to OUT/learning_curve.csv
(`steps,success_rate`), so the curve can be set beside the tabular learners'.
"""

from __future__ import annotations

import argparse
import csv
from pathlib import Path

import gymnasium as gym
import numpy as np

import omni_keeper  # noqa: F401  (registers OmniKeeper-v0)


def success_rate(model, env_kwargs: dict, n: int) -> float:
    env = gym.make("OmniKeeper-v0", **env_kwargs)
    blocked = 0
    for k in range(n):
        obs, _ = env.reset(seed=1_000_000 + k)
        while True:
            action, _ = model.predict(obs, deterministic=True)
            obs, _, term, trunc, info = env.step(int(action))
            if term or trunc:
                blocked += info["outcome"] == "blocked"
                break
    return blocked / n


def main(argv: list[str] | None = None) -> list[tuple[int, float]]:
    from stable_baselines3 import PPO
    from stable_baselines3.common.env_util import make_vec_env

    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--steps", type=int, default=200_000)
    p.add_argument("--eval-every", type=int, default=20_000)
    p.add_argument("--eval-trials", type=int, default=50)
    p.add_argument("--envs", type=int, default=8)
    p.add_argument("--size", type=int, nargs=2, default=(80, 60))
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", type=Path, required=True)
    a = p.parse_args(argv)
    env_kwargs = {"obs": "image", "attention": True, "size": tuple(a.size), "render_mode": None}
    venv = make_vec_env("OmniKeeper-v0", n_envs=a.envs, seed=a.seed, env_kwargs=env_kwargs)
    model = PPO("CnnPolicy", venv, n_steps=256, batch_size=256, gamma=0.99, seed=a.seed, verbose=0)
    a.out.mkdir(parents=True, exist_ok=True)
    curve = [(0, success_rate(model, env_kwargs, a.eval_trials))]
    done = 0
    while done < a.steps:
        chunk = min(a.eval_every, a.steps - done)
        model.learn(total_timesteps=chunk, reset_num_timesteps=False)
        done += chunk
        curve.append((done, success_rate(model, env_kwargs, a.eval_trials)))
        print(f"{done} steps: greedy success {curve[-1][1]:.3f}")
    with (a.out / "learning_curve.csv").open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["steps", "success_rate"])
        w.writerows(curve)
    model.save(a.out / "ppo_omnikeeper")
    return curve


if __name__ == "__main__":
    main()
