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
