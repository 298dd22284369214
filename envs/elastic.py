"""Elastic-time-step environments in the dm_env interface.

An elastic environment's action is the control vector followed by a duration
``D``. One decision holds the control for ``D`` seconds of simulated time,
quantised to ``n = round(D / physics_dt)`` physics steps and clipped to
``[D_min, D_max]``; the *executed* duration ``n * physics_dt`` is what is
reported (``env.info["duration"]``) and what a learner must store.

Two stepping modes share this class:

* an :class:`ElasticTask` (the racing task) is advanced by one ``physics.step(n)``
  call per control segment and scores the whole hold itself, through the hooks
  that class declares;
* any other dm_control task (the suite) is advanced physics step by physics
  step and its reward is summed over the hold; ``info["reward_per_second"]``
  is that sum divided by ``D``.

``terminated`` and ``truncated`` stay separate: a task termination ends the
episode with discount 0; the time limit (in simulated seconds) and a diverging
simulation end it with discount 1 (``info["truncated"]``).
"""

from __future__ import annotations

import abc
import math
from dataclasses import dataclass
from typing import Any

import dm_env
import mujoco
import numpy as np
from dm_control.rl import control
from dm_control.suite import base
from dm_env import specs

from lyap_rl.configbase import ConfigBase, check_range
from lyap_rl.durations import DurationSpec

from .registry import SUITE_TASKS


class ElasticTask(base.Task, abc.ABC):
    """A dm_control task that scores a whole hold itself, as :class:`ElasticEnvironment` steps it.

    One decision holds control segments ``(u_k, m_k)`` (one segment for a plain action, several for an
    option), ``m_k`` physics steps each. For each segment the environment calls, in this order:

    1. ``before_step(u_k, physics)`` (dm_control's hook): apply the control;
    2. ``watch_physics_steps(physics)``: True to follow the segment step by step, and then
       ``physics_step_done(physics, dt)`` after each of its physics steps (the racing task watches the
       finish line); otherwise the segment is one ``physics.step(m_k)``, bitwise the same;
    3. for every segment but the last, ``advance(physics, m_k dt)``, whose return is the segment's reward;
    4. after the last segment, ``end_hold(physics, hold, last)``, with the hold's executed duration and
       the last segment's, in seconds; ``get_reward(physics)`` then gives the last segment's reward.

    ``episode_info()`` adds entries to the environment's ``info`` after each reset and each hold.
    """

    def watch_physics_steps(self, physics: Any) -> bool:
        """Whether to follow the coming segment physics step by step (default: never)."""
        return False

    def physics_step_done(self, physics: Any, dt: float) -> None:
        """After one physics step of a watched segment."""

    @abc.abstractmethod
    def advance(self, physics: Any, seconds: float) -> float:
        """Account ``seconds`` of the hold just simulated; returns the reward they earned."""

    @abc.abstractmethod
    def end_hold(self, physics: Any, hold: float, last: float) -> None:
        """The end of a hold of ``hold`` seconds whose last segment lasted ``last`` seconds."""

    def after_step(self, physics: Any) -> None:  # dm_control's per-physics-step hook: not how a hold ends
        raise TypeError(f"{type(self).__name__} is an ElasticTask: ElasticEnvironment ends a hold with end_hold")

    def episode_info(self) -> dict[str, Any]:
        """Entries of ``info`` (e.g. the lap, for racing); none by default."""
        return {}


