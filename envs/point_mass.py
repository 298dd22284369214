"""A 1-D point mass reaching a target: a tiny elastic task with exact dynamics (no MuJoCo).

State ``(x, v)``, control ``u in [-1, 1]`` (acceleration, m/s^2) held for ``D``
seconds. The zero-order-hold solution of the double integrator is exact::

    x' = x + v D + u D^2 / 2,    v' = v + u D

Task reward per decision: ``|x| - |x'|`` (distance gained towards the
target at 0) plus 10 on success (``|x'| < 0.1`` and ``|v'| < 0.3``, which
terminates). Walls at ``|x| = 2`` stop the mass. The time limit (seconds)
truncates. Observation: ``(x, v, t / time_limit)``.
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from lyap_rl.configbase import ConfigBase, check_range
from lyap_rl.durations import DurationSpec, action_bounds, parse_action
from lyap_rl.options import OptionSpec

SUCCESS_BONUS = 10.0
WALL = 2.0


@dataclass(frozen=True)
class PointMassConfig(ConfigBase):
    """Settings of the point mass (the ``env`` config section).

    Parameters
    ----------
    d_min, d_max : float
        Duration bounds (s), whole multiples of ``dt``.
    dt : float
        Time quantum (s).
    time_limit : float
        Seconds per episode.
    """

    d_min: float = 0.05
    d_max: float = 0.25
    dt: float = 0.05
    time_limit: float = 8.0

    def __post_init__(self) -> None:
        self._coerce_fields()
        check_range("time_limit", self.time_limit, gt=0)
        DurationSpec(self.d_min, self.d_max, self.dt)  # bounds vs the time quantum


class PointMassEnv(gym.Env):
    """Elastic (or fixed-rate) double integrator.

    Parameters
    ----------
    d_min, d_max, dt, time_limit
        See :class:`PointMassConfig`.
    fixed_rate_hz : float or None
        Fixed-rate mode: the action is the control only.
    duration_action : str
        ``"seconds"`` (default: the last action entry is D in seconds) or ``"normalised"``
        (in [-1, 1], mapped linearly onto [d_min, d_max], what third-party agents expect).
    option : OptionSpec or dict or None
        Each decision is an option: the action is its parameters z followed by D, and the
        control changes every ``option.substep`` time quanta (exact ZOH per segment);
        ``info["substep_rewards"]`` / ``info["substep_durations"]`` describe the segments.
    """

    metadata = {"render_modes": []}

    def __init__(self, d_min: float = 0.05, d_max: float = 0.25, dt: float = 0.05,
                 fixed_rate_hz: float | None = None, time_limit: float = 8.0,
                 duration_action: str = "seconds", option: OptionSpec | dict | None = None) -> None:
        cfg = PointMassConfig(d_min, d_max, dt, time_limit)
        self.option = OptionSpec.from_dict(option, "option") if isinstance(option, dict) else option
        if fixed_rate_hz is not None:
            check_range("fixed_rate_hz", fixed_rate_hz, gt=0)
        self.durations = DurationSpec(cfg.d_min, cfg.d_max, cfg.dt,
                                      None if fixed_rate_hz is None else 1.0 / fixed_rate_hz)
        self.time_limit = cfg.time_limit
        self.duration_action = duration_action
        self._elastic = self.durations.fixed_duration is None
        if self.option is not None and not self._elastic:
            raise ValueError("option: an option chooses its duration; it needs elastic durations (no fixed_rate_hz)")
        n_ctrl = 1 if self.option is None else self.option.z_dim(1)
        self.action_space = gym.spaces.Box(*action_bounds(self.durations, n_ctrl, duration_action), dtype=np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (3,), np.float32)
        self.state = np.zeros(2)
        self.t = 0.0
        self._needs_reset = True

    def _obs(self) -> np.ndarray:
        return np.array([self.state[0], self.state[1], self.t / self.time_limit], np.float32)

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        x0 = self.np_random.uniform(0.5, 1.5) * self.np_random.choice([-1.0, 1.0])
        self.state = np.array([x0, 0.0])
        self.t = 0.0
        self._needs_reset = False
        return self._obs(), {"duration": 0.0, "sim_time": 0.0, "success": False}

    def set_state(self, x: float, v: float, t: float = 0.0) -> np.ndarray:
        """Place the mass at position ``x`` with velocity ``v`` at time ``t``; returns the observation.

        For analyses that evaluate a policy at chosen states (the proofs): the env then
        steps from there as from a reset.
        """
        self.state = np.array([float(x), float(v)])
        self.t = float(t)
        self._needs_reset = False
        return self._obs()

    def step(self, action):
        if self._needs_reset:
            raise RuntimeError("step() called before reset() or after the episode ended; call reset() first")
        a, requested, n, d = parse_action(action, self.action_space.shape, self.durations, self.duration_action)
        if self.option is None:
            segments, controls = np.array([n]), np.array([[np.clip(a[0], -1.0, 1.0)]])
        else:
            segments = self.option.segments(n)
            controls = self.option.controls(a[:-1], np.array([-1.0]), np.array([1.0]), segments)
        rewards = np.zeros(len(segments))
        for k, (m, u) in enumerate(zip(segments, controls[:, 0])):
            x, v = self.state
            h = m * self.durations.physics_dt
            x_new = x + v * h + 0.5 * u * h * h
            v_new = v + u * h
            if abs(x_new) > WALL:
                x_new, v_new = float(np.sign(x_new) * WALL), 0.0
            self.state = np.array([x_new, v_new])
            rewards[k] = abs(x) - abs(x_new)
        self.t += d
        x_new, v_new = self.state
        success = abs(x_new) < 0.1 and abs(v_new) < 0.3
        rewards[-1] += SUCCESS_BONUS if success else 0.0
        reward = float(rewards.sum())
        truncated = (not success) and self.t >= self.time_limit - 1e-9
        self._needs_reset = success or truncated
        info = {"duration": d, "sim_time": self.t, "success": success, "substep_rewards": rewards,
                "substep_durations": segments * self.durations.physics_dt}
        if requested is not None:
            info["requested_duration"] = requested
        return self._obs(), reward, success, truncated, info
