"""The calibration files as their own readers see them: `omnikeeper calib`'s
OpenCV and Kalibr files projected by OpenCV's `cv2.omnidir` (the library
itself, not our Mei code), its OCamCalib file by a line-for-line port of the
toolbox's `ocam_functions.c` (`get_ocam_model`, `world2cam`, `cam2world`),
each held against docs/design.md §2's eq. 1 and §3's image convention written out here
in numpy (`spec_tracer.tan_gamma`), so no code is shared with the Rust
that wrote the files.

Points are drawn in the mirror frame (mm) over the whole visible range: from
under the robot to 6 m away, from the floor to above the horizon, kept where
they image inside the frame and inside the mirror rim.
"""

from __future__ import annotations

import re

import numpy as np
import pytest

import spec_tracer as T

cv2 = pytest.importorskip("cv2", reason="opencv-contrib-python-headless (scripts/test installs it)")

# The scene the second case writes: another mirror, sensor and zoom range.
OTHER_SCENE = """
[mirror]
a2_mm2 = 300.0
b2_mm2 = 900.0
height_mm = 300.0
rim_radius_mm = 14.0

[camera]
width_px = 320
height_px = 200
pixel_pitch_mm = 0.012
zoom_min_mm = 4.0
zoom_max_mm = 30.0

[servo]
target_radius_px = 60.0
"""

DEFAULT = dict(a2=T.A2, b2=T.B2, h=T.MIRROR_H, rim=T.RIM, pitch=0.0075, w=640, h_px=480)
OTHER = dict(a2=300.0, b2=900.0, h=300.0, rim=14.0, pitch=0.012, w=320, h_px=200)
CASES = [(DEFAULT, f) for f in (5.0, 10.0, 27.4, 40.0)] + [(OTHER, f) for f in (4.0, 12.0, 30.0)]


def spec_projection(m: dict, f: float, n: int = 50000, seed: int = 1):
    """Mirror-frame points and their image positions by eq. 1 (docs/design.md §2) and docs/design.md §3:
    `(P (n, 3) mm, u, v px with the origin at the top-left corner)`, only
    points that image inside the frame and the mirror rim."""
    rng = np.random.default_rng(seed)
    c = np.sqrt(m["a2"] + m["b2"])
    R = rng.uniform(5.0, 6000.0, n)
    psi = rng.uniform(-np.pi, np.pi, n)
    Z = rng.uniform(0.0, 900.0, n) - m["h"]  # world heights 0..900 mm
    tan_g = T.tan_gamma((Z - c) / R, m["a2"], m["b2"])
    r = f / tan_g / m["pitch"]
    r_rim = f / T.tan_gamma_rim(m["a2"], m["b2"], m["rim"]) / m["pitch"]
    u = m["w"] / 2 - r * np.sin(psi)
    v = m["h_px"] / 2 - r * np.cos(psi)
    keep = (tan_g > 0) & (r <= r_rim) & (u > 0) & (u < m["w"]) & (v > 0) & (v < m["h_px"])
    assert keep.sum() > 200, "enough points in view"
    P = np.stack([R * np.cos(psi), R * np.sin(psi), Z], 1)[keep]
    return P, u[keep], v[keep], c


def write(cli, tmp_path, m: dict, f: float, fmt: str) -> str:
    out = tmp_path / f"cam-{fmt}-{f}"
    args = ["calib", "--focal", f, "--format", fmt, "-o", out]
    if m is OTHER:
        scene = tmp_path / "other.toml"
        scene.write_text(OTHER_SCENE)
        args += ["--scene", scene]
    cli.ok(*args)
    return str(out)


def omnidir_project(P: np.ndarray, c: float, K, xi: float, D) -> np.ndarray:
    """cv2.omnidir.projectPoints of mirror-frame points, in the files' camera
    frame (x = −Y, y = −X, z = −(Z − c), origin at the focus F_m)."""
    cam = np.stack([-P[:, 1], -P[:, 0], -(P[:, 2] - c)], 1).reshape(-1, 1, 3)
    img, _ = cv2.omnidir.projectPoints(cam, np.zeros(3), np.zeros(3), K, xi, D)
    return img.reshape(-1, 2)


