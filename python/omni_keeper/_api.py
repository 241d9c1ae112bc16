"""The renderer, perception and training of the Rust library, for numpy.

Every function here checks types and shapes, hands C-contiguous arrays to
``omni_keeper._core`` (which releases the GIL while the Rust library works)
and turns JSON answers into dicts. Errors of the library come back as
``ValueError`` (``FileNotFoundError`` for a missing file) with the message
the ``omnikeeper`` CLI prints; a wrong array type or dtype is a ``TypeError``.
"""

from __future__ import annotations

import json
import os
from typing import Any, Sequence

import numpy as np

from . import _core

Scene = _core.Scene
Scene.__doc__ = """A scene: every setting of docs/design.md §1–§9 (one TOML file).

``Scene()`` is the built-in default scene, ``Scene(path)`` a scene file,
``Scene.from_toml(text)`` a scene from text; ``.resized(w, h)`` the same scene
at another image size (px)."""

#: Number of actions (docs/design.md §7: each wheel forward, stop or backward).
N_ACTIONS: int = _core.N_ACTIONS


def _array(x: Any, name: str, dtype: Any, shape: Sequence[int | None]) -> np.ndarray:
    """``x`` as a C-contiguous array of ``dtype`` with ``shape`` (``None``: any length)."""
    try:
        a = np.asarray(x)
    except Exception as e:  # noqa: BLE001 - any unconvertible object is a type error here
        raise TypeError(f"{name}: cannot be read as an array ({e})") from None
    if a.dtype == object or not (np.issubdtype(a.dtype, np.number) or a.dtype == np.bool_):
        raise TypeError(f"{name}: expected numbers, got dtype {a.dtype}")
    if a.ndim != len(shape) or any(s is not None and s != d for s, d in zip(shape, a.shape)):
        want = "(" + ", ".join("N" if s is None else str(s) for s in shape) + ")"
        raise ValueError(f"{name}: expected shape {want}, got {a.shape}")
    return np.ascontiguousarray(a, dtype=dtype)


#: The largest image side (px), as the CLI's ``--size`` allows.
MAX_SIDE = 16384


def _size(x: Any) -> tuple[int, int]:
    """``(width, height)`` as two whole numbers in 1..=MAX_SIDE, or a ValueError naming the value."""
    a = _array(x, "size", np.float64, (2,))
    if not all(np.isfinite(a)) or any(v != int(v) or not 1 <= v <= MAX_SIDE for v in a):
        raise ValueError(f"size {tuple(np.asarray(x).tolist())}: width and height must be integers in 1..={MAX_SIDE}")
    return int(a[0]), int(a[1])


def _pair(x: Any, name: str) -> tuple[float, float]:
    a = _array(x, name, np.float64, (2,))
    return float(a[0]), float(a[1])


def _scene_arg(scene: Any) -> Any:
    if scene is None or isinstance(scene, Scene):
        return scene
    if isinstance(scene, (str, os.PathLike)):
        return os.fspath(scene)
    raise TypeError(f"scene must be None, a path to a scene TOML or an omni_keeper.Scene, not {type(scene).__name__}")


