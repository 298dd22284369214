"""Environment construction for the trainer (names -> Gymnasium envs with durations in seconds)."""

from __future__ import annotations

from typing import Any

import gymnasium as gym

ENV_NAMES = ("racing", "point_mass", "cartpole_swingup", "reacher_easy", "cheetah_run")


def make_env(name: str, *, rate_hz: float | None = None, **kwargs: Any) -> gym.Env:
    """Build environment ``name``.

    Parameters
    ----------
    name
        One of ``ENV_NAMES``.
    rate_hz
        Fixed control rate (Hz) for fixed-rate agents; None for elastic durations.
    kwargs
        Passed to the environment's configuration (e.g. ``time_limit``).

    Returns
    -------
    gymnasium.Env
        Its action is the control followed (elastic) by the duration in seconds;
        ``env.unwrapped.durations`` is the :class:`~lyap_rl.envs.DurationSpec`;
        ``info["duration"]`` is the executed duration.
    """
    from lyap_rl import envs

    if name == "racing":
        return envs.make_racing_gym(duration_action="seconds", fixed_rate_hz=rate_hz, **kwargs)
    if name == "point_mass":
        return envs.PointMassEnv(fixed_rate_hz=rate_hz, **kwargs)
    if name in ("cartpole_swingup", "reacher_easy", "cheetah_run"):
        fixed = None if rate_hz is None else 1.0 / rate_hz
        return envs.make_suite_gym(name, duration_action="seconds", fixed=fixed, **kwargs)
    raise ValueError(f"env must be one of {ENV_NAMES}, got {name!r}")


def env_durations(env: gym.Env):
    """The :class:`DurationSpec` of an environment built by :func:`make_env`."""
    return env.unwrapped.durations
