"""``OmniKeeper-v0``: the goalkeeper task as a Gymnasium environment.

One ``step`` is **one simulation frame** (docs/design.md §7: 1/30 s by default): the
action (``Discrete(9)``, index ``3 * left + right`` with each wheel 0 =
forward, 1 = stop, 2 = backward: 0 is straight ahead, 4 standing still; see
:func:`action_name`) drives the wheels
for one time step, then the next frame is rendered and observed. Holding an
action until the quantized state changes (docs/design.md §9) is the tabular learner's
business, not the environment's; wrap the env if you want it.

Rewards are docs/design.md §9's: +1 when the ball touches the robot (a block), −1 when
it enters the goal, 0 otherwise. ``terminated`` is true on a block, a goal or
the ball leaving the field (the trial is over); ``truncated`` at the scene's
time limit (``[sim] time_limit_s``, 10 s). ``info["outcome"]`` is
``"running"``, ``"blocked"``, ``"goal"``, ``"out"`` or ``"timeout"`` and
``info["focal_mm"]`` the focal length of the observed frame.

Observations (``obs=``):

- ``"image"``: the rendered frame, ``Box(0, 255, (H, W, 3), uint8)``;
- ``"features"``: ``Box((7,), float32)``: ball seen (0/1), ball θ (rad,
  counter-clockwise from image-up, in [−π, π]), ball image radius r (px),
  goal seen, goal θ (rad), goal's nearest image radius (px), focal length
  (mm); θ and r are 0 for an object not seen. The blob area is not in it;
- ``"state"``: ``Discrete(n)``, the docs/design.md §8 state index of the crate's
  quantizer (n = 3689 without attention, 425 with, not-seen states
  included; ``omni_keeper.Scene().num_states(attention)``).

``attention=True`` (or ``"on"``; ``False`` or ``"off"`` for none) closes the zoom servo (docs/design.md §6) on the ball's image
radius: each frame sets the focal length of the next. The features come from
the GPU colour-moment pass (``features_from="image"``, as ``train --obs
image``); ``"oracle"`` takes them from the closed-form oracle without
rendering, ``"image-cpu"`` from the CPU segmenter. With ``obs="image"`` the
frame is read back and the features come from the plain-Rust twin of the
moments pass on those very pixels (one dispatch per step).

The vector environment (``gymnasium.make_vec("OmniKeeper-v0", num_envs=N,
vectorization_mode="vector_entry_point")``) steps all N environments with one
render dispatch per step and writes into preallocated arrays (the arrays
returned are reused by the next call: copy them to keep them). It uses
Gymnasium 1.x's default **next-step autoreset**
(``metadata["autoreset_mode"] == AutoresetMode.NEXT_STEP``): the step that
ends a trial returns its last observation with ``terminated`` or
``truncated`` set; the *next* ``step`` call resets that environment, ignores
its action and returns the new trial's first observation with reward 0 and
both flags false.

Seeding: ``reset(seed=s)`` starts environment ``i`` from a fresh RNG seeded
``s + i`` (the single env: ``s``), so the same seed gives the same trials;
``reset()`` without a seed continues the RNG. With sensor noise on
(``[camera] noise_sigma``) the noise pattern depends on how many frames the
environment has rendered, not on the seed.
"""

from __future__ import annotations

import functools
import threading
from typing import Any

import gymnasium as gym
import numpy as np
from gymnasium.vector import AutoresetMode, VectorEnv
from gymnasium.vector.utils import batch_space

from . import _core
from ._api import TRAIN_DEFAULTS, _scene_arg, _size, attention_on

# The training run's image size and supersampling (the library's defaults).
_SIZE: tuple[int, int] = tuple(TRAIN_DEFAULTS["size"])
_SPP: int = TRAIN_DEFAULTS["spp"]

_OUTCOMES = _core.VecEnv.outcome_names()


def action_name(a: int) -> str:
    """``"L fwd, R stop"`` and the like for action index ``a``."""
    if not 0 <= int(a) < _core.N_ACTIONS:
        raise ValueError(f"action {a} outside 0..={_core.N_ACTIONS - 1}")
    return _core.action_name(int(a))