class Renderer:
    """The GPU renderer at one image size, exactly ``omnikeeper render``'s pixels.

    ``Renderer(scene=None, size=(640, 480), spp=2)``: ``scene`` is ``None``
    (the built-in default scene), a path to a scene TOML or a :class:`Scene`;
    ``size`` is ``(width, height)`` in px (the sensor keeps its physical
    size); ``spp`` the supersamples per pixel along each axis.
    """

    def __init__(self, scene: Any = None, size: tuple[int, int] = (640, 480), spp: int = 2):
        w, h = _size(size)
        if int(spp) < 1:
            raise ValueError(f"spp {spp}: must be at least 1")
        self._r = _core.Renderer(_scene_arg(scene), (w, h), int(spp))

    @property
    def size(self) -> tuple[int, int]:
        """``(width, height)`` of the frames (px)."""
        return self._r.size

    @property
    def scene(self) -> Scene:
        """The scene rendered (size and supersampling applied)."""
        return self._r.scene

    def render(
        self,
        robot: Sequence[float] = (0.0, 500.0, 90.0),
        ball: Sequence[float] = (600.0, 1800.0),
        focal_mm: float | None = None,
        noise: float | None = None,
        seed: int = 0,
        *,
        ids: bool = False,
        labels: bool = False,
    ) -> Any:
        """One frame: ``(H, W, 3)`` uint8, byte-identical to ``omnikeeper render``.

        ``robot`` is ``(x mm, y mm, heading deg)`` (counter-clockwise from
        world +x), ``ball`` the ball centre ``(x, y)`` on the floor (mm),
        ``focal_mm`` the focal length (``None``: the scene's start value),
        ``noise`` the sensor noise σ in 8-bit levels (``None``: the scene's),
        ``seed`` the noise seed. The defaults are the CLI's with the default
        scene. With ``ids=True`` and/or ``labels=True`` returns a tuple
        ``(rgb, ids, labels)`` of those asked for: ``ids`` the per-pixel
        object ids ``(H, W)`` uint8 (README's table), ``labels`` the
        ground-truth labels as a dict (what ``render --labels`` writes).
        """
        r = _array(robot, "robot", np.float64, (3,))
        b = _pair(ball, "ball")
        rgb, id_mask, lab = self._r.render(
            (float(r[0]), float(r[1]), float(r[2])),
            b,
            None if focal_mm is None else float(focal_mm),
            None if noise is None else float(noise),
            _seed32(seed),
            bool(ids),
            bool(labels),
        )
        return _pack(rgb, id_mask if ids else None, json.loads(lab) if labels else None, ids, labels)

    def render_batch(
        self,
        robots: Any,
        balls: Any,
        focal_mm: Any = None,
        noise: float | None = None,
        seeds: Any = 0,
        *,
        ids: bool = False,
        labels: bool = False,
    ) -> Any:
        """``B`` frames in one GPU dispatch: ``(B, H, W, 3)`` uint8.

        ``robots`` ``(B, 3)`` (x mm, y mm, heading deg), ``balls`` ``(B, 2)``
        mm, ``focal_mm`` ``(B,)`` or one number (mm; ``None``: the scene's
        start value), ``seeds`` ``(B,)`` or one number. Frame ``k`` equals ``render(robots[k], balls[k],
        focal_mm[k], noise, seeds[k])``. ``ids``/``labels`` as in
        :meth:`render` (``ids`` ``(B, H, W)``, ``labels`` a list of dicts).
        """
        rb = _array(robots, "robots", np.float64, (None, 3))
        n = rb.shape[0]
        if n == 0:
            raise ValueError("robots: an empty batch (B = 0)")
        bl = _array(balls, "balls", np.float64, (n, 2))
        if focal_mm is None:
            focal_mm = self.scene.focal_mm
        f = _array(np.broadcast_to(np.asarray(focal_mm, dtype=np.float64), (n,)) if np.ndim(focal_mm) == 0 else focal_mm, "focal_mm", np.float64, (n,))
        s = np.asarray(seeds)
        if s.ndim == 0:
            s = np.full(n, _seed32(int(s)), dtype=np.uint32)
        else:
            s = _array(s, "seeds", np.int64, (n,))
            if (s < 0).any() or (s > 0xFFFFFFFF).any():
                raise ValueError("seeds: each must be in 0..=4294967295")
            s = s.astype(np.uint32)
        rgb, id_mask, labs = self._r.render_batch(
            rb, bl, f, s, None if noise is None else float(noise), bool(ids), bool(labels)
        )
        return _pack(rgb, id_mask, [json.loads(t) for t in labs] if labels else None, ids, labels)


def _seed32(seed: Any) -> int:
    s = int(seed)
    if not 0 <= s <= 0xFFFFFFFF:
        raise ValueError(f"seed {s}: must be in 0..=4294967295")
    return s


def _pack(rgb: np.ndarray, id_mask: Any, labs: Any, ids: bool, labels: bool) -> Any:
    if not ids and not labels:
        return rgb
    out = [rgb]
    if ids:
        out.append(id_mask)
    if labels:
        out.append(labs)
    return tuple(out)


def perceive(
    image: Any,
    scene: Any = None,
    centre: Sequence[float] | None = None,
    focal_mm: float | None = None,
) -> dict:
    """``omnikeeper perceive --json`` on an image array, as a dict.

    ``image`` is any ``(H, W, 3)`` (or ``(H, W, 4)``, alpha ignored) uint8
    array; ``scene`` gives the ``[perception]`` settings (``None``: the
    built-in default); ``centre`` the image centre ``(u, v)`` in px (``None``:
    the middle); ``focal_mm`` (mm) also fits the goal mouth (key ``goal_fit``),
    as ``--focal`` does.
    """
    if not isinstance(image, np.ndarray):
        raise TypeError(f"image must be a numpy array, not {type(image).__name__}")
    if image.dtype != np.uint8:
        raise TypeError(f"image must have dtype uint8, not {image.dtype}")
    if image.ndim != 3 or image.shape[2] not in (3, 4):
        raise ValueError(f"image must have shape (H, W, 3) or (H, W, 4), got {image.shape}")
    c = None if centre is None else _pair(centre, "centre")
    f = None if focal_mm is None else float(focal_mm)
    return json.loads(_core.perceive(np.ascontiguousarray(image), _scene_arg(scene), c, f))


