"""Bring your own task: the elastic wrapper of any fixed-step Gymnasium env, any dm_control pair, one way to
name an environment, deployment with load_policy (issue 28)."""

from __future__ import annotations

import json

from fractions import Fraction

import gymnasium as gym
import numpy as np
import pytest
from hypothesis import given, settings, strategies as st
from gymnasium.utils.env_checker import check_env

from lyap_rl import environments, load_policy
from lyap_rl.cli import main
from lyap_rl.environments import make_env, validate_env_config
from lyap_rl.envs import ElasticTimeStep
from lyap_rl.options import OptionSpec
from lyap_rl.train import Trainer

pytestmark = pytest.mark.filterwarnings("ignore::UserWarning")


def _drive(env, controls, seed=0):
    """The base env stepped directly with ``controls``, until it ends: observations, rewards, flags."""
    obs, _ = env.reset(seed=seed)
    out = []
    for u in controls:
        obs, r, term, trunc, _ = env.step(u.astype(env.action_space.dtype))
        out.append((obs, r, term, trunc))
        if term or trunc:
            break
    return out


# -- the wrapper --------------------------------------------------------------------------------------------

@pytest.mark.parametrize("name", ["gym:Pendulum-v1", "gym:InvertedPendulum-v5", "gym:HalfCheetah-v5",
                                  "dmc:finger-spin", "dmc:ball_in_cup-catch"])
def test_check_env_passes_on_wrapped_tasks(name):
    """Gymnasium's own checker on the library's view (seconds) and on the normalised third-party view."""
    env = make_env(name)
    check_env(env, skip_render_check=True)
    env.close()
    if name.startswith("gym:"):
        env = ElasticTimeStep(gym.make(name[4:]))
        assert np.all(env.action_space.low == -1) and np.all(env.action_space.high == 1)
        check_env(env, skip_render_check=True)
        env.close()


def test_hold_against_the_base_env_driven_directly():
    """Same observations, the hold's reward is the sum of its base rewards, k = round(D / dt) base steps."""
    wrapped = ElasticTimeStep(gym.make("Pendulum-v1"), d_max=0.25, duration_action="seconds")
    base = gym.make("Pendulum-v1")
    assert wrapped.durations.physics_dt == 0.05 and wrapped.durations.n_max == 5
    rng = np.random.default_rng(0)
    obs, info = wrapped.reset(seed=3)
    assert info["sim_time"] == 0.0
    decisions = [(rng.uniform(-1, 1, 1), float(rng.choice([0.05, 0.1, 0.14, 0.26, 0.2]))) for _ in range(12)]
    controls, holds = [], []
    for y, d in decisions:
        u = wrapped.to_control(y)
        assert -2.0 <= u[0] <= 2.0 and u[0] == pytest.approx(2.0 * y[0])  # [-1, 1] onto Pendulum's [-2, 2]
        k = int(np.clip(round(d / 0.05), 1, 5))
        controls += [u] * k
        holds.append(k)
    ref = _drive(base, controls, seed=3)
    t, sim = 0, 0.0
    for (y, d), k in zip(decisions, holds):
        obs, r, term, trunc, info = wrapped.step(np.append(y, d))
        seg = ref[t:t + k]
        t += k
        sim += k * 0.05
        np.testing.assert_array_equal(obs, seg[-1][0])
        assert r == pytest.approx(sum(x[1] for x in seg), rel=1e-12, abs=1e-12)
        np.testing.assert_allclose(info["substep_rewards"], [x[1] for x in seg], rtol=0, atol=0)
        assert info["base_steps"] == k and info["duration"] == pytest.approx(k * 0.05)
        assert info["requested_duration"] == d and info["sim_time"] == pytest.approx(sim)
        assert not term and not trunc and "success" not in info  # Pendulum reports no success


