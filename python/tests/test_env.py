"""OmniKeeper-v0: the Gymnasium checker, rewards and episode ends,
determinism, the vector environment's next-step autoreset, bad input."""

from __future__ import annotations

import itertools

import gymnasium as gym
import numpy as np
import pytest
from gymnasium.utils.env_checker import check_env
from gymnasium.vector import AutoresetMode

import omni_keeper as ok

OBS = ["image", "features", "state"]


def make(**kw):
    return gym.make("OmniKeeper-v0", **kw)


@pytest.mark.parametrize("obs,attention", list(itertools.product(OBS, [False, True])))
def test_check_env(gpu, obs, attention):
    env = make(obs=obs, attention=attention)
    check_env(env.unwrapped, skip_render_check=False)
    space = env.observation_space
    if obs == "image":
        assert space.shape == (120, 160, 3) and space.dtype == np.uint8
    elif obs == "features":
        assert space.shape == (7,) and space.dtype == np.float32
    else:
        assert space.n == ok.Scene().num_states(attention) == (425 if attention else 3689)
    assert env.action_space.n == 9


def run(env, seed, actions):
    """Observations, rewards and outcomes of a fixed action sequence."""
    o, info = env.reset(seed=seed)
    out = [(np.array(o, copy=True), 0.0, info["outcome"])]
    for a in actions:
        o, r, term, trunc, info = env.step(a)
        out.append((np.array(o, copy=True), r, info["outcome"]))
        if term or trunc:
            break
    return out


@pytest.mark.parametrize("obs", OBS)
def test_reset_seed_is_reproducible(gpu, obs):
    env = make(obs=obs, attention=True)
    acts = np.random.default_rng(0).integers(0, 9, 60)
    a = run(env, 5, acts)
    w5 = env.unwrapped.world()
    b = run(env, 5, acts)
    assert env.unwrapped.world() == w5
    assert len(a) == len(b) and all(np.array_equal(x[0], y[0]) and x[1:] == y[1:] for x, y in zip(a, b))
    env.reset(seed=6)
    env.reset(seed=5)
    first = env.unwrapped.world()
    env.reset(seed=6)
    assert env.unwrapped.world() != first


def test_episode_ends_and_rewards():
    # Oracle features: no rendering, so hundreds of trials are quick.
    env = make(obs="features", features_from="oracle", attention=False)
    rng = np.random.default_rng(1)
    seen = set()
    limit = None
    for seed in range(60):
        env.reset(seed=seed)
        for t in itertools.count(1):
            _, r, term, trunc, info = env.step(int(rng.integers(0, 9)))
            w = env.unwrapped.world()
            assert w["steps"] == t
            if not (term or trunc):
                assert (r, info["outcome"]) == (0.0, "running")
                continue
            seen.add(info["outcome"])
            assert term != trunc
            assert r == {"blocked": 1.0, "goal": -1.0, "out": 0.0, "timeout": 0.0}[info["outcome"]]
            assert trunc == (info["outcome"] == "timeout")
            if trunc:
                limit = t
            break
        with pytest.raises(RuntimeError, match="reset"):
            env.step(4)
    # Random play lets goals in and blocks some.
    assert {"goal", "blocked"} <= seen, seen
    # The time limit (10 s at 1/30 s) if any trial reached it.
    assert limit in (None, 300)


def test_standing_still_lets_the_ball_roll_in():
    # With both wheels stopped nothing moves but the ball: the trial ends when
    # it reaches the goal line (a goal), the robot (a block) or the side.
    env = make(obs="state", features_from="oracle")
    env.reset(seed=3)
    start = env.unwrapped.world()
    speed = np.hypot(*start["ball_velocity"])
    assert speed == pytest.approx(600.0)
    for _ in range(400):
        _, _, term, trunc, info = env.step(4)
        if term or trunc:
            break
    w = env.unwrapped.world()
    assert w["robot"] == start["robot"]
    assert term and info["outcome"] in ("goal", "blocked")
    # The ball rolled at 600 mm/s (20 mm a step) in a straight line; the
    # last step stops it where the trial ended, within that step.
    moved = np.hypot(w["ball"][0] - start["ball"][0], w["ball"][1] - start["ball"][1])
    assert 20.0 * (w["steps"] - 1) < moved <= 20.0 * w["steps"] + 1e-6


