"""The finite-SMDP environment against its FiniteSMDP, and the LyapunovMonitor's V by hand."""

import numpy as np
import pytest
import torch

from lyap_rl.environments import make_env
from lyap_rl.verify.smdp_env import SMDPEnv, action_centres, action_index


def test_action_bins_and_centres():
    assert [action_index(u, 3) for u in (-1.0, -0.34, -0.33, 0.3, 0.34, 1.0, 7.0)] == [0, 0, 1, 1, 2, 2, 2]
    np.testing.assert_allclose(action_centres(4), [-0.75, -0.25, 0.25, 0.75])
    assert all(action_index(u, 4) == i for i, u in enumerate(action_centres(4)))


def test_env_follows_the_mdp_rewards_and_transitions():
    env = make_env("finite_smdp", n_states=3, n_actions=2, n_durations=3, mdp_seed=5, episode_decisions=100000)
    mdp = env.unwrapped.mdp
    obs, info = env.reset(seed=0)
    assert obs.tolist() == np.eye(3)[info["state"]].tolist()
    counts = np.zeros(3)
    for _ in range(4000):
        s = int(np.argmax(obs))
        obs, r, term, trunc, info = env.step(np.array([0.5, 0.1]))  # action 1, D = 0.1 s = 2 units
        assert info["action_index"] == 1 and info["duration_units"] == 2 and info["duration"] == pytest.approx(0.1)
        assert r == mdp.r_task[s, 1, 1] and not term
        if s == 0:
            counts[int(np.argmax(obs))] += 1
    # empirical next-state frequencies from state 0 against P[0, 1, 1] (binomial 4-sigma band)
    n = counts.sum()
    p = mdp.P[0, 1, 1]
    assert np.all(np.abs(counts / n - p) <= 4 * np.sqrt(p * (1 - p) / n) + 1e-9)


def test_truncation_refused_options_and_bad_settings():
    env = make_env("finite_smdp", episode_decisions=2)
    env.reset(seed=1)
    env.step(np.array([0.0, 0.05]))
    *_, trunc, _ = env.step(np.array([0.0, 0.05]))
    assert trunc
    with pytest.raises(RuntimeError, match="reset"):
        env.step(np.array([0.0, 0.05]))
    with pytest.raises(ValueError, match="option"):
        SMDPEnv(option={"kind": "rbf"})
    with pytest.raises(ValueError, match="n_durations"):
        make_env("finite_smdp", n_durations=1)


def test_monitor_V_by_hand_and_the_causes_of_rises():
    from lyap_rl import MOSEAC, MOSEACConfig
    from lyap_rl.verify import LyapunovMonitor, soft_q_star
    from lyap_rl.verify.monitor import LyapunovRecord

    env = make_env("finite_smdp", n_states=2, n_actions=2, n_durations=2, mdp_seed=1)
    cfg = MOSEACConfig(hidden=(8,), temperature=0.05, gamma=0.8, eps_coef=0.2, psi=0.5, alpha_max=2.0, window=2)
    agent = MOSEAC(2, 1, (0.05, 0.1), cfg, seed=0)
    mon = LyapunovMonitor(env, every=1)
    rec = mon.measure(agent)
    # by hand: the critic at one-hot states, bin centres (-0.5, 0.5) and D in {0.05, 0.1} s (normalised -1, 1)
    q = np.zeros((2, 2, 2))
    for s in range(2):
        for a, u in enumerate((-0.5, 0.5)):
            for k, y in enumerate((-1.0, 1.0)):
                with torch.no_grad():
                    q[s, a, k] = agent.sac.critic(torch.eye(2)[s:s + 1], torch.tensor([[u, y]])).min(0).values.item()
    qs = soft_q_star(env.unwrapped.mdp, alpha_m=1.0, temperature=0.05, gamma=0.8, eps_coef=0.2).q
    assert rec.V_moving == pytest.approx(0.5 + ((q - qs) ** 2).sum(), rel=1e-6)
    assert rec.V_frozen == pytest.approx(rec.V_moving)  # alpha_m = alpha_m0: the two readings agree
    assert rec.sup_error == pytest.approx(np.abs(q - qs).max(), rel=1e-6)
    # causes: planted records
    mon.alpha_max = 2.0
    mon.records = [LyapunovRecord(0, 0, 1.0, 5.0, 5.0, 1, 1), LyapunovRecord(1, 1, 1.5, 6.0, 6.0, 1, 1),
                   LyapunovRecord(2, 2, 2.0, 4.0, 4.0, 1, 1), LyapunovRecord(3, 3, 2.0, 4.5, 4.5, 1, 1)]
    inc = mon.increases()
    assert [(v.updates, v.cause, v.at_cap) for v in inc] == [(1, "alpha_m", False), (3, "learning", True)]
    assert [v.updates for v in mon.at_cap()] == [3]
    with pytest.raises(ValueError, match="SMDPEnv"):
        LyapunovMonitor(make_env("point_mass"))
