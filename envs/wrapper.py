"""Elastic time steps for any fixed-step Gymnasium environment with continuous controls.

The base environment advances by one period ``dt`` per ``step`` (``env.unwrapped.dt`` for
Gymnasium's MuJoCo tasks and its classic-control ``Pendulum-v1``, or given). The action is the
control normalised to [-1, 1] per entry (mapped affinely onto the base action bounds,
``u = low + (high - low) (y + 1) / 2``, as the library's agents act in [-1, 1]) followed by the
duration. A decision ``(y, D)`` holds the control ``u`` for

    k = clip(round(D / dt), n_min, n_max)

base steps, ``n_min = d_min / dt``, ``n_max = d_max / dt``, and its reward is the sum of the
``k`` base rewards. A termination or truncation of the base environment *inside* a hold ends
the hold there: the decision then lasts ``m <= k`` base steps and ``info["duration"] = m dt``.

``info`` follows the library's contract (:mod:`lyap_rl.durations`): ``duration`` (executed,
s), ``requested_duration`` (s, before quantisation and clipping), ``base_steps``, ``sim_time``
(s since the reset), ``terminated`` / ``truncated`` (kept apart, as Gymnasium does),
``substep_rewards`` and ``substep_durations`` (one entry per base step: CTCO's option reward
integrates them) and, when the base environment reports one (``is_success`` or ``success``),
``success``. The base step's own ``info`` entries are passed on beside them.

A fixed-rate mode (``fixed_rate_hz``) drops the duration from the action, so SAC at a fixed
rate meets the elastic methods on the same task; an ``option``
(:class:`~lyap_rl.options.OptionSpec`) makes each decision a time-varying control (CTCO),
re-evaluated every ``option.substep`` base steps.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Any

import gymnasium as gym
import numpy as np

from lyap_rl.configbase import ConfigBase, check_range
from lyap_rl.durations import DURATION_ACTIONS, DurationSpec, parse_action
from lyap_rl.options import OptionSpec

WRAPPER_KEYS = ("d_min", "d_max", "dt")
DEFAULT_HOLD_STEPS = 10  # d_max = 10 dt when none is given, as for the dm_control suite tasks


def _whole_multiple(name: str, value: float, dt: float, what: str = "") -> int:
    ratio = value / dt
    if round(ratio) < 1 or abs(ratio - round(ratio)) > 1e-6 * max(1.0, ratio):
        raise ValueError(f"{name}{what} must be a whole multiple (>= 1) of dt={dt} s (the base env's period), "
                         f"got {value} s ({ratio:.6g} periods)")
    return int(round(ratio))


@dataclass(frozen=True)
class ElasticTimeStepConfig(ConfigBase):
    """The wrapper's settings (the keys ``d_min``, ``d_max``, ``dt`` of an ``env`` config section).

    Parameters
    ----------
    d_min, d_max : float or None
        Shortest and longest hold (s), whole multiples of ``dt``; default ``dt`` and ``10 dt``.
    dt : float or None
        The base environment's period (s); default ``env.unwrapped.dt``.
    """

    d_min: float | None = None
    d_max: float | None = None
    dt: float | None = None

    def __post_init__(self) -> None:
        self._coerce_fields()
        for name in WRAPPER_KEYS:
            if getattr(self, name) is not None:
                check_range(name, getattr(self, name), gt=0)

    def resolve(self, env: gym.Env) -> DurationSpec:
        """The :class:`DurationSpec` of these settings on ``env`` (its period when ``dt`` is None)."""
        dt = self.dt
        if dt is None:
            dt = getattr(env.unwrapped, "dt", None)
            if isinstance(dt, bool) or not isinstance(dt, (int, float)) or not math.isfinite(dt) or dt <= 0:
                raise ValueError(f"dt: {type(env.unwrapped).__name__} has no fixed period (env.unwrapped.dt); "
                                 "give dt, the seconds one base step lasts")
            dt = float(dt)
        d_min = dt if self.d_min is None else self.d_min
        d_max = DEFAULT_HOLD_STEPS * dt if self.d_max is None else self.d_max
        n_min, n_max = _whole_multiple("d_min", d_min, dt), _whole_multiple("d_max", d_max, dt)
        if n_max <= n_min:
            raise ValueError(f"d_max must be greater than d_min={d_min} s, got {d_max}")
        return DurationSpec(n_min * dt, n_max * dt, dt)


def _control_space(env: gym.Env) -> gym.spaces.Box:
    space = env.action_space
    if not isinstance(space, gym.spaces.Box):
        raise ValueError(f"env.action_space must be a Box (continuous controls), got {space}")
    if len(space.shape) != 1:
        raise ValueError(f"env.action_space must be a flat Box (one control vector), got shape {space.shape}")
    if not (np.all(np.isfinite(space.low)) and np.all(np.isfinite(space.high))):
        raise ValueError(f"env.action_space must have finite bounds (the policy's controls are scaled to them), "
                         f"got {space}")
    return space


class ElasticTimeStep(gym.Env):
    """A fixed-step Gymnasium env whose action also chooses how long to hold the control.

    Parameters
    ----------
    env
        The base environment: a ``Box`` action space with finite bounds, one ``step`` per period. Its
        controls are the action's first entries, normalised to [-1, 1] (:meth:`to_control`).
    d_min, d_max, dt
        See :class:`ElasticTimeStepConfig`.
    fixed_rate_hz
        Hold every control ``1 / fixed_rate_hz`` s (a whole number of periods); the action is then the
        control alone.
    duration_action
        ``"normalised"`` (default: the duration entry lies in [-1, 1] and maps linearly onto
        ``[d_min, d_max]``, what third-party agents expect) or ``"seconds"`` (the library's trainer).
    option
        Each decision is an option: the action is its parameters ``z`` in [-1, 1]^z_dim, then the
        duration; the control changes every ``option.substep`` base steps.

    Attributes
    ----------
    durations : DurationSpec
        The admissible holds (``physics_dt`` is the base period).

    Examples
    --------
    >>> import gymnasium as gym
    >>> import numpy as np
    >>> from lyap_rl.envs import ElasticTimeStep
    >>> env = ElasticTimeStep(gym.make("Pendulum-v1"), d_max=0.25)  # holds of 1 to 5 periods of 0.05 s
    >>> env.action_space
    Box(-1.0, 1.0, (2,), float32)
    >>> obs, info = env.reset(seed=0)
    >>> obs, reward, terminated, truncated, info = env.step(np.array([0.5, 1.0]))  # torque 1.0, hold d_max
    >>> info["duration"]
    0.25
    """

    def __init__(self, env: gym.Env, *, d_min: float | None = None, d_max: float | None = None,
                 dt: float | None = None, fixed_rate_hz: float | None = None, duration_action: str = "normalised",
                 option: OptionSpec | dict | None = None) -> None:
        if not isinstance(env, gym.Env):
            raise ValueError(f"env must be a gymnasium.Env, got {type(env).__name__}")
        if hasattr(env.unwrapped, "durations"):
            raise ValueError(f"env: {type(env.unwrapped).__name__} already has elastic time steps "
                             "(env.unwrapped.durations); use it as it is")
        if duration_action not in DURATION_ACTIONS:
            raise ValueError(f"duration_action must be one of {DURATION_ACTIONS}, got {duration_action!r}")
        ctrl = _control_space(env)
        spec = ElasticTimeStepConfig(d_min, d_max, dt).resolve(env)
        if fixed_rate_hz is not None:
            check_range("fixed_rate_hz", fixed_rate_hz, gt=0)
            n = _whole_multiple("fixed_rate_hz", 1.0 / fixed_rate_hz, spec.physics_dt, ": its hold 1 / fixed_rate_hz")
            if not spec.n_min <= n <= spec.n_max:
                raise ValueError(f"fixed_rate_hz: its hold 1 / fixed_rate_hz = {1.0 / fixed_rate_hz} s must lie in "
                                 f"[d_min, d_max] = [{spec.d_min}, {spec.d_max}] s")
            spec = DurationSpec(spec.d_min, spec.d_max, spec.physics_dt, n * spec.physics_dt)
        self.option = OptionSpec.from_dict(option, "option") if isinstance(option, dict) else option
        self._elastic = spec.fixed_duration is None
        if self.option is not None and not self._elastic:
            raise ValueError("option: an option chooses its duration; it needs elastic durations (no fixed_rate_hz)")
        self.env = env
        self.durations = spec
        self.duration_action = duration_action
        self._ctrl_low = np.asarray(ctrl.low, np.float64)
        self._ctrl_high = np.asarray(ctrl.high, np.float64)
        self._ctrl_dtype = ctrl.dtype
        n_ctrl = ctrl.shape[0] if self.option is None else self.option.z_dim(ctrl.shape[0])
        lo, hi = -np.ones(n_ctrl), np.ones(n_ctrl)
        if self._elastic:
            normalised = duration_action == "normalised"
            lo = np.append(lo, -1.0 if normalised else spec.d_min)
            hi = np.append(hi, 1.0 if normalised else spec.d_max)
        self.action_space = gym.spaces.Box(lo.astype(np.float32), hi.astype(np.float32), dtype=np.float32)
        base_obs = env.observation_space
        # a Dict (or any non-Box) observation is flattened, as Gymnasium's FlattenObservation does
        self._flatten = not isinstance(base_obs, gym.spaces.Box)
        self.base_observation_space = base_obs
        self.observation_space = gym.spaces.flatten_space(base_obs) if self._flatten else base_obs
        self.metadata = dict(getattr(env, "metadata", {}))
        self.render_mode = getattr(env, "render_mode", None)
        self.sim_time = 0.0
        self._base_steps = 0  # base steps this episode: sim_time is their count times dt, not a running float sum
        self._needs_reset = True

    # -- the contract ------------------------------------------------------------
    def observation(self, obs: Any) -> np.ndarray:
        """The wrapped observation of a base observation (flattened when the base space is not a Box)."""
        return gym.spaces.flatten(self.base_observation_space, obs) if self._flatten else obs

    def to_control(self, y: np.ndarray) -> np.ndarray:
        """The base env's control of a normalised one: ``low + (high - low) (clip(y, -1, 1) + 1) / 2``."""
        y = np.clip(np.asarray(y, np.float64), -1.0, 1.0)
        return self._ctrl_low + (self._ctrl_high - self._ctrl_low) * (y + 1.0) / 2.0

    def hold_controls(self, action: np.ndarray) -> tuple[np.ndarray, float | None, int]:
        """The base env's controls of a decision, one row per base step, with its requested duration (s, None
        at a fixed rate) and its number of base steps ``k`` (:meth:`DurationSpec.quantise`)."""
        a, requested, n, _ = parse_action(action, self.action_space.shape, self.durations, self.duration_action)
        if self.option is None:
            ctrl = self.to_control(a[:-1] if self._elastic else a)
            return np.repeat(ctrl[None, :], n, axis=0), requested, n
        seg = self.option.segments(n)
        controls = self.option.controls(a[:-1], self._ctrl_low, self._ctrl_high, seg)
        return np.repeat(controls, seg, axis=0), requested, n

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        obs, info = self.env.reset(seed=seed, options=options)
        self.sim_time = 0.0
        self._base_steps = 0
        self._needs_reset = False
        return self.observation(obs), {**info, "duration": 0.0, "sim_time": 0.0}

    def step(self, action: np.ndarray):
        """Hold the decision's control for its duration, or until the base env ends the episode."""
        if self._needs_reset:
            raise RuntimeError("step() called before reset() or after the episode ended; call reset() first")
        controls, requested, _ = self.hold_controls(action)
        dt = self.durations.physics_dt
        rewards: list[float] = []
        terminated = truncated = False
        info: dict[str, Any] = {}
        obs = None
        for u in controls:
            obs, r, terminated, truncated, info = self.env.step(u.astype(self._ctrl_dtype))
            rewards.append(float(r))
            if terminated or truncated:
                break
        m = len(rewards)
        duration = m * dt
        # n dt rounded once, so equal episodes have equal times (a sum of 1,000 holds of 0.01 s is not 10.0)
        self._base_steps += m
        self.sim_time = self._base_steps * dt
        self._needs_reset = bool(terminated or truncated)
        out = {**info, "duration": duration, "requested_duration": duration if requested is None else requested,
               "base_steps": m, "sim_time": self.sim_time, "terminated": bool(terminated),
               "truncated": bool(truncated), "substep_rewards": np.array(rewards),
               "substep_durations": np.full(m, dt)}
        for key in ("is_success", "success"):
            if key in info:
                out["success"] = bool(info[key])
                break
        return self.observation(obs), float(sum(rewards)), bool(terminated), bool(truncated), out

    def render(self):
        return self.env.render()

    def close(self) -> None:
        self.env.close()
