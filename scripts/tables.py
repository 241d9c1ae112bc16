#!/usr/bin/env python3
"""The results tables' helper for scripts/reproduce (stdlib only, Python >= 3.11).

    tables.py digest [--root DIR | --commit C]   every table's watched-set digest
    tables.py status [--root DIR]                the staleness check of tests/figures.rs,
                                                 with the watched files changed since
                                                 each table's commit (needs git)
    tables.py write NAME... --runs DIR --into ROOT --commit C --digests FILE [--quick]
                                                 writes each table from its runs into
                                                 every page of ROOT that holds it, copies
                                                 its pictures into ROOT/assets/readme/ and
                                                 records commit and digest in
                                                 ROOT/docs/figures.toml
    tables.py check-runs NAME... --runs DIR --digests FILE
                                                 stamps the run folders NAMEs use with the
                                                 digest of their code, refusing a folder
                                                 started on other code

The digest is the one tests/figures.rs computes (docs/reproducing.md): FNV-1a 64
over the watched files in sorted order of their path relative to the root, each
contributing its path bytes, a 0 byte, its content bytes, a 0 byte.
"""

import argparse
import json
import math
import os
import re
import shutil
import statistics
import subprocess
import sys
import textwrap
import tomllib
from pathlib import Path

FIGURES = "docs/figures.toml"
FNV_OFFSET = 0xCBF29CE484222325
FNV_PRIME = 0x100000001B3
MASK = (1 << 64) - 1


# ----------------------------------------------------------------------------
# Digests


def fnv1a(data, h=FNV_OFFSET):
    for b in data:
        h = ((h ^ b) * FNV_PRIME) & MASK
    return h


def hidden(rel):
    return any(part.startswith(".") for part in rel.split("/"))


def tree_files(root, paths):
    """{relative path: bytes} of the watched `paths` in the folder `root`."""
    out = {}
    for p in paths:
        p = p.rstrip("/")
        full = root / p
        if full.is_file():
            if not hidden(p):
                out[p] = full.read_bytes()
        elif full.is_dir():
            for dirpath, dirnames, filenames in os.walk(full):
                dirnames[:] = [d for d in dirnames if not d.startswith(".")]
                for f in filenames:
                    fp = Path(dirpath) / f
                    rel = fp.relative_to(root).as_posix()
                    if fp.is_file() and not hidden(rel):
                        out[rel] = fp.read_bytes()
    return out


def git(root, *args, text=True):
    return subprocess.run(["git", "-C", str(root), *args], check=True, capture_output=True, text=text).stdout


def commit_files(root, commit, paths):
    """{relative path: bytes} of the watched `paths` in `commit` of the repository at `root`."""
    specs = [p.rstrip("/") for p in paths]
    listing = git(root, "ls-tree", "-r", "-z", "--full-tree", commit, "--", *specs)
    blobs = []
    for entry in listing.split("\0"):
        if not entry:
            continue
        meta, rel = entry.split("\t", 1)
        mode, kind, sha = meta.split()
        if kind == "blob" and not hidden(rel):
            blobs.append((rel, sha))
    out = {}
    if blobs:
        proc = subprocess.run(
            ["git", "-C", str(root), "cat-file", "--batch"],
            input="".join(sha + "\n" for _, sha in blobs).encode(),
            check=True,
            capture_output=True,
        )
        data, pos = proc.stdout, 0
        for rel, sha in blobs:
            header_end = data.index(b"\n", pos)
            size = int(data[pos:header_end].split()[2])
            out[rel] = data[header_end + 1 : header_end + 1 + size]
            pos = header_end + 1 + size + 1
    return out


def digest_of(files):
    h = FNV_OFFSET
    for rel in sorted(files):
        h = fnv1a(rel.encode(), h)
        h = fnv1a(b"\0", h)
        h = fnv1a(files[rel], h)
        h = fnv1a(b"\0", h)
    return f"{h:016x}"


def set_digests(root, sets, commit=None):
    out = {}
    for name, paths in sets.items():
        files = commit_files(root, commit, paths) if commit else tree_files(root, paths)
        out[name] = digest_of(files)
    return out


# ----------------------------------------------------------------------------
# The figures file


def load_figures(root):
    with open(root / FIGURES, "rb") as f:
        return tomllib.load(f)


def table_by_name(figures, name):
    for t in figures.get("table", []):
        if t["name"] == name:
            return t
    raise SystemExit(f"{FIGURES}: no table {name}")


def toml_str(s):
    return json.dumps(s, ensure_ascii=False)


def dump_figures(root, figures):
    """Writes docs/figures.toml back: the comment header as it is, then the
    sets and tables in the file's layout."""
    path = root / FIGURES
    text = path.read_text()
    header = []
    for line in text.splitlines():
        if line.startswith("["):
            break
        header.append(line)
    while header and not header[-1].strip():
        header.pop()
    out = header + ["", "[sets]"]
    for name, paths in figures["sets"].items():
        out.append(f"{name} = [")
        out += [f"  {toml_str(p)}," for p in paths]
        out.append("]")
    for t in figures.get("table", []):
        out += ["", "[[table]]"]
        for key in ("name", "files", "source", "commit", "watch", "digest", "untracked"):
            if key not in t:
                continue
            v = t[key]
            out.append(f"{key} = " + ("[" + ", ".join(toml_str(x) for x in v) + "]" if isinstance(v, list) else toml_str(v)))
        for u in t.get("unaffected", []):
            out += ["", "[[table.unaffected]]", f"digest = {toml_str(u['digest'])}", f"why = {toml_str(u['why'])}"]
    tmp = path.with_suffix(".toml.tmp")
    tmp.write_text("\n".join(out) + "\n")
    tmp.replace(path)


