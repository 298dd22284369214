"""A 1-D point mass reaching a target: a tiny elastic task with exact dynamics.

State ``(x, v)``, control ``u in [-1, 1]`` (acceleration, m/s^2) held for ``D``
seconds. The zero-order-hold solution of the double integrator is exact::

    x' = x + v D + u D^2 / 2,    v' = v + u D

Task reward per decision: ``|x| - |x'|`` (distance gained towards the
target at 0) plus 10 on success (``|x'| < 0.1`` and ``|v'| < 0.3``, which
terminates). Walls at ``|x| = 2`` stop the mass. The time limit (seconds)
truncates. Observation: ``(x, v, t / time_limit)``.
"""

from __future__ import annotations

import gymnasium as gym
import numpy as np

from .elastic import DurationSpec


class PointMassEnv(gym.Env):
    """Elastic (or fixed-rate) double integrator; actions carry the duration in seconds.

    Parameters
    ----------
    d_min, d_max : float
        Duration bounds (s), whole multiples of ``dt``.
    dt : float
        Time quantum (s).
    fixed_rate_hz : float or None
        Fixed-rate mode: the action is the control only.
    time_limit : float
        Seconds per episode.
    """

    metadata = {"render_modes": []}

    def __init__(self, d_min: float = 0.05, d_max: float = 0.25, dt: float = 0.05,
                 fixed_rate_hz: float | None = None, time_limit: float = 8.0) -> None:
        if not time_limit > 0:
            raise ValueError(f"time_limit must be > 0, got {time_limit}")
        self.durations = DurationSpec(d_min, d_max, dt, None if fixed_rate_hz is None else 1.0 / fixed_rate_hz)
        self.time_limit = float(time_limit)
        elastic = self.durations.fixed is None
        lo = np.array([-1.0] + ([d_min] if elastic else []), np.float32)
        hi = np.array([1.0] + ([d_max] if elastic else []), np.float32)
        self.action_space = gym.spaces.Box(lo, hi, dtype=np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (3,), np.float32)
        self.state = np.zeros(2)
        self.t = 0.0

    def _obs(self) -> np.ndarray:
        return np.array([self.state[0], self.state[1], self.t / self.time_limit], np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        x0 = self.np_random.uniform(0.5, 1.5) * self.np_random.choice([-1.0, 1.0])
        self.state = np.array([x0, 0.0])
        self.t = 0.0
        return self._obs(), {"duration": 0.0, "sim_time": 0.0}

    def step(self, action):
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        if a.shape != self.action_space.shape:
            raise ValueError(f"action must have shape {self.action_space.shape}, got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite, got {a}")
        u = float(np.clip(a[0], -1.0, 1.0))
        _, d = self.durations.quantise(float(a[1]) if self.durations.fixed is None else 0.0)
        x, v = self.state
        x_new = x + v * d + 0.5 * u * d * d
        v_new = v + u * d
        if abs(x_new) > 2.0:
            x_new, v_new = float(np.sign(x_new) * 2.0), 0.0
        self.state = np.array([x_new, v_new])
        self.t += d
        success = abs(x_new) < 0.1 and abs(v_new) < 0.3
        reward = abs(x) - abs(x_new) + (10.0 if success else 0.0)
        truncated = (not success) and self.t >= self.time_limit - 1e-9
        info = {"duration": d, "sim_time": self.t, "success": success}
        return self._obs(), reward, success, truncated, info
