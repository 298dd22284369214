"""lyap_rl.environments: one registry and one way to name an environment (registered, Gymnasium id, dm_control
pair, factory path, callable), its folder-safe name and its time limit."""

import math

import gymnasium as gym
import pytest

from lyap_rl.config import RunConfig
from lyap_rl.environments import ENV_NAMES, ENVS, env_slug, env_source, make_env
from lyap_rl.sweep import SweepConfig

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")


def test_one_registry_feeds_cli_gym_and_make_env():
    import gymnasium as gym

    import lyap_rl.envs  # noqa: F401  (importing it registers the Gymnasium ids)

    from lyap_rl.cli import build_parser

    action = next(a for a in build_parser()._subparsers._group_actions[0].choices["train"]._actions
                  if a.dest == "env")
    assert all(name in action.help for name in ENV_NAMES)  # --env takes any name; its help lists the registry
    for e in ENVS.values():
        assert e.gym_id in gym.registry
    for name in ENV_NAMES:  # every entry is reachable and builds
        env = make_env(name)
        env.reset(seed=0)
        assert env.unwrapped.durations.fixed_duration is None
        env.close()


def test_one_name_everywhere():
    assert env_source("racing").kind == "registered" and env_source("gym:Pendulum-v1").target == "Pendulum-v1"
    assert env_source("dmc:ball_in_cup-catch").target == ("ball_in_cup", "catch")
    path = "gymnasium.envs.classic_control.pendulum:PendulumEnv"
    assert env_source(path).kind == "factory"
    from gymnasium.envs.classic_control.pendulum import PendulumEnv

    assert env_source(PendulumEnv).name == path  # an importable callable is recorded by its path
    lam = env_source(lambda: gym.make("Pendulum-v1"))
    assert lam.kind == "callable" and not lam.recordable and lam.name.startswith("callable:")
    assert env_slug("gym:Pendulum-v1") == "gym_Pendulum-v1" and env_slug("racing") == "racing"
    rc = RunConfig.build("sac", path, {"env": {"g": 9.0, "d_max": 0.25}})
    assert rc.env_name == path and rc.env == {"g": 9.0, "d_max": 0.25}
    assert RunConfig.build("ctco", "gym:Pendulum-v1").algo.option_substep == 1  # the wrapper's preset
    assert RunConfig.build("ctco", "racing").algo.option_substep == 5
    sw = SweepConfig.from_dict({"algos": ["seac"], "envs": {"gym:Pendulum-v1": {"d_max": 0.25}, "dmc:finger-spin": {}},
                                "seeds": [0], "train": {"steps": 100}}, "t")
    assert [r.name for r in sw.runs()] == ["seac-gym_Pendulum-v1-s0", "seac-dmc_finger-spin-s0"]
    with pytest.raises(ValueError, match=r"envs: env must be a registered name"):
        SweepConfig.from_dict({"algos": ["seac"], "envs": ["nope"], "seeds": [0]}, "t")
    with pytest.raises(ValueError, match="would share run folder names"):
        SweepConfig.from_dict({"algos": ["seac"], "envs": ["gym:Pendulum-v1", "gym::Pendulum-v1"], "seeds": [0]}, "t")


@pytest.mark.parametrize("name", ["gym:Pendulum-v1", "dmc:ball_in_cup-catch", "pkg.mod:make_env", "a b/c\\d", "racing"])
def test_env_slug_is_folder_safe(name):
    slug = env_slug(name)
    assert slug and all(ch.isalnum() or ch in "_.-" for ch in slug)
    assert env_slug(slug) == slug  # a slug is its own slug


def test_time_limit_from_the_settings():
    from lyap_rl.envs.racing import RacingConfig

    assert env_source("racing").time_limit({}) == RacingConfig().time_limit
    assert env_source("racing").time_limit({"time_limit": 12.5}) == 12.5
    assert env_source("dmc:cartpole-swingup").time_limit({"time_limit": 7.0}) == 7.0
    assert math.isnan(env_source("gym:Pendulum-v1").time_limit({}))  # a wrapped env's limit is in base steps


def test_racing_behaviour_is_declared_by_the_task_not_tested_by_name():
    """What is special about racing (a success is a lap: its noun, the lap-time limit, the track's duration
    maps, the video) is its registry entry's; any other task reads as a task with successes."""
    from lyap_rl.envs.registry import ENVS, has_laps, success_noun

    assert (success_noun("racing"), has_laps("racing")) == ("lap", True)
    for name in ("point_mass", "cartpole_swingup", "gym:Hopper-v5", "dmc:walker-stand", "mypkg.envs:make"):
        assert (success_noun(name), has_laps(name)) == ("success", False)
    assert [e.name for e in ENVS.values() if e.laps] == ["racing"]
