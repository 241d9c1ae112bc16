"""Every mirror shape of docs/design.md §10 against a second tracer of its
own method (`spec_tracer.mirror_classes`: the mirror's profile z(ρ) marched
and bisected in f64, its normal from dz/dρ, not the renderer's quadric):
the renderer's object ids (`render --gt-mask`) are that tracer's classes,
up to pixel centres within rounding of an outline."""

from __future__ import annotations

import tomllib

import numpy as np
import pytest

import omni_keeper as ok
import spec_tracer as T
from conftest import REPO
from test_independent_tracer import OURS

W, H = 160, 120
SHAPES = ["spherical", "conic", "parabolic", "profile", "hyperbolic-tilted", "profile-tilted", "default"]
POSES = [((0, 500, 90), (600, 1800), None), ((-700, 900, 30), (0, 2000), 1.6), ((400, 300, 150), (-300, 1200), 0.7)]


@pytest.mark.parametrize("name", SHAPES)
def test_renderer_ids_are_the_profile_tracers_classes(cli, gpu, tmp_path, name):
    path = REPO / "assets" / "scenes" / f"{name}.toml"
    scene = tomllib.loads(path.read_text())
    camera = scene.get("camera", {})
    f0, zoom_range = camera.get("focal_mm", 10.0), (camera.get("zoom_min_mm", 5.0), camera.get("zoom_max_mm", 40.0))
    seen = set()
    for k, (robot, ball, zoom) in enumerate(POSES):
        f = float(np.clip(f0 * (zoom or 1.0), *zoom_range))
        ids = tmp_path / f"{k}-ids.png"
        cli.ok("render", "--scene", path, f"--robot={robot[0]},{robot[1]},{robot[2]}", f"--ball={ball[0]},{ball[1]}",
               "--focal", f, "--size", f"{W}x{H}", "--spp", "1", "-o", tmp_path / f"{k}.png", "--gt-mask", ids)
        ours = OURS[ok.load_image(ids)[:, :, 0]]
        ref = T.mirror_classes(scene, W, H, f, (robot[0], robot[1], np.radians(robot[2])), ball)
        seen |= set(np.unique(ref).tolist())
        wrong = ours != ref
        where = f"{name}, frame {k}: f {f:.2f} mm"
        # f32 on the GPU against f64 here: pixel centres within rounding of
        # an outline may fall either way, nothing else.
        assert wrong.sum() <= 0.004 * W * H, f"{where}: {wrong.sum()} pixels differ"
        assert (T.outlines(ref) | ~wrong).all(), f"{where}: a pixel off every outline differs"
    assert {T.HOLDER, T.FLOOR, T.GOAL_INSIDE} <= seen, f"{name}: {seen}"
