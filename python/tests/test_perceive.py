"""perceive: the same dict as `omnikeeper perceive --json` on the fixtures,
for any uint8 array layout, and bad input."""

from __future__ import annotations

import json

import numpy as np
import pytest

import omni_keeper as ok
from conftest import FIXTURES

PNGS = sorted(FIXTURES.glob("*.png"))


def test_there_are_fixtures():
    assert len(PNGS) >= 10


@pytest.mark.parametrize("png", PNGS, ids=lambda p: p.stem)
def test_perceive_matches_cli(cli, png):
    want = json.loads(cli.ok("perceive", "--json", png))
    img = ok.load_image(png)
    assert ok.perceive(img) == want
    # The goal-mouth fit too, at the fixture's focal length.
    focal = json.loads(png.with_suffix(".json").read_text()).get("focal_mm")
    if focal is not None:
        want = json.loads(cli.ok("perceive", "--json", "--focal", focal, png))
        assert ok.perceive(img, focal_mm=focal) == want


def test_layouts_and_alpha():
    img = ok.load_image(PNGS[0])
    want = ok.perceive(img)
    # A non-contiguous view (every pixel of a wider array) and RGBA.
    wide = np.zeros((img.shape[0], img.shape[1] * 2, 3), dtype=np.uint8)
    wide[:, ::2] = img
    assert ok.perceive(wide[:, ::2]) == want
    rgba = np.concatenate([img, np.full(img.shape[:2] + (1,), 7, dtype=np.uint8)], axis=2)
    assert ok.perceive(rgba) == want


def test_a_ball_drawn_by_hand():
    # Green carpet, a 10x10 red square centred at (30, 20) in a 100x80 image.
    img = np.zeros((80, 100, 3), dtype=np.uint8)
    img[:] = (40, 140, 50)
    img[15:25, 25:35] = (210, 30, 25)
    f = ok.perceive(img)
    assert f["ball"]["visible"] and f["ball"]["area_px"] == 100
    assert f["ball"]["u_px"] == pytest.approx(30.0) and f["ball"]["v_px"] == pytest.approx(20.0)
    assert not f["goal"]["visible"]


def test_bad_input(cli, tmp_path):
    img = ok.load_image(PNGS[0])
    with pytest.raises(TypeError, match="uint8"):
        ok.perceive(img.astype(np.float32))
    with pytest.raises(TypeError):
        ok.perceive(img.tolist())
    with pytest.raises(ValueError, match=r"\(H, W, 3\)"):
        ok.perceive(img[:, :, :2])
    with pytest.raises(ValueError) as e:
        ok.perceive(np.zeros((0, 5, 3), dtype=np.uint8))
    assert "at least 1" in str(e.value)
    with pytest.raises(ValueError) as e:
        ok.perceive(img, focal_mm=99)
    want = cli.error("perceive", "--focal", "99", PNGS[0])
    assert want.endswith(str(e.value)), (want, str(e.value))
    with pytest.raises(ValueError, match="--focal and --centre together"):
        ok.perceive(img, centre=(10, 10), focal_mm=10)
    with pytest.raises(FileNotFoundError):
        ok.load_image(tmp_path / "nope.png")
