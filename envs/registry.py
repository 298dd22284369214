"""The registered tasks: each name's factory, configuration and Gymnasium ids.

The tasks declare themselves here, inside :mod:`lyap_rl.envs`, so the package needs nothing above it:
:mod:`lyap_rl.environments` (every way to name a task) reads this table, and importing
:mod:`lyap_rl.envs` registers its Gymnasium ids. Factories and configurations are ``"module:Class"``
strings, imported only when a task is built, so listing or validating the registered names needs no
simulator.
"""

from __future__ import annotations

from dataclasses import dataclass, field
from typing import Any

import gymnasium as gym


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
    success_noun
        What one success is called in reports (``"lap"`` on the racing task).
    laps
        A success is a lap of a track: the report adds the lap-time limit, the duration maps over the track,
        and ``lyap-rl evaluate --video`` renders it.
    """

    name: str
    gym_id: str
    factory: str
    config: str
    kwargs: dict[str, Any] = field(default_factory=dict)
    gym_kwargs: dict[str, Any] = field(default_factory=dict)
    fixed_rate_ids: dict[str, float] = field(default_factory=dict)
    mujoco: bool = True
    success_noun: str = "success"
    laps: bool = False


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
                 fixed_rate_ids={"lyap_rl/RacingFixed20Hz-v0": 20.0}, success_noun="lap", laps=True),
        EnvEntry("point_mass", "lyap_rl/ElasticPointMass-v0", "lyap_rl.envs.point_mass:PointMassEnv",
                 "lyap_rl.envs.point_mass:PointMassConfig", gym_kwargs={"duration_action": "normalised"},
                 mujoco=False),
        EnvEntry("finite_smdp", "lyap_rl/FiniteSMDP-v0", "lyap_rl.verify.smdp_env:SMDPEnv",
                 "lyap_rl.verify.smdp_env:SMDPEnvConfig", gym_kwargs={"duration_action": "normalised"},
                 mujoco=False),
        *(EnvEntry(name, _suite_gym_id(name), f"{_GYM}:make_suite_gym", "lyap_rl.envs.elastic:SuiteConfig",
                   kwargs={"domain": name}) for name in SUITE_TASKS),
    ]
}
ENV_NAMES = tuple(ENVS)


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


def task_traits(name: str) -> EnvEntry | None:
    """The registered entry of a task name (what the task declares of itself: :attr:`EnvEntry.success_noun`,
    :attr:`EnvEntry.laps`), or None for a task named otherwise (``gym:``, ``dmc:``, a factory)."""
    return ENVS.get(name) if isinstance(name, str) else None


def success_noun(name: str) -> str:
    """What one success of task ``name`` is called (``"success"`` unless its entry says otherwise)."""
    entry = task_traits(name)
    return entry.success_noun if entry is not None else "success"


def has_laps(name: str) -> bool:
    """Whether a success of task ``name`` is a lap of a track (:attr:`EnvEntry.laps`)."""
    entry = task_traits(name)
    return bool(entry is not None and entry.laps)
