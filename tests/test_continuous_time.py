"""The elastic protocol for a simulator that integrates for any duration (lyap_rl.envs.continuous): the ODE hold
against a closed form, the holds on their resolution, the time limit, and MOSEAC, SEAC and SAC training on it
by factory name and as a callable (CTCO refused in one line)."""

import math

import numpy as np
import pytest

from lyap_rl import TrainConfig, Trainer, load_policy
from lyap_rl.config import default_algo_config
from lyap_rl.envs.continuous import ContinuousTimeEnv, NewtonianTarget

FACTORY = "lyap_rl.envs.continuous:make_newtonian"


def test_a_hold_integrates_the_ode_as_its_closed_form():
    """From rest under force u with quadratic drag k: v(t) = sqrt(u/k) tanh(sqrt(u k) t) and
    x(t) = x0 + ln(cosh(sqrt(u k) t)) / k; without drag the double integrator's x0 + u t^2 / 2."""
    for drag in (0.5, 0.0):
        env = NewtonianTarget(drag=drag)
        env.reset(seed=0)
        env.state = np.array([-2.5, 0.0])
        obs, reward, term, trunc, info = env.step(np.array([1.0, 0.437]))
        t = 0.437
        if drag:
            a = math.sqrt(drag)
            want = (-2.5 + math.log(math.cosh(a * t)) / drag, math.tanh(a * t) / a)
        else:
            want = (-2.5 + t * t / 2, t)
        np.testing.assert_allclose(env.state, want, rtol=1e-7, atol=1e-9)
        assert info["duration"] == t and reward == pytest.approx(2.5 - abs(want[0]), abs=1e-8)


def test_holds_lie_on_the_resolution_and_the_limit_cuts_the_last():
    env = NewtonianTarget(resolution=0.001, d_min=0.02, d_max=0.5, time_limit=1.0)
    env.reset(seed=1)
    durations = []
    for d in (0.2374, 0.5, 0.001, 0.49):
        *_, term, trunc, info = env.step(np.array([0.0, d]))
        durations.append(info["duration"])
        if trunc:
            break
    assert durations == pytest.approx([0.237, 0.5, 0.02, 1.0 - 0.757]) and trunc
    assert info["sim_time"] == pytest.approx(1.0)
    fixed = NewtonianTarget(fixed_rate_hz=20.0)
    assert fixed.action_space.shape == (1,) and fixed.durations.fixed_duration == 0.05
    with pytest.raises(ValueError, match="d_min"):
        NewtonianTarget(d_min=0.0205)


class Spring(ContinuousTimeEnv):
    """A user's own task: an undamped spring driven towards rest (a subclass of the protocol's base)."""

    n_ctrl, obs_dim = 1, 2

    def __init__(self, duration_action="seconds", fixed_rate_hz=None):
        super().__init__(0.05, 0.5, 0.01, fixed_rate_hz, 4.0, duration_action)

    def initial_state(self, rng):
        return np.array([rng.uniform(-1, 1), 0.0])

    def derivative(self, t, x, u):
        return np.array([x[1], -4.0 * x[0] + u[0]])

    def reward(self, x, u, x_next, duration):
        return float(x @ x - x_next @ x_next)

    def outcome(self, x):
        return False, False

    def observe(self, x, t):
        return x


@pytest.mark.parametrize("algo", ["moseac", "seac", "sac"])
def test_the_methods_train_on_it_by_name_and_as_a_callable(algo, tmp_path):
    tc = TrainConfig(steps=120, eval_every=0, eval_episodes=1, progress=False)
    for env, kwargs in ((FACTORY, {"d_max": 0.4}), (Spring, {})):
        cfg = default_algo_config(algo, env, k_init=40, batch_size=16, hidden=(16, 16))
        out = tmp_path / f"{algo}-{getattr(env, '__name__', 'factory')}"
        result = Trainer(algo, env, out, cfg, tc, env_kwargs=kwargs).run()
        assert result.decisions == 120 and result.updates > 0
        if env == FACTORY:
            with load_policy(out, trust_code=True) as policy:
                obs, _ = policy.env.reset(seed=3)
                _, d = policy.predict(obs)
                assert (d == 0.05) if algo == "sac" else (0.02 <= d <= 0.4)
                assert abs(d / 0.001 - round(d / 0.001)) < 1e-9  # on the task's resolution


def test_ctco_and_a_bad_factory_are_refused_in_one_line(tmp_path):
    with pytest.raises(ValueError, match="takes no option"):
        Trainer("ctco", FACTORY, tmp_path / "c", {"k_init": 10},
                TrainConfig(steps=20, eval_every=0, eval_episodes=1, progress=False)).run()

    def not_elastic(duration_action="seconds", fixed_rate_hz=None):
        import gymnasium as gym

        return gym.make("Pendulum-v1")

    with pytest.raises(ValueError, match="unwrapped.durations is a DurationSpec"):
        Trainer("seac", not_elastic, tmp_path / "n")


def test_the_docs_example_task_trains(tmp_path):
    """docs/own-tasks.md's Spring, executed as written and trained for a few decisions."""
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs/own-tasks.md").read_text()
    (block,) = [b for b in re.findall(r"```python\n(.*?)```", text, re.S) if "class Spring(ContinuousTimeEnv)" in b]
    namespace: dict = {}
    exec(compile(block, "own-tasks.md", "exec"), namespace)
    result = Trainer("seac", namespace["Spring"], tmp_path / "spring", {"k_init": 20, "batch_size": 16},
                     TrainConfig(steps=60, eval_every=0, eval_episodes=1, progress=False)).run()
    assert result.decisions == 60 and result.final_eval.episodes[0].sim_time == pytest.approx(4.0)
