"""SEAC: soft elastic actor-critic with a linear reward."""

from __future__ import annotations

from ..config import SEACConfig
from ..rewards import seac_reward
from .agent import Agent


class SEAC(Agent):
    """Elastic SAC with reward ``w_task R_t - w_energy - w_time D``."""

    name = "seac"
    config_cls = SEACConfig

    def __init__(self, obs_dim, ctrl_dim, duration_bounds, config=None, seed=0, fixed_duration=None) -> None:
        if duration_bounds is None:
            raise ValueError("duration_bounds: SEAC needs (d_min, d_max); use SAC for a fixed rate")
        super().__init__(obs_dim, ctrl_dim, duration_bounds, config, seed, fixed_duration)

    def score(self, r_task, duration):
        c = self.config
        return seac_reward(r_task, duration, w_task=c.w_task, w_energy=c.w_energy, w_time=c.w_time)
