"""Sweeps of ``omnikeeper train`` runs on Ray Tune.

``python -m omni_keeper.sweep CONFIG.toml --out DIR [--cpus N]`` (or
:func:`run_sweep`) runs one Rust training run (:func:`omni_keeper.train`, GIL
released) per Ray Tune trial, on a local Ray instance with ``--cpus`` CPUs
(default: all), or on the existing cluster named by ``RAY_ADDRESS`` (then
``DIR`` must be on storage every node sees).

CONFIG.toml::

    [sweep]
    search = "grid"        # or "random"
    samples = 8            # random search: settings drawn (ignored for grid)
    seed = 0               # random search: the draw's seed (same draw on resume)
    threshold = 0.3        # success rate for the trials-to-threshold column
    cpus_per_trial = 1

    [train]                # fixed settings: `train`'s options, CLI names with _
    obs = "oracle"
    trials = 2000
    eval_every = 250

    [grid]                 # grid search: every combination of these lists
    attention = [false, true]
    seed = [0, 1, 2]

    [random]               # random search: one draw per key and sample
    envs = { choice = [16, 64] }
    eval_every = { randint = [50, 200] }   # inclusive

Settings are those of ``omnikeeper train``: ``attention``, ``learner``, ``obs``, ``size``
(``[W, H]``), ``spp``, ``envs``, ``trials``, ``eval_every``, ``eval_trials``,
``seed`` and ``scene`` (a scene TOML: sweep scene parameters by listing scene
files). Grid and random keys may be combined: each drawn sample is crossed
with the grid.

``DIR`` gets ``runs/<key>/`` per trial (the ``train`` run folder plus
``result.json``), ``results.csv`` (one row per trial: settings, final
success, trials-to-threshold, steps, wall seconds) and ``fig9.png``: the
greedy success curves, one line per setting other than ``seed``, mean over
the seeds with a min–max band.

**Resume**: running the same command again skips every trial whose
``result.json`` exists (those rows are already in the table) and resumes an
interrupted trial from its last checkpoint (``train --resume``); the table
and the plot are rebuilt from all ``result.json`` files.
"""

from __future__ import annotations

import argparse
import csv
import hashlib
import itertools
import json
import os
import random
import sys
import time
from pathlib import Path
from typing import Any

from ._api import TRAIN_DEFAULTS, attention_on

try:
    import tomllib
except ModuleNotFoundError:  # Python < 3.11
    import tomli as tomllib  # type: ignore[no-redef]

#: The settings of one run and their defaults (``omnikeeper train``'s).
DEFAULTS: dict[str, Any] = {
    **TRAIN_DEFAULTS,
    "attention": attention_on(TRAIN_DEFAULTS["attention"]),
    "size": tuple(TRAIN_DEFAULTS["size"]),
}

#: Columns of ``results.csv`` after the settings.
RESULT_COLUMNS = ["final_success", "trials_to_threshold", "steps", "wall_s"]
RESULTS_CSV = "results.csv"
FIG9_PNG = "fig9.png"


class SweepConfigError(ValueError):
    """A sweep config that cannot run; the message names the key."""


class SweepInterrupted(RuntimeError):
    """The sweep stopped before every trial ended; its finished trials are kept."""


def _cause(error: BaseException) -> str:
    """The last line of a (Ray) trial error, without terminal colour codes:
    the exception the trial raised, not Ray's wrapper."""
    import re

    text = re.sub(r"\x1b\[[0-9;]*m", "", str(error))
    lines = [line.strip() for line in text.splitlines() if line.strip()]
    return lines[-1] if lines else type(error).__name__


def _check_key(key: str, where: str) -> None:
    if key not in DEFAULTS:
        raise SweepConfigError(f"[{where}] {key}: not a train setting; expected one of {', '.join(DEFAULTS)}")