def _spaces(core: Any, obs: str) -> gym.Space:
    w, h = core.size
    if obs == "image":
        return gym.spaces.Box(0, 255, (h, w, 3), np.uint8)
    if obs == "features":
        lo_f, hi_f = core.zoom_range_mm
        r_max = float(np.hypot(w, h) / 2 + 1)
        low = np.array([0, -np.pi, 0, 0, -np.pi, 0, lo_f], dtype=np.float32)
        high = np.array([1, np.pi, r_max, 1, np.pi, r_max, hi_f], dtype=np.float32)
        return gym.spaces.Box(low, high, dtype=np.float32)
    return gym.spaces.Discrete(core.num_states)


def _one_at_a_time(method):
    """Runs ``method`` under its env's lock: an env used from several threads
    takes one call at a time (each call fills and reads the shared arrays)."""

    @functools.wraps(method)
    def locked(self, *args, **kwargs):
        with self._lock:
            return method(self, *args, **kwargs)

    return locked


class _Batch:
    """The preallocated arrays of ``N`` environments."""

    def __init__(self, core: Any, obs: str):
        n = core.num_envs
        w, h = core.size
        shape = {"image": (n, h, w, 3), "features": (n, _core.VecEnv.n_features), "state": (n,)}[obs]
        dtype = {"image": np.uint8, "features": np.float32, "state": np.int64}[obs]
        self.obs = np.zeros(shape, dtype=dtype)
        self.reward = np.zeros(n, dtype=np.float64)
        self.terminated = np.zeros(n, dtype=np.bool_)
        self.truncated = np.zeros(n, dtype=np.bool_)
        self.outcome = np.zeros(n, dtype=np.uint8)
        self.focal = np.zeros(n, dtype=np.float64)

    def step(self, core: Any, actions: np.ndarray) -> None:
        core.step(actions, self.obs, self.reward, self.terminated, self.truncated, self.outcome, self.focal)

    def reset(self, core: Any, seeds: list[int]) -> None:
        core.reset(seeds, self.obs, self.focal)
        self.outcome[:] = 0


def _actions(action: Any, n: int) -> np.ndarray:
    a = np.asarray(action)
    if a.dtype == object or not np.issubdtype(a.dtype, np.integer):
        if np.issubdtype(a.dtype, np.floating) and np.all(a == np.round(a)):
            a = a.astype(np.int64)
        else:
            raise TypeError(f"actions must be integers, got dtype {a.dtype}")
    a = np.ascontiguousarray(a.reshape(-1), dtype=np.int64)
    if a.shape != (n,):
        raise ValueError(f"expected {n} action(s), got shape {np.shape(action)}")
    return a


def _setup(env, num_envs, attention, obs, size, scene, render_mode, features_from, spp) -> tuple:
    """Makes ``env``'s Rust environments and arrays; returns the spaces of one environment."""
    if render_mode not in (None, "rgb_array"):
        raise ValueError(f"render_mode `{render_mode}`: only rgb_array (or None)")
    if obs not in ("image", "features", "state"):
        raise ValueError(f"obs `{obs}`: expected one of image, features, state")
    w, h = _size(size)
    if int(num_envs) < 1:
        raise ValueError(f"num_envs {num_envs}: must be at least 1")
    env.render_mode = render_mode
    env.obs_kind = obs
    env._core = _core.VecEnv(_scene_arg(scene), obs, str(features_from), attention_on(attention), int(num_envs), (w, h), int(spp))
    env._batch = _Batch(env._core, obs)
    env._lock = threading.RLock()
    return _spaces(env._core, obs), gym.spaces.Discrete(_core.N_ACTIONS)


