import numpy as np
import pytest

from lyap_rl import rewards
import math
from lyap_rl import rewards as R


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


# -- exact values by hand --

@pytest.mark.parametrize("call, message", [
    (lambda: R.r_tau(1.0, 0.0), "d_min must be > 0, got 0.0"),
    (lambda: R.r_tau([0.1, 0.0], 0.05), "duration must be > 0"),
    (lambda: R.alpha_eps(1.0, -0.1), "coef must be >= 0, got -0.1"),
    (lambda: R.moseac_reward(1.0, 0.0, alpha_m=1.0, d_min=0.1), "duration must be > 0"),
    (lambda: R.moseac_reward(1.0, 0.5, alpha_m=1.0, d_min=0.0), "d_min must be > 0, got 0.0"),
    (lambda: R.decision_discount(1.0, gamma=1.0, mode="per-decision"), "gamma must be in (0, 1), got 1.0"),
    (lambda: R.decision_discount(1.0, gamma=0.0, mode="per-decision"), "gamma must be in (0, 1), got 0.0"),
    (lambda: R.decision_discount(1.0, gamma=0.9, mode="per-second", dt_ref=0.0), "dt_ref must be > 0, got 0.0"),
    (lambda: R.decision_discount(1.0, gamma=0.9, mode="per-minute"),
     "discount must be one of ('per-decision', 'per-second'), got 'per-minute'"),
    (lambda: R.ctco_option_reward([], 0.1, rho=1.0, duration_penalty=0.0),
     "substep_rewards must be a non-empty 1-D array, got shape (0,)"),
    (lambda: R.ctco_option_reward([[1.0]], 0.1, rho=1.0, duration_penalty=0.0),
     "substep_rewards must be a non-empty 1-D array, got shape (1, 1)"),
    (lambda: R.ctco_option_reward([1.0], 0.0, rho=1.0, duration_penalty=0.0), "dt must be > 0 (seconds)"),
    (lambda: R.ctco_option_reward([1.0], math.nan, rho=1.0, duration_penalty=0.0), "dt must be > 0 (seconds)"),
    (lambda: R.ctco_option_reward([1.0], 0.1, rho=0.0, duration_penalty=0.0), "rho must be > 0, got 0.0"),
    (lambda: R.ctco_option_reward([1.0], 0.1, rho=math.inf, duration_penalty=0.0), "rho must be > 0, got inf"),
    (lambda: R.ctco_option_reward([1.0], 0.1, rho="1", duration_penalty=0.0), "rho must be > 0, got '1'"),
    (lambda: R.ctco_option_reward([1.0], 0.1, rho=1.0, duration_penalty=-1.0),
     "duration_penalty must be >= 0, got -1.0"),
    (lambda: R.ctco_option_reward([1.0], 0.1, rho=1.0, duration_penalty=math.inf),
     "duration_penalty must be >= 0, got inf"),
])
def test_reward_errors_are_exact(call, message):
    with pytest.raises(ValueError) as err:
        call()
    assert str(err.value) == message


def test_rewards_by_hand():
    np.testing.assert_allclose(R.r_tau([0.05, 0.1, 0.2], 0.05), [1.0, 0.5, 0.25])
    assert R.alpha_eps(1.0) == pytest.approx(0.1) and R.alpha_eps(1.0, 0.0) == 0.0
    assert R.alpha_eps(3.0, 0.5) == pytest.approx(0.5 * (1 - 1 / (1 + math.exp(-2.0))))
    # alpha_m R_t D_min / D - c (1 - sigmoid(alpha_m - 1)), shapes broadcast
    out = R.moseac_reward([1.0, 2.0], [0.1, 0.2], alpha_m=2.0, d_min=0.05, eps_coef=0.4)
    pen = 0.4 * (1 - 1 / (1 + math.exp(-1.0)))
    np.testing.assert_allclose(out, [2 * 1 * 0.5 - pen, 2 * 2 * 0.25 - pen], rtol=1e-12)
    assert R.moseac_reward(1.0, [0.05, 0.1], alpha_m=1.0, d_min=0.05).shape == (2,)
    assert R.moseac_reward(1.0, 0.05, alpha_m=1.0, d_min=0.05) == pytest.approx(0.9)  # default c = 0.2
    assert R.moseac_formula(2.0, 0.5, 3.0, 0.25, 0.1) == pytest.approx(3 * 2 * 0.5 - 0.1)
    np.testing.assert_allclose(R.seac_reward([1.0, 2.0], [0.5, 1.0], w_task=2.0, w_energy=0.1, w_time=0.3),
                               [2 - 0.1 - 0.15, 4 - 0.1 - 0.3])
    np.testing.assert_allclose(R.decision_discount([0.5, 2.0], gamma=0.9, mode="per-decision"), [0.9, 0.9])
    np.testing.assert_allclose(R.decision_discount([0.5, 2.0], gamma=0.81, mode="per-second"), [0.9, 0.81**2])
    np.testing.assert_allclose(R.decision_discount([0.1], gamma=0.9, mode="per-second", dt_ref=0.05), [0.81])
    # one substep: (r / dt) (1 - e^(-rho dt)) / rho - c; two: the second weighted from t = dt0
    assert R.ctco_option_reward([1.0], 0.5, rho=2.0, duration_penalty=0.1) == pytest.approx(
        2.0 * (1 - math.exp(-1.0)) / 2.0 - 0.1, rel=1e-12)
    got = R.ctco_option_reward([1.0, 3.0], [0.5, 0.25], rho=1.0, duration_penalty=0.0)
    want = 2.0 * (1 - math.exp(-0.5)) + 12.0 * (math.exp(-0.5) - math.exp(-0.75))
    assert got == pytest.approx(want, rel=1e-12) and isinstance(got, float)
    assert R.ctco_option_reward([1.0, 3.0], 0.25, rho=1e-9, duration_penalty=0.2) == pytest.approx(3.8, rel=1e-6)
