"""The training settings: one set of defaults (the library's, as the CLI
shows them), and attention spelled only as True/False or "on"/"off"."""

from __future__ import annotations

import re

import gymnasium as gym
import pytest

import omni_keeper as ok
from omni_keeper import sweep

# The CLI flag of each default the CLI shows.
FLAGS = {
    "learner": "--learner",
    "obs": "--obs",
    "size": "--size",
    "spp": "--spp",
    "envs": "--envs",
    "trials": "--trials",
    "eval_every": "--eval-every",
    "eval_trials": "--eval-trials",
    "seed": "--seed",
    "checkpoint_every_s": "--checkpoint-every",
}


def cli_default(help_text: str, flag: str) -> str:
    """The `[default: …]` that `--help` shows for `flag` (its text may wrap)."""
    block = re.search(rf"^\s+{re.escape(flag)} <[^>]+>(.*?)(?=^\s+-|\Z)", help_text, re.M | re.S)
    assert block, f"{flag} not in --help"
    m = re.search(r"\[default: ([^\]]+)\]", block.group(1))
    assert m, f"{flag} shows no default"
    return m.group(1)


def test_the_package_the_sweep_and_the_cli_share_one_set_of_defaults(cli):
    help_text = cli.ok("train", "--help")
    d = ok.TRAIN_DEFAULTS
    assert set(FLAGS) | {"attention", "scene"} == set(d)
    for key, flag in FLAGS.items():
        shown = cli_default(help_text, flag)
        if isinstance(d[key], float):
            assert float(shown) == d[key], key
            continue
        want = f"{d[key][0]}x{d[key][1]}" if key == "size" else str(d[key])
        assert shown == want, key
    assert list(sweep.DEFAULTS) == list(d)
    assert sweep.DEFAULTS["attention"] is (d["attention"] == "on")
    assert sweep.DEFAULTS["size"] == tuple(d["size"])


@pytest.mark.parametrize("value,on", [(True, True), (False, False), ("on", True), ("off", False)])
def test_attention_takes_exactly_four_spellings(tmp_path, value, on):
    r = ok.train(tmp_path / "run", value, obs="oracle", trials=4, eval_every=2, eval_trials=3, envs=2)
    assert r["info"]["attention"] is on


@pytest.mark.parametrize("value", ["true", "On", 1, 0, None, "yes"])
def test_any_other_attention_is_refused_by_name(tmp_path, value):
    with pytest.raises(ValueError, match=r"attention .*expected True, False, 'on' or 'off'"):
        ok.train(tmp_path / "run", value, obs="oracle", trials=4)
    with pytest.raises(ValueError, match="attention"):
        gym.make("OmniKeeper-v0", obs="state", attention=value)
    assert not (tmp_path / "run").exists()


def test_gym_attention_off_means_the_state_space_without_attention():
    off = gym.make("OmniKeeper-v0", obs="state", features_from="oracle", attention="off")
    on = gym.make("OmniKeeper-v0", obs="state", features_from="oracle", attention="on")
    scene = ok.Scene()
    assert off.observation_space.n == scene.num_states(False)
    assert on.observation_space.n == scene.num_states(True)


def test_unknown_settings_and_bad_values_are_named(tmp_path):
    with pytest.raises(TypeError, match="trails"):
        ok.train(tmp_path / "a", True, trails=10)
    with pytest.raises(ValueError, match="--eval-every \\(0\\)"):
        ok.train(tmp_path / "b", True, obs="oracle", eval_every=0)
    with pytest.raises(ValueError, match="unknown variant `pixels`"):
        ok.train(tmp_path / "c", True, obs="pixels")
    with pytest.raises(ValueError, match="--resume and --force together"):
        ok.train(tmp_path / "d", True, obs="oracle", resume=True, force=True)


def test_counts_that_size_memory_are_bounded():
    assert len(ok.eval_starts(3)) == 3 and ok.eval_starts(0) == []
    with pytest.raises(ValueError, match="outside 0..=1000000"):
        ok.eval_starts(2**40)


def test_ctrl_c_stops_train_after_its_checkpoint(tmp_path):
    """Ctrl-C during ``ok.train`` stops the run within a moment, leaves its
    checkpoint (as ``omnikeeper train`` does) and raises KeyboardInterrupt."""
    import json
    import signal
    import subprocess
    import sys
    import time

    run = tmp_path / "run"
    script = (
        "import omni_keeper as ok, sys\n"
        "try:\n"
        f"    ok.train({str(run)!r}, 'on', obs='oracle', trials=100_000_000, eval_every=200, eval_trials=20, envs=4)\n"
        "except KeyboardInterrupt:\n"
        "    print('interrupted'); sys.exit(3)\n"
    )
    p = subprocess.Popen([sys.executable, "-c", script], stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True)
    start = time.monotonic()
    # The first checkpoint follows the first round; wait for one past an
    # evaluation point.
    def trials_done() -> int:
        path = run / "run.json"
        return json.loads(path.read_text())["trials_done"] if path.exists() else -1

    while trials_done() < 200:
        assert p.poll() is None, p.communicate()
        assert time.monotonic() - start < 120, "no checkpoint after 120 s"
        time.sleep(0.05)
    p.send_signal(signal.SIGINT)
    out, err = p.communicate(timeout=60)
    assert p.returncode == 3 and "interrupted" in out, (p.returncode, out, err)
    info = json.loads((run / "run.json").read_text())
    assert info["trials_done"] >= 200
    assert (run / "checkpoint.bin").exists()


@pytest.mark.parametrize("size", [(2**40, 1), (float("nan"), 120), (160.5, 120), (0, 120)])
def test_an_impossible_size_is_named(size):
    with pytest.raises(ValueError, match=r"size .*integers in 1..=16384"):
        ok.Renderer(size=size)
    with pytest.raises(ValueError, match=r"size .*integers in 1..=16384"):
        gym.make("OmniKeeper-v0", obs="state", features_from="oracle", size=size)