# ----------------------------------------------------------------------------
# Pages and markers


def pages(root):
    out = [root / "README.md"]
    out += sorted(p for p in (root / "docs").glob("*.md"))
    return out


def markers(text):
    """[(name, start_line, end_line)] of the table markers outside fenced code."""
    found, open_at, fence = [], {}, False
    for i, line in enumerate(text.split("\n")):
        s = line.strip()
        if s.startswith("```"):
            fence = not fence
            continue
        if fence:
            continue
        m = re.fullmatch(r"<!-- (/?)table: ([A-Za-z0-9_.-]+) -->", s)
        if not m:
            continue
        if m.group(1):
            if m.group(2) in open_at:
                found.append((m.group(2), open_at.pop(m.group(2)), i))
        else:
            open_at[m.group(2)] = i
    return found


def replace_table(path, name, body):
    text = path.read_text()
    lines = text.split("\n")
    for n, start, end in markers(text):
        if n == name:
            lines[start + 1 : end] = body.rstrip("\n").split("\n")
            tmp = path.with_name(path.name + ".tmp")
            tmp.write_text("\n".join(lines))
            tmp.replace(path)
            return
    raise SystemExit(f"{path}: no table {name}")


def caption_commit(body_lines):
    """The commit a caption names: the later of "commits A to B"; None for none."""
    para = []
    for line in body_lines:
        if not line.strip():
            if para:
                break
            continue
        para.append(line.strip())
    m = re.search(r"Measured on commits? ([0-9a-f]{7,40}(?:-dirty)?)(?: to ([0-9a-f]{7,40}(?:-dirty)?))?", " ".join(para))
    return (m.group(2) or m.group(1)) if m else None


# ----------------------------------------------------------------------------
# status: the check of tests/figures.rs, with what changed


def status(root):
    figures = load_figures(root)
    now = set_digests(root, figures["sets"])
    bad = 0
    for t in figures.get("table", []):
        if "source" in t:
            print(f"{t['name']}: a view of {t['source']} ({', '.join(t['files'])})")
            continue
        if "untracked" in t:
            print(f"{t['name']}: not checked ({t['untracked']}); measured on {t.get('commit', '-')}")
            continue
        d = now[t["watch"]]
        ok = [t.get("digest")] + [u["digest"] for u in t.get("unaffected", [])]
        state = "ok" if d in ok else ("never measured" if "digest" not in t else "STALE")
        bad += state != "ok"
        print(f"{t['name']}: {state}; watch {t['watch']}, measured on {t.get('commit', '-')}, "
              f"digest then {t.get('digest', '-')}, now {d} ({', '.join(t['files'])})")
        if "commit" in t and state != "ok":
            paths = [p.rstrip("/") for p in figures["sets"][t["watch"]]]
            try:
                since = t["commit"].removesuffix("-dirty")
                committed = git(root, "diff", "--no-renames", "--name-only", since, "HEAD", "--", *paths).split()
                uncommitted = git(root, "diff", "--no-renames", "--name-only", "HEAD", "--", *paths).split()
                untracked = git(root, "ls-files", "--others", "--exclude-standard", "--", *paths).split()
            except subprocess.CalledProcessError as e:
                print(f"    (git cannot tell what changed: {e.stderr.strip()})")
                continue
            for what, files in ((f"committed since {since}", committed), ("uncommitted", uncommitted),
                                ("untracked", untracked)):
                if files:
                    print(f"    {what}: " + ", ".join(files))
    return 1 if bad else 0


# ----------------------------------------------------------------------------
# Reading the runs


def read_json(path):
    with open(path) as f:
        return json.load(f)


def eval_result(path):
    """The counts of an `omnikeeper eval` output file (its one result line:
    "N trials: success S (95% CI L-H), goal conceded G, out O, timeout T")."""
    text = Path(path).read_text()
    m = re.search(
        r"(\d+) trials: success ([0-9.]+) \(95% CI ([0-9.]+)-([0-9.]+)\), goal conceded ([0-9.]+), out ([0-9.]+), timeout (\d+)",
        text,
    )
    if not m:
        raise SystemExit(f"{path}: no eval result line in {text!r}")
    n = int(m.group(1))
    r = {
        "trials": n,
        "success": float(m.group(2)),
        "ci": (float(m.group(3)), float(m.group(4))),
        "goal": float(m.group(5)),
        "out": float(m.group(6)),
        "timeouts": int(m.group(7)),
    }
    # Three decimals give the count exactly up to 1000 trials.
    r["blocked"] = round(r["success"] * n) if n <= 1000 else None
    return r


def wilson(k, n):
    if n == 0:
        return (0.0, 1.0)
    z = 1.96
    p = k / n
    d = 1 + z * z / n
    c = (p + z * z / (2 * n)) / d
    h = z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n)) / d
    return (max(0.0, c - h), min(1.0, c + h))