def _normal(s: dict[str, Any]) -> dict[str, Any]:
    """Settings with defaults filled in, `size` a tuple, `scene` absolute."""
    out = dict(DEFAULTS)
    out.update(s)
    size = out["size"]
    if not isinstance(size, (list, tuple)) or len(size) != 2 or not all(isinstance(v, int) and v > 0 for v in size):
        raise SweepConfigError(f"size = {size!r}: expected [W, H], two positive integers")
    out["size"] = tuple(size)
    if out["scene"] is not None:
        out["scene"] = str(Path(out["scene"]).resolve())
    out["attention"] = attention_on(out["attention"])
    return out


def key_of(settings: dict[str, Any]) -> str:
    """A stable folder name for one set of settings; a scene file counts by
    its contents, so an edited scene is a new trial."""
    norm = _normal(settings)
    if norm["scene"] is not None:
        try:
            norm["scene_sha1"] = hashlib.sha1(Path(norm["scene"]).read_bytes()).hexdigest()
        except OSError as e:
            raise SweepConfigError(f"scene = {settings['scene']!r}: cannot read it ({e.strerror})") from None
    text = json.dumps(norm, sort_keys=True)
    att = "on" if attention_on(settings["attention"]) else "off"
    return f"{settings.get('learner', 'paper')}-att-{att}-seed{settings['seed']}-{hashlib.sha1(text.encode()).hexdigest()[:10]}"


def _draw(spec: Any, key: str, rng: random.Random) -> Any:
    if not isinstance(spec, dict) or len(spec) != 1:
        raise SweepConfigError(f"[random] {key}: expected {{choice = [...]}}, {{uniform = [a, b]}} or {{randint = [a, b]}}")
    (kind, arg), = spec.items()
    if kind == "choice" and isinstance(arg, list) and arg:
        return rng.choice(arg)
    if kind in ("uniform", "randint") and isinstance(arg, list) and len(arg) == 2:
        return rng.uniform(*arg) if kind == "uniform" else rng.randint(*arg)
    raise SweepConfigError(f"[random] {key} = {spec}: expected choice = [values], uniform = [a, b] or randint = [a, b]")


def expand(config: dict[str, Any]) -> tuple[list[dict[str, Any]], dict[str, Any]]:
    """The list of settings a config asks for, and its ``[sweep]`` options."""
    for section in config:
        if section not in ("sweep", "train", "grid", "random"):
            raise SweepConfigError(f"[{section}]: unknown section; expected sweep, train, grid, random")
    opts = {"search": "grid", "samples": 1, "seed": 0, "threshold": 0.5, "cpus_per_trial": 1}
    for k, v in config.get("sweep", {}).items():
        if k not in opts:
            raise SweepConfigError(f"[sweep] {k}: unknown; expected one of {', '.join(opts)}")
        opts[k] = v
    if opts["search"] not in ("grid", "random"):
        raise SweepConfigError(f"[sweep] search = {opts['search']!r}: expected \"grid\" or \"random\"")
    for k in ("samples", "cpus_per_trial"):
        if isinstance(opts[k], bool) or not isinstance(opts[k], (int, float)) or opts[k] < 1:
            raise SweepConfigError(f"[sweep] {k} = {opts[k]!r}: expected a number of at least 1")
    t = opts["threshold"]
    if isinstance(t, bool) or not isinstance(t, (int, float)) or not 0 <= t <= 1:
        raise SweepConfigError(f"[sweep] threshold = {t!r}: expected a success rate in [0, 1]")
    fixed = config.get("train", {})
    grid = config.get("grid", {})
    rand = config.get("random", {})
    for where, table in (("train", fixed), ("grid", grid), ("random", rand)):
        for k in table:
            _check_key(k, where)
    for k, v in grid.items():
        if not isinstance(v, list) or not v:
            raise SweepConfigError(f"[grid] {k}: expected a non-empty list of values")
    if opts["search"] == "grid" and rand:
        raise SweepConfigError("[random] given with search = \"grid\": set search = \"random\"")
    samples = [dict()]
    if opts["search"] == "random":
        rng = random.Random(int(opts["seed"]))
        samples = [{k: _draw(spec, k, rng) for k, spec in sorted(rand.items())} for _ in range(int(opts["samples"]))]
    keys = sorted(grid)
    out = []
    for sample in samples:
        for combo in itertools.product(*(grid[k] for k in keys)):
            s = dict(fixed)
            s.update(sample)
            s.update(dict(zip(keys, combo)))
            out.append(_normal(s))
    return out, opts


