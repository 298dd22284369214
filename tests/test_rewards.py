import numpy as np
import pytest

from lyap_rl import rewards


def test_alpha_eps_hand_values():
    # sigmoid(0) = 1/2 -> 0.2 * 1/2 = 0.1; sigmoid(1) = e/(1+e)
    assert rewards.alpha_eps(1.0) == pytest.approx(0.1)
    assert rewards.alpha_eps(2.0) == pytest.approx(0.2 * (1 - np.e / (1 + np.e)))
    assert rewards.alpha_eps(1.0, coef=0.02) == pytest.approx(0.01)


def test_moseac_reward_hand_values():
    # alpha_m = 2, R_t = 0.5, D = 0.1, D_min = 0.05: 2 * 0.5 * 0.5 - 0.2 * (1 - e/(1+e))
    expected = 0.5 - 0.2 * (1 / (1 + np.e))
    got = rewards.moseac_reward(np.array([0.5]), np.array([0.1]), alpha_m=2.0, d_min=0.05)
    assert got.shape == (1,)
    assert got[0] == pytest.approx(expected)


def test_moseac_reward_shapes_and_r_tau():
    rt = np.ones((3, 2))
    d = np.full((3, 2), 0.2)
    out = rewards.moseac_reward(rt, d, alpha_m=1.0, d_min=0.05, eps_coef=0.0)
    assert out.shape == (3, 2)
    np.testing.assert_allclose(out, 0.25)
    np.testing.assert_allclose(rewards.r_tau([0.05, 0.1], 0.05), [1.0, 0.5])


def test_seac_reward_hand_values():
    got = rewards.seac_reward(np.array([1.0, 0.0]), np.array([0.1, 0.2]), w_task=3.0, w_energy=0.001, w_time=0.01)
    np.testing.assert_allclose(got, [3.0 - 0.001 - 0.001, -0.001 - 0.002])


@pytest.mark.parametrize("bad", [0.0, -1.0])
def test_r_tau_rejects_bad_d_min(bad):
    with pytest.raises(ValueError, match="d_min"):
        rewards.r_tau([0.1], bad)