def load_image(path: str | os.PathLike) -> np.ndarray:
    """An image file (PNG, JPEG, GIF, BMP, TIFF or WebP, by content) as ``(H, W, 3)`` uint8,
    decoded exactly as ``omnikeeper perceive`` decodes it."""
    return _core.load_image(os.fspath(path))


def adapter() -> dict:
    """The GPU adapter in use: ``{"name", "backend", "device_type", "driver"}``."""
    name, backend, device_type, driver = _core.adapter()
    return {"name": name, "backend": backend, "device_type": device_type, "driver": driver}


#: The defaults of every ``train`` setting (``omnikeeper train``'s), read from
#: the library: ``attention``, ``learner``, ``obs``, ``size``, ``spp``,
#: ``envs``, ``trials``, ``eval_every``, ``eval_trials``, ``seed``,
#: ``checkpoint_every_s``, ``scene``.
TRAIN_DEFAULTS: dict[str, Any] = json.loads(_core.train_defaults())


def attention_on(value: Any) -> bool:
    """Attention control as a bool: exactly ``True``/``False`` or ``"on"``/``"off"``.

    Anything else (``"true"``, ``1``, ``None`` …) is a ``ValueError``, so that
    ``"off"`` can never mean on.
    """
    if isinstance(value, (bool, np.bool_)):
        return bool(value)
    if isinstance(value, str) and value in ("on", "off"):
        return value == "on"
    raise ValueError(f"attention {value!r}: expected True, False, 'on' or 'off'")


def train(out: str | os.PathLike, attention: Any, *, resume: bool = False, force: bool = False, **settings: Any) -> dict:
    """One ``omnikeeper train`` run into folder ``out`` (the CLI's options and defaults).

    ``attention`` is ``True``/``False`` or ``"on"``/``"off"``; ``settings``
    are any of :data:`TRAIN_DEFAULTS`' keys (``learner``, ``obs``,
    ``size=(w, h)``, ``spp``, ``envs``, ``trials``, ``eval_every``,
    ``eval_trials``, ``seed``, ``checkpoint_every_s``, ``scene``); an
    unknown key or a value out of range is a ``ValueError`` naming it, with
    the CLI's message.

    As the CLI, it refuses a folder that already holds a run unless
    ``resume`` (continue from its ``checkpoint.bin``) or ``force`` (start over).

    Returns ``{"curve": [{"trial", "success", "goal_rate", "out_rate",
    "epsilon", "steps"}, ...], "info": {...}}``: the greedy learning curve and
    what ``run.json`` holds (``steps``, ``wall_s``, ``final_success`` …).
    """
    unknown = [k for k in settings if k not in TRAIN_DEFAULTS or k == "attention"]
    if unknown:
        raise TypeError(f"train() got unknown settings {unknown}; expected any of {sorted(set(TRAIN_DEFAULTS) - {'attention'})}")
    config: dict[str, Any] = {"attention": "on" if attention_on(attention) else "off"}
    for k, v in settings.items():
        if k == "size":
            v = list(_size(v))
        elif k == "scene":
            v = None if v is None else os.fspath(v)
        elif isinstance(v, (np.integer, np.bool_)):
            v = v.item()
        config[k] = v
    text = _core.train(os.fspath(out), json.dumps(config), bool(resume), bool(force))
    return json.loads(text)


def line_chart(path: str | os.PathLike, title: str, x_label: str, y_label: str, series: list) -> None:
    """The crate's line chart as a PNG: ``series`` is a list of
    ``(label, [(x, y), ...], [(x, low, high), ...] or None)`` (a band drawn
    behind the line)."""
    _core.line_chart(os.fspath(path), title, x_label, y_label, series)


def eval_starts(n: int) -> list[int]:
    """The seeds of the first ``n`` fixed evaluation starts of ``train`` and
    ``omnikeeper eval``: an environment reset with seed ``eval_starts(n)[k]``
    starts exactly as the crate's evaluation start ``k``, so a learner trained
    in Python can be evaluated on the tabular learners' starts."""
    if int(n) < 0:
        raise ValueError(f"n {n}: must be at least 0")
    return _core.eval_starts(int(n))


def wilson(k: int, n: int) -> tuple[float, float]:
    """95 % Wilson interval ``(low, high)`` of ``k`` successes in ``n`` trials (as ``omnikeeper eval``)."""
    if not 0 <= int(k) <= int(n):
        raise ValueError(f"{k} successes in {n} trials: need 0 <= k <= n")
    return _core.wilson(int(k), int(n))
