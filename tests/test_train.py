import csv

import numpy as np
import pytest
import torch

from lyap_rl import MOSEACConfig, Trainer, TrainConfig
from lyap_rl.algos import NonFiniteLossError

TIMING = {"decisions_per_s", "wall_time"}


def _rows(path):
    with open(path) as f:
        return [{k: v for k, v in r.items() if k not in TIMING} for r in csv.DictReader(f)]


def _cfg(**kw):
    return MOSEACConfig(hidden=(16, 16), batch_size=32, buffer_size=5000, k_init=100, psi=0.05, window=3, **kw)


def _train(tmp, steps, **kw):
    tc = TrainConfig(steps=steps, seed=3, eval_every=300, eval_episodes=2, checkpoint_every=150, progress=False, **kw)
    return Trainer("moseac", "point_mass", tmp, _cfg(), tc)


def test_same_seed_same_metrics(tmp_path):
    _train(tmp_path / "a", 400).run()
    _train(tmp_path / "b", 400).run()
    assert _rows(tmp_path / "a/metrics.csv") == _rows(tmp_path / "b/metrics.csv")
    assert _rows(tmp_path / "a/eval_metrics.csv") == _rows(tmp_path / "b/eval_metrics.csv")


@pytest.mark.parametrize("async_env", [False, True])
def test_interrupted_and_resumed_run_matches_uninterrupted(tmp_path, monkeypatch, async_env):
    full = _train(tmp_path / "full", 700, async_env=async_env)
    full.run()

    # interrupt: crash the run partway through (after a periodic checkpoint was written)
    part = _train(tmp_path / "part", 700, async_env=async_env)
    calls = {"n": 0}
    orig_update = type(part).run.__globals__["Agent"].update

    def crashing_update(self):
        calls["n"] += 1
        if calls["n"] == 450:
            raise KeyboardInterrupt
        return orig_update(self)

    monkeypatch.setattr("lyap_rl.algos.agent.Agent.update", crashing_update)
    with pytest.raises(KeyboardInterrupt):
        part.run()
    monkeypatch.undo()
    state = torch.load(tmp_path / "part/checkpoint.pt", weights_only=False)
    assert 0 < state["loop"]["decision"] < 700 and state["loop"]["at_boundary"]
    Trainer.from_run_dir(tmp_path / "part").run(resume=True)
    assert _rows(tmp_path / "full/metrics.csv") == _rows(tmp_path / "part/metrics.csv")
    assert _rows(tmp_path / "full/eval_metrics.csv") == _rows(tmp_path / "part/eval_metrics.csv")
    a = torch.load(tmp_path / "full/checkpoint.pt", weights_only=False)["agent"]["sac"]["actor"]
    b = torch.load(tmp_path / "part/checkpoint.pt", weights_only=False)["agent"]["sac"]["actor"]
    for k in a:
        torch.testing.assert_close(a[k], b[k], rtol=0, atol=0)


def test_async_env_is_deterministic_and_owes_the_same_updates(tmp_path):
    sync = _train(tmp_path / "s", 500).run()
    runs = [_train(tmp_path / n, 500, async_env=True).run() for n in ("a", "b")]
    assert _rows(tmp_path / "a/metrics.csv") == _rows(tmp_path / "b/metrics.csv")
    assert _rows(tmp_path / "a/eval_metrics.csv") == _rows(tmp_path / "b/eval_metrics.csv")
    assert runs[0].updates == sync.updates == 500 - 100  # one update per decision after k_init
    # before learning starts the policy is the same, so the warm-up episodes are the same
    s_rows, a_rows = _rows(tmp_path / "s/metrics.csv"), _rows(tmp_path / "a/metrics.csv")
    warm = [r for r in s_rows if int(r["decision"]) <= 100]
    assert warm and a_rows[: len(warm)] == warm
    # after it, acting one decision behind on the updates makes it a different run
    assert a_rows != s_rows


