"""Continuous-time tasks: a simulator that integrates for whatever duration the decision asks.

Many elastic-RL tasks have no base period: an ODE integrated by ``scipy.integrate.solve_ivp`` can be stepped for
any ``D``. Such a task speaks the library's **elastic protocol** itself, so nothing wraps it:

* its factory (a function or class) takes the keywords ``duration_action`` and ``fixed_rate_hz`` (the library
  passes them, as to its own registered tasks) and returns a ``gymnasium.Env``;
* ``env.unwrapped.durations`` is a :class:`~lyap_rl.durations.DurationSpec` whose ``physics_dt`` is the task's
  time *resolution* (the holds are its whole multiples in ``[d_min, d_max]``; the resolution is a choice, not a
  simulator step);
* the action is the controls in [-1, 1], then (elastic) the hold, in seconds (``duration_action="seconds"``) or in
  [-1, 1] (``"normalised"``); at a fixed rate the controls alone;
* ``step`` returns ``info["duration"]`` (the executed hold) and ``info["sim_time"]``, and ``info["success"]`` where the
  task has a goal.

Name the factory as any other, ``"package.module:function"`` (``lyap-rl train --env mypkg.tasks:make``), or pass it
as a callable; the library recognises the protocol by the factory's keywords. :class:`ContinuousTimeEnv` implements
it for an ODE: a subclass gives the vector field, the reward, the start and the end. :class:`NewtonianTarget` is an
example: a mass with quadratic drag pushed to a target, whose hold has no closed form.
"""

from __future__ import annotations

import abc
from dataclasses import dataclass

import gymnasium as gym
import numpy as np
from scipy.integrate import solve_ivp

from lyap_rl.configbase import ConfigBase, check_range
from lyap_rl.durations import DurationSpec, action_bounds, parse_action