def trials_to_threshold(curve: list[dict[str, Any]], threshold: float) -> int | None:
    """First evaluation trial after the untrained start with success ≥ ``threshold``."""
    return next((p["trial"] for p in curve[1:] if p["success"] >= threshold), None)


def run_trial(settings: dict[str, Any], run_dir: str, threshold: float) -> dict[str, Any]:
    """One training run into ``run_dir`` (resumed from its checkpoint if one
    is there); writes and returns its ``result.json``."""
    # Absolute imports: Ray workers unpickle this without the package context.
    from omni_keeper import train

    d = Path(run_dir)
    # The run's whole-state checkpoint: resuming from it ends with the
    # uninterrupted run's bytes.
    resume = (d / "checkpoint.bin").exists()
    kwargs = {k: v for k, v in settings.items() if k != "attention"}
    # No checkpoint: nothing to resume, whatever a crash left is started over.
    r = train(d, settings["attention"], resume=resume, force=not resume, **kwargs)
    curve = r["curve"]
    result = {
        "settings": settings,
        "key": d.name,
        "final_success": curve[-1]["success"] if curve else None,
        "trials_to_threshold": trials_to_threshold(curve, threshold),
        "threshold": threshold,
        "steps": r["info"]["steps"],
        "wall_s": r["info"]["wall_s"],
        "curve": [(p["trial"], p["success"]) for p in curve],
    }
    tmp = d / "result.json.tmp"
    tmp.write_text(json.dumps(result, indent=1))
    tmp.replace(d / "result.json")
    return result


def _results(out: Path) -> list[dict[str, Any]]:
    return [json.loads(p.read_text()) for p in sorted((out / "runs").glob("*/result.json"))]


def _cell(v: Any) -> Any:
    if isinstance(v, (tuple, list)):
        return "x".join(str(x) for x in v)
    return "" if v is None else v


def write_table(out: Path, results: list[dict[str, Any]]) -> Path:
    """``results.csv``: one row per trial, the settings then the results."""
    path = out / RESULTS_CSV
    tmp = path.with_suffix(".csv.tmp")
    with tmp.open("w", newline="") as f:
        w = csv.writer(f)
        w.writerow(["key", *DEFAULTS, *RESULT_COLUMNS])
        for r in sorted(results, key=lambda r: r["key"]):
            s = r["settings"]
            w.writerow([r["key"], *(_cell(s[k]) for k in DEFAULTS), *(_cell(r[c]) for c in RESULT_COLUMNS)])
    tmp.replace(path)
    return path


def write_fig9(out: Path, results: list[dict[str, Any]]) -> Path | None:
    """``fig9.png``: mean success curve per setting other than the seed, with a min–max band over the seeds."""
    from omni_keeper import line_chart

    if not results:
        return None
    groups: dict[str, list[dict[str, Any]]] = {}
    varying = [k for k in DEFAULTS if k != "seed" and len({json.dumps(r["settings"][k]) for r in results}) > 1]
    for r in results:
        s = r["settings"]
        label = ", ".join(
            f"attention {'on' if s[k] else 'off'}" if k == "attention" else f"{k} {_cell(s[k])}" for k in varying
        ) or "all runs"
        groups.setdefault(label, []).append(r)
    series = []
    for label, rs in sorted(groups.items()):
        n = min(len(r["curve"]) for r in rs)
        pts, band = [], []
        for k in range(n):
            v = [r["curve"][k][1] for r in rs]
            x = float(rs[0]["curve"][k][0])
            pts.append((x, sum(v) / len(v)))
            band.append((x, min(v), max(v)))
        series.append((f"{label} (mean of {len(rs)} seeds, band min-max)", pts, band))
    path = out / FIG9_PNG
    line_chart(path, "Greedy success rate over training (sweep)", "training trials", "success rate", series)
    return path