def test_env_worker_steps_like_the_local_env():
    from lyap_rl.env_worker import EnvWorker
    from lyap_rl.environments import make_env

    import functools

    factory = functools.partial(make_env, "point_mass")
    local, worker = factory(), EnvWorker(factory)
    try:
        rng = np.random.default_rng(0)
        for episode in range(2):
            a, b = local.reset(seed=episode), worker.reset(seed=episode)
            np.testing.assert_array_equal(a[0], b[0])
            for _ in range(200):
                action = rng.uniform(local.action_space.low, local.action_space.high)
                la, wa = local.step(action), worker.step(action)
                np.testing.assert_array_equal(la[0], wa[0])
                assert la[1:4] == wa[1:4]
                assert set(la[4]) == set(wa[4])
                for k, v in la[4].items():
                    np.testing.assert_array_equal(v, wa[4][k], err_msg=k)
                if la[2] or la[3]:
                    break
    finally:
        local.close()
        worker.close()


def test_checkpoint_holds_schedules_buffer_and_rngs(tmp_path):
    _train(tmp_path, 400).run()
    state = torch.load(tmp_path / "checkpoint.pt", weights_only=False)
    agent = state["agent"]
    assert {"alpha_m", "buffer", "rng", "sac"} <= set(agent)
    assert {"rewards", "alpha_m", "increases"} <= set(agent["alpha_m"])
    assert agent["buffer"]["size"] == 400
    assert {"generator", "actor_opt", "critic_opt", "log_temperature", "critic_target"} <= set(agent["sac"])
    assert len(agent["sac"]["actor_opt"]["param_groups"]) == 2  # the actor's parameters and the temperature
    assert state["loop"]["decision"] == 400


def test_non_finite_loss_stops_and_keeps_last_checkpoint(tmp_path, monkeypatch):
    tr = _train(tmp_path, 700)
    calls = {"n": 0}
    from lyap_rl.algos.sac_core import SoftActorCritic

    orig = SoftActorCritic.update

    def poisoned(self, *a):
        calls["n"] += 1
        out = orig(self, *a)
        return out * float("nan") if calls["n"] >= 400 else out

    monkeypatch.setattr(SoftActorCritic, "update", poisoned)
    with pytest.raises(NonFiniteLossError, match="non-finite loss"):
        tr.run()
    state = torch.load(tmp_path / "checkpoint.pt", weights_only=False)
    assert state["loop"]["decision"] < 500  # the last good periodic checkpoint, before the NaN
    for v in state["agent"]["sac"]["actor"].values():
        assert torch.isfinite(v).all()


def test_diagnostics_columns_against_the_buffer(tmp_path):
    """The episode's discounted return in metrics.csv equals the one recomputed from the stored rewards."""
    cfg = MOSEACConfig(hidden=(16, 16), batch_size=32, buffer_size=5000, k_init=100, psi=0.05, window=3, gamma=0.9,
                       discount="per-second", dt_ref=0.05)
    tr = Trainer("moseac", "point_mass", tmp_path, cfg,
                 TrainConfig(steps=400, seed=3, eval_every=0, eval_episodes=1, progress=False))
    tr.run()
    with open(tmp_path / "metrics.csv") as f:
        rows = list(csv.DictReader(f))
    buf = tr.agent.buffer.data
    start = 0
    for row in rows[:3]:
        n = int(row["energy"])
        r, d = buf["reward"][start:start + n], buf["duration"][start:start + n]
        disc = np.concatenate([[1.0], np.cumprod(0.9 ** (d / 0.05))[:-1]])  # gamma^(elapsed / dt_ref) before each
        assert float(row["discounted_return"]) == pytest.approx(float(np.sum(disc * r)), rel=1e-9, abs=1e-12)
        assert float(row["mean_duration"]) == pytest.approx(float(d.mean()))
        lo, hi = 0.05, 0.25
        assert float(row["dur_saturation"]) == pytest.approx(float(np.mean(np.isclose(d, lo) | np.isclose(d, hi))))
        start += n
    late = rows[-1]
    assert np.isfinite(float(late["q_mean"])) and float(late["td_abs"]) >= 0 and np.isfinite(float(late["q_start"]))
    assert 0.0 <= float(late["act_saturation"]) <= 1.0


