"""The one registry of environments: names for the trainer and the CLI, Gymnasium ids, env configs.

Each :class:`EnvEntry` names a factory (``"module:callable"``, imported only when the env is
built, so listing or validating environments needs no simulator) that returns a Gymnasium env
whose action is the control followed, in elastic mode, by the duration, and whose
``env.unwrapped.durations`` is a :class:`~lyap_rl.durations.DurationSpec`. The CLI's
``--env`` choices, :func:`make_env` and the Gymnasium registration all read :data:`ENVS`.
"""

from __future__ import annotations

import importlib
from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym

from .durations import DurationSpec


@dataclass(frozen=True)
class EnvEntry:
    """One registered environment.

    Attributes
    ----------
    name
        Trainer / CLI name.
    gym_id
        Gymnasium id of the elastic variant (duration normalised to [-1, 1]).
    factory
        ``"module:callable"`` called as ``factory(duration_action=..., fixed_rate_hz=..., **kwargs, **config)``.
    config
        ``"module:Class"``: the typed configuration that validates an ``env`` config section.
    kwargs
        Fixed factory arguments (the suite task's name).
    gym_kwargs
        Extra arguments of the Gymnasium ids only.
    fixed_rate_ids
        Extra Gymnasium ids at a fixed control rate: ``{id: rate_hz}``.
    mujoco
        Whether building it needs MuJoCo.
    """

    name: str
    gym_id: str
    factory: str
    config: str
    kwargs: dict[str, Any] = field(default_factory=dict)
    gym_kwargs: dict[str, Any] = field(default_factory=dict)
    fixed_rate_ids: dict[str, float] = field(default_factory=dict)
    mujoco: bool = True


_GYM = "lyap_rl.envs.gym_adapter"
# dm_control suite tasks made elastic by lyap_rl.envs.elastic_suite: name -> (domain, task)
SUITE_TASKS: dict[str, tuple[str, str]] = {
    "cartpole_swingup": ("cartpole", "swingup"), "reacher_easy": ("reacher", "easy"),
    "reacher_hard": ("reacher", "hard"), "cheetah_run": ("cheetah", "run"),
    "pendulum_swingup": ("pendulum", "swingup"), "walker_walk": ("walker", "walk"),
}


def _suite_gym_id(name: str) -> str:
    return "lyap_rl/Elastic" + "".join(w.capitalize() for w in name.split("_")) + "-v0"


ENVS: dict[str, EnvEntry] = {
    e.name: e for e in [
        EnvEntry("racing", "lyap_rl/Racing-v0", f"{_GYM}:make_racing_gym", "lyap_rl.envs.racing:RacingConfig",
                 fixed_rate_ids={"lyap_rl/RacingFixed20Hz-v0": 20.0}),
        EnvEntry("point_mass", "lyap_rl/ElasticPointMass-v0", "lyap_rl.envs.point_mass:PointMassEnv",
                 "lyap_rl.envs.point_mass:PointMassConfig", gym_kwargs={"duration_action": "normalised"},
                 mujoco=False),
        EnvEntry("finite_smdp", "lyap_rl/FiniteSMDP-v0", "lyap_rl.verify.smdp_env:SMDPEnv",
                 "lyap_rl.verify.smdp_env:SMDPEnvConfig", gym_kwargs={"duration_action": "normalised"},
                 mujoco=False),
        *(EnvEntry(name, _suite_gym_id(name), f"{_GYM}:make_suite_gym", "lyap_rl.envs.elastic:SuiteConfig",
                   kwargs={"name": name}) for name in SUITE_TASKS),
    ]
}
ENV_NAMES = tuple(ENVS)


def resolve(path: str) -> Any:
    """Import ``"module:attribute"``."""
    module, _, attr = path.partition(":")
    return getattr(importlib.import_module(module), attr)


def env_entry(name: str) -> EnvEntry:
    if name not in ENVS:
        raise ValueError(f"env must be one of {list(ENV_NAMES)}, got {name!r}")
    return ENVS[name]


def validate_env_config(name: str, config: Any) -> dict[str, Any]:
    """Check an ``env`` config section for environment ``name``; returns its validated values.

    The control rate is not an environment setting here: a fixed-rate agent sets it
    (``algo.fixed_rate_hz``), an elastic agent chooses durations, so ``fixed_rate_hz`` is refused.
    """
    entry = env_entry(name)
    if not isinstance(config, dict):
        raise ValueError(f"env must be an object of {name} settings, got {config!r}")
    if "fixed_rate_hz" in config:
        raise ValueError("env.fixed_rate_hz: the control rate belongs to the algorithm (algo.fixed_rate_hz of "
                         "'sac'); elastic algorithms choose their durations")
    cfg = resolve(entry.config).from_dict(config, "env").to_dict()
    return {k: cfg[k] for k in config}


def make_env(name: str, *, fixed_rate_hz: float | None = None, option: Any = None, **config: Any) -> gym.Env:
    """Build environment ``name`` for the trainer (duration in seconds).

    Parameters
    ----------
    name
        One of ``ENV_NAMES``.
    fixed_rate_hz
        Fixed control rate (Hz) for fixed-rate agents; None for elastic durations.
    option
        An :class:`~lyap_rl.options.OptionSpec`: each decision is an option (a time-varying control
        over its hold, CTCO); None for a constant control per decision.
    config
        The environment's configuration (e.g. ``time_limit``), see :func:`validate_env_config`.

    Returns
    -------
    gymnasium.Env
        Its action is the control followed (elastic) by the duration in seconds;
        ``env.unwrapped.durations`` is the :class:`~lyap_rl.durations.DurationSpec`;
        ``info["duration"]`` is the executed duration.
    """
    entry = env_entry(name)
    extra = {} if option is None else {"option": option}
    return resolve(entry.factory)(duration_action="seconds", fixed_rate_hz=fixed_rate_hz, **extra, **entry.kwargs,
                                  **config)


def env_durations(env: gym.Env) -> DurationSpec:
    """The :class:`DurationSpec` of an environment built by :func:`make_env`."""
    return env.unwrapped.durations


def gym_ids() -> dict[str, tuple[str, dict[str, Any]]]:
    """Every Gymnasium id with its entry point and keyword arguments."""
    ids = {}
    for e in ENVS.values():
        ids[e.gym_id] = (e.factory, {**e.kwargs, **e.gym_kwargs})
        for gid, hz in e.fixed_rate_ids.items():
            ids[gid] = (e.factory, {**e.kwargs, **e.gym_kwargs, "fixed_rate_hz": hz})
    return ids


def register_gym_ids() -> None:
    """Register :func:`gym_ids` with Gymnasium (idempotent)."""
    for env_id, (entry_point, kwargs) in gym_ids().items():
        if env_id not in gym.registry:
            gym.register(env_id, entry_point=entry_point, kwargs=kwargs, disable_env_checker=True)
