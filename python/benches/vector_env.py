"""Speed of the Python vector environment against the Rust library, measured
in one run (medians of paired, back-to-back repeats, so load changes cancel
in the ratios).

    python python/benches/vector_env.py [--envs 256] [--frames 40] [--repeats 5]

Figures:
- obs="features" and obs="state" (features from the GPU moments pass):
  Python `VectorEnv.step` steps/s against the Rust episode loop on the same
  `VecEnv` (render + GPU features + quantizer + simulation, random actions);
- obs="image": Python steps/s (every frame read back into the observation
  array) against the Rust render-and-read-back frames/s of the same batch.
"""

from __future__ import annotations

import argparse
import os
import statistics
import time

import gymnasium as gym
import numpy as np

import omni_keeper as ok
from omni_keeper import _core


def python_rate(obs: str, n: int, frames: int, size: tuple[int, int]) -> callable:
    venv = gym.make_vec("OmniKeeper-v0", num_envs=n, vectorization_mode="vector_entry_point", obs=obs,
                        attention=True, size=size)
    venv.reset(seed=0)
    rng = np.random.default_rng(0)
    acts = rng.integers(0, 9, (frames, n))

    def run() -> float:
        t = time.perf_counter()
        for a in acts:
            venv.step(a)
        return frames * n / (time.perf_counter() - t)

    run()  # warm-up
    return run


def main() -> None:
    p = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    p.add_argument("--envs", type=int, default=256)
    p.add_argument("--frames", type=int, default=40, help="steps per timed run")
    p.add_argument("--repeats", type=int, default=5)
    a = p.parse_args()
    size = (160, 120)
    print(f"adapter: {ok.adapter()['name']}; N = {a.envs}, {size[0]}x{size[1]}, 1 spp, attention on; "
          f"load average {os.getloadavg()[0]:.2f}")
    for obs in ("features", "state", "image"):
        py = python_rate(obs, a.envs, a.frames, size)
        pairs = []
        for _ in range(a.repeats):
            if obs == "image":
                rust = _core.rust_readback_rate(None, a.envs, size, 1, a.frames, 1)
            else:
                rust = _core.rust_env_rate(None, "image", True, a.envs, size, 1, a.frames, 1)
            pairs.append((py(), rust))
        py_m = statistics.median(x for x, _ in pairs)
        rust_m = statistics.median(y for _, y in pairs)
        ratios = sorted(x / y for x, y in pairs)
        what = "render + read back (frames/s)" if obs == "image" else "episode loop (steps/s)"
        # The spread of the paired ratios says how much the load moved them.
        print(f"obs={obs:<8}  Python {py_m:>10.0f} steps/s   Rust {what} {rust_m:>10.0f}   "
              f"ratio {statistics.median(ratios):.2f} (pairs {ratios[0]:.2f}-{ratios[-1]:.2f})")


if __name__ == "__main__":
    main()