def n_states(run_dir):
    """The paper learner's state count from its qtable.bin header."""
    try:
        with open(Path(run_dir) / "qtable.bin", "rb") as f:
            f.readline()
            return json.loads(f.readline())["n_states"]
    except (OSError, ValueError, KeyError):
        return None


class Compare:
    """A `compare` output folder: summary.json and its runs' run.json."""

    def __init__(self, folder):
        self.dir = Path(folder)
        self.s = read_json(self.dir / "summary.json")

    def learner(self, name, attention):
        for l in self.s["learners"]:
            if l["learner"] == name and l["attention"] == attention:
                return l
        raise SystemExit(f"{self.dir}/summary.json: no learner {name}, attention {attention}")

    def run_dir(self, name, attention, seed=0):
        on = "on" if attention else "off"
        return self.dir / (f"seed{seed}-attention-{on}" if name == "paper" else f"seed{seed}-{name}-attention-{on}")

    def run_json(self, name="paper", attention=True, seed=0):
        return read_json(self.run_dir(name, attention, seed) / "run.json")

    def eval_trials(self):
        return self.run_json()["options"]["eval_trials"]

    def adapter(self):
        a = self.s.get("adapter")
        if a:
            return a
        for l in self.s["learners"]:
            a = self.run_json(l["learner"], l["attention"]).get("adapter")
            if a:
                return a
        return None

    @staticmethod
    def middle(l, trials):
        """The curve point nearest the middle of the run: (trial, mean)."""
        pts = l["curve"]
        c = min(pts, key=lambda p: (abs(p[0] - trials / 2), p[0]))
        return c[0], c[1]


# ----------------------------------------------------------------------------
# Formatting


def f3(x):
    return f"{x:.3f}"


def signed(x):
    return f"{x:+.3f}".replace("-", "−")


def neg(s):
    return s.replace("-", "−")


def ci_signed(t):
    return f"{signed(t[1])} to {signed(t[2])}"


def gain(t):
    return f"{signed(t[0])} ({ci_signed(t)})"


def grouped(x, decimals=0):
    return f"{x:,.{decimals}f}"


def figure(x):
    """A bench figure as the tables show it: one decimal below 100, whole and grouped above."""
    return f"{x:.1f}" if x < 100 else grouped(x)


def caption(text):
    return "\n".join(textwrap.wrap("*" + text + "*", width=78, break_on_hyphens=False))


def adapter_note(adapter):
    return f"adapter `{adapter}`" if adapter else "no rendering adapter recorded"


def row(cells):
    return "| " + " | ".join(str(c) for c in cells) + " |"


def table(header, rows):
    return "\n".join([row(header), "|" + "---|" * len(header)] + [row(r) for r in rows])


def seeds_text(k):
    return f"seeds 0–{k - 1}" if k > 1 else "seed 0"


# ----------------------------------------------------------------------------
# The tables. Each writer returns {file: body} for the files of its table and
# the names of its pictures to copy ({destination in assets/readme: source}).


def attention_label(a):
    return "with attention control" if a else "without attention control"


def w_fig9(runs, commit, names):
    c = Compare(runs / "fig9")
    s, trials = c.s, c.s["trials"]
    k, starts = s["seeds"], c.eval_trials()
    off, on = c.learner("paper", False), c.learner("paper", True)
    mid = Compare.middle(on, trials)[0]
    thr = s["threshold"]
    full, short = [], []
    for a, l in ((False, off), (True, on)):
        states = n_states(c.run_dir("paper", a)) or "—"
        first = l["curve"][0][1]
        at_mid = Compare.middle(l, trials)[1]
        last = l["curve"][-1]
        reached = l["trials_to_threshold"]
        full.append([
            attention_label(a), states, f3(first), f3(at_mid),
            f"**{f3(l['final_mean'])}** (seeds {f3(last[2])}–{f3(last[3])})", gain(l["gain"]),
            f3(l["auc_mean"]), reached if reached is not None else "not reached",
            f"{l['steps'] / 1e6:.2f} M", f"{l['wall_s']:.0f} s",
        ])
        short.append([
            attention_label(a), states, f3(first), f3(at_mid),
            f"**{f3(l['final_mean'])}** ({f3(last[2])}–{f3(last[3])})", gain(l["gain"]),
        ])
    d = s["auc_difference"]
    paired = ("Paired effect of attention control (per seed, AUC with minus without):\n"
              f"**{signed(d[0])} (95 % t-interval {ci_signed(d)})**.")
    wall_s = off["wall_s"] + on["wall_s"]
    wall = f"{wall_s / 60:.0f} min" if wall_s >= 120 else f"{wall_s:.0f} s"
    what = f"{s['obs']} mode, {k} seeds × {trials} trials, {starts} fixed starts"
    cap_full = caption(f"Measured on commit {commit} ({what}), {adapter_note(c.adapter())}: "
                       f"{wall} of training summed over the {2 * k} runs.")
    cap_short = caption(f"Measured on commit {commit} ({what}), {adapter_note(c.adapter())}.")
    body_full = "\n\n".join([cap_full, table(
        ["learner", "states", "success at trial 0", f"at {mid} trials", f"final success (mean of {k})",
         "gain over trial 0 (95 % CI)", "AUC", f"trials to {f3(thr)}", "env steps", "wall"], full), paired])
    body_short = "\n\n".join([cap_short, table(
        ["learner", "states", "success at trial 0", f"at {mid} trials", f"final (mean of {k} seeds)",
         "gain over trial 0 (95 % CI)"], short), paired])
    return {"docs/results.md": body_full, "README.md": body_short}, {"compare.png": runs / "fig9/compare.png"}


