"""omni-keeper for Python: the Rust library's renderer, perception, Gymnasium
environment and training, with numpy arrays.

- :class:`Renderer` renders frames byte-identical to ``omnikeeper render``
  (one frame, or a batch in one GPU dispatch), with the id mask and labels on
  request; :func:`perceive` is ``omnikeeper perceive --json`` on an array.
- ``import omni_keeper`` registers the Gymnasium environment
  ``OmniKeeper-v0``; :mod:`omni_keeper.env` documents what one step is (one
  simulation frame), the observations, and the vector environment's
  autoreset mode (Gymnasium 1.x **next-step** autoreset).
- :func:`train` is one ``omnikeeper train`` run; ``python -m
  omni_keeper.sweep CONFIG.toml --out DIR`` runs a study of them on Ray Tune.

Everything is computed by the Rust library (``omni_keeper._core``), which
releases the GIL while it works. Bad input raises ``ValueError`` (or
``FileNotFoundError``, ``TypeError``) with the CLI's one-line message.
"""

from __future__ import annotations

import gymnasium as _gym

from ._api import (
    N_ACTIONS,
    TRAIN_DEFAULTS,
    Renderer,
    Scene,
    adapter,
    eval_starts,
    line_chart,
    load_image,
    perceive,
    train,
    wilson,
)
from .env import OmniKeeperEnv, OmniKeeperVectorEnv, action_name

__all__ = [
    "N_ACTIONS",
    "TRAIN_DEFAULTS",
    "OmniKeeperEnv",
    "OmniKeeperVectorEnv",
    "Renderer",
    "Scene",
    "action_name",
    "adapter",
    "eval_starts",
    "line_chart",
    "load_image",
    "perceive",
    "train",
    "wilson",
]

if "OmniKeeper-v0" not in _gym.registry:
    _gym.register(
        id="OmniKeeper-v0",
        entry_point="omni_keeper.env:OmniKeeperEnv",
        vector_entry_point="omni_keeper.env:OmniKeeperVectorEnv",
    )
