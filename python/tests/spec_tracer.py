"""A second omni tracer, written from docs/design.md alone in numpy, for tests that want
frames and masks not made by omni-keeper's renderer.

It shares no code and no method with `shaders/omni.wgsl`: a pixel's scene
direction comes from the inverse of eq. 1 (the mirror's focal property: the
ray leaves the focus F_m at the elevation whose image radius is the pixel's),
not from a reflection off the hyperboloid; every object is intersected in
f64. `frame` shades with colours and a light of its own (flat albedo,
ambient plus one directional light, no shadows, no field lines);
`scene_frame` with omni-keeper's default scene's colours, light, lines and
its own shadow rays, to compare colours. Geometry is the scene of docs/design.md §4:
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


# The goal's four faces (docs/design.md §4: back wall, two side walls, roof), each a
# rectangle: (axis, its value there, the two other axes and their ranges),
# with the unit normal into the goal's inside.
_GW, _GD, _GH = GOAL
GOAL_FACES = [
    ((1, -_GD, (0, 2), ((-_GW, _GW), (0, _GH))), np.array([0.0, 1.0, 0.0])),
    ((0, -_GW, (1, 2), ((-_GD, 0), (0, _GH))), np.array([1.0, 0.0, 0.0])),
    ((0, _GW, (1, 2), ((-_GD, 0), (0, _GH))), np.array([-1.0, 0.0, 0.0])),
    ((2, _GH, (0, 1), ((-_GW, _GW), (-_GD, 0))), np.array([0.0, 0.0, -1.0])),
]


def face_t(o: np.ndarray, d: np.ndarray, face) -> np.ndarray:
    """Where the rays `o + t d` meet the rectangle `face` (t > 0), inf where
    they miss it."""
    ax, val, (a1, a2), ((l1, h1), (l2, h2)) = face
    t = (val - o[..., ax]) / d[..., ax]
    p = o + t[..., None] * d
    on = (t > 0) & (p[..., a1] >= l1) & (p[..., a1] <= h1) & (p[..., a2] >= l2) & (p[..., a2] <= h2)
    return np.where(on, t, np.inf)


def tan_gamma(tan: np.ndarray, a2: float = A2, b2: float = B2) -> np.ndarray:
    """Eq. 1: `tan γ` of a scene direction of elevation `tan α` seen from
    F_m. It is an involution: the same formula takes `tan γ` back to
    `tan α`."""
    c, b = np.sqrt(a2 + b2), np.sqrt(b2)
    return ((b2 + c * c) * tan - 2 * b * c * np.sqrt(1 + tan**2)) / (b2 - c * c)


def tan_gamma_rim(a2: float = A2, b2: float = B2, rim: float = RIM) -> float:
    """`tan γ` of the camera ray through the mirror rim (the mirror point at
    radius `rim` seen from the pinhole F_c); a pixel sees the mirror when its
    `tan γ` is larger."""
    c, b = np.sqrt(a2 + b2), np.sqrt(b2)
    return (b * np.sqrt(1 + rim**2 / a2) + c) / rim


def directions(width: int, height: int, f: float, heading: float, sub: int = 1):
    """World directions of the `sub`×`sub` samples of every pixel from F_m,
    shape (H, W, sub, sub, 3), and whether each sees the mirror (inside the
    rim's image)."""
    pitch = SENSOR_MM[0] / width
    s = (np.arange(sub) + 0.5) / sub
    u = np.arange(width)[None, :, None, None] + s[None, None, None, :]
    v = np.arange(height)[:, None, None, None] + s[None, None, :, None]
    xs = (u - width / 2) * pitch + 0 * v  # sensor mm, image right
    ys = (height / 2 - v) * pitch + 0 * u  # image up
    r = np.hypot(xs, ys)
    psi = np.arctan2(-xs, ys)  # docs/design.md §3: u = W/2 − r sin ψ, v = H/2 − r cos ψ
    with np.errstate(divide="ignore"):
        tan_g = f / r
    tan_a = tan_gamma(tan_g)
    seen = tan_g > tan_gamma_rim()
    cos_a = 1 / np.sqrt(1 + tan_a**2)
    az = psi + heading
    return np.stack([cos_a * np.cos(az), cos_a * np.sin(az), tan_a * cos_a], -1), seen


def trace(d: np.ndarray, robot, ball, o: np.ndarray | None = None):
    """Nearest hit of every direction from the focus of a robot at `robot`
    (x, y mm, heading rad) with the ball centre at `ball` (x, y mm), or from
    the world points `o` (one per direction): the class, the unit normal and
    the hit point."""
    c = np.sqrt(A2 + B2)
    if o is None:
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
        take(np.where(dz < 0, -o[..., 2] / dz, far), FLOOR, np.array([0.0, 0.0, 1.0]))
        cc = np.array([ball[0], ball[1], BALL_R]) - o
        bq = (d * cc).sum(-1)
        disc = bq * bq - ((cc * cc).sum(-1) - BALL_R**2)
        tb = np.where(disc >= 0, bq - np.sqrt(np.maximum(disc, 0)), far)
        take(tb, BALL, (o + tb[..., None] * d - (cc + o)) / BALL_R)
        for face, inner in GOAL_FACES:
            inside = (d @ inner) < 0  # met from the goal's inner side
            take(face_t(o, d, face), np.where(inside, GOAL_INSIDE, GOAL_OUTSIDE),
                 np.where(inside[..., None], inner, -inner))
        # The body seen from the focus on its axis: only its top disc.
        tt = (ROBOT_H - o[..., 2]) / dz
        p = o + tt[..., None] * d
        on = (np.hypot(p[..., 0] - robot[0], p[..., 1] - robot[1]) <= ROBOT_R) & (dz < 0)
        take(np.where(on, tt, far), ROBOT, np.array([0.0, 0.0, 1.0]))
    p = o + np.where(t < far, t, 0)[..., None] * d
    return cls, nrm, p


PLAIN = {SKY: (150, 150, 160), FLOOR: (40, 130, 50), BALL: (210, 40, 30), GOAL_INSIDE: (30, 60, 190),
         GOAL_OUTSIDE: (200, 200, 200), ROBOT: (40, 40, 40)}


def on_carpet(p: np.ndarray) -> np.ndarray:
    """Whether floor points `p` are carpet: the field, and the goal's
    footprint, under which the carpet runs on (docs/design.md §4 paints only the
    goal's walls and roof)."""
    ax, y = np.abs(p[..., 0]), p[..., 1]
    field = (ax <= FIELD_HALF_W) & (y >= 0) & (y <= FIELD_LEN)
    return field | ((ax <= GOAL[0]) & (y < 0) & (y >= -GOAL[1]))


def centre_classes(width, height, f, robot, ball) -> np.ndarray:
    """The class of every pixel-centre ray (H, W), HOLDER outside the rim.
    `robot` is (x mm, y mm, heading rad)."""
    d, seen = directions(width, height, f, robot[2], 1)
    return np.where(seen, trace(d, robot, ball)[0], HOLDER)[:, :, 0, 0]


def outlines(mask: np.ndarray) -> np.ndarray:
    """Pixels of a class mask with a 4-neighbour of another class."""
    b = np.zeros(mask.shape, bool)
    b[1:] |= mask[1:] != mask[:-1]
    b[:-1] |= mask[1:] != mask[:-1]
    b[:, 1:] |= mask[:, 1:] != mask[:, :-1]
    b[:, :-1] |= mask[:, 1:] != mask[:, :-1]
    return b


def frame(width, height, f, robot, ball, colours=PLAIN, light=(0.3, -0.4, 1.0), ambient=0.35, sub=2):
    """An 8-bit RGB frame (H, W, 3) and the class mask of its pixel-centre
    rays (H, W). `robot` is (x mm, y mm, heading rad)."""
    d, seen = directions(width, height, f, robot[2], sub)
    cls, nrm, p = trace(d, robot, ball)
    l = np.asarray(light, float) / np.linalg.norm(light)
    albedo = np.zeros(cls.shape + (3,))
    for k, col in colours.items():
        albedo[cls == k] = col
    albedo[(cls == FLOOR) & ~on_carpet(p)] = (110, 110, 110)
    rgb = albedo * (ambient + (1 - ambient) * np.clip(nrm @ l, 0, 1))[..., None]
    rgb[~seen] = 0
    img = np.clip(rgb.mean(axis=(2, 3)), 0, 255).round().astype(np.uint8)
    return img, centre_classes(width, height, f, robot, ball)


# omni-keeper's default scene as it looks (its `Scene::default()` values,
# which docs/design.md leaves to the scene file): albedo in 8-bit levels, ambient
# 0.45 plus 0.55 of one directional light towards (0.3, 0.5, 1.0), shadows
# of the ball, the robot and the goal's faces, 50 mm lines inside the
# field's boundary and the goal area's (2500 × 500 mm).
SCENE_COLOURS = {SKY: (150, 150, 150), BALL: (210, 30, 25), GOAL_INSIDE: (30, 60, 200), GOAL_OUTSIDE: (220, 220, 220),
                 ROBOT: (45, 45, 50)}
CARPET, LINE, OFF_FIELD = (40, 140, 50), (235, 235, 235), (120, 120, 120)
SCENE_LIGHT, SCENE_AMBIENT, SCENE_DIFFUSE = (0.3, 0.5, 1.0), 0.45, 0.55
LINE_W, GOAL_AREA = 50.0, (1250.0, 500.0)


def in_shadow(q: np.ndarray, cls: np.ndarray, robot, ball, light: np.ndarray) -> np.ndarray:
    """Whether the ray from `q` towards the light meets the ball, the solid
    robot body (not for the body's own top) or one of the goal's four faces
    (each intersected as a rectangle)."""
    qc = q - np.array([ball[0], ball[1], BALL_R])
    b, c = qc @ light, (qc * qc).sum(-1) - BALL_R**2
    disc = b * b - c
    ball_sh = (disc >= 0) & (np.sqrt(np.maximum(disc, 0)) - b > 0)
    qo = q[..., :2] - np.array(robot[:2])
    a = light[0] ** 2 + light[1] ** 2
    cb, cc = qo @ light[:2], (qo * qo).sum(-1) - ROBOT_R**2
    cd = cb * cb - a * cc
    s0, s1 = (-cb - np.sqrt(np.maximum(cd, 0))) / a, (-cb + np.sqrt(np.maximum(cd, 0))) / a
    z0, z1 = -q[..., 2] / light[2], (ROBOT_H - q[..., 2]) / light[2]
    robot_sh = (cd >= 0) & (np.maximum(np.maximum(s0, z0), 0) <= np.minimum(s1, z1)) & (cls != ROBOT)
    goal_sh = np.zeros(q.shape[:-1], bool)
    with np.errstate(divide="ignore", invalid="ignore"):
        for face, _ in GOAL_FACES:
            goal_sh |= face_t(q, np.broadcast_to(light, q.shape), face) < np.inf
    return ball_sh | robot_sh | goal_sh


def floor_albedo(p: np.ndarray):
    """Floor colour at the hit points `p` and whether each lies within 3 mm
    of a line's edge (where the two tracers' rounding may disagree)."""
    ax, y = np.abs(p[..., 0]), p[..., 1]
    # Signed distances (mm, ≤ 0 inside) to the field's and the goal area's outlines.
    e_field = np.maximum(ax - FIELD_HALF_W, np.maximum(-y, y - FIELD_LEN))
    e_area = np.maximum(ax - GOAL_AREA[0], y - GOAL_AREA[1])
    line = (e_field <= 0) & ((e_field >= -LINE_W) | ((e_area <= 0) & (e_area >= -LINE_W)))
    albedo = np.where(on_carpet(p)[..., None], CARPET, OFF_FIELD).astype(float)
    albedo = np.where(line[..., None], LINE, albedo)
    edges = [np.abs(e_field), np.abs(e_field + LINE_W), np.where(e_area <= 5, np.abs(e_area), 1e9),
             np.where(e_area <= 5, np.abs(e_area + LINE_W), 1e9)]
    return albedo, np.minimum.reduce(edges) < 3.0


def scene_frame(width, height, f, robot, ball):
    """omni-keeper's default scene at one sample per pixel (its centre): the
    8-bit frame (H, W, 3), the classes (H, W), the pixels fit to judge (off
    every object outline and line edge) and those in a cast shadow. `robot`
    is (x mm, y mm, heading rad)."""
    d, seen = directions(width, height, f, robot[2], 1)
    cls, nrm, p = (a[:, :, 0, 0] for a in trace(d, robot, ball))
    seen = seen[:, :, 0, 0]
    light = np.asarray(SCENE_LIGHT, float) / np.linalg.norm(SCENE_LIGHT)
    albedo = np.zeros(cls.shape + (3,))
    for k, col in SCENE_COLOURS.items():
        albedo[cls == k] = col
    fa, line_edge = floor_albedo(p)
    floor = cls == FLOOR
    albedo[floor] = fa[floor]
    # The shadow ray leaves half a millimetre off the surface, as a renderer must.
    shadow = in_shadow(p + 0.5 * nrm, cls, robot, ball, light) & (cls != SKY)
    lam = np.where(shadow, 0.0, np.clip(nrm @ light, 0, 1))
    rgb = albedo * (SCENE_AMBIENT + SCENE_DIFFUSE * lam)[..., None]
    rgb[cls == SKY] = SCENE_COLOURS[SKY]
    rgb[~seen] = 0
    cls = np.where(seen, cls, HOLDER)
    judge = ~outlines(cls) & ~(floor & line_edge)
    return np.clip(np.round(rgb), 0, 255).astype(np.uint8), cls, judge, shadow & seen


# Any mirror of revolution (docs/design.md §10), traced by its own method:
# the mirror's profile z(ρ) from its scene keys, the camera ray marched to
# its first crossing of the profile and bisected there, the normal from
# dz/dρ. Nothing of it is the renderer's quadric.


def profile(m: dict):
    """`z(ρ)` (mm above the floor) and `dz/dρ` of the `[mirror]` section `m`."""
    shape = m.get("shape", "hyperbolic")
    if shape == "profile":
        return _monotone_cubic(np.array(m["profile_mm"], dtype=np.float64))
    if shape == "spherical":
        r, zc = m["radius_mm"], m["centre_height_mm"]
        return (lambda q: zc - np.sqrt(r * r - q * q)), (lambda q: q / np.sqrt(r * r - q * q))
    if shape == "conic":
        t = np.tan(np.radians(m["half_angle_deg"]))
        return (lambda q: m["apex_height_mm"] + q / t), (lambda q: np.full_like(q, 1 / t))
    if shape == "parabolic":
        h, zf = m["param_mm"], m["focus_height_mm"]
        return (lambda q: zf + (q * q - h * h) / (2 * h)), (lambda q: q / h)
    a2, b2, h = m.get("a2_mm2", A2), m.get("b2_mm2", B2), m.get("height_mm", MIRROR_H)
    z = lambda q: h + np.sqrt(b2 * (1 + q * q / a2))  # noqa: E731
    return z, (lambda q: b2 * q / (a2 * (z(q) - h)))


def _monotone_cubic(p: np.ndarray):
    """z(ρ) and dz/dρ through the points `p` ((n, 2): ρ, z): Hermite cubics
    with Fritsch–Butland slopes (the harmonic mean of the neighbouring
    secants where they agree in sign, else 0), slope 0 on the axis and the
    last secant's at the end."""
    x, y = p[:, 0], p[:, 1]
    h, d = np.diff(x), np.diff(y) / np.diff(x)
    m = np.zeros_like(x)
    # The three-point end slope, kept monotone.
    end = ((2 * h[-1] + h[-2]) * d[-1] - h[-1] * d[-2]) / (h[-1] + h[-2])
    m[-1] = 0.0 if end * d[-1] <= 0 else (3 * d[-1] if d[-2] * d[-1] <= 0 and abs(end) > 3 * abs(d[-1]) else end)
    for k in range(1, len(x) - 1):
        if d[k - 1] * d[k] > 0:
            m[k] = 3 * (h[k - 1] + h[k]) / ((2 * h[k] + h[k - 1]) / d[k - 1] + (h[k] + 2 * h[k - 1]) / d[k])

    def seg(q):
        i = np.clip(np.searchsorted(x, q, side="right") - 1, 0, len(x) - 2)
        t = (q - x[i]) / h[i]
        return i, t

    def z(q):
        i, t = seg(q)
        return ((2 * t**3 - 3 * t**2 + 1) * y[i] + (t**3 - 2 * t**2 + t) * h[i] * m[i]
                + (-2 * t**3 + 3 * t**2) * y[i + 1] + (t**3 - t**2) * h[i] * m[i + 1])

    def dz(q):
        i, t = seg(q)
        return ((6 * t**2 - 6 * t) * y[i] + (3 * t**2 - 4 * t + 1) * h[i] * m[i]
                + (-6 * t**2 + 6 * t) * y[i + 1] + (3 * t**2 - 2 * t) * h[i] * m[i + 1]) / h[i]

    return z, dz


def _turn(tilt_deg) -> np.ndarray:
    """The mirror's rotation: about x by tilt[0], then about y by tilt[1]."""
    ax, ay = np.radians(tilt_deg[0]), np.radians(tilt_deg[1])
    about_x = np.array([[1, 0, 0], [0, np.cos(ax), -np.sin(ax)], [0, np.sin(ax), np.cos(ax)]])
    about_y = np.array([[np.cos(ay), 0, np.sin(ay)], [0, 1, 0], [-np.sin(ay), 0, np.cos(ay)]])
    return about_y @ about_x


def mirror_classes(scene: dict, width: int, height: int, f: float, robot, ball) -> np.ndarray:
    """The class of every pixel-centre ray (H, W) through the scene's mirror
    and lens (a scene file's tables), HOLDER where the camera sees no mirror."""
    m, cam = scene["mirror"], scene.get("camera", {})
    z_of, dz_of = profile(m)
    rim = m["rim_radius_mm"]
    c = np.sqrt(m.get("a2_mm2", A2) + m.get("b2_mm2", B2))
    zc = m.get("camera_height_mm", m.get("height_mm", MIRROR_H) - c)
    pitch = cam.get("pixel_pitch_mm", 0.0075) * cam.get("width_px", 640) / width
    u = np.arange(width)[None, :] + 0.5 + 0 * np.arange(height)[:, None]
    v = np.arange(height)[:, None] + 0.5 + 0 * u
    xs, ys = (u - width / 2) * pitch, (height / 2 - v) * pitch
    if cam.get("lens", "perspective") == "telecentric":
        k = f * cam["telecentric_magnification_per_mm"]
        o = np.stack([ys / k, -xs / k, np.full_like(xs, zc)], -1)
        d = np.broadcast_to(np.array([0.0, 0.0, 1.0]), o.shape).copy()
    else:
        o = np.broadcast_to(np.array([0.0, 0.0, zc]), xs.shape + (3,)).copy()
        d = np.stack([ys, -xs, np.full_like(xs, f)], -1)
    d = d / np.linalg.norm(d, axis=-1, keepdims=True)
    # Into the mirror's own frame: undo its offset and its tilt about the vertex.
    turn = _turn(m.get("tilt_deg", [0.0, 0.0]))
    vertex = np.array([*m.get("offset_mm", [0.0, 0.0]), z_of(np.zeros(1))[0]])
    ol = (o - vertex) @ turn + np.array([0.0, 0.0, vertex[2]])
    dl = d @ turn
    # March to the first point over the profile within the rim, then bisect.
    def gap(t):
        p = ol + t[..., None] * dl
        q = np.hypot(p[..., 0], p[..., 1])
        return p[..., 2] - z_of(np.minimum(q, rim)), q
    t_far = (z_of(np.array([rim]))[0] + 10.0 - ol[..., 2]) / np.maximum(dl[..., 2], 1e-9)
    lo, hi = np.zeros(xs.shape), np.full(xs.shape, np.nan)
    steps = 600
    for k in range(1, steps + 1):
        t = t_far * k / steps
        g, q = gap(t)
        fresh = np.isnan(hi) & (q <= rim) & (g >= 0)
        hi = np.where(fresh, t, hi)
        lo = np.where(np.isnan(hi) & (q <= rim), t, lo)
    seen = ~np.isnan(hi)
    hi = np.where(seen, hi, 0.0)
    for _ in range(60):
        mid = 0.5 * (lo + hi)
        g, _ = gap(mid)
        lo, hi = np.where(g < 0, mid, lo), np.where(g < 0, hi, mid)
    p = ol + hi[..., None] * dl
    q = np.hypot(p[..., 0], p[..., 1])
    with np.errstate(invalid="ignore", divide="ignore"):
        slope = dz_of(q)
        n = np.stack([-slope * p[..., 0] / q, -slope * p[..., 1] / q, np.ones_like(q)], -1)
    n = np.where(q[..., None] > 0, n, np.array([0.0, 0.0, 1.0]))
    n = n / np.linalg.norm(n, axis=-1, keepdims=True)
    r = dl - 2 * (dl * n).sum(-1, keepdims=True) * n
    # Back to the robot frame, then the world.
    p = (p - np.array([0.0, 0.0, vertex[2]])) @ turn.T + vertex
    r = r @ turn.T
    ch, sh = np.cos(robot[2]), np.sin(robot[2])
    rot = np.array([[ch, -sh, 0], [sh, ch, 0], [0, 0, 1]])
    ow = p @ rot.T + np.array([robot[0], robot[1], 0.0])
    dw = r @ rot.T
    return np.where(seen, trace(dw, robot, ball, ow)[0], HOLDER)