def w_fig9_perturbed(runs, commit, names):
    rows = []
    adapter = None
    for label, folder in (("default", "fig9"), ("focal length 1 ppm longer (`perturbed-focal.toml`)", "fig9-perturbed")):
        c = Compare(runs / folder)
        adapter = adapter or c.adapter()
        cells = [label]
        for a in (False, True):
            l = c.learner("paper", a)
            last = l["curve"][-1]
            cells.append(f"{f3(l['final_mean'])}, gain {gain(l['gain'])}")
        cells.append(gain(c.s["auc_difference"]))
        rows.append(cells)
    c = Compare(runs / "fig9-perturbed")
    what = f"{c.s['obs']} mode, {c.s['seeds']} seeds × {c.s['trials']} trials, {c.eval_trials()} fixed starts"
    cap = caption(f"Measured on commit {commit} ({what}; the default row is the Fig. 9 table's run), "
                  f"{adapter_note(adapter)}.")
    body = "\n\n".join([cap, table(
        ["scene", "without attention: final success, gain (95 % CI)", "with attention: final success, gain",
         "AUC on − off (95 % CI)"],
        rows)])
    return {"docs/results.md": body}, {}


BASELINES = [
    ("random", "random actions"),
    ("stand-still", "stand still"),
    ("intercept", "the cheating `intercept` keeper (the simulator's true positions, no camera)"),
]


def w_baselines(runs, commit, names):
    c = Compare(runs / "fig9")
    trials = c.s["trials"]
    rows = []
    for a in (True, False):
        r = eval_result(runs / f"evals/fig9-seed0-{'on' if a else 'off'}.txt")
        on = "on" if a else "off"
        rows.append([f"trained, attention {on} (seed 0, {trials} trials)", f3(r["success"]),
                     f"{f3(r['ci'][0])}–{f3(r['ci'][1])}", f3(r["goal"])])
    if rows and float(rows[0][1]) >= float(rows[1][1]):
        rows[0][1] = f"**{rows[0][1]}**"
    else:
        rows[1][1] = f"**{rows[1][1]}**"
    n = None
    for key, label in BASELINES:
        r = eval_result(runs / f"evals/{key}.txt")
        n = r["trials"]
        rows.append([label, f3(r["success"]), f"{f3(r['ci'][0])}–{f3(r['ci'][1])}", f3(r["goal"])])
    cap = caption(f"Measured on commit {commit} ({n} fixed starts, image mode but the intercept keeper's "
                  f"oracle mode), {adapter_note(c.adapter())}.")
    return {"docs/results.md": "\n\n".join([cap, table(["policy", "success", "95 % CI", "goal conceded"], rows)])}, {}


# The band study's rows: (folder under bands/, label, size, scene [state] lines).
# The narrow rows once had a direction band of 1°; the scene now gives the
# direction band as an arc in px, so they narrow the radial band alone.
BAND_ROWS = [
    ("radius-0.125", "0.125 px radius (arc 0.48 px)", "160x120", {"ball_radial_band_px": 0.125}),
    ("radius-0.37", "radius 0.37 px (arc 0.48 px)", "160x120", {"ball_radial_band_px": 0.37}),
    ("criterion", "**criterion: 0.48 px both (default)**", "160x120", {}),
    ("criterion-320", "criterion: 0.48 px both", "320x240", {}),
    ("criterion-640", "criterion: 0.48 px both", "640x480", {}),
    ("none", "none (bands 10⁶ px: no change substates)", "160x120",
     {"ball_radial_band_px": 1e6, "ball_turn_band_px": 1e6}),
]


def band_scenes(runs):
    """Writes runs/bands/FOLDER.toml, the default scene with the row's [state]
    keys changed, for each row that changes any; prints "FOLDER SIZE SCENE"
    ("-" for the default scene)."""
    (runs / "bands").mkdir(parents=True, exist_ok=True)
    for folder, _, size, state in BAND_ROWS:
        scene = "-"
        if state:
            p = runs / "bands" / f"{folder}.toml"
            lines = ["# The default scene with these [state] bands (the band study, docs/results.md).", "[state]"]
            lines += [f"{k} = {v!r}" for k, v in state.items()]
            text = "\n".join(lines) + "\n"
            if not p.exists() or p.read_text() != text:
                p.write_text(text)
            scene = str(p)
        print(folder, size, scene)


def band_cells(c):
    """Middle / final success and gain per learner (the final in bold where
    the gain's interval lies above 0), and the paired AUC difference."""
    trials = c.s["trials"]
    cells = []
    for a in (False, True):
        l = c.learner("paper", a)
        final = f3(l["final_mean"])
        if l["gain"][1] > 0:
            final = f"**{final}**"
        cells.append(f"{f3(Compare.middle(l, trials)[1])} / {final}, {gain(l['gain'])}")
    cells.append(gain(c.s["auc_difference"]))
    return cells


