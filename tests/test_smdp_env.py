"""The finite-SMDP environment against its FiniteSMDP, and the LyapunovMonitor's V by hand."""

import math

import numpy as np
import pytest
import torch

from lyap_rl.environments import make_env
from lyap_rl.verify.smdp import FiniteSMDP, soft_q_star
from lyap_rl.verify.smdp_env import SMDPEnv, SMDPEnvConfig, action_centres, action_index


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
    from lyap_rl.verify import LyapunovMonitor
    from lyap_rl.verify.monitor import LyapunovRecord

    env = make_env("finite_smdp", n_states=2, n_actions=2, n_durations=2, mdp_seed=1)
    agent = _moseac()
    mon = LyapunovMonitor(env, every=1)
    rec = mon.measure(agent)
    q = _critic_grid(agent)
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


# -- the Lyapunov monitor: every field of a record by hand, its cadence, cache and messages ----------------

def _moseac(**kw):
    from lyap_rl import MOSEAC, MOSEACConfig

    cfg = MOSEACConfig(hidden=(8,), temperature=0.05, gamma=0.8, eps_coef=0.2, psi=0.5, alpha_max=2.0, window=2,
                       **kw)
    return MOSEAC(2, 1, (0.05, 0.1), cfg, seed=0)


def _critic_grid(agent):
    """The critic by hand at one-hot states, bin centres (-0.5, 0.5) and D in {0.05, 0.1} s (normalised -1, 1)."""
    q = np.zeros((2, 2, 2))
    for s in range(2):
        for a, u in enumerate((-0.5, 0.5)):
            for k, y in enumerate((-1.0, 1.0)):
                with torch.no_grad():
                    q[s, a, k] = agent.learner.critic(torch.eye(2)[s:s + 1], torch.tensor([[u, y]])).min(0).values.item()
    return q


def test_monitor_record_fields_by_hand_away_from_alpha_m0():
    from lyap_rl.verify import LyapunovMonitor

    env = make_env("finite_smdp", n_states=2, n_actions=2, n_durations=2, mdp_seed=1)
    agent = _moseac()
    agent.alpha_m.load_state_dict({"alpha_m": 1.5, "increases": 1, "rewards": []})
    mon = LyapunovMonitor(env, every=1)
    assert mon.alpha_max == math.inf and mon.records == []
    rec = mon.measure(agent, 7, 9)
    q = _critic_grid(agent)
    mdp = env.unwrapped.mdp
    q15 = soft_q_star(mdp, alpha_m=1.5, temperature=0.05, gamma=0.8, eps_coef=0.2).q
    q10 = soft_q_star(mdp, alpha_m=1.0, temperature=0.05, gamma=0.8, eps_coef=0.2).q
    sq = ((q - q15) ** 2).sum()
    assert (rec.updates, rec.decision, rec.alpha_m) == (7, 9, 1.5) and mon.alpha_max == 2.0
    assert rec.V_moving == pytest.approx(0.5 * 1.5**2 + sq, rel=1e-6)
    assert rec.V_frozen == pytest.approx(0.5 * 1.5**2 + ((q - q10) ** 2).sum(), rel=1e-6)
    assert rec.sq_error == pytest.approx(sq, rel=1e-6) and rec.sup_error == pytest.approx(np.abs(q - q15).max(), 1e-6)
    np.testing.assert_allclose(mon.q_theta(agent), q, rtol=1e-6)
    assert mon.q_theta(agent).dtype == np.float64
    first = mon.measure(agent)
    assert (first.updates, first.decision) == (0, 0)  # the defaults
    # the reference is cached per (alpha_m, temperature)
    assert mon.q_star(agent, 1.5) is mon.q_star(agent, 1.5)
    # an explicit temperature replaces the agent's
    mon2 = LyapunovMonitor(env, temperature=0.2)
    np.testing.assert_allclose(mon2.q_star(agent, 1.0),
                               soft_q_star(mdp, alpha_m=1.0, temperature=0.2, gamma=0.8, eps_coef=0.2).q, rtol=1e-9)


def test_monitor_per_second_reference_and_its_dt_ref_check():
    from lyap_rl.verify import LyapunovMonitor

    env = make_env("finite_smdp", n_states=2, n_actions=2, n_durations=2, mdp_seed=1)  # unit 0.05 s
    mdp = env.unwrapped.mdp
    ok = _moseac(discount="per-second", dt_ref=0.05)
    np.testing.assert_allclose(LyapunovMonitor(env).q_star(ok, 1.0), soft_q_star(
        mdp, alpha_m=1.0, temperature=0.05, gamma=0.8, discount="per-second", eps_coef=0.2).q, rtol=1e-6)  # float32 T
    with pytest.raises(ValueError) as err:
        LyapunovMonitor(env).q_star(_moseac(discount="per-second", dt_ref=0.1), 1.0)
    assert str(err.value) == ("dt_ref=0.1 must equal the env's unit=0.05 for the per-second discount to be the "
                              "SMDP's gamma^k")