def test_a_termination_inside_a_hold_ends_it_at_that_base_step():
    """Hopper falls: the wrapper stops at the base step where the base env terminates."""
    controls = [np.array([1.0, -1.0, 1.0])] * 400
    ref = _drive(gym.make("Hopper-v5"), controls, seed=1)
    T = len(ref)
    k = 3  # holds of 3 base steps (0.024 s): the fall at step T comes inside one
    assert ref[-1][2] and not ref[-1][3] and 3 < T < 400 and T % k  # it terminates (falls) mid-hold
    wrapped = ElasticTimeStep(gym.make("Hopper-v5"), d_max=0.08, duration_action="seconds")  # up to 10 steps
    wrapped.reset(seed=1)
    y = (controls[0] - wrapped._ctrl_low) / (wrapped._ctrl_high - wrapped._ctrl_low) * 2 - 1
    done_steps, sim = 0, 0.0
    while True:
        obs, r, term, trunc, info = wrapped.step(np.append(y, k * 0.008))
        m = info["base_steps"]
        done_steps += m
        sim += m * 0.008
        if term or trunc:
            break
        assert m == k
    assert done_steps == T and term and not trunc and info["terminated"] and not info["truncated"]
    assert m == T % k  # the last hold was cut short at the falling step
    assert info["duration"] == pytest.approx(m * 0.008) and info["sim_time"] == pytest.approx(sim)
    assert info["requested_duration"] == pytest.approx(k * 0.008)
    np.testing.assert_array_equal(obs, ref[-1][0])
    with pytest.raises(RuntimeError, match="reset"):
        wrapped.step(np.append(y, k * 0.008))


def test_a_truncation_inside_a_hold_is_reported_apart_from_termination():
    wrapped = ElasticTimeStep(gym.make("Pendulum-v1", max_episode_steps=7), d_max=0.25, duration_action="seconds")
    wrapped.reset(seed=0)
    _, _, term, trunc, info = wrapped.step(np.array([0.0, 0.25]))
    assert info["base_steps"] == 5 and not term and not trunc
    _, _, term, trunc, info = wrapped.step(np.array([0.0, 0.25]))
    assert info["base_steps"] == 2 and info["duration"] == pytest.approx(0.1) and trunc and not term
    assert info["truncated"] and not info["terminated"] and info["requested_duration"] == 0.25


@settings(max_examples=25, deadline=None)
@given(holds=st.lists(st.integers(1, 5), min_size=1, max_size=60))
def test_simulated_time_is_the_base_steps_times_dt_rounded_once(holds):
    """After any holds, ``sim_time`` is the exact ``n dt`` (``n`` base steps) rounded to the nearest float,
    computed here in exact rationals: a running float sum of the holds drifts from it."""
    env = ElasticTimeStep(gym.make("Pendulum-v1"), d_max=0.25, duration_action="seconds")
    env.reset(seed=0)
    n = 0
    for k in holds:
        _, _, term, trunc, info = env.step(np.array([0.0, k * 0.05]))
        n += info["base_steps"]
        assert info["sim_time"] == float(Fraction(0.05) * n)
        if term or trunc:
            break
    assert n == min(sum(holds), 200)  # Pendulum truncates at 200 base steps, mid-hold if need be


@settings(max_examples=8, deadline=None)
@given(holds=st.lists(st.integers(1, 10), min_size=1, max_size=20), seed=st.integers(0, 3))
def test_every_full_suite_episode_lasts_exactly_its_time_limit(holds, seed):
    """cartpole's episode is 1,000 periods of 0.01 s whatever the holds: it ends at exactly 10.0 s (a float
    sum of 1,000 holds of 0.01 s gives 9.999999999999831, and equal episodes would read as different)."""
    env = make_env("dmc:cartpole-swingup")
    env.reset(seed=seed)
    i = 0
    while True:
        _, _, term, trunc, info = env.step(np.array([0.0, holds[i % len(holds)] * 0.01]))
        i += 1
        if term or trunc:
            break
    assert trunc and not term and info["sim_time"] == 10.0
    env.close()


