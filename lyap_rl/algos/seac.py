"""SEAC: soft elastic actor-critic with a linear reward."""

from __future__ import annotations

from ..config import SEACConfig
from ..rewards import seac_reward
from .agent import Agent


class SEAC(Agent):
    """Elastic SAC with reward ``w_task R_t - w_energy - w_time D``."""

    config_cls = SEACConfig
    elastic_only = True

    def score(self, r_task, duration):
        c = self.config
        return seac_reward(r_task, duration, w_task=c.w_task, w_energy=c.w_energy, w_time=c.w_time)