def test_monitor_arguments_cadence_and_summaries():
    from lyap_rl import SAC, FixedSACConfig
    from lyap_rl.verify import LyapunovMonitor
    from lyap_rl.verify.monitor import LyapunovRecord, VIncrease

    env = make_env("finite_smdp", n_states=2, n_actions=2, n_durations=2, mdp_seed=1)
    for bad, message in ((make_env("point_mass"), "env must be the finite-SMDP environment (SMDPEnv), got PointMass"),):
        with pytest.raises(ValueError) as err:
            LyapunovMonitor(bad)
        assert str(err.value).startswith(message)
    for every in (0, True, 1.0):
        with pytest.raises(ValueError) as err:
            LyapunovMonitor(env, every=every)
        assert str(err.value) == f"every must be an int >= 1, got {every!r}"
    mon = LyapunovMonitor(env, every=3)
    assert mon.every == 3 and mon.temperature is None and mon.env is env.unwrapped
    agent = _moseac()
    for u in range(1, 8):
        mon.on_update(agent, u, 10 * u)
    assert [(r.updates, r.decision) for r in mon.records] == [(3, 30), (6, 60)]
    with pytest.raises(ValueError) as err:
        mon.on_update(SAC(2, 1, None, FixedSACConfig(hidden=(8,)), seed=0), 3, 3)
    assert str(err.value) == "LyapunovMonitor needs a MOSEAC agent (the candidate contains alpha_m)"
    mon.alpha_max = 2.0
    mon.records = [LyapunovRecord(0, 0, 1.0, 5.0, 5.0, 1, 1), LyapunovRecord(1, 1, 1.5, 6.0, 7.0, 1, 1),
                   LyapunovRecord(2, 2, 2.0, 6.0, 6.0, 1, 1), LyapunovRecord(3, 3, 2.0, 4.0, 4.0, 1, 1),
                   LyapunovRecord(4, 4, 2.0, 4.5, 4.5, 1, 1), LyapunovRecord(5, 5, 2.0, 6.5, 4.5, 1, 1)]
    assert mon.increases() == [VIncrease(1, 5.0, 6.0, 1.0, 1.5, "alpha_m", False),  # equal V is no rise
                               VIncrease(4, 4.0, 4.5, 2.0, 2.0, "learning", True),
                               VIncrease(5, 4.5, 6.5, 2.0, 2.0, "learning", True)]
    assert mon.at_cap() == mon.increases()[1:]
    d = mon.to_dict()
    assert d["records"][1] == {"updates": 1, "decision": 1, "alpha_m": 1.5, "V_moving": 6.0, "V_frozen": 7.0,
                               "sup_error": 1, "sq_error": 1}
    assert d["increases"][0] == {"updates": 1, "V_before": 5.0, "V_after": 6.0, "alpha_m_before": 1.0,
                                 "alpha_m_after": 1.5, "cause": "alpha_m", "at_cap": False}
    assert len(d["records"]) == 6 and len(d["increases"]) == 3
    mon.alpha_max = 2.5  # below the cap at both records: no rise is "at the cap"
    assert mon.at_cap() == []


def test_monitor_unwraps_a_wrapped_env_and_uses_the_agents_penalty():
    import gymnasium as gym

    from lyap_rl.verify import LyapunovMonitor

    env = make_env("finite_smdp", n_states=2, n_actions=2, n_durations=2, mdp_seed=1)
    mon = LyapunovMonitor(gym.wrappers.RecordEpisodeStatistics(env))
    assert mon.env is env.unwrapped
    from lyap_rl import MOSEAC, MOSEACConfig

    agent = MOSEAC(2, 1, (0.05, 0.1), MOSEACConfig(hidden=(8,), temperature=0.05, gamma=0.8, eps_coef=0.05), seed=0)
    want = soft_q_star(env.unwrapped.mdp, alpha_m=1.0, temperature=float(agent.learner.temperature), gamma=0.8,
                       eps_coef=0.05, tol=1e-12).q
    np.testing.assert_allclose(mon.q_star(agent, 1.0), want, atol=1e-9)


# -- exact values by hand --

@pytest.mark.parametrize("kw, message", [
    ({"n_states": 0}, "n_states must be a finite number >= 1 and <= 1000, got 0"),
    ({"n_states": 1001}, "n_states must be a finite number >= 1 and <= 1000, got 1001"),
    ({"n_actions": 0}, "n_actions must be a finite number >= 1 and <= 100, got 0"),
    ({"n_actions": 101}, "n_actions must be a finite number >= 1 and <= 100, got 101"),
    ({"n_durations": 1}, "n_durations must be a finite number >= 2 and <= 100, got 1"),
    ({"n_durations": 101}, "n_durations must be a finite number >= 2 and <= 100, got 101"),
    ({"mdp_seed": -1}, "mdp_seed must be a finite number >= 0, got -1"),
    ({"concentration": 0.0}, "concentration must be a finite number > 0, got 0.0"),
    ({"unit": 0.0}, "unit must be a finite number > 0, got 0.0"),
    ({"episode_decisions": 0}, "episode_decisions must be a finite number >= 1, got 0"),
])
def test_smdp_env_config_errors(kw, message):
    with pytest.raises(ValueError) as err:
        SMDPEnvConfig(**kw)
    assert str(err.value) == message


