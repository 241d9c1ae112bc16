"""The Ray Tune sweep: a tiny grid on a local Ray with two CPUs, checked
against direct `train` runs of the same settings, then resumed."""

from __future__ import annotations

import csv
import os

import pytest

ray = pytest.importorskip("ray")

import omni_keeper as ok  # noqa: E402
from omni_keeper import sweep  # noqa: E402

CONFIG = """
[sweep]
threshold = 0.05

[train]
obs = "oracle"
trials = 100
eval_every = 50
eval_trials = 50
envs = 8

[grid]
attention = [false, true]
seed = [0, 1]
"""


def rows(out):
    with open(out / "results.csv", newline="") as f:
        return {r["key"]: r for r in csv.DictReader(f)}


def test_tiny_sweep_matches_train_and_resumes(tmp_path):
    cfg = tmp_path / "sweep.toml"
    cfg.write_text(CONFIG)
    out = tmp_path / "out"
    try:
        results = sweep.run_sweep(cfg, out, cpus=2)
        assert len(results) == 4
        table = rows(out)
        assert len(table) == 4
        assert (out / "fig9.png").stat().st_size > 1000
        settings, _ = sweep.expand(sweep.tomllib.loads(CONFIG))
        for s in settings:
            row = table[sweep.key_of(s)]
            direct = ok.train(tmp_path / f"direct-{sweep.key_of(s)}", s["attention"], obs="oracle", trials=100,
                              eval_every=50, eval_trials=50, envs=8, seed=s["seed"])
            curve = direct["curve"]
            assert [p["trial"] for p in curve] == [0, 50, 100]
            assert float(row["final_success"]) == curve[-1]["success"]
            assert int(row["steps"]) == direct["info"]["steps"] > 0
            want = sweep.trials_to_threshold(curve, 0.05)
            assert row["trials_to_threshold"] == ("" if want is None else str(want))
            assert row["attention"] == str(s["attention"]) and row["seed"] == str(s["seed"])
        # Seeds differ: not one run copied four times.
        assert len({r["steps"] for r in table.values()}) > 1

        # Run again: nothing is redone.
        stamps = {p: p.stat().st_mtime_ns for p in out.glob("runs/*/result.json")}
        sweep.run_sweep(cfg, out, cpus=2)
        assert {p: p.stat().st_mtime_ns for p in out.glob("runs/*/result.json")} == stamps
        assert rows(out) == table

        # An interrupted sweep (one result missing): only that trial runs, from its checkpoint.
        lost = sorted(stamps)[0]
        os.remove(lost)
        sweep.run_sweep(cfg, out, cpus=2)
        assert lost.exists()
        # The same results; the wall time is that of the resumed run alone.
        no_wall = lambda t: {k: {c: v for c, v in r.items() if c != "wall_s"} for k, r in t.items()}  # noqa: E731
        assert no_wall(rows(out)) == no_wall(table)
        for p, t in stamps.items():
            if p != lost:
                assert p.stat().st_mtime_ns == t

        # A trial that fails inside Ray is reported by its own error's last
        # line, not Ray's wrapper, and without colour codes.
        bad_scene = tmp_path / "bad.toml"
        bad_scene.write_text("[camera]\nfocal_mm = 100.0\n")
        bad = tmp_path / "bad-sweep.toml"
        bad.write_text(CONFIG.replace("[grid]", f"scene = {str(bad_scene)!r}\n\n[grid]"))
        with pytest.raises(RuntimeError) as e:
            sweep.run_sweep(bad, tmp_path / "bad-out", cpus=2)
        msg = str(e.value)
        assert "4 of 4 sweep trials failed" in msg and "scene key `camera.focal_mm` = 100" in msg, msg
        assert "\x1b" not in msg and "ImplicitFunc" not in msg, msg
    finally:
        if ray.is_initialized():
            ray.shutdown()


def test_bad_configs(tmp_path):
    bad = {
        "[grid]\nseeds = [1]\n": "not a train setting",
        "[sweep]\nsearch = \"bayes\"\n": "expected \"grid\" or \"random\"",
        "[random]\nseed = {uniform = [0, 1]}\n": "set search = \"random\"",
        "[grid]\nseed = 3\n": "non-empty list",
        "[trian]\n": "unknown section",
    }
    for text, msg in bad.items():
        with pytest.raises(sweep.SweepConfigError, match=msg):
            sweep.expand(sweep.tomllib.loads(text))
    with pytest.raises(FileNotFoundError):
        sweep.run_sweep(tmp_path / "none.toml", tmp_path / "o")


def test_random_search_draws_are_reproducible():
    text = """
[sweep]
search = "random"
samples = 5
seed = 3
[random]
envs = { choice = [4, 8, 16] }
eval_every = { randint = [10, 20] }
[grid]
attention = [false, true]
"""
    a, _ = sweep.expand(sweep.tomllib.loads(text))
    b, _ = sweep.expand(sweep.tomllib.loads(text))
    assert a == b and len(a) == 10
    assert all(s["envs"] in (4, 8, 16) and 10 <= s["eval_every"] <= 20 for s in a)
    assert len({sweep.key_of(s) for s in a}) == len({str(sorted(s.items())) for s in a})


def test_a_trial_key_follows_the_scene_contents_and_attention_spellings(tmp_path):
    scene = tmp_path / "s.toml"
    scene.write_text("[camera]\nfocal_mm = 10.0\n")
    s = {**sweep.DEFAULTS, "scene": str(scene)}
    before = sweep.key_of(s)
    scene.write_text("[camera]\nfocal_mm = 12.0\n")
    assert sweep.key_of(s) != before, "an edited scene file is a new trial"
    off = {**sweep.DEFAULTS, "attention": "off"}
    on = {**sweep.DEFAULTS, "attention": "on"}
    assert sweep.key_of(off) == sweep.key_of({**off, "attention": False}) != sweep.key_of(on)


@pytest.mark.parametrize("text,needle", [
    ("[sweep]\nsearch = \"random\"\nsamples = 0\n[random]\nseed = { randint = [0, 3] }\n", "samples = 0"),
    ("[train]\nsize = 160\n", "size = 160"),
    ("[sweep]\nthreshold = \"abc\"\n", "threshold = 'abc'"),
    ("[grid]\nattention = [\"off\", \"maybe\"]\n", "attention 'maybe'"),
])
def test_bad_sweep_configs_are_named_without_a_traceback(tmp_path, capsys, text, needle):
    cfg = tmp_path / "sweep.toml"
    cfg.write_text(text)
    assert sweep.main([str(cfg), "--out", str(tmp_path / "out")]) == 1
    err = capsys.readouterr().err
    assert needle in err and "Traceback" not in err, err


def test_a_folder_for_the_config_or_a_file_for_out_is_named(tmp_path, capsys):
    assert sweep.main([str(tmp_path), "--out", str(tmp_path / "out")]) == 1
    assert "cannot read sweep config" in capsys.readouterr().err
    cfg = tmp_path / "sweep.toml"
    cfg.write_text(CONFIG)
    (tmp_path / "file").write_text("mine")
    assert sweep.main([str(cfg), "--out", str(tmp_path / "file")]) == 1
    assert "a file, not a folder" in capsys.readouterr().err
    assert (tmp_path / "file").read_text() == "mine"