def w_band_study(runs, commit, names):
    rows = []
    first = None
    for folder, label, size, _ in BAND_ROWS:
        c = Compare(runs / "bands" / folder)
        first = first or c
        rows.append([label, size.replace("x", "×")] + band_cells(c))
    trials = first.s["trials"]
    mid = Compare.middle(first.learner("paper", True), trials)[0]
    cap = caption(f"Measured on commit {commit} (oracle mode, {first.s['seeds']} seeds, "
                  f"{first.eval_trials()} fixed starts).")
    body = "\n\n".join([cap, table(
        ["bands", "size", f"without attention: {mid} / {trials} trials, gain", f"with attention: {mid} / {trials}, gain",
         "AUC on − off"], rows)])
    pics = {"compare_oracle_6000.png": runs / "bands/criterion/compare.png",
            "compare_oracle_no_change.png": runs / "bands/none/compare.png"}
    return {"docs/results.md": body}, pics


KEEPERS = [("tiles", True, "**tiles**, attention on"), ("paper", True, "paper, attention on"),
           ("paper", False, "paper, attention off")]


def keeper_rows(runs):
    c = Compare(runs / "keepers")
    k, trials = c.s["seeds"], c.s["trials"]
    out = []
    for learner, a, label in KEEPERS:
        rs = [eval_result(runs / f"evals/keepers-seed{s}-{learner}-{'on' if a else 'off'}.txt") for s in range(k)]
        if any(r["blocked"] is None for r in rs):
            raise SystemExit("keepers: per-seed evals of more than 1000 trials cannot be pooled from their text")
        blocked, n = sum(r["blocked"] for r in rs), sum(r["trials"] for r in rs)
        lo, hi = wilson(blocked, n)
        rates = [r["success"] for r in rs]
        out.append(dict(label=label, mean=statistics.fmean(rates), lo=min(rates), hi=max(rates),
                        ci=(lo, hi), pooled=n, k=k, trials=trials, starts=rs[0]["trials"]))
    return c, out


def w_keepers(runs, commit, names):
    c, keepers = keeper_rows(runs)
    k = c.s["seeds"]
    full, short = [], []
    for i, r in enumerate(keepers):
        mean = f"**{f3(r['mean'])}**"
        ci = f"{f3(r['ci'][0])}–{f3(r['ci'][1])}"
        full.append([f"{r['label']} ({seeds_text(k)}, {grouped(r['trials'])} trials)", mean,
                     f"{f3(r['lo'])}–{f3(r['hi'])}", f"{ci} ({r['pooled']} trials pooled)"])
        short.append([r["label"], mean if i == 0 else f3(r["mean"]), ci])
    labels = {"random": "random actions", "stand-still": "stand still",
              "intercept": "the cheating `intercept` keeper"}
    for key in ("random", "stand-still", "intercept"):
        r = eval_result(runs / f"evals/{key}.txt")
        ci = f"{f3(r['ci'][0])}–{f3(r['ci'][1])}"
        full.append([labels[key], f3(r["success"]), "—", ci])
        short_label = "`intercept`: cheats with the simulator's true positions" if key == "intercept" else labels[key]
        short.append([short_label, f3(r["success"]), ci])
    starts = keepers[0]["starts"]
    adapter = read_eval_adapter(runs)
    cap_full = caption(f"Measured on commit {commit}; greedy success on the {starts} fixed starts, image mode "
                       f"(`eval --run DIR --obs image --trials {starts}` per seed; the 95 % interval pools the "
                       f"seeds' trials), {adapter_note(adapter)}.")
    cap_short = caption(f"Measured on commit {commit} (greedy success on the {starts} fixed starts, image mode; "
                        f"the 95 % interval pools the seeds' trials), {adapter_note(adapter)}.")
    return ({"docs/results.md": "\n\n".join([cap_full, table(
                ["keeper", "success (mean over seeds)", "seeds' range", "95 % CI"], full)]),
             "README.md": "\n\n".join([cap_short, table(
                ["keeper", f"success (mean of {k} seeds)", "95 % CI"], short)])},
            {"compare_learners.png": runs / "keepers/compare.png"})


def split_adapter(line):
    """(name, backend, driver) of an adapter line as `info` and `bench` print
    it: "NAME (BACKEND, DEVICE TYPE, DRIVER)"."""
    line = line.strip().removeprefix("adapter: ").strip()
    if line.endswith(")"):
        depth = 0
        for i in range(len(line) - 1, -1, -1):
            depth += {")": 1, "(": -1}.get(line[i], 0)
            if depth == 0:
                parts = line[i + 1 : -1].split(", ", 2)
                if len(parts) == 3:
                    return line[:i].strip(), parts[0], parts[2]
                break
    return line, None, None


def read_eval_adapter(runs):
    p = runs / "evals/adapter.txt"
    return split_adapter(p.read_text())[0] if p.exists() else None