def test_smdp_env_config_bounds_and_defaults():
    assert SMDPEnvConfig().to_dict() == {"n_states": 4, "n_actions": 2, "n_durations": 3, "mdp_seed": 0,
                                         "concentration": 1.0, "unit": 0.05, "episode_decisions": 50}
    for kw in ({"n_states": 1}, {"n_states": 1000}, {"n_actions": 1}, {"n_actions": 100}, {"n_durations": 2},
               {"n_durations": 100}, {"episode_decisions": 1}):
        SMDPEnvConfig(**kw)
    m = SMDPEnvConfig(n_states=3, n_actions=2, n_durations=4, mdp_seed=9, concentration=0.3).mdp()
    ref = FiniteSMDP.random(3, 2, (1, 2, 3, 4), seed=9, concentration=0.3)
    np.testing.assert_array_equal(m.P, ref.P)
    np.testing.assert_array_equal(m.r_task, ref.r_task)
    np.testing.assert_array_equal(m.durations, [1.0, 2.0, 3.0, 4.0])


def test_action_bins_by_hand():
    np.testing.assert_allclose(action_centres(1), [0.0])
    np.testing.assert_allclose(action_centres(2), [-0.5, 0.5])
    # floor((u + 1) A / 2), capped at A - 1, after clipping u to [-1, 1]
    assert [action_index(u, 4) for u in (-5.0, -1.0, -0.51, -0.5, -0.01, 0.0, 0.49, 0.5, 0.99, 1.0, 5.0)] == \
        [0, 0, 0, 1, 1, 2, 2, 3, 3, 3, 3]
    assert action_index(0.3, 1) == 0 and isinstance(action_index(0.3, 2), int)


def test_smdp_env_spaces_and_first_steps_by_hand():
    env = SMDPEnv(n_states=3, n_actions=2, n_durations=3, unit=0.1, mdp_seed=2, episode_decisions=3)
    assert env.observation_space.shape == (3,) and env.observation_space.dtype == np.float32
    assert env.observation_space.low.tolist() == [0.0] * 3 and env.observation_space.high.tolist() == [1.0] * 3
    np.testing.assert_allclose(env.action_space.low, [-1.0, 0.1], rtol=1e-6)
    np.testing.assert_allclose(env.action_space.high, [1.0, 0.3], rtol=1e-6)
    with pytest.raises(RuntimeError) as err:
        env.step(np.array([0.0, 0.1]))
    assert str(err.value) == "step() called before reset() or after the episode ended; call reset() first"
    obs, info = env.reset(seed=11)
    rng = np.random.default_rng(11)  # Gymnasium's np_random for seed 11
    s = int(rng.integers(3))
    assert info == {"duration": 0.0, "sim_time": 0.0, "success": False, "state": s}
    assert obs.dtype == np.float32 and obs.tolist() == np.eye(3)[s].tolist()
    t = 0.0
    for i, (u, d, a, k) in enumerate([(0.7, 0.2, 1, 2), (-0.2, 0.1, 0, 1), (0.0, 0.3, 1, 3)]):
        obs, r, term, trunc, info = env.step(np.array([u, d]))
        s_next = int(rng.choice(3, p=env.mdp.P[s, a, k - 1]))
        t += k * 0.1
        assert r == env.mdp.r_task[s, a, k - 1] and term is False and trunc is (i == 2)
        assert info == pytest.approx({"duration": k * 0.1, "sim_time": t, "success": False, "state": s_next,
                                      "action_index": a, "duration_units": k, "requested_duration": d})
        assert obs.tolist() == np.eye(3)[s_next].tolist()
        s = s_next
    with pytest.raises(RuntimeError):
        env.step(np.array([0.0, 0.1]))
    obs, info = env.reset(seed=3)
    assert info["sim_time"] == 0.0 and env.k == 0


def test_smdp_env_fixed_rate_and_normalised_durations():
    env = SMDPEnv(fixed_rate_hz=5.0, unit=0.1, n_durations=3)  # 0.2 s = 2 units
    assert env.action_space.shape == (1,) and env.durations.fixed_duration == pytest.approx(0.2)
    env.reset(seed=0)
    *_, info = env.step(np.array([0.9]))
    assert info["duration_units"] == 2 and "requested_duration" not in info and info["action_index"] == 1
    env = SMDPEnv(duration_action="normalised", unit=0.1, n_durations=3)
    np.testing.assert_allclose(env.action_space.low, [-1.0, -1.0])
    env.reset(seed=0)
    *_, info = env.step(np.array([0.0, 1.0]))  # D = 1 in [-1, 1] is D_max = 0.3 s
    assert info["duration_units"] == 3 and info["requested_duration"] == pytest.approx(0.3)
    with pytest.raises(ValueError) as err:
        SMDPEnv(option={"kind": "rbf"})
    assert str(err.value) == "option: the finite SMDP has discrete actions; options (CTCO) do not apply to it"
