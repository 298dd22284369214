import numpy as np
import pytest
import torch

from lyap_rl import MOSEAC, SAC, SEAC, FixedSACConfig, MOSEACConfig, SEACConfig
from lyap_rl.algos.sac_core import soft_target


def test_soft_target_hand_values():
    r = torch.tensor([1.0, 1.0])
    g = torch.tensor([0.9, 0.9])
    term = torch.tensor([1.0, 0.0])
    q = torch.tensor([5.0, 5.0])
    logp = torch.tensor([-2.0, -2.0])
    y = soft_target(r, g, term, q, logp, 0.5)
    # terminated: r only; otherwise r + 0.9 * (5 + 0.5 * 2) = 1 + 5.4
    np.testing.assert_allclose(y.numpy(), [1.0, 6.4])


def test_discount_modes_by_hand():
    durations = np.array([1 / 30, 0.05, 0.2])
    per_dec = MOSEAC(3, 1, (1 / 30, 0.2), MOSEACConfig(gamma=0.9, discount="per-decision"))
    np.testing.assert_allclose(per_dec.discount(durations), [0.9, 0.9, 0.9])
    per_sec = MOSEAC(3, 1, (1 / 30, 0.2), MOSEACConfig(gamma=0.9, discount="per-second", dt_ref=0.05))
    np.testing.assert_allclose(per_sec.discount(durations), [0.9 ** (2 / 3), 0.9, 0.9**4])
    # a hold of 4 reference steps discounts like 4 reference decisions: semi-MDP consistency
    assert per_sec.discount(np.array([0.2]))[0] == pytest.approx(per_sec.discount(np.array([0.05]))[0] ** 4)


def _agent_with_one_transition(terminated: bool, truncated: bool, next_obs):
    ag = SAC(2, 1, None, FixedSACConfig(batch_size=4, buffer_size=4, gamma=0.5, temperature=0.1), seed=0)
    for _ in range(4):
        ag.store(np.zeros(2), np.zeros(1), 0.05, 1.0, terminated, truncated, next_obs)
    return ag


def _critic_loss(ag):
    return float(ag.update()[0])


def test_terminated_stops_bootstrapping_truncated_does_not():
    # With identical networks and batches, the critic loss depends on next_obs
    # only through the bootstrap term.
    term_a = _critic_loss(_agent_with_one_transition(True, False, np.array([5.0, -5.0])))
    term_b = _critic_loss(_agent_with_one_transition(True, False, np.array([-3.0, 7.0])))
    assert term_a == pytest.approx(term_b, rel=1e-6)
    trunc_a = _critic_loss(_agent_with_one_transition(False, True, np.array([5.0, -5.0])))
    trunc_b = _critic_loss(_agent_with_one_transition(False, True, np.array([-3.0, 7.0])))
    assert trunc_a != pytest.approx(trunc_b, rel=1e-3)


def test_stored_duration_is_the_executed_one():
    ag = MOSEAC(2, 1, (0.05, 0.25), MOSEACConfig(batch_size=1, buffer_size=2))
    ag.store(np.zeros(2), np.array([0.0, 1.0]), 0.1, 0.0, False, False, np.zeros(2))  # requested D_max, executed 0.1
    assert ag.buffer.data["duration"][0] == pytest.approx(0.1)
    assert ag.buffer.data["action"][0, -1] == pytest.approx((0.1 - 0.05) / 0.2 * 2 - 1)


def test_moseac_relabel_uses_current_alpha_m():
    cfg = dict(batch_size=1, buffer_size=2, alpha_m0=1.0, psi=0.5, alpha_max=5.0, window=2, eps_coef=0.0)
    for relabel, expected in [(False, 1.0 * 0.5), (True, 1.5 * 0.5)]:
        ag = MOSEAC(2, 1, (0.05, 0.25), MOSEACConfig(relabel=relabel, **cfg))
        ag.store(np.zeros(2), np.zeros(2), 0.1, 1.0, False, False, np.zeros(2))  # R = alpha_m * 1 * 0.05/0.1
        ag.on_episode_end(np.array([2.0]))
        ag.on_episode_end(np.array([1.0]))  # falling trend -> alpha_m = 1.5
        assert ag.alpha_m.alpha_m == 1.5
        batch = ag.buffer.sample(1, ag.rng)
        assert ag.batch_reward(batch)[0] == pytest.approx(expected)


def test_seac_scores_its_linear_reward():
    ag = SEAC(2, 1, (0.05, 0.25), SEACConfig(w_task=2.0, w_energy=0.1, w_time=1.0, batch_size=1, buffer_size=2))
    r = ag.store(np.zeros(2), np.zeros(2), 0.2, 0.5, False, False, np.zeros(2))
    assert r == pytest.approx(2 * 0.5 - 0.1 - 0.2)


@pytest.mark.parametrize("cls, bounds", [(MOSEAC, None), (SEAC, None), (SAC, (0.1, 0.2))])
def test_duration_head_mismatch_is_rejected(cls, bounds):
    with pytest.raises(ValueError, match="duration_bounds"):
        cls(2, 1, bounds)


def test_critic_losses_by_hand():
    from lyap_rl.algos.sac_core import critic_loss_fn

    q = torch.tensor([[0.5, 3.0], [0.0, -2.0]])  # two critics, batch of two
    y = torch.tensor([0.0, 0.0])
    # mse: critic 1 mean(0.25, 9) + critic 2 mean(0, 4)
    assert float(critic_loss_fn(q, y, "mse")) == pytest.approx((0.25 + 9) / 2 + 4 / 2)
    # huber: e^2 inside |e| <= 1, 2|e| - 1 outside
    assert float(critic_loss_fn(q, y, "huber")) == pytest.approx((0.25 + 5) / 2 + (0 + 3) / 2)
