"""A second omni tracer, written from SPEC alone in numpy, for tests that want
frames and masks not made by omni-keeper's renderer.

It shares no code and no method with `shaders/omni.wgsl`: a pixel's scene
direction comes from the inverse of eq. 1 (the mirror's focal property: the
ray leaves the focus F_m at the elevation whose image radius is the pixel's),
not from a reflection off the hyperboloid; every object is intersected in
f64; colours and light are its own (flat albedo, ambient plus one
directional light, no shadows, no field lines). Defaults are SPEC's scene:
mirror a² = 233.3, b² = 1135.7 mm², h = 250 mm, rim 9 mm; pitch 7.5 µm on a
640×480 sensor; goal 1500 × 600 × 450 mm; ball radius 100 mm; robot
radius 200 mm, height 150 mm.
"""

from __future__ import annotations

import numpy as np

# Object classes of the tracer's masks.
HOLDER, SKY, FLOOR, BALL, GOAL_INSIDE, GOAL_OUTSIDE, ROBOT = -1, 0, 1, 2, 3, 4, 5

A2, B2, MIRROR_H, RIM = 233.3, 1135.7, 250.0, 9.0
SENSOR_MM = (640 * 0.0075, 480 * 0.0075)
FIELD_HALF_W, FIELD_LEN = 2287.5, 4110.0
GOAL = (750.0, 450.0, 600.0)  # half width, depth, height (mm)
BALL_R, ROBOT_R, ROBOT_H = 100.0, 200.0, 150.0


def directions(width: int, height: int, f: float, heading: float, sub: int = 1):
    """World directions of the `sub`×`sub` samples of every pixel from F_m,
    shape (H, W, sub, sub, 3), and whether each sees the mirror (inside the
    rim's image)."""
    c, b = np.sqrt(A2 + B2), np.sqrt(B2)
    pitch = SENSOR_MM[0] / width
    s = (np.arange(sub) + 0.5) / sub
    u = np.arange(width)[None, :, None, None] + s[None, None, None, :]
    v = np.arange(height)[:, None, None, None] + s[None, None, :, None]
    xs = (u - width / 2) * pitch + 0 * v  # sensor mm, image right
    ys = (height / 2 - v) * pitch + 0 * u  # image up
    r = np.hypot(xs, ys)
    psi = np.arctan2(-xs, ys)  # SPEC §3: u = W/2 − r sin ψ, v = H/2 − r cos ψ
    with np.errstate(divide="ignore"):
        tan_g = f / r
    # Eq. 1 is an involution: the same formula takes tan γ back to tan α.
    tan_a = ((B2 + c * c) * tan_g - 2 * b * c * np.sqrt(1 + tan_g**2)) / (B2 - c * c)
    z_rim = b * np.sqrt(1 + RIM**2 / A2)
    seen = tan_g > (z_rim + c) / RIM
    cos_a = 1 / np.sqrt(1 + tan_a**2)
    az = psi + heading
    return np.stack([cos_a * np.cos(az), cos_a * np.sin(az), tan_a * cos_a], -1), seen