ABLATION = [
    ("default", "all six inputs (the default)"),
    ("drop-ball_bearing", "without the ball bearing"),
    ("drop-ball_goal_angle", "without the ball–goal angle"),
    ("drop-angle_rate", "without the rate of the ball–goal angle"),
    ("drop-ball_distance", "without the ball distance"),
    ("drop-goal_distance", "without the goal distance"),
    ("drop-distance_rate", "without the ball-distance rate"),
    ("lambda-0", "λ = 0 (one-step SARSA, no traces)"),
    ("hold-1", "a decision every frame (`hold_frames = 1`)"),
]


def study_result(path):
    """{seed: (trial, success)} of the last line per seed of a keeper_study output."""
    out = {}
    for m in re.finditer(r"^seed (\d+) trial +(\d+) success ([0-9.]+)", Path(path).read_text(), re.M):
        out[int(m.group(1))] = (int(m.group(2)), float(m.group(3)))
    if not out:
        raise SystemExit(f"{path}: no result line")
    return out


def w_keeper_ablation(runs, commit, names):
    rows = []
    trials = None
    for key, label in ABLATION:
        r = study_result(runs / f"keeper-ablation/{key}.txt")
        trials = r[1][0]
        cell = f3(r[1][1])
        if key == "default":
            cell = f"**{cell}**" + "".join(f" (seed {s}: {f3(v[1])})" for s, v in sorted(r.items()) if s != 1)
        rows.append([label, cell])
    cap = caption(f"Measured on commit {commit} (oracle mode, seed 1, {trials} trials, the study's tuning starts).")
    return {"docs/results.md": "\n\n".join([cap, table(["variant", "success"], rows)])}, {}


def w_heatmaps(runs, commit, names):
    p = eval_result(runs / "heatmaps/paper.txt")
    t = eval_result(runs / "heatmaps/tiles.txt")
    cap = caption(f"Measured on commit {commit}, with the runs of the keepers table, oracle mode: success "
                  f"{f3(p['success'])} (paper) and {f3(t['success'])} (tiles) on the {p['trials']} starts.")
    body = "\n\n".join([cap, table(["paper, attention on (seed 0)", "tiles (seed 0)"], [[
        "![paper heat map](../assets/readme/heatmap_paper.png)", "![tiles heat map](../assets/readme/heatmap_tiles.png)"]])])
    return {"docs/results.md": body}, {"heatmap_paper.png": runs / "heatmaps/heatmap_paper.png",
                                       "heatmap_tiles.png": runs / "heatmaps/heatmap_tiles.png"}


def bench_figures(path):
    """(adapter line, {figure name: value}) of a `bench` output."""
    text = Path(path).read_text()
    adapter, figs = None, {}
    for line in text.splitlines():
        if line.startswith("adapter: "):
            adapter = line[len("adapter: "):].strip()
            continue
        m = re.fullmatch(r"(.*\S)\s+(-?[0-9]+\.[0-9]+|NaN|-?inf) (\S.*)", line.rstrip())
        if m:
            figs[m.group(1).strip()] = float(m.group(2))
    if not figs:
        raise SystemExit(f"{path}: no figures")
    return adapter, figs