def test_best_checkpoint_rule_breaks_return_ties_by_time():
    from lyap_rl.train import is_better

    inf = float("inf")
    assert is_better(1.0, 30.0, -inf, inf)  # the first evaluation
    assert is_better(117.3, 33.0, 117.2, 20.0)  # a higher return wins whatever the time
    assert not is_better(117.2, 20.0, 117.3, 33.0)
    # all-lap evaluations return the same up to float rounding: the faster laps win, the slower do not
    assert is_better(117.30000000000007, 29.0, 117.3, 33.0)
    assert not is_better(117.29999999999995, 33.5, 117.3, 33.0)
    assert not is_better(117.3, 33.0, 117.3, 33.0)  # an exact repeat keeps the earliest
    assert is_better(117.3, 29.0, 117.3, float("nan")) is False  # an old checkpoint's unknown time: no tie-break


def test_snapshot_equals_the_final_policy_of_the_shorter_run(tmp_path):
    """The docstring's promise: the snapshot at N of a longer run is the final policy of a run of N decisions."""
    import torch

    from lyap_rl.config import SEACConfig, TrainConfig
    from lyap_rl.train import Trainer, load_agent, snapshot_path

    algo = SEACConfig(hidden=(16, 16), batch_size=32, k_init=50)
    for name, steps, snaps in (("long", 300, (200,)), ("short", 200, ())):
        Trainer("seac", "point_mass", tmp_path / name, algo,
                TrainConfig(steps=steps, seed=3, eval_every=100, eval_episodes=1, progress=False,
                            snapshots=snaps)).run()
    assert snapshot_path(tmp_path / "long", 200).is_file()
    snap, env1, _ = load_agent(tmp_path / "long", snapshot=200)
    short, env2, _ = load_agent(tmp_path / "short")
    for p, q in zip(snap.learner.actor.parameters(), short.learner.actor.parameters()):
        assert torch.equal(p, q)
    env1.close(), env2.close()
    with pytest.raises(ValueError, match="snapshots"):
        TrainConfig(steps=100, snapshots=(150,))
    with pytest.raises(ValueError, match="snapshots"):
        TrainConfig(steps=100, snapshots=(50, 50))


def test_a_checkpoint_from_before_new_settings_existed_resumes(tmp_path):
    """Settings added to the library later (with defaults) must not make old checkpoints unresumable; a
    genuinely different setting still does."""
    import torch

    from lyap_rl.config import SEACConfig, TrainConfig
    from lyap_rl.train import RunDirError, Trainer

    algo = SEACConfig(hidden=(16, 16), batch_size=32, k_init=50)
    out = tmp_path / "run"
    Trainer("seac", "point_mass", out, algo, TrainConfig(steps=200, seed=0, eval_every=0, eval_episodes=1,
                                                         progress=False)).run()
    state = torch.load(out / "checkpoint.pt", weights_only=False)
    del state["config"]["algo"]["critic_layer_norm"], state["config"]["algo"]["max_grad_norm"]  # an older version's
    del state["config"]["train"]["snapshots"]
    del state["loop"]["best_time"]
    torch.save(state, out / "checkpoint.pt")
    res = Trainer.from_run_dir(out, steps=300, progress=False).run(resume=True)
    assert res.decisions == 300
    state = torch.load(out / "checkpoint.pt", weights_only=False)
    state["config"]["algo"]["actor_lr"] = 0.123
    torch.save(state, out / "checkpoint.pt")
    with pytest.raises(RunDirError, match="differs"):
        Trainer.from_run_dir(out, steps=400, progress=False).run(resume=True)
