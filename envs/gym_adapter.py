"""Gymnasium adapter for elastic dm_env environments.

Observation dicts are flattened (keys in sorted order, each raveled) into one
float32 vector. The action is the control followed, in elastic mode, by the
duration: with ``duration_action="normalised"`` (default, what third-party
agents expect) it lies in [-1, 1] and maps linearly onto ``[d_min, d_max]``;
with ``"seconds"`` it is the duration itself. ``info`` carries ``duration``
(executed, seconds), ``requested_duration`` (seconds, before clipping), ``sim_time``,
``success``, and for racing ``progress`` and ``lap_completed``.

With ``option`` (an :class:`~lyap_rl.options.OptionSpec`) a decision is an option: the action is
the option's parameters ``z`` in [-1, 1]^z_dim followed by the duration, and the control varies
over the hold (:meth:`ElasticEnvironment.step_segments`); ``info["substep_rewards"]`` and
``info["substep_durations"]`` describe the hold's control segments.

As in Gymnasium, ``step`` after an episode ended (or before the first ``reset``) is an
error, not a silent reset.
"""

from __future__ import annotations

from typing import TYPE_CHECKING, Any, Callable

import gymnasium as gym
import numpy as np

from lyap_rl.durations import to_seconds
from lyap_rl.options import OptionSpec

if TYPE_CHECKING:  # the adapter module itself must import without MuJoCo (Gymnasium registration)
    from .elastic import ElasticEnvironment


def flatten_observation(obs: dict[str, np.ndarray]) -> np.ndarray:
    """Concatenate raveled observation entries in sorted key order (float32)."""
    return np.concatenate([np.asarray(obs[k], dtype=np.float32).ravel() for k in sorted(obs)])


class GymElasticEnv(gym.Env):
    """Gymnasium view of an :class:`ElasticEnvironment`.

    Parameters
    ----------
    factory
        Callable ``seed -> ElasticEnvironment`` building the wrapped env.
    duration_action
        ``"normalised"`` or ``"seconds"`` (see module docstring).
    """

    metadata = {"render_modes": ["rgb_array"], "render_fps": 30}

    def __init__(self, factory: Callable[[int | None], ElasticEnvironment], duration_action: str = "normalised",
                 render_mode: str | None = None, option: OptionSpec | dict | None = None) -> None:
        if duration_action not in ("normalised", "seconds"):
            raise ValueError(f"duration_action must be 'normalised' or 'seconds', got {duration_action!r}")
        self.option = OptionSpec.from_dict(option, "option") if isinstance(option, dict) else option
        self.env = factory(None)
        self.duration_action = duration_action
        self.render_mode = render_mode
        spec = self.env.action_spec()
        lo, hi = np.array(spec.minimum, np.float64), np.array(spec.maximum, np.float64)
        self._elastic = self.env.durations.fixed_duration is None
        if self.option is not None:
            if not self._elastic:
                raise ValueError("option: an option chooses its duration; it needs an elastic env (no fixed_rate_hz)")
            n_ctrl = len(lo) - 1
            self._ctrl_low, self._ctrl_high = lo[:-1].copy(), hi[:-1].copy()
            z = self.option.z_dim(n_ctrl)
            lo = np.concatenate([-np.ones(z), lo[-1:]])
            hi = np.concatenate([np.ones(z), hi[-1:]])
        if self._elastic and duration_action == "normalised":
            lo[-1], hi[-1] = -1.0, 1.0
        self.action_space = gym.spaces.Box(lo.astype(np.float32), hi.astype(np.float32), dtype=np.float32)
        obs_dim = sum(int(np.prod(s.shape)) for s in self.env.observation_spec().values())
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (obs_dim,), dtype=np.float32)
        self._needs_reset = True
        self._closed = False

    @property
    def durations(self):
        """The wrapped environment's :class:`DurationSpec`."""
        return self.env.durations

    def to_env_action(self, action: np.ndarray) -> tuple[np.ndarray, float | None]:
        """Map a Gymnasium action onto the dm_env action (duration in seconds).

        Returns the dm_env action and the requested duration in seconds before clipping
        (None at a fixed rate).
        """
        a = np.array(action, dtype=np.float64)
        if a.shape != self.action_space.shape:
            raise ValueError(f"action must have shape {self.action_space.shape}, got {a.shape}")
        if not np.all(np.isfinite(a)):
            raise ValueError(f"action must be finite, got {a}")
        if not self._elastic:
            return a, None
        d = self.env.durations
        if self.duration_action == "normalised":
            requested = float(to_seconds(a[-1], d.d_min, d.d_max))
            a[-1] = to_seconds(np.clip(a[-1], -1.0, 1.0), d.d_min, d.d_max)
        else:
            requested = float(a[-1])
        return a, requested

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self.env.seed(seed)
        if self._closed:
            raise RuntimeError("reset() on a closed environment")
        ts = self.env.reset()
        self._needs_reset = False
        return flatten_observation(ts.observation), dict(self.env.info)

    def step(self, action: np.ndarray):
        if self._needs_reset:
            raise RuntimeError("step() called before reset() or after the episode ended; call reset() first")
        env_action, requested = self.to_env_action(action)
        if self.option is None:
            ts = self.env.step(env_action)
        else:
            n, _ = self.env.durations.quantise(requested)
            seg = self.option.segments(n)
            controls = self.option.controls(env_action[:-1], self._ctrl_low, self._ctrl_high, seg)
            ts = self.env.step_segments(controls, requested, seg)
        info = dict(self.env.info)
        if requested is not None:
            info["requested_duration"] = requested
        terminated = bool(ts.last() and info.get("terminated", False))
        truncated = bool(ts.last() and not terminated)
        self._needs_reset = terminated or truncated
        return flatten_observation(ts.observation), float(ts.reward), terminated, truncated, info

    def render(self):
        return self.env.physics.render(height=240, width=320, camera_id=0)

    def close(self) -> None:
        """Free the physics and its render contexts (idempotent)."""
        if not self._closed:
            self._closed = True
            self.env.close()


def _racing_factory(**cfg: Any) -> Callable[[int | None], ElasticEnvironment]:
    from .racing import RacingConfig, make_racing

    config = RacingConfig(**cfg)  # validated once, before any physics is built

    def make(seed: int | None) -> ElasticEnvironment:
        return make_racing(config, seed=seed)

    return make


def _suite_factory(domain: str, task: str | None, **kw: Any) -> Callable[[int | None], ElasticEnvironment]:
    from .elastic import elastic_suite

    def make(seed: int | None) -> ElasticEnvironment:
        return elastic_suite(domain, task, seed=seed, **kw)

    return make


def make_racing_gym(duration_action: str = "normalised", render_mode: str | None = None,
                    option: OptionSpec | dict | None = None, **config: Any) -> GymElasticEnv:
    """Gymnasium racing env; ``config`` (``fixed_rate_hz`` included) goes to :class:`RacingConfig`."""
    return GymElasticEnv(_racing_factory(**config), duration_action, render_mode, option)


def make_suite_gym(domain: str, task: str | None = None, duration_action: str = "normalised",
                   render_mode: str | None = None, option: OptionSpec | dict | None = None, **kw: Any) -> GymElasticEnv:
    """Gymnasium view of an elastic dm_control suite task (a ``(domain, task)`` pair, or a registered name as
    ``domain``); ``kw`` goes to :func:`elastic_suite`."""
    return GymElasticEnv(_suite_factory(domain, task, **kw), duration_action, render_mode, option)