def w_speed(runs, commit, names):
    info = json.loads((runs / "bench/machine.json").read_text())
    adapter_line, f = bench_figures(runs / "bench/bench.txt")
    name, backend, driver = split_adapter(adapter_line or "unknown")
    adapter = f"`{name}`" + (f" on {backend}" if backend else "")

    def g(name):
        if name not in f:
            raise SystemExit(f"bench output has no figure {name!r}")
        return f[name]

    def opt(name):
        return f.get(name)

    def per_b(fmt, unit=""):
        bs = [b for b in (1, 16, 256, 1024) if fmt.format(b=b) in f]
        return bs, " / ".join(figure(g(fmt.format(b=b))) if "ratio" not in unit else f"{g(fmt.format(b=b)):.2f}"
                              for b in bs) + unit

    cores = info["cores"]
    big = g("render 640x480 2x2, read back (frames/s)")
    samples = g("samples/s (4 per pixel, holder pixels included)")
    ds_name = next((k for k in f if k.startswith("dataset 640x480 2x2")), None)
    ds_n = re.search(r"(\d+) frames", ds_name).group(1) if ds_name else "?"
    ds = f[ds_name] if ds_name else float("nan")
    alone = g("its frames rendered alone, B = 8, read back (frames/s)")
    bs, feats = per_b("render + GPU features 160x120, B = {b} (frames/s)", " frames/s")
    _, steps = per_b("image-mode env steps/s, B = {b}")
    _, ratios = per_b("steps/s ÷ frames/s (median of paired runs), B = {b}", " ratio")
    bl = " / ".join(str(b) for b in bs)
    o1 = lambda a: g(f"oracle-mode env steps/s, B = 1, 1 thread, attention {a}")
    on = lambda a: g(f"oracle-mode env steps/s, B = 1, {cores} threads, attention {a}")
    om = lambda a: g(f"oracle-mask env steps/s, B = 1, 1 thread, attention {a}")
    full = [
        ["render 640×480, 2×2 supersampling (5 rays a pixel with the ground-truth id ray), one frame a dispatch, "
         "read back", f"{figure(big)} frames/s ({samples:.1f} M samples/s)"],
        [f"`dataset`, 640×480 2×2, {ds_n} frames, the whole command (render, labels, PNGs, files; encoding on "
         "worker threads while the next batches render)", f"{figure(ds)} frames/s"],
        [f"the dataset's own {ds_n} frames rendered alone, in its batches of 8, read back (the pace the command is "
         "held to)", f"{figure(alone)} frames/s (the command ÷ this: {ds / alone:.2f})"],
        ["render 160×120, 1 spp, read back", f"{figure(g('render 160x120 1x1, read back (frames/s)'))} frames/s"],
        [f"render + GPU features 160×120, B = {bl}", feats],
        ["the same at B = 256, shadows on ÷ off (median of paired runs)",
         f"{g('shadows on ÷ off (median of paired runs)'):.2f}: what all shadows (ball, robot, goal) cost the "
         "training loop"],
        ["ray-traced pixels, B = 256", f"{g('pixels/s at B = 256 (1 sample per pixel)'):.1f} M pixels/s"],
        ["CPU segmenter, 640×480, with outline refinement / colour rule alone",
         f"{g('CPU segmenter 640x480, outline refined (ms/frame)'):.1f} / "
         f"{g('CPU segmenter 640x480, colour rule alone (ms/frame)'):.1f} ms/frame"],
        [f"image-mode env steps/s (render + GPU perception + simulation + Q-update), B = {bl}", steps],
        ["steps/s ÷ render + GPU features alone on the very frames those steps rendered (median of back-to-back "
         "pairs)", ratios.removesuffix(" ratio")],
        [f"oracle-mode env steps/s (`--obs oracle`), B = 1, 1 thread / {cores} threads, attention off",
         f"{grouped(o1('off'))} / {grouped(on('off'))}"],
        ["the same, attention on", f"{grouped(o1('on'))} / {grouped(on('on'))}"],
        ["oracle-mask env steps/s (`--obs oracle-mask`, the ray-traced reference), B = 1, 1 thread, "
         "attention off / on", f"{grouped(om('off'))} / {grouped(om('on'))}"],
    ]
    feat256 = g("render + GPU features 160x120, B = 256 (frames/s)")
    short = [
        ["render 640×480, 2×2 supersampling, read back", f"{figure(big)} frames/s"],
        ["render + GPU features 160×120, B = 256", f"{figure(feat256)} frames/s"],
        ["image-mode env steps/s (render, GPU perception, simulation, Q-update), B = 256",
         grouped(g("image-mode env steps/s, B = 256"))],
        [f"oracle-mode env steps/s (`--obs oracle`), 1 thread / {cores} threads",
         f"{grouped(o1('off'))} / {grouped(on('off'))}"],
        ["CPU segmenter, 640×480, with outline refinement",
         f"{g('CPU segmenter 640x480, outline refined (ms/frame)'):.1f} ms/frame"],
    ]
    machine = f"{info['cpu']} with {cores} cores, load average {info['load']} at the start"
    cap_full = caption(f"Measured on commit {commit} with `bench {info['args']}`: {machine}, adapter "
                       f"{adapter}" + (f" (driver `{driver}`)." if driver else "."))
    cap_short = caption(f"Measured on commit {commit}, {cores} cores, adapter {adapter}, load average "
                        f"{info['load']} at the start.")
    return ({"docs/speed.md": "\n\n".join([cap_full, table(["what", "figure"], full)]),
             "README.md": "\n\n".join([cap_short, table(["what", "figure"], short)])}, {})


MIRRORS = [("default", "hyperbolic (default)", "yes"), ("spherical", "spherical", "no"),
           ("conic", "conic", "no"), ("parabolic", "parabolic, telecentric lens", "yes")]


def w_mirrors(runs, commit, names):
    rows, adapter, trials = [], None, None
    for key, label, central in MIRRORS:
        c = Compare(runs / "mirrors" / key)
        k, trials = c.s["seeds"], c.s["trials"]
        rates = [c.run_json("tiles", True, s)["final_success"] for s in range(k)]
        adapter = adapter or c.adapter()
        far = read_json(runs / "mirrors" / f"far-{key}.json")
        seen = far["ball"]["in_frame"]
        rows.append([label, central, f"**{f3(statistics.fmean(rates))}**", f"{f3(min(rates))}–{f3(max(rates))}",
                     f"{far['ball']['r_px']:.1f} px" if seen else "out of view",
                     f"{far['ball_mask']['area_px']} px" if seen else "—",
                     f"[`{key}.toml`](../assets/scenes/{key}.toml)"])
    cap = caption(f"Measured on commit {commit}: the tiles keeper with attention control, image mode (160×120, "
                  f"1 sample per pixel), {seeds_text(k)} × {grouped(trials)} trials per camera, greedy success on "
                  f"the 500 fixed starts at the end; the ball 3.5 m ahead (robot at (0, 500) mm facing it, ball "
                  f"at (0, 4000) mm) at the scene's start focal length, from the labels; "
                  f"{adapter_note(adapter)}.")
    return ({"docs/results.md": "\n\n".join([cap, table(
        ["camera", "central", "success (mean)", "seeds' range", "ball at 3.5 m: image radius",
         "its mask", "scene"], rows)])}, {})


WRITERS = {
    "fig9": w_fig9,
    "fig9-perturbed": w_fig9_perturbed,
    "baselines": w_baselines,
    "band-study": w_band_study,
    "keepers": w_keepers,
    "keeper-ablation": w_keeper_ablation,
    "heatmaps": w_heatmaps,
    "speed-full": w_speed,
    "mirrors": w_mirrors,
}


