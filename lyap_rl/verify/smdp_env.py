"""A :class:`~lyap_rl.verify.smdp.FiniteSMDP` as an elastic Gymnasium environment, so that the library's
own agents train on a semi-MDP whose Q* is known exactly.

Observation: the one-hot state, ``(S,)``. Action: a control ``u in [-1, 1]`` followed by a duration
``D`` in seconds. The control selects the discrete action of its bin, ``a = min(floor((u + 1) A / 2),
A - 1)`` (bin centres :func:`action_centres`); ``D`` is quantised to a whole number of time units
``k = 1 .. K`` (``unit`` seconds each, :class:`~lyap_rl.durations.DurationSpec`), the SMDP's duration
``k``. The decision then draws ``s' ~ P[s, a, k]`` and returns the task reward ``r_task[s, a, k]``.
Episodes start in a uniformly drawn state and are truncated (never terminated) after
``episode_decisions`` decisions, so the discounted infinite-horizon Q* of the SMDP is what a
bootstrapping critic estimates. With the per-second discount and ``dt_ref = unit``, the agent's
discount of a decision of ``k`` units is ``gamma^k``, the SMDP's ``discounts(gamma, "per-second")``.
"""

from __future__ import annotations

from dataclasses import dataclass

import gymnasium as gym
import numpy as np

from ..config import ConfigBase, check_range
from ..durations import DurationSpec, action_bounds, parse_action
from .smdp import FiniteSMDP


@dataclass(frozen=True)
class SMDPEnvConfig(ConfigBase):
    """A seeded random SMDP (:meth:`FiniteSMDP.random`) as an environment.

    Parameters
    ----------
    n_states, n_actions, n_durations : int
        ``S``, ``A`` and ``K`` (durations ``1 .. K`` time units).
    mdp_seed : int
        Seed of the SMDP itself (transitions and rewards), separate from the episode seeds.
    concentration : float
        Dirichlet concentration of the transition rows (small: nearly deterministic).
    unit : float
        Seconds per time unit.
    episode_decisions : int
        Decisions before truncation.
    """

    n_states: int = 4
    n_actions: int = 2
    n_durations: int = 3
    mdp_seed: int = 0
    concentration: float = 1.0
    unit: float = 0.05
    episode_decisions: int = 50

    def __post_init__(self) -> None:
        self._coerce_fields()
        check_range("n_states", self.n_states, ge=1, le=1000)
        check_range("n_actions", self.n_actions, ge=1, le=100)
        check_range("n_durations", self.n_durations, ge=2, le=100)
        check_range("mdp_seed", self.mdp_seed, ge=0)
        check_range("concentration", self.concentration, gt=0)
        check_range("unit", self.unit, gt=0)
        check_range("episode_decisions", self.episode_decisions, ge=1)

    def mdp(self) -> FiniteSMDP:
        return FiniteSMDP.random(self.n_states, self.n_actions, tuple(range(1, self.n_durations + 1)),
                                 seed=self.mdp_seed, concentration=self.concentration)


def action_centres(n_actions: int) -> np.ndarray:
    """The control at the centre of each discrete action's bin of ``[-1, 1]``."""
    return -1.0 + (2.0 * np.arange(n_actions) + 1.0) / n_actions


def action_index(u: float, n_actions: int) -> int:
    """The discrete action of control ``u`` (clipped to [-1, 1])."""
    return int(min(np.floor((np.clip(u, -1.0, 1.0) + 1.0) * n_actions / 2.0), n_actions - 1))


class SMDPEnv(gym.Env):
    """The SMDP of an :class:`SMDPEnvConfig` (keywords as its fields), stepped by the library's agents.

    ``fixed_rate_hz`` (a fixed-rate agent) holds every decision for that rate's duration, which must
    be a whole number of units in ``1 .. K``. ``duration_action="normalised"`` takes D in [-1, 1].
    """

    metadata = {"render_modes": []}

    def __init__(self, fixed_rate_hz: float | None = None, duration_action: str = "seconds", option=None,
                 **config) -> None:
        if option is not None:
            raise ValueError("option: the finite SMDP has discrete actions; options (CTCO) do not apply to it")
        self.config = SMDPEnvConfig.from_dict(config, "env")
        c = self.config
        self.mdp = c.mdp()
        self.durations = DurationSpec(c.unit, c.n_durations * c.unit, c.unit,
                                      None if fixed_rate_hz is None else 1.0 / fixed_rate_hz)
        self.duration_action = duration_action
        self.action_space = gym.spaces.Box(*action_bounds(self.durations, 1, duration_action), dtype=np.float32)
        self.observation_space = gym.spaces.Box(0.0, 1.0, (c.n_states,), np.float32)
        self.state, self.t, self.k = 0, 0.0, 0
        self._needs_reset = True

    def one_hot(self, s: int) -> np.ndarray:
        o = np.zeros(self.config.n_states, np.float32)
        o[s] = 1.0
        return o

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.state = int(self.np_random.integers(self.config.n_states))
        self.t, self.k, self._needs_reset = 0.0, 0, False
        return self.one_hot(self.state), {"duration": 0.0, "sim_time": 0.0, "success": False, "state": self.state}

    def step(self, action):
        if self._needs_reset:
            raise RuntimeError("step() called before reset() or after the episode ended; call reset() first")
        a, requested, n, d = parse_action(action, self.action_space.shape, self.durations, self.duration_action)
        ai, ki = action_index(float(a[0]), self.config.n_actions), n - 1
        s = self.state
        reward = float(self.mdp.r_task[s, ai, ki])
        self.state = int(self.np_random.choice(self.config.n_states, p=self.mdp.P[s, ai, ki]))
        self.t += d
        self.k += 1
        truncated = self.k >= self.config.episode_decisions
        self._needs_reset = truncated
        info = {"duration": d, "sim_time": self.t, "success": False, "state": self.state, "action_index": ai,
                "duration_units": n}
        if requested is not None:
            info["requested_duration"] = requested
        return self.one_hot(self.state), reward, False, truncated, info
