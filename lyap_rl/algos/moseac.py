"""MOSEAC: multi-objective soft elastic actor-critic."""

from __future__ import annotations

import numpy as np

from ..config import MOSEACConfig
from ..rewards import alpha_eps, moseac_reward
from ..schedules import AlphaMSchedule
from .agent import Agent


class MOSEAC(Agent):
    """Elastic SAC with reward ``alpha_m R_t D_min/D - alpha_eps(alpha_m)``.

    ``alpha_m`` follows :class:`~lyap_rl.schedules.AlphaMSchedule`, fed with
    each episode's mean reward. With ``config.relabel`` a sampled batch is
    scored with the current ``alpha_m``; otherwise with the reward scored at
    collection time (the paper's behaviour).
    """

    config_cls = MOSEACConfig
    elastic_only = True

    def __init__(self, obs_dim, ctrl_dim, duration_bounds, config=None, seed=0, fixed_duration=None) -> None:
        super().__init__(obs_dim, ctrl_dim, duration_bounds, config, seed, fixed_duration)
        c = self.config
        self.alpha_m = AlphaMSchedule(c.alpha_m0, c.psi, c.alpha_max, c.window)

    def score(self, r_task, duration):
        return moseac_reward(r_task, duration, alpha_m=self.alpha_m.alpha_m, d_min=self.duration_bounds[0],
                             eps_coef=self.config.eps_coef)

    def batch_reward(self, batch):
        return self.score(batch["r_task"], batch["duration"]) if self.config.relabel else batch["reward"]

    def on_episode_end(self, rewards: np.ndarray) -> dict[str, float]:
        self.alpha_m.observe_episode(float(np.mean(rewards)))
        return self.schedule_state()

    def schedule_state(self) -> dict[str, float]:
        return {"alpha_m": self.alpha_m.alpha_m, "alpha_eps": float(alpha_eps(self.alpha_m.alpha_m, self.config.eps_coef))}

    def state_dict(self):
        return {**super().state_dict(), "alpha_m": self.alpha_m.state_dict()}

    def load_state_dict(self, state) -> None:
        super().load_state_dict(state)
        self.alpha_m.load_state_dict(state["alpha_m"])