def test_fixed_rate_and_options_on_a_wrapped_env():
    fixed = ElasticTimeStep(gym.make("Pendulum-v1"), d_max=0.25, fixed_rate_hz=10.0)
    assert fixed.action_space.shape == (1,) and fixed.durations.fixed_duration == pytest.approx(0.1)
    fixed.reset(seed=0)
    assert fixed.step(np.array([0.5]))[4]["base_steps"] == 2
    opt = ElasticTimeStep(gym.make("HalfCheetah-v5"), d_max=0.25, duration_action="seconds",
                          option=OptionSpec("rbf", 3, 1))
    assert opt.action_space.shape == (6 * 3 + 1,)
    opt.reset(seed=0)
    z = np.random.default_rng(1).uniform(-1, 1, 18)
    controls, _, k = opt.hold_controls(np.append(z, 0.25))
    assert k == 5 and controls.shape == (5, 6) and np.all(np.abs(controls) <= 1)
    assert len({tuple(c) for c in controls}) > 1  # the control changes within the hold, at each base step
    _, r, _, _, info = opt.step(np.append(z, 0.25))
    assert len(info["substep_rewards"]) == 5 and r == pytest.approx(info["substep_rewards"].sum())
    np.testing.assert_allclose(info["substep_durations"], 0.05)


class _GoalEnv(gym.Env):
    """A 1-D reach without a period attribute, reporting is_success; Dict observations."""

    observation_space = gym.spaces.Dict({"x": gym.spaces.Box(-5, 5, (1,)), "t": gym.spaces.Box(0, 100, (1,))})
    action_space = gym.spaces.Box(-1.0, 1.0, (1,))

    def reset(self, *, seed=None, options=None):
        super().reset(seed=seed)
        self.x, self.t = 1.0, 0
        return self._obs(), {}

    def _obs(self):
        return {"x": np.array([self.x], np.float32), "t": np.array([self.t], np.float32)}

    def step(self, a):
        self.x = float(np.clip(self.x + 0.1 * float(a[0]), -5, 5))
        self.t += 1
        ok = abs(self.x) < 0.05
        return self._obs(), -abs(self.x), ok, self.t >= 50, {"is_success": ok}


def test_success_from_is_success_and_dict_observations_flattened():
    with pytest.raises(ValueError, match=r"dt: _GoalEnv has no fixed period .*give dt"):
        ElasticTimeStep(_GoalEnv())
    env = ElasticTimeStep(_GoalEnv(), dt=0.1, d_max=1.0, duration_action="seconds")
    check_env(env, skip_render_check=True)
    obs, _ = env.reset(seed=0)
    assert obs.shape == (2,)
    _, _, term, _, info = env.step(np.array([-1.0, 1.0]))  # ten steps of -0.1: x = 0, the goal
    assert term and info["success"] is True and info["base_steps"] == 10


def test_bad_input_is_one_line_naming_the_parameter():
    class NoBox(_GoalEnv):
        action_space = gym.spaces.Dict({"a": gym.spaces.Box(-1, 1, (1,))})

    cases = [
        (lambda: ElasticTimeStep(gym.make("CartPole-v1")), r"env.action_space must be a Box .*Discrete"),
        (lambda: ElasticTimeStep(NoBox(), dt=0.1), r"env.action_space must be a Box .*Dict"),
        (lambda: ElasticTimeStep(gym.make("Pendulum-v1"), d_min=0.07), r"d_min must be a whole multiple .*dt=0.05"),
        (lambda: ElasticTimeStep(gym.make("Pendulum-v1"), d_min=0.1, d_max=0.05), "d_max must be greater than d_min"),
        (lambda: ElasticTimeStep(gym.make("Pendulum-v1"), dt=0.0), r"dt must be a finite number > 0"),
        (lambda: ElasticTimeStep(gym.make("Hopper-v5"), fixed_rate_hz=20.0), "fixed_rate_hz: its hold"),
        (lambda: validate_env_config("gym:NoSuchEnv-v0", {}), r"env gym:NoSuchEnv-v0: NameNotFound"),
        (lambda: validate_env_config("dmc:finger-spiin", {}), r"task must be one of the finger tasks"),
        (lambda: validate_env_config("dmc:fingr-spin", {}), r"domain must be a dm_control suite domain"),
        (lambda: validate_env_config("dmc:finger", {}), r"'dmc:DOMAIN-TASK'"),
        (lambda: validate_env_config("no_such_pkg.mod:make", {}), r"cannot import the factory .*no_such_pkg"),
        (lambda: validate_env_config("gym:Pendulum-v1", {"frame_skip": 1}), r"unexpected keyword argument 'frame_skip'"),
        (lambda: validate_env_config("gym:Pendulum-v1", {"d_max": "long"}), r"d_max must be"),
        (lambda: validate_env_config("dmc:finger-spin", {"d_maxx": 0.2}), r"unknown SuiteConfig parameters"),
        (lambda: validate_env_config("racer", {}), r"env must be a registered name .*'gym:ID'"),
        (lambda: validate_env_config("gym:lyap_rl/Racing-v0", {}), r"already has elastic time steps"),
    ]
    for make, message in cases:
        with pytest.raises(ValueError, match=message) as exc:
            make()
        assert "\n" not in str(exc.value)


