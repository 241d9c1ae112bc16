"""Renderer: byte-identical to `omnikeeper render` (pixels, id mask, labels),
batches equal to single frames, and bad input raising the CLI's message."""

from __future__ import annotations

import json

import numpy as np
import pytest

import omni_keeper as ok

# (CLI flags, Renderer arguments, render() arguments): the CLI's defaults,
# then a small noisy frame with the robot turned and the zoom in.
CASES = [
    ([], {}, {}),
    (
        ["--size", "320x240", "--spp", "1", "--robot", "-300,800,-35.5", "--ball", "250,1500", "--focal", "17.25",
         "--noise", "3", "--seed", "11"],
        {"size": (320, 240), "spp": 1},
        {"robot": (-300, 800, -35.5), "ball": (250, 1500), "focal_mm": 17.25, "noise": 3.0, "seed": 11},
    ),
]


@pytest.mark.parametrize("flags,ctor,call", CASES)
def test_render_matches_cli_bytes(gpu, cli, tmp_path, flags, ctor, call):
    png, mask, labels = tmp_path / "f.png", tmp_path / "ids.png", tmp_path / "labels.json"
    cli.ok("render", *flags, "-o", png, "--gt-mask", mask, "--labels", labels)
    r = ok.Renderer(**ctor)
    rgb, ids, lab = r.render(**call, ids=True, labels=True)
    want = ok.load_image(png)
    assert rgb.dtype == np.uint8 and rgb.shape == want.shape
    assert np.array_equal(rgb, want), f"{np.count_nonzero((rgb != want).any(axis=2))} pixels differ"
    assert np.array_equal(ids, ok.load_image(mask)[:, :, 0])
    assert lab == json.loads(labels.read_text())
    # The image alone when nothing else is asked for.
    assert np.array_equal(r.render(**call), rgb)


def test_batch_is_the_single_frames(gpu):
    r = ok.Renderer(size=(160, 120), spp=1)
    robots = np.array([[0, 500, 90], [-400, 900, 10], [600, 300, -120]], dtype=np.float64)
    balls = np.array([[600, 1800], [0, 2000], [-900, 1200]], dtype=np.float64)
    focal = np.array([10.0, 22.5, 7.0])
    batch, ids = r.render_batch(robots, balls, focal, seeds=[0, 1, 2], ids=True)
    assert batch.shape == (3, 120, 160, 3) and ids.shape == (3, 120, 160)
    for k in range(3):
        one, one_ids = r.render(robots[k], balls[k], focal[k], seed=k, ids=True)
        assert np.array_equal(batch[k], one)
        assert np.array_equal(ids[k], one_ids)
    # The frames differ: a batch is not one frame repeated.
    assert not np.array_equal(batch[0], batch[1])


def test_bad_input_gives_the_cli_message(gpu, cli, tmp_path):
    r = ok.Renderer(size=(160, 120), spp=1)
    # The ball inside the robot body.
    with pytest.raises(ValueError) as e:
        r.render(robot=(0, 500, 90), ball=(50, 500))
    want = cli.error("render", "--robot", "0,500,90", "--ball", "50,500", "-o", tmp_path / "x.png")
    assert want.endswith(": " + str(e.value)), (want, str(e.value))
    with pytest.raises(ValueError, match=r"focal length 55 mm outside zoom range \[5, 40\] mm"):
        r.render(focal_mm=55)
    with pytest.raises(ValueError, match="focal length 55 mm outside zoom range"):
        r.render_batch([[0, 500, 90]], [[600, 1800]], [55.0])
    with pytest.raises(FileNotFoundError) as e:
        ok.Renderer(scene=tmp_path / "missing.toml")
    assert "missing.toml" in str(e.value)
    with pytest.raises(TypeError):
        r.render_batch([["a", "b", "c"]], [[600, 1800]])
    with pytest.raises(ValueError, match=r"balls: expected shape \(1, 2\)"):
        r.render_batch([[0, 500, 90]], [[600, 1800, 3]])
    with pytest.raises(TypeError):
        ok.Renderer(scene=42)
    with pytest.raises(ValueError, match="seed"):
        r.render(seed=-1)
    bad = tmp_path / "bad.toml"
    bad.write_text("[camera]\nfocal_mm = 100.0\n")
    with pytest.raises(ValueError) as e:
        ok.Renderer(scene=bad)
    want = cli.error("render", "--scene", bad, "-o", tmp_path / "y.png")
    assert want.endswith(str(e.value)), (want, str(e.value))


def test_scene_object_and_path_agree(gpu):
    from conftest import REPO

    path = REPO / "assets" / "scenes" / "default.toml"
    a = ok.Renderer(scene=ok.Scene(path), size=(160, 120), spp=1).render()
    b = ok.Renderer(scene=str(path), size=(160, 120), spp=1).render()
    c = ok.Renderer(size=(160, 120), spp=1).render()
    assert np.array_equal(a, b) and np.array_equal(a, c)


def test_one_renderer_serves_two_threads(gpu):
    """Calls on one Renderer from two threads take turns: each thread gets
    its own frames (its own noise), never an error."""
    import threading

    r = ok.Renderer(size=(80, 60), spp=1)
    calls = [dict(robot=(0, 500, 90), ball=(600, 1800), focal_mm=8.0, noise=3.0, seed=1),
             dict(robot=(-300, 800, 10), ball=(0, 2000), focal_mm=12.0)]
    want = [r.render(**c) for c in calls]
    got: dict[int, list] = {}
    errors: list[BaseException] = []
    start = threading.Barrier(2)

    def work(k: int) -> None:
        try:
            start.wait()
            got[k] = [r.render(**calls[k]) for _ in range(15)]
        except BaseException as e:  # noqa: BLE001 - reported below
            errors.append(e)

    threads = [threading.Thread(target=work, args=(k,)) for k in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
    for k in range(2):
        assert all(np.array_equal(a, want[k]) for a in got[k]), f"thread {k} got another frame"


@pytest.mark.parametrize("name", ["spherical", "conic", "parabolic", "profile", "hyperbolic-tilted", "profile-tilted"])
def test_every_camera_renders_as_the_cli_does(gpu, cli, tmp_path, name):
    from conftest import REPO

    path = REPO / "assets" / "scenes" / f"{name}.toml"
    png, labels = tmp_path / "f.png", tmp_path / "l.json"
    cli.ok("render", "--scene", path, "--size", "160x120", "--spp", "1", "-o", png, "--labels", labels)
    rgb, lab = ok.Renderer(scene=path, size=(160, 120), spp=1).render(labels=True)
    assert np.array_equal(rgb, ok.load_image(png))
    assert lab == json.loads(labels.read_text())
