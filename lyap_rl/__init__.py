"""lyap_rl: formally checked variable-time-step reinforcement learning.

Algorithms: :class:`MOSEAC`, :class:`SEAC`, :class:`SAC` (fixed rate) on one
shared soft actor-critic update, and :class:`CTCO` (continuous options), trained by :class:`Trainer` on
the testbeds of :mod:`lyap_rl.envs` or on any Gymnasium or dm_control task (:mod:`lyap_rl.environments`);
:func:`load_policy` deploys a run. Verification: :mod:`lyap_rl.verify` and :mod:`lyap_rl.proofs`.

The names below load on first use, so importing a light part of the library (the tasks of
:mod:`lyap_rl.envs`, the configuration, the verification) does not import torch.
"""

from __future__ import annotations

import importlib
from typing import TYPE_CHECKING, Any

__version__ = "0.1.0"

# public name -> the submodule that defines it
_LAZY = {
    "CTCO": "algos", "MOSEAC": "algos", "SAC": "algos", "SEAC": "algos",
    "CTCOConfig": "config", "FixedSACConfig": "config", "LearnerConfig": "config", "MOSEACConfig": "config",
    "SACConfig": "config",
    "SEACConfig": "config", "TrainConfig": "config",
    "Policy": "policy", "evaluate_policy": "policy", "load_policy": "policy",
    "AlphaMSchedule": "schedules", "Trainer": "train", "TrainResult": "train", "Callback": "train",
    "EpisodeSummary": "train",
}
_SUBMODULES = ("rewards", "schedules")

__all__ = sorted([*_LAZY, *_SUBMODULES])


def __getattr__(name: str) -> Any:
    if name in _LAZY:
        value = getattr(importlib.import_module(f"{__name__}.{_LAZY[name]}"), name)
    elif name in _SUBMODULES:
        value = importlib.import_module(f"{__name__}.{name}")
    else:
        raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
    globals()[name] = value  # later lookups skip this function
    return value


def __dir__() -> list[str]:
    return sorted({*globals(), *__all__})


if TYPE_CHECKING:  # what the names are, for type checkers and editors
    from . import rewards, schedules
    from .algos import CTCO, MOSEAC, SAC, SEAC
    from .config import CTCOConfig, FixedSACConfig, LearnerConfig, MOSEACConfig, SACConfig, SEACConfig, TrainConfig
    from .policy import Policy, evaluate_policy, load_policy
    from .schedules import AlphaMSchedule
    from .train import Callback, EpisodeSummary, Trainer, TrainResult
