"""Gymnasium adapter for elastic dm_env environments.

Observation dicts are flattened (keys in sorted order, each raveled) into one
float32 vector. The action is the control followed, in elastic mode, by the
duration: with ``duration_action="normalised"`` (default, what third-party
agents expect) it lies in [-1, 1] and maps linearly onto ``[d_min, d_max]``;
with ``"seconds"`` it is the duration itself. ``info`` carries ``duration``
(executed, seconds), ``sim_time``, ``progress`` and ``lap_completed`` (racing).
"""

from __future__ import annotations

from typing import Any, Callable

import gymnasium as gym
import numpy as np

from lyap_rl.durations import to_seconds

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
                 render_mode: str | None = None) -> None:
        if duration_action not in ("normalised", "seconds"):
            raise ValueError(f"duration_action must be 'normalised' or 'seconds', got {duration_action!r}")
        self.env = factory(None)
        self.duration_action = duration_action
        self.render_mode = render_mode
        spec = self.env.action_spec()
        lo, hi = np.array(spec.minimum, np.float64), np.array(spec.maximum, np.float64)
        self._elastic = self.env.durations.fixed is None
        if self._elastic and duration_action == "normalised":
            lo[-1], hi[-1] = -1.0, 1.0
        self.action_space = gym.spaces.Box(lo.astype(np.float32), hi.astype(np.float32), dtype=np.float32)
        obs_dim = sum(int(np.prod(s.shape)) for s in self.env.observation_spec().values())
        self.observation_space = gym.spaces.Box(-np.inf, np.inf, (obs_dim,), dtype=np.float32)

    @property
    def durations(self):
        """The wrapped environment's :class:`DurationSpec`."""
        return self.env.durations

    def to_env_action(self, action: np.ndarray) -> np.ndarray:
        """Map a Gymnasium action onto the dm_env action (duration in seconds)."""
        a = np.asarray(action, dtype=np.float64).copy()
        if self._elastic and self.duration_action == "normalised":
            if not np.isfinite(a[-1]):
                raise ValueError(f"action must be finite, got {a}")
            u = np.clip(a[-1], -1.0, 1.0)
            d = self.env.durations
            a[-1] = to_seconds(u, d.d_min, d.d_max)
        return a

    def reset(self, *, seed: int | None = None, options: dict | None = None):
        super().reset(seed=seed)
        if seed is not None:
            self.env.seed(seed)
        ts = self.env.reset()
        return flatten_observation(ts.observation), dict(self.env.info)

    def step(self, action: np.ndarray):
        ts = self.env.step(self.to_env_action(action))
        info = dict(self.env.info)
        terminated = bool(ts.last() and info.get("terminated", False))
        truncated = bool(ts.last() and not terminated)
        return flatten_observation(ts.observation), float(ts.reward), terminated, truncated, info

    def render(self):
        return self.env.physics.render(height=240, width=320, camera_id=0)

    def close(self) -> None:
        pass


def _racing_factory(**cfg: Any) -> Callable[[int | None], ElasticEnvironment]:
    def make(seed: int | None) -> ElasticEnvironment:
        from .racing import RacingConfig, make_racing

        return make_racing(RacingConfig(**cfg), seed=seed)

    return make


def _suite_factory(name: str, **kw: Any) -> Callable[[int | None], ElasticEnvironment]:
    def make(seed: int | None) -> ElasticEnvironment:
        from .elastic import elastic_suite

        return elastic_suite(name, seed=seed, **kw)

    return make


def make_racing_gym(duration_action: str = "normalised", render_mode: str | None = None, **config: Any) -> GymElasticEnv:
    """Gymnasium racing env; ``config`` goes to :class:`RacingConfig`."""
    return GymElasticEnv(_racing_factory(**config), duration_action, render_mode)


def make_suite_gym(name: str, duration_action: str = "normalised", render_mode: str | None = None, **kw: Any) -> GymElasticEnv:
    """Gymnasium view of an elastic dm_control suite task."""
    return GymElasticEnv(_suite_factory(name, **kw), duration_action, render_mode)


GYM_IDS = {
    "lyap_rl/Racing-v0": ("make_racing_gym", {}),
    "lyap_rl/RacingFixed20Hz-v0": ("make_racing_gym", {"fixed_rate_hz": 20.0}),
    "lyap_rl/ElasticCartpoleSwingup-v0": ("make_suite_gym", {"name": "cartpole_swingup"}),
    "lyap_rl/ElasticReacherEasy-v0": ("make_suite_gym", {"name": "reacher_easy"}),
    "lyap_rl/ElasticCheetahRun-v0": ("make_suite_gym", {"name": "cheetah_run"}),
}


def register_all() -> None:
    """Register the Gymnasium ids in ``GYM_IDS`` (idempotent)."""
    for env_id, (fn, kwargs) in GYM_IDS.items():
        if env_id not in gym.registry:
            gym.register(env_id, entry_point=f"{__name__}:{fn}", kwargs=kwargs, disable_env_checker=True)
