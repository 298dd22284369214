"""The parity study's script end to end on a few thousand decisions (the study itself runs outside CI): both
learners train on the same env, are evaluated by the same function on the same episodes, and the summary reads
their records."""

import importlib
import sys
from pathlib import Path

import numpy as np
import pytest

ROOT = Path(__file__).resolve().parents[1]


@pytest.fixture(scope="module")
def parity():
    sys.path.insert(0, str(ROOT / "examples" / "benchmarks"))
    try:
        return importlib.import_module("parity_sb3")
    finally:
        sys.path.remove(str(ROOT / "examples" / "benchmarks"))


@pytest.mark.slow
def test_both_learners_on_the_same_episodes_and_the_summary(parity, tmp_path):
    from lyap_rl.files import read_json

    for impl in ("lyap_rl", "sb3"):
        parity.run_one(tmp_path, "hopper", 64, impl, 0, 1600, 800)
    recs = {impl: read_json(parity.record_path(tmp_path, "hopper", 64, impl, 0)) for impl in ("lyap_rl", "sb3")}
    for r in recs.values():
        assert [c["decision"] for c in r["curve"]] == [800, 1600]
        assert all(len(c["returns"]) == len(parity.EVAL_SEEDS) and min(c["lengths"]) >= 1 for c in r["curve"])
        assert r["eval_seeds"] == list(parity.EVAL_SEEDS) and r["hyper"] == parity.HYPER
        assert 0 < r["cpu_seconds_per_decision"] and 0 < r["seconds_per_decision"]
    # a policy evaluated twice on the same reset seeds gives the same episodes: the evaluation is deterministic
    from lyap_rl.environments import make_env

    env = make_env("gym:Hopper-v5", fixed_rate_hz=125.0)
    still = lambda obs: np.zeros(3, dtype=np.float32)  # noqa: E731
    assert parity.evaluate(still, env, (1000, 1001)) == parity.evaluate(still, env, (1000, 1001))
    env.close()
    summary = parity.summarise(tmp_path)
    (cell,) = summary["cells"]
    assert (cell["task"], cell["width"], cell["verdict"]) == ("hopper", 64, "too few seeds")
    assert cell["final_returns"] == {impl: [float(np.mean(r["curve"][-1]["returns"]))] for impl, r in recs.items()}
    assert "(n=1)" in parity.table(summary)


@pytest.mark.parametrize("task", ["hopper", "halfcheetah", "reacher"])
def test_the_wrapped_task_preset_is_the_studys_configuration(parity, task):
    """The library's default on a wrapped or dm_control task is, setting for setting, what the parity study
    trained (at its 64x64 width and the task's rate), so its records are evidence about the default."""
    from lyap_rl.config import default_algo_config

    t = parity.TASKS[task]
    assert default_algo_config("sac", t.env, fixed_rate_hz=t.rate_hz) == parity.lyap_rl_config(t, 64)
    # every method's shared learner starts from the same settings
    for algo in ("moseac", "seac", "ctco"):
        c = default_algo_config(algo, t.env)
        assert (c.init_temperature, c.critic_loss, c.buffer_size, c.k_init, c.hidden) == (1.0, "mse", 10**6, 1000,
                                                                                          (64, 64))
    # the racing task keeps its own preset
    assert default_algo_config("sac", "racing").critic_loss == "huber"