def test_a_lambda_trains_but_its_run_cannot_be_resumed(tmp_path):
    from lyap_rl.config import TrainConfig
    from lyap_rl.train import RunDirError

    tc = TrainConfig(steps=60, eval_every=60, eval_episodes=1, progress=False, seed=0)
    Trainer("seac", lambda: gym.make("Pendulum-v1"), tmp_path / "r", train_config=tc).run()
    name = json.loads((tmp_path / "r/config.json").read_text())["env_name"]
    assert name.startswith("callable:")
    environments._CALLABLES.pop(name)  # what a later process sees: the callable is gone
    with pytest.raises(RunDirError, match="a run folder cannot record") as exc:
        Trainer.from_run_dir(tmp_path / "r")
    assert "\n" not in str(exc.value)
    with pytest.raises(ValueError, match="train.async_env"):
        Trainer("seac", lambda: gym.make("Pendulum-v1"), tmp_path / "s",
                train_config=TrainConfig(steps=60, async_env=True, progress=False))


@pytest.mark.slow
@pytest.mark.parametrize("env", ["gym:Pendulum-v1", "dmc:finger-spin"])
@pytest.mark.parametrize("algo", ["moseac", "seac", "sac", "ctco"])
def test_every_algorithm_trains_resumes_evaluates_and_deploys(tmp_path, env, algo):
    """From the CLI: a few hundred decisions with gradient updates, resumed, evaluated; the deployed policy's
    controls lie in the task's bounds and its durations in [d_min, d_max]."""
    cfg = tmp_path / "cfg.json"
    settings = {"d_max": 0.25} if env.startswith("gym:") else {"d_max": 0.2, "time_limit": 2.0}
    algo_cfg = {"k_init": 100, "batch_size": 32, "hidden": [32, 32]}
    if algo == "sac":
        algo_cfg["fixed_rate_hz"] = 20.0 if env.startswith("gym:") else 50.0
    cfg.write_text(json.dumps({"algo": algo_cfg, "env": settings,
                               "train": {"eval_every": 150, "eval_episodes": 1}}))
    out = tmp_path / "run"
    assert main(["train", "--algo", algo, "--env", env, "--config", str(cfg), "--steps", "200", "--seed", "0",
                 "--out", str(out), "--no-progress", "--eval-episodes", "0"]) == 0
    assert main(["train", "--resume", str(out), "--steps", "300", "--no-progress", "--eval-episodes", "1"]) == 0
    assert json.loads((out / "config.json").read_text())["env_name"] == env
    assert main(["evaluate", str(out), "--episodes", "1"]) == 0
    assert json.loads((out / "eval.json").read_text())["episodes"][0]["energy"] > 0
    with load_policy(out) as policy:
        d = policy.durations
        if env.startswith("gym:"):
            raw = gym.make(env[4:])
            low, high = raw.action_space.low, raw.action_space.high
            obs, _ = raw.reset(seed=0)
        else:  # the library's view of the suite task, as the run trained on it (its rate, its options)
            raw = policy.env
            low, high = -1.0, 1.0  # finger's actuator ranges
            obs, _ = raw.reset(seed=0)
        for _ in range(20):
            control, duration = policy.predict(obs)
            assert np.all(control >= low - 1e-6) and np.all(control <= high + 1e-6)
            assert d.d_min - 1e-9 <= duration <= d.d_max + 1e-9
            k = round(duration / d.physics_dt)
            assert k * d.physics_dt == pytest.approx(duration)
            if algo == "ctco":
                assert control.shape[0] == k
            done = False
            if env.startswith("gym:"):  # the raw Gymnasium task, stepped k periods by hand
                for j in range(k):
                    obs, _, term, trunc, _ = raw.step((control[j] if control.ndim == 2 else control).astype(np.float32))
                    done = term or trunc
                    if done:
                        break
            else:
                obs, _, term, trunc, _ = raw.step(policy.act(obs))
                done = term or trunc
            if done:
                obs, _ = raw.reset()
        if raw is not policy.env:
            raw.close()


