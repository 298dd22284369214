"""What an SB3 user reaches for: a policy that takes what their env gives, runs that warn when they cannot learn,
and an env whose output is non-finite refused before it poisons the replay buffer."""

import json
import subprocess
import sys
import warnings

import numpy as np
import pytest
import torch

from lyap_rl import SEACConfig, TrainConfig, Trainer, load_policy
from lyap_rl.train import NonFiniteEnvError, NoUpdatesWarning

SMALL = dict(batch_size=16, hidden=(16, 16))
NAN_FACTORY = '''
import gymnasium as gym
import numpy as np

FIRED = []  # the NaN comes once per process: a resumed run meets a healthy env


class NaNOnce(gym.Wrapper):
    def __init__(self, env, at):
        super().__init__(env)
        self.at, self.n = at, 0

    def step(self, action):
        obs, r, term, trunc, info = self.env.step(action)
        self.n += 1
        if self.n == self.at and not FIRED:
            FIRED.append(self.n)
            r = float("nan")
        return obs, r, term, trunc, info


def make(at=300):
    return NaNOnce(gym.make("Pendulum-v1"), at)
'''


def test_a_run_that_cannot_update_warns_before_it_starts(tmp_path):
    with pytest.warns(NoUpdatesWarning, match=r"steps = 50 <= k_init = 100: .* no gradient update"):
        Trainer("seac", "gym:Pendulum-v1", tmp_path / "a", SEACConfig(k_init=100, **SMALL),
                TrainConfig(steps=50, eval_every=0, eval_episodes=1, progress=False), env_kwargs={"d_max": 0.25}).run()
    cfg = tmp_path / "c.json"
    cfg.write_text(json.dumps({"algo": {"k_init": 100, "batch_size": 16, "hidden": [16, 16]}, "env": {"d_max": 0.25}}))
    r = subprocess.run([sys.executable, "-m", "lyap_rl.cli", "train", "--algo", "seac", "--env", "gym:Pendulum-v1",
                        "--config", str(cfg), "--steps", "40", "--out", str(tmp_path / "b"), "--no-progress",
                        "--eval-episodes", "0"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert r.stderr.startswith("lyap-rl: warning: steps = 40 <= k_init = 100") and r.stderr.count("\n") == 1


def test_a_non_finite_reward_is_refused_where_it_happens_and_the_run_resumes(tmp_path, monkeypatch):
    (tmp_path / "nan_once_mod.py").write_text(NAN_FACTORY)
    monkeypatch.syspath_prepend(str(tmp_path))
    cfg, tc = SEACConfig(k_init=50, **SMALL), TrainConfig(steps=400, eval_every=0, eval_episodes=1, progress=False,
                                                          checkpoint_every=100)
    out = tmp_path / "run"
    with pytest.raises(NonFiniteEnvError) as err:
        Trainer("seac", "nan_once_mod:make", out, cfg, tc, env_kwargs={"d_max": 0.25}).run()
    msg = str(err.value)
    # the base env's 300th step is the NaN: which decision holds it depends on the policy's holds
    assert "\n" not in msg and "non-finite reward (nan at base step" in msg and "in the hold)" in msg
    assert msg.startswith("decision ") and str(out / "checkpoint.pt") in msg
    state = torch.load(out / "checkpoint.pt", weights_only=True)
    assert torch.isfinite(state["agent"]["buffer"]["r_task"]).all()
    result = Trainer("seac", "nan_once_mod:make", out, cfg, tc, env_kwargs={"d_max": 0.25}).run(resume=True)
    assert result.decisions == 400 and result.updates > 0


def test_predict_takes_what_an_env_gives(tmp_path):
    Trainer("seac", "dmc:cartpole-balance", tmp_path / "r", SEACConfig(k_init=10, **SMALL),
            TrainConfig(steps=40, eval_every=0, eval_episodes=1, progress=False),
            env_kwargs={"d_max": 0.1, "time_limit": 1.0}).run()
    from dm_control import suite

    with load_policy(tmp_path / "r") as policy:
        assert repr(policy) == ("Policy(algo='seac', env='dmc:cartpole-balance', obs_dim=5, D in [0.01, 0.1] s, "
                                "base period 0.01 s)")
        ts = suite.load("cartpole", "balance", task_kwargs={"random": 0}).reset()
        by_hand = np.concatenate([np.ravel(ts.observation[k]) for k in sorted(ts.observation)])
        c1, d1 = policy.predict(ts.observation)  # the dm_control TimeStep's OrderedDict
        c2, d2 = policy.predict(by_hand)
        assert np.array_equal(c1, c2) and d1 == d2
        batch = np.stack([by_hand, by_hand * 0.5, by_hand + 0.1]).astype(np.float32)
        cs, ds = policy.predict(batch)
        assert cs.shape == (3, 1) and ds.shape == (3,)
        for i, o in enumerate(batch):
            c, d = policy.predict(o)
            assert np.array_equal(cs[i], c) and ds[i] == d
        with pytest.raises(ValueError, match=r"^obs must be the observation, got an \(obs, info\) pair"):
            policy.predict((by_hand, {}))


def test_a_gym_run_builds_its_env_once_to_validate_and_once_per_use(tmp_path, monkeypatch):
    """`lyap-rl train --env gym:Pendulum-v1 --config f` then its evaluation: one build to validate the settings,
    the training and evaluation envs, and the final evaluation's env (it built seven before)."""
    import gymnasium

    from lyap_rl.cli import main

    made = []
    real = gymnasium.make
    monkeypatch.setattr(gymnasium, "make", lambda *a, **k: made.append(a[0]) or real(*a, **k))
    cfg = tmp_path / "c.json"
    cfg.write_text(json.dumps({"algo": {"k_init": 100, "batch_size": 16, "hidden": [16, 16]}, "env": {"d_max": 0.25}}))
    assert main(["train", "--algo", "seac", "--env", "gym:Pendulum-v1", "--config", str(cfg), "--steps", "300",
                 "--out", str(tmp_path / "r"), "--no-progress", "--eval-episodes", "1"]) == 0
    assert made == ["Pendulum-v1"] * 4
    made.clear()
    load_policy(tmp_path / "r").close()  # reading a run folder builds the one env the policy holds
    assert made == ["Pendulum-v1"]


def test_settings_change_the_preset_field_by_field_and_a_whole_object_says_what_it_replaced(tmp_path):
    from lyap_rl import MOSEACConfig
    from lyap_rl.config import ENV_PRESETS
    from lyap_rl.train import PresetReplacedWarning

    racing = ENV_PRESETS["racing"]["moseac"]
    t = Trainer("moseac", "racing", tmp_path / "a", {"eps_coef": 0.02})
    assert t.algo_config.eps_coef == 0.02 and t.algo_config.policy_average_rate == racing["policy_average_rate"]
    with pytest.warns(PresetReplacedWarning, match=r"replaces the racing preset of moseac whole: it sets "
                                                   r"policy_average_rate=0\.0005 \(given 0\.0\)"):
        t = Trainer("moseac", "racing", tmp_path / "b", MOSEACConfig(eps_coef=0.01))
    assert t.algo_config.policy_average_rate == 0.0  # used as given
    with warnings.catch_warnings():
        warnings.simplefilter("error")  # a task without a preset for the algorithm: nothing to say
        Trainer("moseac", "point_mass", tmp_path / "c", MOSEACConfig(eps_coef=0.01))


def test_a_policy_runs_on_the_raw_task_the_user_holds(tmp_path):
    """Policy.rollout on gymnasium.make("Pendulum-v1") gives what the library's elastic env gave on the same episode
    seeds, return for return (two independent paths: the wrapper's hold and the loop here); on a dm_control suite
    env a run whose holds are not whole control steps is refused in one line."""
    import gymnasium as gym
    from dm_control import suite

    from lyap_rl import evaluate_policy
    from lyap_rl.evaluate import evaluate

    Trainer("seac", "gym:Pendulum-v1", tmp_path / "p", SEACConfig(k_init=50, **SMALL),
            TrainConfig(steps=150, eval_every=0, eval_episodes=1, progress=False), env_kwargs={"d_max": 0.25}).run()
    with load_policy(tmp_path / "p") as policy:
        raw = gym.make("Pendulum-v1")
        mine = policy.rollout(raw, episodes=2, seed=7)
        ours = evaluate(policy.agent, policy.env, 2, 7)
        for a, b in zip(mine.episodes, ours.episodes):
            assert a.ret == pytest.approx(b.ret, rel=1e-12) and a.energy == b.energy
            assert a.sim_time == pytest.approx(b.sim_time)
        with pytest.raises(ValueError, match="episodes must be an integer >= 1"):
            evaluate_policy(policy, raw, 0)
    Trainer("seac", "dmc:walker-stand", tmp_path / "w", SEACConfig(k_init=10, **SMALL),
            TrainConfig(steps=20, eval_every=0, eval_episodes=1, progress=False),
            env_kwargs={"d_min": 0.0075, "d_max": 0.0175, "time_limit": 1.0}).run()
    with load_policy(tmp_path / "w") as policy:
        with pytest.raises(ValueError, match=r"^env: the run's hold of .* s is .* of this env's control steps of "
                                             r"0.025 s; its holds cannot be replayed"):
            policy.rollout(suite.load("walker", "stand", task_kwargs={"random": 0}))
    Trainer("seac", "dmc:cartpole-balance", tmp_path / "c", SEACConfig(k_init=10, **SMALL),
            TrainConfig(steps=20, eval_every=0, eval_episodes=1, progress=False),
            env_kwargs={"d_max": 0.1, "time_limit": 1.0}).run()
    with load_policy(tmp_path / "c") as policy:  # physics and control steps are both 0.01 s: its holds replay
        env = suite.load("cartpole", "balance", task_kwargs={"random": 0, "time_limit": 1.0})
        (ep,) = policy.rollout(env).episodes
        # dm_control's own scale: a reward in [0, 1] per control step of the 1 s episode
        assert ep.sim_time == pytest.approx(1.0) and 0 < ep.energy <= 100 and 0 <= ep.ret <= 100


def test_evaluate_leads_with_the_return_and_states_success_only_where_there_is_one(tmp_path, capsys):
    from lyap_rl.cli import main

    Trainer("seac", "gym:Pendulum-v1", tmp_path / "p", SEACConfig(k_init=20, **SMALL),
            TrainConfig(steps=40, eval_every=0, eval_episodes=1, progress=False), env_kwargs={"d_max": 0.25}).run()
    assert main(["evaluate", str(tmp_path / "p"), "--episodes", "2"]) == 0
    last = capsys.readouterr().out.strip().splitlines()[-1]
    rets = [e["ret"] for e in json.loads((tmp_path / "p" / "eval.json").read_text())["episodes"]]
    assert last.startswith(f"return {np.mean(rets):.3f} (sd {np.std(rets, ddof=1):.3f} over 2 episodes)")
    assert "(no episode succeeded)" in last and "energy/success" not in last


def test_a_misspelt_setting_gets_its_near_name_and_the_whole_allowed_list(tmp_path):
    from lyap_rl import MOSEACConfig
    from lyap_rl.environments import make_env

    with pytest.raises(ValueError, match=r"\['eps_coeff'\] \(did you mean 'eps_coef'\?\); allowed: \[.*'window'\]"):
        MOSEACConfig.from_dict({"eps_coeff": 0.1}, "algo")
    with pytest.raises(ValueError, match=r"unknown PointMassConfig parameters \['dmax'\] \(did you mean 'd_max'\?\)"):
        make_env("point_mass", dmax=0.2)
    with pytest.raises(ValueError, match=r"unexpected keyword argument 'dmax'.*\(did you mean 'd_max'\?\)"):
        make_env("gym:Pendulum-v1", dmax=0.2)
    with pytest.raises(ValueError, match=r"unknown SuiteConfig parameters \['dmax'\] \(did you mean 'd_max'\?\)"):
        make_env("dmc:cartpole-balance", dmax=0.2)
    # the CLI's one line keeps the whole allowed list
    cfg = tmp_path / "c.json"
    cfg.write_text(json.dumps({"algo": {"eps_coeff": 0.1}}))
    r = subprocess.run([sys.executable, "-m", "lyap_rl.cli", "train", "--env", "point_mass", "--config", str(cfg)],
                       capture_output=True, text=True)
    assert r.returncode == 2 and r.stderr.count("\n") == 1 and "left out" not in r.stderr
    assert "did you mean 'eps_coef'" in r.stderr and "'window'" in r.stderr


def test_env_settings_on_the_command_line(tmp_path):
    out = tmp_path / "r"
    args = [sys.executable, "-m", "lyap_rl.cli", "train", "--algo", "sac", "--env", "gym:Pendulum-v1", "--steps",
            "20", "--eval-episodes", "0", "--no-progress", "--out", str(out)]
    r = subprocess.run([*args, "--env-kwarg", "d_max=0.25", "--env-kwarg", "g=9.0"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert json.loads((out / "config.json").read_text())["env"] == {"d_max": 0.25, "g": 9.0}
    cfg = tmp_path / "c.json"
    cfg.write_text(json.dumps({"env": {"d_max": 0.25}}))
    for extra, message in ((["--env-kwarg", "dmax"], "--env-kwarg must be KEY=VALUE"),
                           (["--env-kwarg", "d_max=0.2", "--config", str(cfg)], "also set in"),
                           (["--env-kwarg", "dmax=0.2", "--overwrite"], "did you mean 'd_max'")):
        r = subprocess.run([*args, *extra], capture_output=True, text=True)
        assert r.returncode == 2 and message in r.stderr and r.stderr.count("\n") == 1, r.stderr
    r = subprocess.run([sys.executable, "-m", "lyap_rl.cli", "train", "--resume", str(out), "--env-kwarg", "g=1"],
                       capture_output=True, text=True)
    assert r.returncode == 2 and "--env-kwarg" in r.stderr


def test_a_checkpoint_file_names_its_run_and_python_callers_get_python_advice(tmp_path):
    run = tmp_path / "r"
    Trainer("seac", "point_mass", run, SEACConfig(k_init=10, **SMALL),
            TrainConfig(steps=40, eval_every=20, eval_episodes=1, progress=False)).run()
    obs = np.zeros(load_policy(run).env.observation_space.shape, dtype=np.float32)
    final, best = load_policy(run), load_policy(run, best=True)
    for path, ref in ((run / "checkpoint.pt", final), (run / "best_checkpoint.pt", best)):
        with load_policy(path) as p:
            assert np.array_equal(p.predict(obs)[0], ref.predict(obs)[0]) and p.predict(obs)[1] == ref.predict(obs)[1]
    (run / "notes.txt").write_text("x")
    with pytest.raises(ValueError, match="is a file; give its run folder"):
        load_policy(run / "notes.txt")
    with pytest.raises(ValueError, match=r"run\(resume=True\), lyap-rl train --resume"):
        Trainer("seac", "point_mass", run, SEACConfig(k_init=10, **SMALL),
                TrainConfig(steps=40, eval_every=0, eval_episodes=1, progress=False)).run()


def test_a_callback_sees_each_episode_and_stops_the_run_which_then_resumes(tmp_path):
    from lyap_rl import Callback

    class StopAfter(Callback):
        def __init__(self, episodes):
            self.episodes, self.seen, self.evals = episodes, [], []

        def on_episode(self, agent, summary):
            self.seen.append(summary)
            return False if len(self.seen) >= self.episodes else None

        def on_evaluation(self, agent, result, decision):
            self.evals.append(decision)

    run = tmp_path / "r"
    cb = StopAfter(2)
    tc = TrainConfig(steps=400, eval_every=20, eval_episodes=1, progress=False)
    result = Trainer("seac", "point_mass", run, SEACConfig(k_init=10, **SMALL), tc).run(callbacks=[cb])
    assert result.stopped and result.decisions == cb.seen[-1].decision < 400 and len(cb.seen) == 2
    rows = [r for r in __import__("csv").DictReader(open(run / "metrics.csv"))]
    assert [float(r["return"]) for r in rows] == pytest.approx([s.episode_return for s in cb.seen])
    assert [int(r["energy"]) for r in rows] == [s.length for s in cb.seen]
    assert cb.evals and all(d % 20 == 0 for d in cb.evals[:-1]) and cb.evals[-1] == result.decisions
    resumed = Trainer.from_run_dir(run).run(resume=True)
    assert resumed.decisions == 400 and not resumed.stopped


def test_an_env_object_trains_in_this_process_and_its_run_says_why_it_cannot_resume(tmp_path):
    import gymnasium as gym

    env = gym.make("Pendulum-v1")
    cfg = SEACConfig(k_init=20, **SMALL)
    tc = TrainConfig(steps=60, eval_every=0, eval_episodes=1, progress=False)
    result = Trainer("seac", env, tmp_path / "r", cfg, tc, env_kwargs={"d_max": 0.25}).run()
    assert result.decisions == 60 and result.final_eval.episodes[0].energy > 0
    assert not hasattr(env.unwrapped, "state")  # the object itself was never reset: each env is a copy of it
    assert Trainer.from_run_dir(tmp_path / "r", steps=80).run(resume=True).decisions == 80  # this process: it can
    probe = f"from lyap_rl import Trainer; Trainer.from_run_dir({str(tmp_path / 'r')!r}, steps=100).run(resume=True)"
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    assert r.returncode != 0 and "callable:PendulumEnv-object" in r.stderr.splitlines()[-1], r.stderr[-500:]
    with pytest.raises(ValueError, match=r"an env object takes no settings of its own, got \['g'\]"):
        Trainer("seac", env, tmp_path / "q", cfg, tc, env_kwargs={"g": 9.0})
    from lyap_rl.environments import make_env

    with pytest.raises(ValueError, match="already elastic"):
        Trainer("seac", make_env("point_mass"), tmp_path / "p", cfg, tc)


def test_a_callback_sets_the_evaluation_schedule(tmp_path):
    from lyap_rl import Callback

    class AtSquares(Callback):
        def __init__(self):
            self.at = []

        def evaluation_due(self, decision):
            return decision in (16, 49, 81)

        def on_evaluation(self, agent, result, decision):
            self.at.append(decision)

    cb = AtSquares()
    Trainer("seac", "point_mass", tmp_path / "r", SEACConfig(k_init=10, **SMALL),
            TrainConfig(steps=100, eval_every=0, eval_episodes=1, progress=False)).run(callbacks=[cb])
    assert cb.at == [16, 49, 81, 100]  # the callback's, then the final evaluation
    rows = list(__import__("csv").DictReader(open(tmp_path / "r" / "eval_metrics.csv")))
    assert [int(r["decision"]) for r in rows] == [16, 49, 81, 100]


def test_a_sweep_plan_builds_each_task_once_to_check_it_not_once_per_run(monkeypatch):
    """Three methods x four seeds on a Gymnasium task: one build for the elastic methods' settings and one for
    SAC's fixed rate, not twelve."""
    import gymnasium

    from lyap_rl.sweep import SweepConfig

    made = []
    real = gymnasium.make
    monkeypatch.setattr(gymnasium, "make", lambda *a, **k: made.append(a[0]) or real(*a, **k))
    cfg = SweepConfig.from_dict({"algos": {"moseac": {}, "seac": {}, "sac": {"fixed_rate_hz": 20.0}},
                                 "envs": {"gym:Pendulum-v1": {"d_max": 0.25}}, "seeds": [0, 1, 2, 3],
                                 "train": {"steps": 100}})
    made.clear()  # from_dict may check the plan: count what the runs need
    assert len(cfg.runs()) == 12 and made == ["Pendulum-v1"] * 2


def test_a_run_description_trains_as_it_is(tmp_path):
    from lyap_rl.config import RunConfig

    rc = RunConfig.build("seac", "point_mass", {"algo": {"k_init": 10, **{k: list(v) if isinstance(v, tuple) else v
                                                                        for k, v in SMALL.items()}},
                                                 "train": {"steps": 40, "eval_every": 0, "eval_episodes": 1,
                                                           "progress": False}})
    result = Trainer(rc, tmp_path / "r").run()
    assert result.decisions == 40
    assert RunConfig.from_dict(json.loads((tmp_path / "r" / "config.json").read_text())).to_dict() == rc.to_dict()
    with pytest.raises(ValueError, match="takes the folder only"):
        Trainer(rc, tmp_path / "q", train_config=TrainConfig(steps=10))
