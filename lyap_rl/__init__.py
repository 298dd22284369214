"""lyap_rl: formally checked variable-time-step reinforcement learning.

Algorithms: :class:`MOSEAC`, :class:`SEAC`, :class:`SAC` (fixed rate) on one
shared soft actor-critic update, and :class:`CTCO` (continuous options), trained by :class:`Trainer` on
the testbeds of :mod:`lyap_rl.envs` or on any Gymnasium or dm_control task (:mod:`lyap_rl.environments`);
:func:`load_policy` deploys a run. Verification: :mod:`lyap_rl.verify` and :mod:`lyap_rl.proofs`.
"""

from . import rewards, schedules
from .algos import CTCO, MOSEAC, SAC, SEAC
from .config import CTCOConfig, FixedSACConfig, MOSEACConfig, SACConfig, SEACConfig, TrainConfig
from .policy import Policy, evaluate_policy, load_policy
from .schedules import AlphaMSchedule
from .train import Trainer, TrainResult

__version__ = "0.1.0"

__all__ = ["CTCO", "CTCOConfig", "MOSEAC", "SAC", "SEAC", "AlphaMSchedule", "FixedSACConfig", "MOSEACConfig", "SACConfig", "SEACConfig",
           "Policy", "TrainConfig", "evaluate_policy", "load_policy", "TrainResult", "Trainer", "rewards", "schedules"]