def write(names, runs, into, commit, digests):
    figures = load_figures(into)
    for name in names:
        entry = table_by_name(figures, name)
        if "source" in entry:
            raise SystemExit(f"{name} is a view of {entry['source']}: regenerate {entry['source']}")
        bodies, pictures = WRITERS[name](runs, commit, names)
        views = [t for t in figures["table"] if t.get("source") == name]
        # A view's body is keyed by its file; it is written under the view's name.
        for t in [entry] + views:
            for f in t["files"]:
                if f not in bodies:
                    raise SystemExit(f"writer of {name} gives no table for {f}")
                replace_table(into / f, t["name"], bodies[f])
        for dest, src in pictures.items():
            (into / "assets/readme").mkdir(parents=True, exist_ok=True)
            shutil.copyfile(src, into / "assets/readme" / dest)
        entry["commit"] = commit
        if "untracked" not in entry:
            entry["digest"] = digests[entry["watch"]]
        entry.pop("unaffected", None)
        # Keep the key order of the file's layout.
        order = ["name", "files", "source", "commit", "watch", "digest", "untracked", "unaffected"]
        figures["table"][figures["table"].index(entry)] = {k: entry[k] for k in order if k in entry}
        dump_figures(into, figures)
        print(f"wrote {name} into {', '.join(sorted({f for t in [entry] + views for f in t['files']}))}"
              + (f" and {', '.join('assets/readme/' + p for p in pictures)}" if pictures else ""))


# The run folders each table reads, and the watched set of the code that made them.
USES = {
    "fig9": [("fig9", "image")],
    "fig9-perturbed": [("fig9", "image"), ("fig9-perturbed", "image")],
    "baselines": [("fig9", "image"), ("evals", "image")],
    "band-study": [("bands", "oracle")],
    "keepers": [("keepers", "oracle"), ("evals", "image")],
    "keeper-ablation": [("keeper-ablation", "oracle")],
    "heatmaps": [("keepers", "oracle"), ("heatmaps", "oracle")],
    "speed-full": [("bench", "speed")],
    "pictures": [("fig9", "image")],
    "mirrors": [("mirrors", "mirrors")],
}


def check_runs(names, runs, digests):
    """Stamps each run folder the tables `names` read with the digest of the
    code that makes it; refuses a folder stamped with another digest (its runs
    would mix two versions of the code)."""
    stamps = runs / ".stamps"
    stamps.mkdir(parents=True, exist_ok=True)
    uses = {}
    for name in names:
        uses.update(dict(USES[name]))
    bad = []
    for folder, watch in uses.items():
        stamp = stamps / folder
        if not stamp.exists():
            stamp.write_text(f"{digests[watch]} {watch}\n")
            continue
        was = stamp.read_text().split()[0]
        if was != digests[watch]:
            bad.append(f"{runs / folder} was started on other code ({watch} set {was}, now {digests[watch]}): "
                       f"remove it to start it over, or, where the change cannot touch it, write "
                       f"{digests[watch]} into {stamp}")
    if bad:
        raise SystemExit("\n".join(bad))


def main():
    ap = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    sub = ap.add_subparsers(dest="cmd", required=True)
    d = sub.add_parser("digest")
    d.add_argument("--root", type=Path, default=Path("."))
    d.add_argument("--commit")
    d.add_argument("--json", action="store_true", help="the sets' digests as JSON")
    s = sub.add_parser("status")
    s.add_argument("--root", type=Path, default=Path("."))
    w = sub.add_parser("write")
    w.add_argument("names", nargs="+")
    w.add_argument("--runs", type=Path, required=True)
    w.add_argument("--into", type=Path, required=True)
    w.add_argument("--commit", required=True)
    w.add_argument("--digests", type=Path, required=True)
    c = sub.add_parser("check-runs")
    c.add_argument("names", nargs="+")
    c.add_argument("--runs", type=Path, required=True)
    c.add_argument("--digests", type=Path, required=True)
    n = sub.add_parser("names", help="the tables scripts/reproduce can write, in its order")
    b = sub.add_parser("band-scenes", help="writes the band study's scene files; prints FOLDER SIZE SCENE per row")
    b.add_argument("--runs", type=Path, required=True)
    a = ap.parse_args()
    if a.cmd == "digest":
        figures = load_figures(a.root)
        sets = set_digests(a.root, figures["sets"], a.commit)
        if a.json:
            print(json.dumps(sets))
            return 0
        for t in figures.get("table", []):
            if "source" not in t and "untracked" not in t:
                print(f"{t['name']} {t['watch']} {sets[t['watch']]}")
        for k, v in sets.items():
            print(f"set {k} {v}")
        return 0
    if a.cmd == "status":
        return status(a.root)
    if a.cmd == "band-scenes":
        band_scenes(a.runs)
        return 0
    if a.cmd == "names":
        print(" ".join(WRITERS))
        return 0
    digests = json.loads(a.digests.read_text())
    if a.cmd == "check-runs":
        check_runs(a.names, a.runs, digests)
        return 0
    write(a.names, a.runs, a.into, a.commit, digests)
    return 0


if __name__ == "__main__":
    sys.exit(main())
