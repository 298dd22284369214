"""The deployed policy's parameter average (``policy_average_rate``), against an independent computation."""

import csv

import numpy as np
import pytest
import torch

from lyap_rl import SAC, CTCOConfig, FixedSACConfig, SEACConfig, TrainConfig, Trainer
from lyap_rl.algos.agent import TrainedActor
from lyap_rl.algos.ctco import CTCO
from lyap_rl.evaluate import evaluate
from lyap_rl.train import load_agent

ALGOS = ("sac", "ctco")


def _agent(algo: str, rate: float):
    if algo == "sac":
        ag = SAC(3, 2, None, FixedSACConfig(hidden=(8, 8), batch_size=4, buffer_size=16, policy_average_rate=rate),
                 seed=0, fixed_duration=0.05)
        for i in range(8):
            ag.store(np.full(3, i / 8), np.zeros(2), 0.05, 0.1 * i, False, False, np.full(3, (i + 1) / 8))
        return ag
    ag = CTCO(3, 3, (0.05, 0.25), CTCOConfig(hidden=(8, 8), batch_size=4, buffer_size=16, policy_average_rate=rate),
              seed=0)
    info = {"substep_rewards": np.array([0.1]), "substep_durations": np.array([0.1])}
    for i in range(8):
        ag.store(np.full(3, i / 8), np.zeros(4), 0.1, 0.1, False, False, np.full(3, (i + 1) / 8), info)
    return ag


def _flat(module: torch.nn.Module) -> np.ndarray:
    return np.concatenate([p.detach().double().numpy().ravel() for p in module.parameters()])


@pytest.mark.parametrize("algo", ALGOS)
def test_average_is_the_closed_form_moving_average_of_the_iterates(algo):
    beta, k = 0.2, 6
    ag = _agent(algo, beta)
    thetas = [_flat(ag.learner.actor)]
    for _ in range(k):
        ag.update()
        thetas.append(_flat(ag.learner.actor))
    # theta_bar_K = (1 - b)^K theta_0 + sum_{j=1..K} b (1 - b)^(K - j) theta_j, summed in float64
    expected = (1 - beta) ** k * thetas[0] + sum(beta * (1 - beta) ** (k - j) * thetas[j] for j in range(1, k + 1))
    np.testing.assert_allclose(_flat(ag.learner.policy), expected, rtol=0, atol=1e-6)
    assert np.abs(_flat(ag.learner.policy) - thetas[-1]).max() > 1e-4  # it is not the last iterate


@pytest.mark.parametrize("algo", ALGOS)
def test_training_is_the_same_with_and_without_the_average(algo):
    plain, averaged = _agent(algo, 0.0), _agent(algo, 0.3)
    assert plain.learner.policy is plain.learner.actor
    for _ in range(5):
        assert torch.equal(plain.update(), averaged.update())
    for name in ("actor", "critic", "critic_target"):
        for p, q in zip(getattr(plain.learner, name).parameters(), getattr(averaged.learner, name).parameters()):
            assert torch.equal(p, q)
    obs = np.array([0.3, -0.2, 0.5])
    # exploration samples the actor (same draws), the deterministic action is the average's
    assert np.array_equal(plain.learner.act(obs), averaged.learner.act(obs))
    det = averaged.learner.act(obs, deterministic=True)
    with torch.inference_mode():
        expected = averaged.learner.policy.sample(torch.as_tensor(obs, dtype=torch.float32)[None], True)[0]
    np.testing.assert_array_equal(det, expected.numpy().astype(np.float64))
    assert not np.array_equal(det, plain.learner.act(obs, deterministic=True))


@pytest.mark.parametrize("algo", ALGOS)
def test_checkpoint_keeps_the_average(algo):
    ag = _agent(algo, 0.3)
    for _ in range(3):
        ag.update()
    fresh = _agent(algo, 0.3)
    fresh.load_state_dict(ag.state_dict())
    assert np.array_equal(_flat(fresh.learner.policy), _flat(ag.learner.policy))
    assert not np.array_equal(_flat(fresh.learner.policy), _flat(fresh.learner.actor))
    with pytest.raises(KeyError, match="policy_average"):  # a checkpoint of a run without the average
        fresh.load_state_dict(_agent(algo, 0.0).state_dict())