def _python_blocks(text):
    import re

    return re.findall(r"```python\n(.*?)```", text, re.S)


@pytest.mark.slow
def test_the_documented_deployment_loops_run(tmp_path, monkeypatch):
    """The deployment loop of docs/own-tasks.md and the README's quick start, on a short run of their task."""
    from pathlib import Path

    from lyap_rl.config import TrainConfig

    root = Path(__file__).resolve().parents[1]
    tc = TrainConfig(steps=200, eval_every=200, eval_episodes=1, progress=False, seed=0)
    Trainer("moseac", "gym:Pendulum-v1", tmp_path / "runs/moseac-gym_Pendulum-v1-s0", train_config=tc,
            env_kwargs={"d_max": 0.25}).run()
    monkeypatch.chdir(tmp_path)
    (block,) = [b for b in _python_blocks((root / "docs/own-tasks.md").read_text()) if "load_policy" in b]
    ns: dict = {}
    exec(block, ns)  # noqa: S102  (the page's own code)
    assert ns["done"] and ns["decisions"] > 0
    readme = [b for b in _python_blocks((root / "README.md").read_text()) if "load_policy" in b][0]
    deploy = readme[readme.index("# deploy"):]  # the README trains 20k decisions first; reuse the short run
    (tmp_path / "runs/pendulum").symlink_to(tmp_path / "runs/moseac-gym_Pendulum-v1-s0")
    ns = {"lyap_rl": __import__("lyap_rl")}
    exec(deploy, ns)  # noqa: S102
    assert ns["done"]


@pytest.mark.slow
def test_a_sweep_on_a_gymnasium_id_reports_returns_and_decisions(tmp_path):
    """The sweep and the report on gym:Pendulum-v1: slugged folder and figure names, and the returns table's
    decisions per episode against a hand count (200 periods of 0.05 s at 20 Hz) and the stored episodes."""
    from lyap_rl.report import iqm, read_summary, returns_table

    cfg = tmp_path / "sweep.json"
    cfg.write_text(json.dumps({"algos": {"seac": {"k_init": 100}, "sac": {"fixed_rate_hz": 20.0, "k_init": 100}},
                               "envs": {"gym:Pendulum-v1": {"d_max": 0.25}}, "seeds": [0, 1],
                               "train": {"steps": 300, "eval_every": 300, "eval_episodes": 1},
                               "evaluation": {"final_episodes": 2, "best_episodes": 2, "seed": 7}}))
    out = tmp_path / "sw"
    assert main(["sweep", str(cfg), "--out", str(out), "--backend", "serial"]) == 0
    assert sorted(p.name for p in (out / "runs").iterdir()) == ["sac-gym_Pendulum-v1-s0", "sac-gym_Pendulum-v1-s1",
                                                               "seac-gym_Pendulum-v1-s0", "seac-gym_Pendulum-v1-s1"]
    assert (out / "curves_gym_Pendulum-v1.png").is_file() and not list(out.glob("*:*"))
    s = read_summary(out / "summary.json")
    sac = s["envs"]["gym:Pendulum-v1"]["methods"]["sac"]["final"]["mean_energy"]
    assert sac["per_seed"] == [200.0, 200.0] and sac["iqm"] == 200.0
    seac = s["envs"]["gym:Pendulum-v1"]["methods"]["seac"]["final"]["mean_energy"]
    by_hand = [np.mean([e["energy"] for e in json.loads((out / f"runs/seac-gym_Pendulum-v1-s{k}/sweep_eval.json")
                                                         .read_text())["final"]["episodes"]]) for k in (0, 1)]
    assert seac["per_seed"] == pytest.approx(by_hand) and seac["iqm"] == pytest.approx(iqm(np.array(by_hand)))
    table = returns_table(s, "gym:Pendulum-v1")
    assert "| sac | 2 | final |" in table and "200.0 [200.0, 200.0] (n=2)" in table
