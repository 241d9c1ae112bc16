"""The Stable-Baselines3 example runs (skipped where torch or SB3 is missing:
CI does not install them)."""

from __future__ import annotations

import importlib.util
import sys
from pathlib import Path

import pytest

pytest.importorskip("torch")
pytest.importorskip("stable_baselines3")


def test_ppo_example_runs(gpu, tmp_path):
    path = Path(__file__).resolve().parents[1] / "examples" / "sb3_ppo_pixels.py"
    spec = importlib.util.spec_from_file_location("sb3_ppo_pixels", path)
    mod = importlib.util.module_from_spec(spec)
    sys.modules["sb3_ppo_pixels"] = mod
    spec.loader.exec_module(mod)
    curve = mod.main(["--steps", "512", "--eval-every", "512", "--eval-trials", "2", "--envs", "2",
                      "--out", str(tmp_path)])
    assert [s for s, _ in curve] == [0, 512]
    assert all(0.0 <= r <= 1.0 for _, r in curve)
    assert (tmp_path / "learning_curve.csv").exists()