def trace(d: np.ndarray, robot, ball):
    """Nearest hit of every direction from the focus of a robot at `robot`
    (x, y mm, heading rad) with the ball centre at `ball` (x, y mm): the
    class, the unit normal and the hit point."""
    c = np.sqrt(A2 + B2)
    o = np.array([robot[0], robot[1], MIRROR_H + c])
    far = 1e18
    t = np.full(d.shape[:-1], far)
    cls = np.full(d.shape[:-1], SKY)
    nrm = np.zeros(d.shape)

    def take(tt, k, n):
        nonlocal t, cls, nrm
        better = (tt > 1e-9) & (tt < t)
        t = np.where(better, tt, t)
        cls = np.where(better, k, cls)
        nrm = np.where(better[..., None], n, nrm)

    with np.errstate(divide="ignore", invalid="ignore"):
        dz = d[..., 2]
        take(np.where(dz < 0, -o[2] / dz, far), FLOOR, np.array([0.0, 0.0, 1.0]))
        cc = np.array([ball[0], ball[1], BALL_R]) - o
        bq = d @ cc
        disc = bq * bq - (cc @ cc - BALL_R**2)
        tb = np.where(disc >= 0, bq - np.sqrt(np.maximum(disc, 0)), far)
        take(tb, BALL, (o + tb[..., None] * d - (cc + o)) / BALL_R)
        gw, gd, gh = GOAL
        # (axis, value, the two other axes and their ranges, inner normal)
        faces = [
            (1, -gd, (0, 2), ((-gw, gw), (0, gh)), np.array([0.0, 1.0, 0.0])),
            (0, -gw, (1, 2), ((-gd, 0), (0, gh)), np.array([1.0, 0.0, 0.0])),
            (0, gw, (1, 2), ((-gd, 0), (0, gh)), np.array([-1.0, 0.0, 0.0])),
            (2, gh, (0, 1), ((-gw, gw), (-gd, 0)), np.array([0.0, 0.0, -1.0])),
        ]
        for ax, val, (a1, a2), ((l1, h1), (l2, h2)), inner in faces:
            tt = (val - o[ax]) / d[..., ax]
            p = o + tt[..., None] * d
            on = (p[..., a1] >= l1) & (p[..., a1] <= h1) & (p[..., a2] >= l2) & (p[..., a2] <= h2)
            tt = np.where(on, tt, far)
            inside = (d @ inner) < 0  # met from the goal's inner side
            better = (tt > 1e-9) & (tt < t)
            t = np.where(better, tt, t)
            cls = np.where(better, np.where(inside, GOAL_INSIDE, GOAL_OUTSIDE), cls)
            nrm = np.where(better[..., None], np.where(inside[..., None], inner, -inner), nrm)
        # The body seen from the focus on its axis: only its top disc.
        tt = (ROBOT_H - o[2]) / dz
        p = o + tt[..., None] * d
        on = (np.hypot(p[..., 0] - robot[0], p[..., 1] - robot[1]) <= ROBOT_R) & (dz < 0)
        take(np.where(on, tt, far), ROBOT, np.array([0.0, 0.0, 1.0]))
    p = o + np.where(t < far, t, 0)[..., None] * d
    return cls, nrm, p


PLAIN = {SKY: (150, 150, 160), FLOOR: (40, 130, 50), BALL: (210, 40, 30), GOAL_INSIDE: (30, 60, 190),
         GOAL_OUTSIDE: (200, 200, 200), ROBOT: (40, 40, 40)}


def frame(width, height, f, robot, ball, colours=PLAIN, light=(0.3, -0.4, 1.0), ambient=0.35, sub=2):
    """An 8-bit RGB frame (H, W, 3) and the class mask of its pixel-centre
    rays (H, W). `robot` is (x mm, y mm, heading rad)."""
    d, seen = directions(width, height, f, robot[2], sub)
    cls, nrm, p = trace(d, robot, ball)
    l = np.asarray(light, float) / np.linalg.norm(light)
    albedo = np.zeros(cls.shape + (3,))
    for k, col in colours.items():
        albedo[cls == k] = col
    floor = cls == FLOOR
    in_goal = (p[..., 1] < 0) & (np.abs(p[..., 0]) <= GOAL[0]) & (p[..., 1] >= -GOAL[1])
    off_field = (np.abs(p[..., 0]) > FIELD_HALF_W) | (p[..., 1] > FIELD_LEN) | ((p[..., 1] < 0) & ~in_goal)
    albedo[floor & off_field] = (110, 110, 110)
    rgb = albedo * (ambient + (1 - ambient) * np.clip(nrm @ l, 0, 1))[..., None]
    rgb[~seen] = 0
    img = np.clip(rgb.mean(axis=(2, 3)), 0, 255).round().astype(np.uint8)
    dc, seen_c = directions(width, height, f, robot[2], 1)
    mask = np.where(seen_c, trace(dc, robot, ball)[0], HOLDER)[:, :, 0, 0]
    return img, mask
