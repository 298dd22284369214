"""lyap_rl: formally checked variable-time-step reinforcement learning.

Algorithms: :class:`MOSEAC`, :class:`SEAC`, :class:`SAC` (fixed rate) on one
shared soft actor-critic update, and :class:`CTCO` (continuous options). Testbeds: :mod:`lyap_rl.envs`.
Verification: :mod:`lyap_rl.verify` and :mod:`lyap_rl.proofs`.
"""

from . import rewards, schedules
from .algos import CTCO, MOSEAC, SAC, SEAC
from .config import CTCOConfig, FixedSACConfig, MOSEACConfig, SACConfig, SEACConfig, TrainConfig
from .schedules import AlphaMSchedule
from .train import Trainer, TrainResult

__version__ = "0.1.0"

__all__ = ["CTCO", "CTCOConfig", "MOSEAC", "SAC", "SEAC", "AlphaMSchedule", "FixedSACConfig", "MOSEACConfig", "SACConfig", "SEACConfig",
           "TrainConfig", "TrainResult", "Trainer", "rewards", "schedules"]