def test_image_obs_is_the_rendered_frame(gpu):
    env = make(obs="image", attention=True)
    r = ok.Renderer(size=(160, 120), spp=1)
    o, info = env.reset(seed=2)
    for a in [0, 0, 6, 6, 4]:
        w = env.unwrapped.world()
        x, y, h = w["robot"]
        want = r.render((x, y, np.degrees(h)), w["ball"], info["focal_mm"])
        # Heading rad -> deg -> rad may move the last bit; allow a handful of edge pixels.
        assert np.count_nonzero((o != want).any(axis=2)) <= 5
        assert np.array_equal(env.render(), o)
        o, _, term, trunc, info = env.step(a)
        assert not (term or trunc)
    # Attention on: the zoom moved towards the servo's target.
    assert info["focal_mm"] != 10.0


def test_features_follow_the_oracle(gpu):
    # The GPU-moment features and the closed-form oracle see the same ball.
    img = make(obs="features", attention=False)
    orc = make(obs="features", features_from="oracle", attention=False)
    a, _ = img.reset(seed=4)
    b, _ = orc.reset(seed=4)
    for t in range(30):
        assert a[0] == b[0]  # ball seen or not in both
        if a[0]:
            assert abs(a[1] - b[1]) < 0.05  # θ (rad)
            assert abs(a[2] - b[2]) < 2.0  # r (px)
        assert a[6] == b[6] == 10.0  # no zoom without attention
        a, _, term, trunc, _ = img.step(4)
        b, _, term_b, trunc_b, _ = orc.step(4)
        assert (term, trunc) == (term_b, trunc_b)
        if term or trunc:
            break
    assert t >= 10


@pytest.mark.parametrize("obs", OBS)
def test_vector_env_equals_single_envs(gpu, obs):
    n = 4
    venv = gym.make_vec("OmniKeeper-v0", num_envs=n, vectorization_mode="vector_entry_point", obs=obs)
    assert isinstance(venv, gym.vector.VectorEnv)
    assert venv.metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP
    assert venv.observation_space.shape[0] == n
    rng = np.random.default_rng(7)
    acts = rng.integers(0, 9, (40, n))
    o, info = venv.reset(seed=10)
    singles = [run(make(obs=obs), 10 + i, acts[:, i]) for i in range(n)]
    done = np.zeros(n, dtype=bool)
    for t in range(40):
        for i in range(n):
            if not done[i]:
                assert np.array_equal(o[i], singles[i][t][0]), (t, i)
        o, r, term, trunc, info = venv.step(acts[t])
        for i in range(n):
            if not done[i]:
                assert r[i] == singles[i][t + 1][1] and info["outcome"][i] == singles[i][t + 1][2]
        done |= term | trunc
    frames = venv.render()
    assert isinstance(frames, tuple) and len(frames) == n and frames[0].shape == (120, 160, 3)


def test_next_step_autoreset():
    n = 8
    venv = gym.make_vec("OmniKeeper-v0", num_envs=n, vectorization_mode="vector_entry_point", obs="features",
                        features_from="oracle", attention=False)
    venv.reset(seed=0)
    ended = np.zeros(n, dtype=bool)
    resets = 0
    for _ in range(400):
        o, r, term, trunc, info = venv.step(np.full(n, 4))
        for i in range(n):
            steps = venv.unwrapped.world(i)["steps"]
            if ended[i]:
                # The step after the end: a new trial, action ignored, reward 0.
                assert steps == 0 and r[i] == 0.0 and not term[i] and not trunc[i]
                assert info["outcome"][i] == "running"
                resets += 1
            else:
                assert steps >= 1
        ended = term | trunc
    assert resets >= n


