"""The Stable-Baselines3 example runs (skipped where torch or SB3 is missing:
CI does not install them)."""

from __future__ import annotations

import csv
import json
import subprocess
import sys
from pathlib import Path

import pytest

pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")


def test_ppo_example_runs(gpu, tmp_path):
    # Its own interpreter: the example must import torch before any
    # environment loads the Vulkan driver (see the example), and this
    # process already has one.
    path = Path(__file__).resolve().parents[1] / "examples" / "sb3_ppo_pixels.py"
    subprocess.run([sys.executable, str(path), "--steps", "512", "--eval-every", "256", "--eval-trials", "2",
                    "--envs", "2", "--final-trials", "3", "--out", str(tmp_path)], check=True, timeout=600)
    with (tmp_path / "learning_curve.csv").open() as f:
        rows = list(csv.DictReader(f))
    assert [int(r["steps"]) for r in rows] == [0, 256, 512]
    assert [int(r["frames"]) for r in rows] == [0, 1024, 2048]  # 4 frames per agent step
    assert all(0.0 <= float(r["success_rate"]) <= 1.0 for r in rows)
    assert int(rows[-1]["trials"]) > 0
    assert (tmp_path / "ppo_omnikeeper.zip").exists()
    assert (tmp_path / "learning_curve.png").stat().st_size > 0
    final = json.loads((tmp_path / "final_eval.json").read_text())
    assert final["trials"] == 3 and sum(final["outcomes"].values()) == 3
    assert final["success_rate"] == final["blocked"] / 3