def run_sweep(config_path: str | os.PathLike, out: str | os.PathLike, cpus: int | None = None) -> list[dict[str, Any]]:
    """Runs the sweep of ``config_path`` into ``out`` (see the module doc) and
    returns every trial's result (finished earlier or now)."""
    import ray
    from ray import tune

    config_path = Path(config_path)
    try:
        config = tomllib.loads(config_path.read_text())
    except FileNotFoundError:
        raise FileNotFoundError(f"cannot read sweep config {config_path}: no such file") from None
    except OSError as e:
        raise SweepConfigError(f"cannot read sweep config {config_path}: {e.strerror}") from None
    except tomllib.TOMLDecodeError as e:
        raise SweepConfigError(f"sweep config {config_path}: {e}") from None
    all_settings, opts = expand(config)
    out = Path(out).resolve()
    if out.exists() and not out.is_dir():
        raise SweepConfigError(f"--out {out}: a file, not a folder")
    (out / "runs").mkdir(parents=True, exist_ok=True)
    done = {r["key"] for r in _results(out)}
    todo = [s for s in all_settings if key_of(s) not in done]
    threshold = float(opts["threshold"])
    print(f"sweep: {len(all_settings)} trials, {len(all_settings) - len(todo)} already done, {len(todo)} to run")
    if todo:
        if not ray.is_initialized():
            if os.environ.get("RAY_ADDRESS"):
                ray.init()
            else:
                ray.init(num_cpus=cpus or os.cpu_count(), include_dashboard=False, log_to_driver=False)
        runs = str(out / "runs")

        def trainable(cfg: dict[str, Any]) -> None:
            s = cfg["settings"]
            r = run_trial(s, os.path.join(runs, key_of(s)), threshold)
            tune.report({"final_success": r["final_success"], "steps": r["steps"], "wall_s": r["wall_s"]})

        tuner = tune.Tuner(
            tune.with_resources(trainable, {"cpu": float(opts["cpus_per_trial"])}),
            param_space={"settings": tune.grid_search(todo)},
            run_config=tune.RunConfig(
                storage_path=str(out / "ray"), name=f"sweep-{int(time.time())}", verbose=0,
                failure_config=tune.FailureConfig(max_failures=0),
            ),
        )
        grid = tuner.fit()
        errors = [r.error for r in grid if r.error is not None]
        if errors:
            # Finished trials are kept; the next run resumes the rest.
            write_table(out, _results(out))
            raise RuntimeError(f"{len(errors)} of {len(todo)} sweep trials failed; first: {_cause(errors[0])}")
    results = _results(out)
    missing = len({key_of(s) for s in all_settings} - {r["key"] for r in results})
    if missing:
        # Ray stopped (Ctrl-C, SIGTERM) before every trial ended.
        write_table(out, results)
        raise SweepInterrupted(f"interrupted with {missing} of {len(all_settings)} trials not done; "
                               f"run the same command again to continue {out}")
    write_table(out, results)
    write_fig9(out, results)
    return results


def main(argv: list[str] | None = None) -> int:
    p = argparse.ArgumentParser(prog="python -m omni_keeper.sweep", description=__doc__.split("\n\n")[0])
    p.add_argument("config", help="sweep config (TOML)")
    p.add_argument("--out", required=True, help="output folder (results.csv, fig9.png, runs/)")
    p.add_argument("--cpus", type=int, default=None, help="CPUs of the local Ray instance (default: all; ignored with RAY_ADDRESS)")
    a = p.parse_args(argv)
    # The module's own functions, not __main__'s copies, go to the Ray workers.
    from omni_keeper import sweep

    try:
        results = sweep.run_sweep(a.config, a.out, a.cpus)
    except sweep.SweepInterrupted as e:
        print(f"omni_keeper.sweep: {e}", file=sys.stderr)
        return 130
    except (ValueError, OSError, RuntimeError) as e:
        print(f"omni_keeper.sweep: error: {e}", file=sys.stderr)
        return 1
    print(f"wrote {Path(a.out) / RESULTS_CSV} ({len(results)} rows) and {Path(a.out) / FIG9_PNG}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