@pytest.mark.parametrize("m,f", CASES, ids=lambda x: "" if isinstance(x, dict) else f"f{x}")
def test_opencv_omnidir_reads_the_opencv_file(cli, tmp_path, m, f):
    fs = cv2.FileStorage(write(cli, tmp_path, m, f, "opencv"), cv2.FILE_STORAGE_READ)
    assert fs.isOpened()
    K, D = fs.getNode("camera_matrix").mat(), fs.getNode("distortion_coefficients").mat()
    xi = fs.getNode("xi").real()
    assert (int(fs.getNode("image_width").real()), int(fs.getNode("image_height").real())) == (m["w"], m["h_px"])
    P, u, v, c = spec_projection(m, f)
    img = omnidir_project(P, c, K, xi, D)
    # OpenCV puts pixel centres at integers: half a pixel left and up.
    err = np.hypot(img[:, 0] - (u - 0.5), img[:, 1] - (v - 0.5))
    assert err.max() < 1e-6, f"cv2.omnidir vs eq. 1: max {err.max():.2e} px"


@pytest.mark.parametrize("m,f", CASES, ids=lambda x: "" if isinstance(x, dict) else f"f{x}")
def test_kalibr_intrinsics_project_through_the_same_model(cli, tmp_path, m, f):
    text = open(write(cli, tmp_path, m, f, "kalibr")).read()
    assert re.search(r"camera_model:\s*omni\b", text)
    nums = lambda key: [float(x) for x in re.search(key + r":\s*\[([^\]]*)\]", text).group(1).split(",")]
    xi, fu, fv, pu, pv = nums("intrinsics")
    assert nums("resolution") == [m["w"], m["h_px"]]
    # Kalibr's omni model is Mei's (xi, then the pinhole's fu fv pu pv), with
    # radtan distortion [k1 k2 r1 r2]: OpenCV's omnidir with D = [k1 k2 p1 p2].
    K = np.array([[fu, 0.0, pu], [0.0, fv, pv], [0.0, 0.0, 1.0]])
    P, u, v, c = spec_projection(m, f, seed=2)
    img = omnidir_project(P, c, K, xi, np.array(nums("distortion_coeffs")).reshape(1, 4))
    err = np.hypot(img[:, 0] - (u - 0.5), img[:, 1] - (v - 0.5))
    assert err.max() < 1e-6, f"Kalibr intrinsics vs eq. 1: max {err.max():.2e} px"


def read_ocam(path: str):
    """get_ocam_model: the five value lines of calib_results.txt, comments
    and blank lines skipped."""
    rows = [line.split() for line in open(path) if line.strip() and not line.startswith("#")]
    pol = [float(x) for x in rows[0][1 : 1 + int(rows[0][0])]]
    invpol = [float(x) for x in rows[1][1 : 1 + int(rows[1][0])]]
    xc, yc = map(float, rows[2])
    c, d, e = map(float, rows[3])
    height, width = map(int, rows[4])
    return pol, invpol, xc, yc, c, d, e, height, width


def world2cam(model, P):
    """ocam_functions.c world2cam: a 3-D point to (row, column) px."""
    pol, invpol, xc, yc, c, d, e, _, _ = model
    norm = np.hypot(P[:, 0], P[:, 1])
    theta = np.arctan(P[:, 2] / norm)
    rho = sum(k * theta**i for i, k in enumerate(invpol))
    x, y = P[:, 0] / norm * rho, P[:, 1] / norm * rho
    return np.stack([x * c + y * d + xc, x * e + y + yc], 1)


def cam2world(model, p):
    """ocam_functions.c cam2world: (row, column) px to a unit ray."""
    pol, _, xc, yc, c, d, e, _, _ = model
    invdet = 1 / (c - d * e)
    xp = invdet * ((p[:, 0] - xc) - d * (p[:, 1] - yc))
    yp = invdet * (-e * (p[:, 0] - xc) + c * (p[:, 1] - yc))
    zp = sum(k * np.hypot(xp, yp) ** i for i, k in enumerate(pol))
    ray = np.stack([xp, yp, zp], 1)
    return ray / np.linalg.norm(ray, axis=1, keepdims=True)