def test_bad_input(gpu):
    env = make(obs="state", features_from="oracle")
    env.reset(seed=0)
    with pytest.raises(ValueError, match=r"action 9 outside 0..=8"):
        env.unwrapped.step(9)
    with pytest.raises(ValueError, match=r"action -1 outside"):
        env.unwrapped.step(-1)
    with pytest.raises(TypeError):
        env.unwrapped.step("left")
    with pytest.raises(ValueError, match="obs `pixels`"):
        make(obs="pixels")
    with pytest.raises(ValueError, match="features_from `magic`"):
        make(features_from="magic")
    with pytest.raises(ValueError, match="obs `image` renders frames"):
        make(obs="image", features_from="oracle")
    with pytest.raises(ValueError):
        make(size=(0, 120))
    venv = gym.make_vec("OmniKeeper-v0", num_envs=2, vectorization_mode="vector_entry_point", obs="state",
                        features_from="oracle")
    venv.reset(seed=0)
    with pytest.raises(ValueError, match="expected 2 action"):
        venv.step([1, 2, 3])
    assert ok.action_name(0) == "L fwd, R fwd" and ok.action_name(4) == "L stop, R stop"


def test_eval_starts_are_the_clis(cli):
    # Standing still, the outcome depends only on the start: the vector env
    # reset from eval_starts(n) must concede exactly the goals that
    # `omnikeeper eval --policy stand-still --trials n` reports.
    n = 400
    starts = ok.eval_starts(n)
    assert starts[:10] == ok.eval_starts(10) and len(set(starts)) == n
    venv = gym.make_vec("OmniKeeper-v0", num_envs=n, vectorization_mode="vector_entry_point", obs="state",
                        features_from="oracle", attention=False, render_mode=None)
    venv.reset(seed=starts)
    stop = [i for i in range(ok.N_ACTIONS) if ok.action_name(i) == "L stop, R stop"]
    ended = [None] * n
    while any(e is None for e in ended):
        _, _, term, trunc, info = venv.step(np.full(n, stop[0]))
        for k in np.flatnonzero(term | trunc):
            ended[k] = ended[k] or str(info["outcome"][k])
    out = cli.ok("eval", "--policy", "stand-still", "--obs", "oracle", "--attention", "off", "--trials", n)
    success = float(out.split("success ")[1].split()[0])
    goal = float(out.split("goal conceded ")[1].split(",")[0])
    assert (ended.count("blocked") / n, ended.count("goal") / n) == pytest.approx((success, goal), abs=1e-3), out
    assert ended.count("blocked") > 10  # some starts are blocked by standing still, or equality says little
    with pytest.raises(ValueError, match="-1"):
        ok.eval_starts(-1)
    assert ok.wilson(178, 1000) == pytest.approx((0.156, 0.203), abs=5e-4)  # README's table, from `eval`
    with pytest.raises(ValueError, match="5 successes in 3"):
        ok.wilson(5, 3)


def test_one_env_stepped_from_two_threads_takes_turns():
    """The core environment is shared safely: steps from two threads wait for
    each other instead of failing."""
    import threading

    # The vector env resets by itself, so neither thread meets an ended trial.
    venv = gym.make_vec("OmniKeeper-v0", num_envs=3, vectorization_mode="vector_entry_point", obs="state",
                        features_from="oracle")
    venv.reset(seed=3)
    errors: list[BaseException] = []
    start = threading.Barrier(2)

    def work() -> None:
        try:
            start.wait()
            for _ in range(300):
                venv.step(np.array([0, 4, 8]))
        except BaseException as e:  # noqa: BLE001 - reported below
            errors.append(e)

    threads = [threading.Thread(target=work) for _ in range(2)]
    for t in threads:
        t.start()
    for t in threads:
        t.join()
    assert not errors, errors
