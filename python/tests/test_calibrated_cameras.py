"""A user's calibration file as the camera (docs/design.md §10.1), held
against OpenCV itself: the files are read with `cv2.FileStorage` (OpenCV
formats) or as plain YAML numbers (Kalibr), and

- every pixel whose centre ray `cv2.fisheye.undistortPoints` /
  `cv2.omnidir.undistortPoints` sends into the ball is the renderer's ball,
  up to pixel centres within rounding of the outline;
- the rendered ball's centroid lies where `cv2.fisheye.projectPoints` /
  `cv2.omnidir.projectPoints` put its centre, within 0.7 px: a sphere's
  image is not symmetric about its centre's image (the offset is second
  order in its angular size: 0.1 px for the fisheyes, up to 0.6 px near
  the mirror camera's horizon, for this 100 mm ball 1.1-1.9 m away), and
  within 0.05 px of the centroid of OpenCV's mask above (the sampling of
  the outline).

The camera frame is the one `calib` writes in its files' headers: looking
down, x = -Y, y = -X, z = -Z (robot frame X heading, Y left, Z up), from
the viewpoint at `camera_height_mm`; the zoom scales fx, fy (and skew) by
f / focal_mm about the principal point.
"""

from __future__ import annotations

import re
import tomllib

import numpy as np
import pytest

import omni_keeper as ok
from conftest import REPO

cv2 = pytest.importorskip("cv2", reason="opencv-contrib-python-headless (scripts/test installs it)")

BALL_ID = 5
BALL_R = 100.0
POSES = [((0.0, 700.0, 90.0), (300.0, 1800.0)), ((-400.0, 500.0, 40.0), (-900.0, 1400.0)),
         ((600.0, 900.0, 150.0), (100.0, 1900.0))]


def kalibr_numbers(text: str, key: str) -> list[float]:
    m = re.search(rf"^\s*{key}:\s*\[([^\]]*)\]", text, re.M)
    return [float(x) for x in m.group(1).split(",") if x.strip()]


def camera(name: str):
    """(model, K, D, xi, height) of a shipped scene's camera, read without omni-keeper."""
    scene_path = REPO / "assets" / "scenes" / f"{name}.toml"
    cam = tomllib.loads(scene_path.read_text())["camera"]
    path = (scene_path.parent / cam["calibration"]).resolve()
    if path.suffix == ".yaml" and path.read_text().startswith("%YAML:"):
        fs = cv2.FileStorage(str(path), cv2.FILE_STORAGE_READ)
        K, D = fs.getNode("camera_matrix").mat(), fs.getNode("distortion_coefficients").mat().reshape(-1)
        model = fs.getNode("model").string() or "omnidir"
        xi = fs.getNode("xi").real() if model == "omnidir" else None
    else:
        text = path.read_text()
        intr, dist = kalibr_numbers(text, "intrinsics"), kalibr_numbers(text, "distortion_coeffs")
        model = "fisheye" if "equidistant" in text else "omnidir"
        xi = intr.pop(0) if model == "omnidir" else None
        K = np.array([[intr[0], 0, intr[2]], [0, intr[1], intr[3]], [0, 0, 1.0]])
        D = np.array(dist, float)
    return model, K, D, xi, cam["camera_height_mm"]


def zoomed(K: np.ndarray, s: float) -> np.ndarray:
    Z = K.copy()
    Z[0, :2] *= s
    Z[1, 1] *= s
    return Z


def ball_in_camera(robot, ball, height) -> np.ndarray:
    """The ball centre in the files' camera frame (mm)."""
    x, y, hd = robot[0], robot[1], np.radians(robot[2])
    dx, dy = ball[0] - x, ball[1] - y
    X, Y = np.cos(hd) * dx + np.sin(hd) * dy, -np.sin(hd) * dx + np.cos(hd) * dy
    return np.array([-Y, -X, -(BALL_R - height)])


def project(model, K, D, xi, P: np.ndarray) -> np.ndarray:
    P = P.reshape(-1, 1, 3).astype(np.float64)
    if model == "fisheye":
        img, _ = cv2.fisheye.projectPoints(P, np.zeros(3), np.zeros(3), K, D)
    else:
        img, _ = cv2.omnidir.projectPoints(P, np.zeros(3), np.zeros(3), K, float(xi), D.reshape(1, 4))
    return img.reshape(-1, 2)