class OmniKeeperEnv(gym.Env):
    """One goalkeeper environment (see the module doc for the semantics)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(
        self,
        attention: bool = True,
        obs: str = "image",
        size: tuple[int, int] = _SIZE,
        scene: Any = None,
        render_mode: str | None = "rgb_array",
        features_from: str = "image",
        spp: int = _SPP,
    ):
        self.observation_space, self.action_space = _setup(
            self, 1, attention, obs, size, scene, render_mode, features_from, spp
        )
        self._ended = True

    def _obs(self) -> Any:
        o = self._batch.obs[0]
        return int(o) if self.obs_kind == "state" else o.copy()

    def _info(self) -> dict:
        return {"outcome": _OUTCOMES[int(self._batch.outcome[0])], "focal_mm": float(self._batch.focal[0])}

    @_one_at_a_time
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        # Without a seed the next trial comes from this env's own generator
        # (seeded once by Gymnasium from `seed` or from entropy).
        s = seed if seed is not None else int(self.np_random.integers(0, 2**63))
        self._batch.reset(self._core, [int(s)])
        self._ended = False
        return self._obs(), self._info()

    @_one_at_a_time
    def step(self, action: Any):
        if self._ended:
            raise RuntimeError("step() after the trial ended: call reset() first")
        self._batch.step(self._core, _actions(action, 1))
        terminated = bool(self._batch.terminated[0])
        truncated = bool(self._batch.truncated[0])
        self._ended = terminated or truncated
        return self._obs(), float(self._batch.reward[0]), terminated, truncated, self._info()

    @_one_at_a_time
    def render(self) -> np.ndarray | None:
        """The frame last observed, ``(H, W, 3)`` uint8 (at the env's size)."""
        if self.render_mode is None:
            return None
        if self.obs_kind == "image":
            return self._batch.obs[0].copy()
        return self._core.render()[0]

    @_one_at_a_time
    def world(self) -> dict:
        """Ground truth: robot ``(x mm, y mm, heading rad)``, ball ``(x, y)`` mm,
        ball velocity (mm/s), steps into the trial."""
        robot, ball, velocity, steps = self._core.world(0)
        return {"robot": robot, "ball": ball, "ball_velocity": velocity, "steps": steps}


class OmniKeeperVectorEnv(VectorEnv):
    """``num_envs`` goalkeeper environments stepped together, one dispatch a
    step, next-step autoreset (see the module doc)."""

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30, "autoreset_mode": AutoresetMode.NEXT_STEP}

    def __init__(
        self,
        num_envs: int = 1,
        attention: bool = True,
        obs: str = "image",
        size: tuple[int, int] = _SIZE,
        scene: Any = None,
        render_mode: str | None = "rgb_array",
        features_from: str = "image",
        spp: int = _SPP,
    ):
        self.single_observation_space, self.single_action_space = _setup(
            self, num_envs, attention, obs, size, scene, render_mode, features_from, spp
        )
        self.num_envs = self._core.num_envs
        self.observation_space = batch_space(self.single_observation_space, self.num_envs)
        self.action_space = batch_space(self.single_action_space, self.num_envs)

    def _info(self) -> dict:
        names = np.array(_OUTCOMES, dtype=object)[self._batch.outcome]
        return {"outcome": names, "focal_mm": self._batch.focal}

    @_one_at_a_time
    def reset(self, *, seed: int | list[int] | None = None, options: dict | None = None):
        """Resets every environment: env ``i`` from seed ``seed + i`` (or ``seed[i]``)."""
        if seed is None:
            # Fresh seeds from the vector env's generator (seeded by the last
            # integer seed, or from entropy on first use).
            seeds = [int(s) for s in self.np_random.integers(0, 2**63, size=self.num_envs)]
        elif isinstance(seed, int):
            self._np_random, self._np_random_seed = gym.utils.seeding.np_random(seed)
            seeds = [seed + i for i in range(self.num_envs)]
        else:
            seeds = [int(s) for s in seed]
            if len(seeds) != self.num_envs:
                raise ValueError(f"{len(seeds)} seeds for {self.num_envs} environments")
        if any(s < 0 for s in seeds):
            raise ValueError("seeds must be at least 0")
        self._batch.reset(self._core, seeds)
        return self._batch.obs, self._info()

    @_one_at_a_time
    def step(self, actions: Any):
        self._batch.step(self._core, _actions(actions, self.num_envs))
        b = self._batch
        return b.obs, b.reward, b.terminated, b.truncated, self._info()

    @_one_at_a_time
    def render(self) -> tuple[np.ndarray, ...] | None:
        """The frames last observed, one ``(H, W, 3)`` uint8 per environment."""
        if self.render_mode is None:
            return None
        frames = self._batch.obs if self.obs_kind == "image" else self._core.render()
        return tuple(f.copy() for f in frames)

    @_one_at_a_time
    def world(self, i: int) -> dict:
        """Ground truth of environment ``i`` (as :meth:`OmniKeeperEnv.world`)."""
        robot, ball, velocity, steps = self._core.world(int(i))
        return {"robot": robot, "ball": ball, "ball_velocity": velocity, "steps": steps}