@pytest.mark.parametrize("m,f", CASES, ids=lambda x: "" if isinstance(x, dict) else f"f{x}")
def test_ocamcalib_toolbox_functions_read_the_ocamcalib_file(cli, tmp_path, m, f):
    model = read_ocam(write(cli, tmp_path, m, f, "ocamcalib"))
    assert model[7:] == (m["h_px"], m["w"])
    P, u, v, c = spec_projection(m, f, seed=3)
    # The file's frame: x = −X (image down), y = −Y (image right), z = Z − c.
    Q = np.stack([-P[:, 0], -P[:, 1], P[:, 2] - c], 1)
    rc = world2cam(model, Q)
    err = np.hypot(rc[:, 0] - (v - 0.5), rc[:, 1] - (u - 0.5))
    # A fitted polynomial, not exact: README gives its residuals (≤ 7e-4 px).
    assert err.max() < 2e-3, f"world2cam vs eq. 1: max {err.max():.2e} px"
    ray = cam2world(model, np.stack([v - 0.5, u - 0.5], 1))
    want = Q / np.linalg.norm(Q, axis=1, keepdims=True)
    ang = np.degrees(np.arccos(np.clip((ray * want).sum(1), -1.0, 1.0)))
    assert ang.max() < 1e-3, f"cam2world vs eq. 1: max {ang.max():.2e} deg"


@pytest.mark.parametrize("f", [5.0, 10.0, 24.0])
def test_opencv_omnidir_reads_the_para_catadioptric_file(cli, tmp_path, f):
    """The paraboloid seen by a telecentric lens (docs/design.md §10) is
    central: `calib` writes it as the unified model with ξ = 1, and OpenCV
    projects it as the closed form does: a direction of elevation α from
    the focus images at r = f k h (tan α + sec α) / pitch."""
    import tomllib

    from conftest import REPO

    path = REPO / "assets" / "scenes" / "parabolic.toml"
    s = tomllib.loads(path.read_text())
    h, zf, rim = s["mirror"]["param_mm"], s["mirror"]["focus_height_mm"], s["mirror"]["rim_radius_mm"]
    k, pitch = s["camera"]["telecentric_magnification_per_mm"], 0.0075
    out = tmp_path / "para.yaml"
    cli.ok("calib", "--scene", path, "--focal", f, "--format", "opencv", "-o", out)
    fs = cv2.FileStorage(str(out), cv2.FILE_STORAGE_READ)
    K, D, xi = fs.getNode("camera_matrix").mat(), fs.getNode("distortion_coefficients").mat(), fs.getNode("xi").real()
    rng = np.random.default_rng(3)
    n = 20000
    R, psi, z = rng.uniform(5.0, 6000.0, n), rng.uniform(-np.pi, np.pi, n), rng.uniform(0.0, 900.0, n)
    alpha = np.arctan2(z - zf, R)
    rho = h * (np.tan(alpha) + 1 / np.cos(alpha))
    keep = rho <= rim
    r = f * k * rho / pitch
    u, v = 320 - r * np.sin(psi), 240 - r * np.cos(psi)
    P = np.stack([R * np.cos(psi), R * np.sin(psi), z - zf], 1)[keep]
    cam = np.stack([-P[:, 1], -P[:, 0], -P[:, 2]], 1).reshape(-1, 1, 3)
    img, _ = cv2.omnidir.projectPoints(cam, np.zeros(3), np.zeros(3), K, xi, D)
    img = img.reshape(-1, 2)
    err = np.hypot(img[:, 0] - (u[keep] - 0.5), img[:, 1] - (v[keep] - 0.5))
    assert keep.sum() > 1000 and err.max() < 1e-6, f"cv2.omnidir vs the para closed form: max {err.max():.2e} px"
    with pytest.raises(AssertionError, match="OCamCalib"):
        cli.ok("calib", "--scene", path, "--focal", f, "--format", "ocamcalib", "-o", tmp_path / "o.txt")