def rays(model, K, D, xi, uv: np.ndarray) -> np.ndarray:
    """Unit camera-frame rays of integer-centre pixels, by OpenCV."""
    pts = uv.reshape(-1, 1, 2).astype(np.float64)
    if model == "fisheye":
        n = cv2.fisheye.undistortPoints(pts, K, D).reshape(-1, 2)
        d = np.column_stack([n, np.ones(len(n))])
    else:
        # omnidir's undistortPoints (OpenCV 5) returns x/z, y/z of the lifted ray.
        n = cv2.omnidir.undistortPoints(pts, K, D.reshape(1, 4), np.array([[xi]]), np.eye(3)).reshape(-1, 2)
        d = np.column_stack([n, np.ones(len(n))])
    return d / np.linalg.norm(d, axis=1, keepdims=True)


@pytest.mark.parametrize("name", ["camera-opencv-fisheye", "camera-kalibr-equidistant", "camera-opencv-omnidir",
                                  "camera-kalibr-omni"])
def test_the_rendered_ball_is_where_opencv_sees_it(cli, gpu, tmp_path, name):
    model, K, D, xi, height = camera(name)
    scene = REPO / "assets" / "scenes" / f"{name}.toml"
    worst = 0.0
    for k, ((robot, ball), f) in enumerate(zip(POSES, (10.0, 14.0, 8.0))):
        ids = tmp_path / f"{k}-ids.png"
        cli.ok("render", "--scene", scene, f"--robot={robot[0]},{robot[1]},{robot[2]}", f"--ball={ball[0]},{ball[1]}",
               "--focal", f, "-o", tmp_path / f"{k}.png", "--gt-mask", ids)
        mask = ok.load_image(ids)[:, :, 0] == BALL_ID
        assert mask.sum() > 30, f"{name} frame {k}: ball {mask.sum()} px"
        Kf = zoomed(K, f / 10.0)
        c = ball_in_camera(robot, ball, height)
        # The pixels OpenCV's unprojection sends into the ball, near its image.
        j, i = np.nonzero(np.ones_like(mask))
        near = np.hypot(*(np.column_stack([i, j]) - project(model, Kf, D, xi, c)[0]).T) < 40
        uv = np.column_stack([i[near], j[near]]).astype(float)
        d = rays(model, Kf, D, xi, uv)
        # Ray from the viewpoint (origin) meets the sphere |p - c| = r.
        b = d @ c
        hit = b * b - (c @ c - BALL_R**2) >= 0
        ref = np.zeros_like(mask)
        ref[j[near][hit], i[near][hit]] = True
        wrong = (ref != mask).sum()
        assert wrong <= 2 + mask.sum() // 100, f"{name} frame {k}: {wrong} of {mask.sum()} ball pixels differ"
        # The centroid of pixel centres (integer-centre coordinates) against
        # the centre's projection, and against the centroid of OpenCV's mask.
        jj, ii = np.nonzero(mask)
        centre = project(model, Kf, D, xi, c)[0]
        off = np.hypot(ii.mean() - centre[0], jj.mean() - centre[1])
        rj, ri = np.nonzero(ref)
        off_mask = np.hypot(ii.mean() - ri.mean(), jj.mean() - rj.mean())
        worst = max(worst, off)
        assert off < 0.7, f"{name} frame {k}: centroid {off:.3f} px from cv2's projection of the centre"
        assert off_mask < 0.05, f"{name} frame {k}: centroid {off_mask:.3f} px from that of cv2's mask"
    print(f"{name}: worst centroid offset {worst:.3f} px")


@pytest.mark.parametrize("name", ["camera-kalibr-ds", "camera-ocamcalib", "camera-fisheye-up"])
def test_the_python_front_serves_a_calibrated_camera(cli, gpu, tmp_path, name):
    """The package's renderer gives `omnikeeper render`'s bytes and labels for
    a calibrated camera, and its environment steps through one."""
    scene = REPO / "assets" / "scenes" / f"{name}.toml"
    out = tmp_path / "f.png"
    cli.ok("render", "--scene", scene, "--robot=0,500,90", "--ball=600,1800", "--size", "320x240", "-o", out)
    r = ok.Renderer(scene, size=(320, 240))
    rgb, ids, labels = r.render((0.0, 500.0, 90.0), (600.0, 1800.0), ids=True, labels=True)
    assert np.array_equal(rgb, ok.load_image(out)), name
    assert labels["ball"]["in_frame"] and (ids == BALL_ID).sum() == labels["ball_mask"]["area_px"]
    env = ok.OmniKeeperEnv(scene=scene, size=(160, 120), obs="features")
    env.reset(seed=3)
    for _ in range(5):
        _, _, done, trunc, info = env.step(0)
        assert info["focal_mm"] > 0
        if done or trunc:
            break