class ElasticEnvironment(dm_env.Environment):
    """dm_env environment holding each action for an agent-chosen duration.

    Parameters
    ----------
    physics, task
        A dm_control ``Physics`` and ``Task``.
    durations
        The admissible durations; with ``durations.fixed_duration`` set, the action has no
        duration entry.
    time_limit : float
        Episode length limit in simulated seconds (truncation).
    random_state : int or numpy RandomState, optional
        Seeds the task's ``random`` (initial states), as in dm_control.
    cut_at_limit : bool
        End the hold that reaches ``time_limit`` there: it runs ``min(n, n_left)`` physics steps, with
        ``n_left = round((time_limit - t) / dt)`` (so it may be shorter than ``d_min``), and
        ``info["duration"]`` is the time held. Every episode then lasts ``time_limit`` seconds at most, as
        a fixed-rate one does and as a Gymnasium ``TimeLimit`` ends a wrapped task's, so returns compare at
        equal time. :func:`elastic_suite` sets it; False (the default) lets the last hold run to its end
        (up to ``d_max`` past the limit), which the registered racing and point-mass tasks keep.
    """

    def __init__(
        self,
        physics: Any,
        task: Any,
        durations: DurationSpec,
        time_limit: float,
        *,
        random_state: int | np.random.RandomState | None = None,
        cut_at_limit: bool = False,
    ) -> None:
        if not time_limit > 0:
            raise ValueError(f"time_limit must be > 0 seconds, got {time_limit}")
        if abs(physics.timestep() - durations.physics_dt) > 1e-9 * durations.physics_dt:
            raise ValueError(
                f"physics_dt={durations.physics_dt} differs from the model timestep {physics.timestep()}"
            )
        self._physics = physics
        self._task = task
        self.durations = durations
        self.time_limit = float(time_limit)
        self._native = isinstance(task, ElasticTask)
        self.cut_at_limit = bool(cut_at_limit)
        if random_state is not None:
            self.seed(random_state)
        self._ctrl_spec = task.action_spec(physics)
        self._action_spec: specs.BoundedArray | None = None  # built on first use, then reused every step
        self.sim_time = 0.0
        self._physics_steps = 0  # this episode's: sim_time is their count times dt, not a running float sum
        self.decisions = 0
        self.info: dict[str, Any] = {}
        self._reset_next = True

    # -- seeding ---------------------------------------------------------------
    def seed(self, seed: int | np.random.RandomState) -> None:
        """Reseed the task's random state (initial-state noise)."""
        rs = seed if isinstance(seed, np.random.RandomState) else np.random.RandomState(int(seed))
        self._task._random = rs

    @property
    def physics(self) -> Any:
        return self._physics

    @property
    def task(self) -> Any:
        return self._task

    # -- dm_env API --------------------------------------------------------------
    def action_spec(self) -> specs.BoundedArray:
        # built once: rebuilding it cost about 70 us per step (a tenth of a racing decision)
        if self._action_spec is None:
            self._action_spec = self._build_action_spec()
        return self._action_spec

    def _build_action_spec(self) -> specs.BoundedArray:
        lo = np.asarray(self._ctrl_spec.minimum, dtype=np.float64) * np.ones(self._ctrl_spec.shape)
        hi = np.asarray(self._ctrl_spec.maximum, dtype=np.float64) * np.ones(self._ctrl_spec.shape)
        if self.durations.fixed_duration is None:
            lo = np.append(lo, self.durations.d_min)
            hi = np.append(hi, self.durations.d_max)
        return specs.BoundedArray(lo.shape, np.float64, lo, hi, name="action")

    def observation_spec(self) -> dict:
        try:
            return self._task.observation_spec(self._physics)
        except NotImplementedError:  # suite tasks: infer from an observation, as dm_control does
            obs = self._task.get_observation(self._physics)
            return {k: specs.Array(np.shape(v), np.asarray(v).dtype, k) for k, v in obs.items()}

    def reset(self) -> dm_env.TimeStep:
        self._reset_next = False
        self.sim_time = 0.0
        self._physics_steps = 0  # this episode's: sim_time is their count times dt, not a running float sum
        self.decisions = 0
        with self._physics.reset_context():
            self._task.initialize_episode(self._physics)
        self.info = {"duration": 0.0, "sim_time": 0.0, "truncated": False, "diverged": False, "success": False}
        self.info.update(getattr(self._task, "episode_info", lambda: {})())
        self._last_obs = self._task.get_observation(self._physics)
        return dm_env.restart(self._last_obs)

    def split_action(self, action: np.ndarray) -> tuple[np.ndarray, float]:
        """Validate an action; return the clipped control and the requested (unclipped) duration."""
        a = np.asarray(action, dtype=np.float64).reshape(-1)
        spec = self.action_spec()
        if a.shape != spec.shape:
            raise ValueError(f"action must have shape {spec.shape}, got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite, got {a}")
        if self.durations.fixed_duration is None:
            # the duration is reported as requested; DurationSpec.quantise clips it
            return np.clip(a[:-1], spec.minimum[:-1], spec.maximum[:-1]), float(a[-1])
        return np.clip(a, spec.minimum, spec.maximum), float(self.durations.fixed_duration)

    def step(self, action: np.ndarray) -> dm_env.TimeStep:
        """Hold the action's control for its duration (one ``physics.step(n)`` for native tasks)."""
        if self._reset_next:
            return self.reset()
        ctrl, requested = self.split_action(action)
        n, duration = self.durations.quantise(requested)
        return self._hold(ctrl[None, :], np.array([n]), duration, requested)

    def _cut(self, segments: np.ndarray) -> np.ndarray:
        """``segments`` (physics steps per segment) ended at the time limit (:attr:`cut_at_limit`)."""
        left = max(1, int(round((self.time_limit - self.sim_time) / self.durations.physics_dt)))
        if int(segments.sum()) <= left:
            return segments
        ends = np.minimum(np.cumsum(segments), left)
        cut = np.diff(ends, prepend=0)
        return cut[cut > 0]

    def step_segments(self, controls: np.ndarray, requested: float, segments: np.ndarray) -> dm_env.TimeStep:
        """Hold a time-varying control: ``controls[k]`` for ``segments[k]`` physics steps (an option).

        ``requested`` is the requested duration (s); ``segments`` must add up to the physics steps it
        quantises to (:meth:`DurationSpec.quantise`). ``info["substep_rewards"]`` and
        ``info["substep_durations"]`` give each segment's reward and length; they add up to the
        decision's reward and duration.
        """
        if self._reset_next:
            return self.reset()
        if not math.isfinite(requested):
            raise ValueError(f"duration must be finite, got {requested}")
        n, duration = self.durations.quantise(requested)
        segments = np.asarray(segments, dtype=np.int64)
        if segments.ndim != 1 or np.any(segments < 1) or int(segments.sum()) != n:
            raise ValueError(f"segments must be positive physics-step counts adding up to {n}, got {segments}")
        spec = self._ctrl_spec
        c = np.asarray(controls, dtype=np.float64)
        if c.shape != (len(segments), int(np.prod(spec.shape))):
            raise ValueError(f"controls must have shape {(len(segments), int(np.prod(spec.shape)))}, got {c.shape}")
        if not np.all(np.isfinite(c)):
            raise ValueError("controls must be finite")
        c = np.clip(c, np.broadcast_to(spec.minimum, spec.shape), np.broadcast_to(spec.maximum, spec.shape))
        return self._hold(c, segments, duration, requested)

    def _hold(self, controls: np.ndarray, segments: np.ndarray, duration: float, requested: float) -> dm_env.TimeStep:
        if self.cut_at_limit and int((cut := self._cut(segments)).sum()) < int(segments.sum()):
            # the time limit ends this hold early
            controls, segments, duration = controls[:len(cut)], cut, float(cut.sum()) * self.durations.physics_dt
        diverged = False
        rewards = np.zeros(len(segments))
        dt = self.durations.physics_dt
        try:
            if self._native:
                # the task scores itself: after each segment but the last (advance), and at the end (end_hold)
                for k, (ctrl, m) in enumerate(zip(controls, segments)):
                    self._task.before_step(ctrl, self._physics)
                    if self._task.watch_physics_steps(self._physics):
                        # the task follows this segment step by step (racing: the finish line may be crossed
                        # here); m single steps are bitwise the same as one step(m), so the run is unchanged
                        for _ in range(int(m)):
                            self._physics.step(1)
                            self._task.physics_step_done(self._physics, dt)
                    else:
                        self._physics.step(int(m))
                    if k < len(segments) - 1:
                        rewards[k] = self._task.advance(self._physics, m * dt)
                self._task.end_hold(self._physics, duration, float(segments[-1] * dt))
                rewards[-1] = float(self._task.get_reward(self._physics))
            else:
                for k, (ctrl, m) in enumerate(zip(controls, segments)):
                    for _ in range(int(m)):
                        self._task.before_step(ctrl, self._physics)
                        self._physics.step()
                        self._task.after_step(self._physics)
                        rewards[k] += float(self._task.get_reward(self._physics))
        except control.PhysicsError:
            diverged = True
        if not diverged and not np.all(np.isfinite(self._physics.data.qpos)):
            diverged = True
        reward = float(rewards.sum())
        # n dt rounded once, so equal episodes have equal times (a sum of 1,000 holds of 0.01 s is not 10.0)
        self._physics_steps += int(segments.sum())
        self.sim_time = self._physics_steps * dt
        self.decisions += 1
        discount = None if diverged else self._task.get_termination(self._physics)
        truncated = discount is None and (diverged or self.sim_time >= self.time_limit - 1e-9)
        self.info = {
            "duration": duration,
            "requested_duration": requested,
            "physics_steps": int(segments.sum()),
            "sim_time": self.sim_time,
            "reward_per_second": reward / duration,
            "truncated": bool(truncated),
            "terminated": discount is not None,
            "diverged": diverged,
            "success": False,  # tasks with a goal (racing: the lap) report it in episode_info
        }
        self.info["substep_rewards"] = rewards
        self.info["substep_durations"] = segments * dt
        self.info.update(getattr(self._task, "episode_info", lambda: {})())
        if diverged:
            obs = self._last_obs
        else:
            obs = self._task.get_observation(self._physics)
            self._last_obs = obs
        if discount is not None:
            self._reset_next = True
            return dm_env.termination(reward, obs) if discount == 0 else dm_env.truncation(reward, obs, discount)
        if truncated:
            self._reset_next = True
            return dm_env.truncation(reward, obs)
        return dm_env.transition(reward, obs)

    def close(self) -> None:
        """Free the physics and its render contexts (idempotent)."""
        if not getattr(self, "_closed", False):
            self._closed = True
            self._physics.free()


