"""omni-keeper against a second tracer written from docs/design.md alone
(`spec_tracer.py`: inverse eq. 1 instead of the mirror reflection, f64,
its own colours and light):

- the renderer's object ids (`render --gt-mask`) are the second tracer's
  pixel-centre classes, on random poses including the robot beside the
  goal, the ball across the goal line and zoomed-in frames;
- its colours, at one sample per pixel with the default scene's albedos and
  light, are the second tracer's (Lambert, lines, every cast shadow);
- the segmenter, on frames the second tracer made, finds the ball and the
  goal where that tracer's own masks put them (and, with lowered colour
  floors, on frames darker than the defaults take);
- the goal-mouth fit, on those frames, finds the mouth's true direction and
  distance.
"""

from __future__ import annotations

import numpy as np
import pytest

import omni_keeper as ok
import spec_tracer as T

W, H = 320, 240

# omnikeeper's object ids (README) as the second tracer's classes; field
# lines are floor to it.
OURS = np.full(256, -99)
for ours, ref in {0: T.SKY, 1: T.HOLDER, 2: T.FLOOR, 3: T.FLOOR, 4: T.GOAL_INSIDE, 5: T.BALL, 6: T.ROBOT,
                  7: T.GOAL_OUTSIDE}.items():
    OURS[ours] = ref


def poses(seed: int, n: int, f_range: tuple[float, float]):
    """Random robot poses (x, y mm, heading deg), balls (x, y mm) clear of
    the body and focal lengths (mm): anywhere in front of and beside the
    goal, the ball anywhere on the field side of the line."""
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        robot = (rng.uniform(-2100, 2100), rng.uniform(250, 2300), rng.uniform(-180, 180))
        ball = (rng.uniform(-2100, 2100), rng.uniform(0, 2500))
        if np.hypot(ball[0] - robot[0], ball[1] - robot[1]) > 310:
            out.append((robot, ball, float(rng.uniform(*f_range))))
    return out


def render(cli, out, robot, ball, f, *more):
    """`omnikeeper render` of one pose at the tests' size into `out`."""
    cli.ok("render", f"--robot={robot[0]},{robot[1]},{robot[2]}", f"--ball={ball[0]},{ball[1]}",
           "--focal", f, "--size", f"{W}x{H}", "-o", out, *more)


@pytest.mark.parametrize("seed", [1, 2])
def test_renderer_ids_are_the_second_tracers_classes(cli, gpu, tmp_path, seed):
    seen = {T.BALL: 0, T.GOAL_INSIDE: 0, T.GOAL_OUTSIDE: 0, T.ROBOT: 0}
    for k, (robot, ball, f) in enumerate(poses(seed, 12, (5.0, 25.0))):
        ids = tmp_path / f"{k}-ids.png"
        render(cli, tmp_path / f"{k}.png", robot, ball, f, "--gt-mask", ids)
        ours = OURS[ok.load_image(ids)[:, :, 0]]
        ref = T.centre_classes(W, H, f, (robot[0], robot[1], np.radians(robot[2])), ball)
        for c in seen:
            seen[c] += int((ref == c).sum())
        wrong = ours != ref
        # f32 on the GPU against f64 here: a pixel centre within rounding of
        # an outline may fall either way, nothing else.
        where = f"frame {k}: robot {robot}, ball {ball}, f {f:.2f} mm"
        assert wrong.sum() <= 3, f"{where}: {wrong.sum()} pixels differ"
        assert (T.outlines(ref) | ~wrong).all(), f"{where}: a pixel off every outline differs"
    assert min(seen.values()) > 200, f"every object in view somewhere: {seen}"


PALETTES = {
    "plain": dict(colours=T.PLAIN, ambient=0.35, light=(0.3, -0.4, 1.0)),
    # Another ball red, a lighter blue, a brighter light from elsewhere.
    "bright": dict(colours={**T.PLAIN, T.BALL: (255, 60, 60), T.GOAL_INSIDE: (80, 110, 255),
                            T.FLOOR: (90, 200, 90), T.SKY: (230, 230, 230)}, ambient=0.6, light=(-0.5, 0.2, 1.0)),
}


# Darker than the default colour rules take (README, Segmenter): an orange
# ball and a dark blue goal under a weak ambient light, read with the lower
# level and margin floors README suggests for such images.
DARK = dict(colours={**T.PLAIN, T.SKY: (90, 90, 100), T.FLOOR: (60, 110, 40), T.BALL: (240, 120, 20),
                     T.GOAL_INSIDE: (20, 40, 140), T.GOAL_OUTSIDE: (170, 170, 170), T.ROBOT: (30, 30, 30)},
            ambient=0.15, light=(0.3, -0.4, 1.0))
