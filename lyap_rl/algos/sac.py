"""SAC at a fixed control rate (the paper's 20 Hz baseline)."""

from __future__ import annotations

from ..config import FixedSACConfig
from .agent import Agent


class SAC(Agent):
    """Soft actor-critic without a duration head: every decision lasts ``1 / fixed_rate_hz``.

    Reward is the task reward; the discount modes apply with ``D = 1 / rate_hz``.
    """

    config_cls = FixedSACConfig
    elastic_only = False

    def __init__(self, obs_dim, ctrl_dim, duration_bounds=None, config=None, seed=0, fixed_duration=None) -> None:
        super().__init__(obs_dim, ctrl_dim, duration_bounds, config, seed, fixed_duration)
        if fixed_duration is None:
            self.fixed_duration = 1.0 / self.config.fixed_rate_hz

    @classmethod
    def env_options(cls, config):
        return {"fixed_rate_hz": config.fixed_rate_hz}