@dataclass(frozen=True)
class SuiteConfig(ConfigBase):
    """Settings of an elastic suite task (the ``env`` config section); None means the suite's own value.

    Parameters
    ----------
    d_min, d_max : float or None
        Duration bounds (s); default the suite's control timestep and ten times it.
    time_limit : float or None
        Seconds per episode; default the suite's own limit.
    """

    d_min: float | None = None
    d_max: float | None = None
    time_limit: float | None = None

    def __post_init__(self) -> None:
        self._coerce_fields()
        for name in ("d_min", "d_max", "time_limit"):
            if getattr(self, name) is not None:
                check_range(name, getattr(self, name), gt=0)




def suite_task(domain: str, task: str | None = None) -> tuple[str, str]:
    """The dm_control suite pair ``(domain, task)``: given as such, or one registered name of
    ``SUITE_TASKS`` (e.g. ``"cartpole_swingup"``) as ``domain`` alone."""
    from dm_control import suite

    if task is None:
        if domain not in SUITE_TASKS:
            raise ValueError(f"name must be one of {sorted(SUITE_TASKS)}, or give a dm_control (domain, task) pair, "
                             f"got {domain!r}")
        return SUITE_TASKS[domain]
    if (domain, task) not in suite.ALL_TASKS:
        domains = sorted({d for d, _ in suite.ALL_TASKS})
        if domain not in domains:
            raise ValueError(f"domain must be a dm_control suite domain ({', '.join(domains)}), got {domain!r}")
        tasks = sorted(t for d, t in suite.ALL_TASKS if d == domain)
        raise ValueError(f"task must be one of the {domain} tasks ({', '.join(tasks)}), got {task!r}")
    return domain, task