DARK_RULES = """
[perception.ball]
channel = "red"
min_level = 15
min_margin = 8
min_ratio = 0.40

[perception.goal]
channel = "blue"
min_level = 12
min_margin = 8
min_ratio = 0.40
"""


@pytest.mark.parametrize("palette", sorted(PALETTES) + ["dark"])
def test_segmenter_finds_what_the_second_tracer_drew(palette, tmp_path):
    # Bounds (px, fraction of the area): the dark frames' outlines blend into
    # near-black, which the outline refinement unmixes less well.
    scene, look, (c_tol, area_tol) = None, PALETTES.get(palette), (0.25, 0.04)
    if palette == "dark":
        scene, look, (c_tol, area_tol) = tmp_path / "dark.toml", DARK, (0.5, 0.15)
        scene.write_text(DARK_RULES)
    checked = {"ball": 0, "goal": 0}
    for robot, ball, f in poses(3, 10, (6.0, 20.0)):
        img, mask = T.frame(W, H, f, (robot[0], robot[1], np.radians(robot[2])), ball, sub=3, **look)
        got = ok.perceive(img, scene=scene)
        for key, cls in (("ball", T.BALL), ("goal", T.GOAL_INSIDE)):
            jj, ii = np.nonzero(mask == cls)
            if len(ii) < 20:
                continue  # a sliver: no centroid worth comparing
            blob = got[key]
            where = f"{palette} {key}: robot {robot}, ball {ball}, f {f:.2f} mm"
            assert blob["visible"], f"{where}: not found ({len(ii)} px in the mask)"
            err = np.hypot(blob["u_px"] - (ii.mean() + 0.5), blob["v_px"] - (jj.mean() + 0.5))
            assert err < c_tol, f"{where}: centroid {err:.3f} px from the mask's"
            assert abs(blob["area_px"] / len(ii) - 1) < area_tol, f"{where}: area {blob['area_px']} vs {len(ii)} px"
            checked[key] += 1
    assert min(checked.values()) >= 5, checked


def test_goal_fit_on_the_second_tracers_frames():
    """`perceive --focal`'s goal-mouth fit, on frames it has never seen the
    like of, against the true direction and ground distance of the mouth's
    centre (the world origin) from the robot."""
    angle, dist = [], []
    for robot, ball, f in poses(7, 12, (6.0, 20.0)):
        img, _ = T.frame(W, H, f, (robot[0], robot[1], np.radians(robot[2])), ball, sub=2)
        fit = ok.perceive(img, focal_mm=f).get("goal_fit")
        assert fit is not None, f"robot {robot}, f {f:.2f} mm: no goal fit"
        true = np.degrees(np.arctan2(-robot[1], -robot[0])) - robot[2]
        angle.append(abs((fit["centre_theta_deg"] - true + 180) % 360 - 180))
        dist.append(abs(fit["centre_distance_mm"] / np.hypot(robot[0], robot[1]) - 1))
    # README (Goal fit): on our own frames at 320×240 the median error is
    # 0.24° and none is over 2°.
    assert np.median(angle) < 0.5 and max(angle) < 2.0, f"direction errors (deg): {np.round(angle, 2)}"
    assert max(dist) < 0.04, f"distance errors: {np.round(dist, 3)}"


def test_renderer_colours_are_the_second_tracers(cli, gpu, tmp_path):
    """The shading: at one sample per pixel both tracers shade the pixel
    centre, so off outlines and line edges their 8-bit colours must agree
    to rounding: Lambert with the default light, every cast shadow (ball,
    robot, the goal's faces, here by four rectangle tests, in the shader by
    one box), the lines and the off-field floor."""
    judged = shadowed = 0
    for k, (robot, ball, f) in enumerate(poses(11, 8, (5.0, 20.0))):
        out = tmp_path / f"{k}.png"
        render(cli, out, robot, ball, f, "--spp", "1")
        ours = ok.load_image(out).astype(int)
        ref, cls, judge, shadow = T.scene_frame(W, H, f, (robot[0], robot[1], np.radians(robot[2])), ball)
        diff = np.abs(ours - ref.astype(int)).max(-1)
        where = f"frame {k}: robot {robot}, ball {ball}, f {f:.2f} mm"
        assert diff[judge].max() <= 1, f"{where}: {(diff[judge] > 1).sum()} pixels off by up to {diff[judge].max()}"
        judged += judge.sum()
        shadowed += (judge & shadow).sum()
    assert judged > 400_000 and shadowed > 1000, f"{judged} pixels judged, {shadowed} of them in shadow"