class ContinuousTimeEnv(gym.Env, abc.ABC):
    """An elastic task integrated by ``solve_ivp`` over each hold (module docstring).

    A subclass defines :attr:`n_ctrl`, :attr:`obs_dim`, :meth:`initial_state`, :meth:`derivative` (with the control
    held), :meth:`reward`, :meth:`outcome` and :meth:`observe`.

    Parameters
    ----------
    d_min, d_max
        The shortest and longest hold (s), whole multiples of ``resolution``.
    resolution
        The holds' grid (s).
    fixed_rate_hz
        Hold every control ``1 / fixed_rate_hz`` s (a whole multiple of ``resolution``); the action is then the
        controls alone.
    time_limit
        Seconds per episode: the hold that reaches it ends there (truncation).
    duration_action
        ``"seconds"`` or ``"normalised"`` (module docstring).
    rtol, atol
        ``solve_ivp``'s tolerances.
    """

    metadata = {"render_modes": []}
    n_ctrl: int = 1
    obs_dim: int = 1

    def __init__(self, d_min: float, d_max: float, resolution: float = 1e-3, fixed_rate_hz: float | None = None,
                 time_limit: float = 10.0, duration_action: str = "seconds", rtol: float = 1e-8,
                 atol: float = 1e-10) -> None:
        check_range("time_limit", time_limit, gt=0)
        if fixed_rate_hz is not None:
            check_range("fixed_rate_hz", fixed_rate_hz, gt=0)
        self.durations = DurationSpec(d_min, d_max, resolution, None if fixed_rate_hz is None else 1 / fixed_rate_hz)
        self.time_limit, self.duration_action = float(time_limit), duration_action
        self.rtol, self.atol = float(rtol), float(atol)
        self.action_space = gym.spaces.Box(*action_bounds(self.durations, self.n_ctrl, duration_action),
                                           dtype=np.float32)
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (self.obs_dim,), np.float32)
        self.state = np.zeros(0)
        self.t = 0.0
        self._needs_reset = True

    # -- what a task defines --------------------------------------------------------------------------------------
    @abc.abstractmethod
    def initial_state(self, rng: np.random.Generator) -> np.ndarray:
        """The state an episode starts from."""

    @abc.abstractmethod
    def derivative(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``dx/dt`` with the control ``u`` (in [-1, 1]) held."""

    @abc.abstractmethod
    def reward(self, x: np.ndarray, u: np.ndarray, x_next: np.ndarray, duration: float) -> float:
        """The task reward of one hold from ``x`` to ``x_next``."""

    @abc.abstractmethod
    def outcome(self, x: np.ndarray) -> tuple[bool, bool]:
        """``(terminated, success)`` at state ``x``."""

    @abc.abstractmethod
    def observe(self, x: np.ndarray, t: float) -> np.ndarray:
        """The observation at state ``x`` and time ``t``."""

    # -- the protocol ---------------------------------------------------------------------------------------------
    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        self.state = np.asarray(self.initial_state(self.np_random), dtype=np.float64)
        self.t = 0.0
        self._needs_reset = False
        return self.observe(self.state, 0.0).astype(np.float32), {"duration": 0.0, "sim_time": 0.0, "success": False}

    def step(self, action):
        if self._needs_reset:
            raise RuntimeError("step() called before reset() or after the episode ended; call reset() first")
        a, requested, n, d = parse_action(action, self.action_space.shape, self.durations, self.duration_action)
        u = np.clip(a[: self.n_ctrl], -1.0, 1.0)
        d = min(d, self.time_limit - self.t)  # the hold that reaches the time limit ends there
        sol = solve_ivp(lambda t, x: self.derivative(self.t + t, x, u), (0.0, d), self.state, rtol=self.rtol,
                        atol=self.atol)
        if not sol.success:
            raise RuntimeError(f"solve_ivp failed over a hold of {d} s from {self.state}: {sol.message}")
        x_next = sol.y[:, -1]
        reward = float(self.reward(self.state, u, x_next, d))
        self.state, self.t = x_next, self.t + d
        terminated, success = self.outcome(x_next)
        truncated = not terminated and self.t >= self.time_limit - 1e-9
        self._needs_reset = terminated or truncated
        info = {"duration": d, "sim_time": self.t, "success": bool(success)}
        if requested is not None:
            info["requested_duration"] = requested
        return self.observe(x_next, self.t).astype(np.float32), reward, bool(terminated), bool(truncated), info


@dataclass(frozen=True)
class NewtonianConfig(ConfigBase):
    """Settings of :class:`NewtonianTarget` (the ``env`` config section of a run on it).

    Parameters
    ----------
    d_min, d_max, resolution
        The holds (s), whole multiples of ``resolution``.
    time_limit
        Seconds per episode.
    drag
        Quadratic drag coefficient ``k`` (1/m).
    """

    d_min: float = 0.02
    d_max: float = 0.5
    resolution: float = 0.001
    time_limit: float = 10.0
    drag: float = 0.5

    def __post_init__(self) -> None:
        self._coerce_fields()
        check_range("time_limit", self.time_limit, gt=0)
        check_range("drag", self.drag, ge=0)
        DurationSpec(self.d_min, self.d_max, self.resolution)


class NewtonianTarget(ContinuousTimeEnv):
    """A mass pushed to a target against quadratic drag, integrated by ``solve_ivp``:

    ``dx/dt = v``, ``dv/dt = u - k v |v|`` with the force ``u`` in [-1, 1] (m/s^2) held over the hold. The reward of
    a hold is the distance gained towards the target at 0, ``|x| - |x'|``, plus 10 when the mass is within 0.1 m of
    it at under 0.3 m/s (which ends the episode). Starts at ``|x_0|`` in [1, 3] m, at rest. Observation
    ``(x, v, t / time_limit)``.

    Parameters
    ----------
    d_min, d_max, resolution, time_limit, drag
        See :class:`NewtonianConfig`.
    fixed_rate_hz, duration_action
        See :class:`ContinuousTimeEnv`.

    Examples
    --------
    >>> import numpy as np
    >>> from lyap_rl.envs.continuous import NewtonianTarget
    >>> env = NewtonianTarget()
    >>> obs, info = env.reset(seed=0)
    >>> obs, reward, terminated, truncated, info = env.step(np.array([1.0, 0.237]))  # any hold: 0.237 s
    >>> round(info["duration"], 9)
    0.237
    """

    n_ctrl, obs_dim = 1, 3
    SUCCESS_BONUS = 10.0

    def __init__(self, d_min: float = 0.02, d_max: float = 0.5, resolution: float = 0.001, time_limit: float = 10.0,
                 drag: float = 0.5, fixed_rate_hz: float | None = None, duration_action: str = "seconds") -> None:
        cfg = NewtonianConfig(d_min, d_max, resolution, time_limit, drag)
        self.drag = cfg.drag
        super().__init__(cfg.d_min, cfg.d_max, cfg.resolution, fixed_rate_hz, cfg.time_limit, duration_action)

    def initial_state(self, rng: np.random.Generator) -> np.ndarray:
        return np.array([rng.uniform(1.0, 3.0) * rng.choice([-1.0, 1.0]), 0.0])

    def derivative(self, t: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        return np.array([x[1], u[0] - self.drag * x[1] * abs(x[1])])

    def reward(self, x: np.ndarray, u: np.ndarray, x_next: np.ndarray, duration: float) -> float:
        _, success = self.outcome(x_next)
        return abs(x[0]) - abs(x_next[0]) + (self.SUCCESS_BONUS if success else 0.0)

    def outcome(self, x: np.ndarray) -> tuple[bool, bool]:
        success = abs(x[0]) < 0.1 and abs(x[1]) < 0.3
        return success, success

    def observe(self, x: np.ndarray, t: float) -> np.ndarray:
        return np.array([x[0], x[1], t / self.time_limit])


def make_newtonian(duration_action: str = "seconds", fixed_rate_hz: float | None = None,
                   **config) -> NewtonianTarget:
    """The factory of :class:`NewtonianTarget` in the elastic protocol (its ``env`` settings: :class:`NewtonianConfig`):
    ``lyap-rl train --env lyap_rl.envs.continuous:make_newtonian``."""
    return NewtonianTarget(**NewtonianConfig.from_dict(config, "env").to_dict(), fixed_rate_hz=fixed_rate_hz,
                           duration_action=duration_action)


def is_elastic_factory(fn) -> bool:
    """Whether a factory speaks the elastic protocol: it takes ``duration_action`` and ``fixed_rate_hz``."""
    import inspect

    try:
        params = inspect.signature(fn).parameters
    except (TypeError, ValueError):
        return False
    return {"duration_action", "fixed_rate_hz"} <= set(params)


__all__ = ["ContinuousTimeEnv", "NewtonianConfig", "NewtonianTarget", "is_elastic_factory", "make_newtonian"]