def elastic_suite(
    domain: str,
    task: str | None = None,
    *,
    d_min: float | None = None,
    d_max: float | None = None,
    fixed_rate_hz: float | None = None,
    time_limit: float | None = None,
    seed: int | None = None,
) -> ElasticEnvironment:
    """Turn any dm_control suite task into an elastic-time-step environment.

    Parameters
    ----------
    domain, task
        A pair of ``dm_control.suite.ALL_TASKS`` (e.g. ``"finger", "spin"``), or one registered name of
        ``SUITE_TASKS`` (e.g. ``"cartpole_swingup"``) alone.
    d_min, d_max
        Duration bounds in seconds; default the suite's control timestep and ten
        times it.
    fixed_rate_hz
        Fixed control rate (Hz) instead of elastic durations.
    time_limit
        Seconds per episode; default the suite's own limit. The hold that reaches it ends there
        (``cut_at_limit``), so an elastic episode is as long as a fixed-rate one.
    seed
        Seeds the initial-state noise.

    Examples
    --------
    >>> import numpy as np
    >>> from lyap_rl.envs import elastic_suite
    >>> env = elastic_suite("cartpole", "balance", d_max=0.1, seed=0)
    >>> env.durations
    DurationSpec(d_min=0.01, d_max=0.1, physics_dt=0.01, fixed_duration=None)
    >>> sorted(env.reset().observation)
    ['position', 'velocity']
    >>> env.action_spec().shape  # the cart's force, then the hold in seconds
    (2,)
    >>> ts = env.step(np.array([0.0, 0.1]))
    """
    from dm_control import suite

    domain, task = suite_task(domain, task)
    SuiteConfig(d_min, d_max, time_limit)  # types and ranges, before the suite is loaded
    if fixed_rate_hz is not None:
        check_range("fixed_rate_hz", fixed_rate_hz, gt=0)
    base = suite.load(domain, task, task_kwargs={"random": seed})
    physics, t = base.physics, base.task
    dt = physics.timestep()
    control_dt = base.control_timestep()
    d_min = control_dt if d_min is None else d_min
    d_max = 10 * control_dt if d_max is None else d_max
    limit = base._step_limit * control_dt if time_limit is None else time_limit  # noqa: SLF001
    fixed = None if fixed_rate_hz is None else 1.0 / fixed_rate_hz
    # the last hold ends at the limit: an elastic episode lasts as long as the suite's own
    return ElasticEnvironment(physics, t, DurationSpec(d_min, d_max, dt, fixed), limit, cut_at_limit=True)


def disable_sensors(physics: Any, disabled: bool) -> None:
    """Switch MuJoCo sensor evaluation off (during holds) or on (for observing)."""
    flag = int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
    if disabled:
        physics.model.opt.disableflags |= flag
    else:
        physics.model.opt.disableflags &= ~flag