@pytest.mark.parametrize("rate", [-0.1, 1.5, float("nan")])
def test_rate_out_of_range_is_a_one_line_error(rate):
    with pytest.raises(ValueError, match=r"policy_average_rate must be a finite number >= 0 and <= 1"):
        SEACConfig(policy_average_rate=rate)


def _rows(path, drop=("decisions_per_s", "wall_time")):
    with open(path) as f:
        return [{k: v for k, v in r.items() if k not in drop} for r in csv.DictReader(f)]


def test_runs_evaluate_snapshot_and_keep_the_deployed_policy(tmp_path):
    """A run with the average trains exactly as one without; its evaluations, snapshot and final checkpoint
    are the average's."""
    runs = {}
    for name, rate, steps, snaps in (("plain", 0.0, 300, (200,)), ("avg", 0.05, 300, (200,)),
                                     ("avg_short", 0.05, 200, ())):
        algo = SEACConfig(hidden=(16, 16), batch_size=32, k_init=50, policy_average_rate=rate)
        Trainer("seac", "point_mass", tmp_path / name, algo,
                TrainConfig(steps=steps, seed=3, eval_every=100, eval_episodes=2, progress=False,
                            snapshots=snaps, eval_actor=rate > 0)).run()
        runs[name] = tmp_path / name
    assert _rows(runs["plain"] / "metrics.csv") == _rows(runs["avg"] / "metrics.csv")
    assert _rows(runs["plain"] / "eval_metrics.csv") != _rows(runs["avg"] / "eval_metrics.csv")
    # eval_actor: the trained actor's evaluations are those of the run without the average (the same actor)
    assert _rows(runs["plain"] / "eval_metrics.csv") == _rows(runs["avg"] / "eval_actor_metrics.csv")
    assert not (runs["plain"] / "eval_actor_metrics.csv").exists()
    plain_snap, env0, _ = load_agent(runs["plain"], snapshot=200)
    # the snapshot at 200 is the deployed policy of the 200-decision run
    snap, env1, _ = load_agent(runs["avg"], snapshot=200)
    short, env2, _ = load_agent(runs["avg_short"])
    assert np.array_equal(_flat(snap.learner.policy), _flat(short.learner.policy))
    assert np.array_equal(_flat(snap.learner.actor), _flat(plain_snap.learner.policy))  # the snapshot keeps the actor
    assert not np.array_equal(_flat(short.learner.policy), _flat(short.learner.actor))
    # the final evaluation was of the final checkpoint's average
    final, env3, trainer = load_agent(runs["avg"])
    again = evaluate(final, env3, trainer.train_config.eval_episodes, trainer.train_config.seed)
    last = _rows(runs["avg"] / "eval_metrics.csv")[-1]
    assert int(last["decision"]) == 300
    assert again.mean_return == pytest.approx(float(last["mean_return"]), rel=1e-12)
    actor_again = evaluate(TrainedActor(final), env3, trainer.train_config.eval_episodes, trainer.train_config.seed)
    assert actor_again.mean_return == pytest.approx(float(_rows(runs["plain"] / "eval_metrics.csv")[-1]["mean_return"]),
                                                    rel=1e-12)
    for env in (env0, env1, env2, env3):
        env.close()


def test_eval_actor_needs_an_average(tmp_path):
    with pytest.raises(ValueError, match="eval_actor needs a policy average"):
        Trainer("seac", "point_mass", tmp_path, SEACConfig(), TrainConfig(eval_actor=True))


def test_resume_cuts_the_actor_log_back_with_the_evaluations(tmp_path):
    from lyap_rl.runlog import EVAL_FIELDS, EVALS, EVALS_ACTOR, METRIC_FIELDS, METRICS, truncate_to_checkpoint

    def write(name, fields, n):
        with open(tmp_path / name, "w", newline="") as f:
            w = csv.DictWriter(f, fieldnames=fields)
            w.writeheader()
            w.writerows({k: (i if k in ("decision", "episode") else 0) for k in fields} for i in range(n))

    write(METRICS, METRIC_FIELDS, 4)
    write(EVALS, EVAL_FIELDS, 2)
    write(EVALS_ACTOR, EVAL_FIELDS, 3)  # a crash between the actor's row and the average's
    truncate_to_checkpoint(tmp_path, 4, 2, 3)
    assert len(_rows(tmp_path / EVALS_ACTOR)) == len(_rows(tmp_path / EVALS)) == 2
