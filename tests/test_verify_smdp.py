"""`lyap_rl.verify.smdp`: the finite semi-MDP, soft values, soft Q* and policy evaluation in closed form."""

import math
import numpy as np
import pytest
from lyap_rl.verify.smdp import FiniteSMDP
from lyap_rl.verify.smdp import soft_bellman, soft_policy_evaluation, soft_q_star, soft_value


def _one(r=1.0, d=(1.0,)):
    k = len(d)
    return FiniteSMDP(np.ones((1, 1, k, 1)), np.full((1, 1, k), r), np.array(d))


@pytest.mark.parametrize("args, message", [
    ((np.ones((2, 1, 1, 3)) / 3, np.zeros((2, 1, 1)), [1.0]), "P must have shape (S, A, K, S), got (2, 1, 1, 3)"),
    ((np.ones((1, 1, 1, 1)), np.zeros((1, 2, 1)), [1.0]), "r_task must have shape (1, 1, 1), got (1, 2, 1)"),
    ((np.ones((1, 1, 1, 1)), np.zeros((1, 1, 1)), [0.0]), "durations must be 1 positive values, got [0.]"),
    ((np.ones((1, 1, 2, 1)), np.zeros((1, 1, 2)), [1.0]), "durations must be 2 positive values, got [1.]"),
    ((np.full((1, 1, 1, 2), 0.6), np.zeros((2, 1, 1)), [1.0]), "P must have shape (S, A, K, S), got (1, 1, 1, 2)"),
    ((np.array([[[[1.2, -0.2], [0.5, 0.5]]], [[[0.5, 0.5], [0.5, 0.5]]]]).reshape(2, 1, 2, 2), np.zeros((2, 1, 2)),
      [1.0, 2.0]), "P: rows must be probability distributions"),
    ((np.full((2, 1, 1, 2), 0.6), np.zeros((2, 1, 1)), [1.0]), "P: rows must be probability distributions"),
])
def test_finite_smdp_errors(args, message):
    with pytest.raises(ValueError) as err:
        FiniteSMDP(*args)
    assert str(err.value) == message


def test_finite_smdp_random_and_moseac_quantities_by_hand():
    with pytest.raises(ValueError) as err:
        FiniteSMDP.random(0, 2)
    assert str(err.value) == "n_states and n_actions must be >= 1, got 0, 2"
    with pytest.raises(ValueError):
        FiniteSMDP.random(2, 0)
    m = FiniteSMDP.random(3, 2, (1, 2, 4), seed=5, concentration=0.5)
    assert m.shape == (3, 2, 3) and m.d_min == 1.0 and m.P.dtype == np.float64
    rng = np.random.default_rng(5)
    np.testing.assert_array_equal(m.P, rng.dirichlet(np.full(3, 0.5), size=(3, 2, 3)))
    u = rng.uniform(0, 1, (3, 2))
    np.testing.assert_array_equal(m.r_task, u[:, :, None] * np.array([1.0, 2.0, 4.0]))
    assert FiniteSMDP.random(2, 2).durations.tolist() == [1.0, 2.0, 3.0]
    # R = alpha_m r (D_min / D) - c (1 - sigmoid(alpha_m - 1)); at alpha_m = 1 the penalty is c / 2
    np.testing.assert_allclose(m.reward(1.0, eps_coef=0.2), u[:, :, None] * np.ones(3) - 0.1, rtol=1e-12)
    np.testing.assert_allclose(m.reward(2.0), 2 * u[:, :, None] * np.ones(3) - 0.2 * (1 - 1 / (1 + math.exp(-1))),
                               rtol=1e-12)
    np.testing.assert_allclose(m.discounts(0.9), [0.9, 0.9, 0.9])
    np.testing.assert_allclose(m.discounts(0.9, "per-second"), [0.9, 0.81, 0.9**4])


def test_soft_value_and_bellman_by_hand():
    q = np.array([0.0, math.log(3.0)]).reshape(1, 2, 1)
    assert soft_value(q, 1.0)[0] == pytest.approx(math.log(4.0))
    assert soft_value(q, 2.0)[0] == pytest.approx(2 * math.log(1 + math.sqrt(3.0)))
    q2 = np.array([[[1.0]], [[2.0]]])  # two states, one action each: V = Q
    np.testing.assert_allclose(soft_value(q2, 0.5), [1.0, 2.0])
    P = np.array([[[[0.25, 0.75]]], [[[1.0, 0.0]]]])
    out = soft_bellman(q2, np.array([[[1.0]], [[-1.0]]]), P, np.array([0.5]), 0.5)
    np.testing.assert_allclose(out.reshape(-1), [1 + 0.5 * (0.25 + 1.5), -1 + 0.5 * 1.0])


def test_soft_q_star_closed_form_and_its_iteration_count():
    # one state, one action: Q* = r / (1 - g); step_k = g^(k-1), bound g / (1 - g) g^(k-1) <= tol
    res = soft_q_star(_one(), alpha_m=1.0, temperature=0.3, gamma=0.9, reward=np.ones((1, 1, 1)), tol=1e-6)
    assert res.q[0, 0, 0] == pytest.approx(10.0, abs=1e-5) and res.modulus == pytest.approx(0.9)
    k = next(k for k in range(1, 10_000) if 9 * 0.9 ** (k - 1) <= 1e-6)
    assert res.iterations == k and res.error_bound == pytest.approx(9 * 0.9 ** (k - 1)) and res.error_bound <= 1e-6
    assert abs(res.q[0, 0, 0] - 10.0) <= res.error_bound
    # the MOSEAC reward by default: r_task 1, D = D_min, alpha_m 2, c = 0.2
    r = 2.0 - 0.2 * (1 - 1 / (1 + math.exp(-1)))
    assert soft_q_star(_one(), alpha_m=2.0, temperature=1.0, gamma=0.5).q[0, 0, 0] == pytest.approx(2 * r, abs=1e-9)
    assert soft_q_star(_one(), alpha_m=1.0, temperature=1.0, gamma=0.5, eps_coef=0.0).q[0, 0, 0] == \
        pytest.approx(2.0, abs=1e-9)
    # per second: durations 1 and 2, the modulus is the largest g = gamma
    two = _one(d=(1.0, 2.0))
    res = soft_q_star(two, alpha_m=1.0, temperature=1.0, gamma=0.5, discount="per-second", reward=np.zeros((1, 1, 2)))
    assert res.modulus == 0.5
    # Q = T log-sum-exp scaled: V = log(e^Q1 + e^Q2), Q_d = g_d V with g = (0.5, 0.25) -> V = 0 is not it;
    # the fixed point solves V = log(exp(0.5 V) + exp(0.25 V)); check it
    V = soft_value(res.q, 1.0)[0]
    assert V == pytest.approx(math.log(math.exp(0.5 * V) + math.exp(0.25 * V)), abs=1e-9)


def test_soft_q_star_errors_and_policy():
    for kw, message in (({"temperature": 0.0}, "temperature must be > 0, got 0.0"),
                        ({"tol": 0.0}, "tol must be > 0, got 0.0")):
        with pytest.raises(ValueError) as err:
            soft_q_star(_one(), **{"alpha_m": 1.0, "temperature": 1.0, "gamma": 0.9, **kw})
        assert str(err.value) == message
    with pytest.raises(RuntimeError) as err:
        soft_q_star(_one(), alpha_m=1.0, temperature=1.0, gamma=0.9, reward=np.ones((1, 1, 1)), max_iter=5)
    # after 5 iterations the step is 0.9^4 and the bound 9 * 0.9^4 = 5.9
    assert str(err.value) == "soft value iteration did not reach tol=1e-10 in 5 iterations (bound 5.9)"
    m = FiniteSMDP(np.ones((1, 2, 1, 1)), np.array([[[1.0], [3.0]]]), np.array([1.0]))
    res = soft_q_star(m, alpha_m=1.0, temperature=1.0, gamma=0.5, reward=m.r_task)
    pi = res.policy(1.0)
    np.testing.assert_allclose(pi.sum(), 1.0)
    np.testing.assert_allclose(pi.reshape(-1), np.exp(m.r_task.reshape(-1)) / np.exp(m.r_task).sum())


def test_soft_policy_evaluation_closed_forms():
    m = FiniteSMDP(np.ones((1, 2, 1, 1)), np.array([[[1.0], [3.0]]]), np.array([1.0]))
    # uniform policy: mean Q = (mean r + g T log 2) / (1 - g), V = mean Q + T log 2, Q = r + g V
    q = soft_policy_evaluation(m, np.full((1, 2, 1), 0.5), m.r_task, gamma=0.5, temperature=1.0)
    V = (2.0 + 0.5 * math.log(2)) / 0.5 + math.log(2)
    np.testing.assert_allclose(q.reshape(-1), [1 + 0.5 * V, 3 + 0.5 * V], rtol=1e-12)
    # a deterministic policy has no entropy bonus: Q0 = r0 / (1 - g), Q1 = r1 + g Q0
    q = soft_policy_evaluation(m, np.array([[[1.0], [0.0]]]), m.r_task, gamma=0.5, temperature=1.0)
    np.testing.assert_allclose(q.reshape(-1), [2.0, 4.0], rtol=1e-12)
    # per second with D = 2 units: g = gamma^2
    m2 = FiniteSMDP(np.ones((1, 1, 1, 1)), np.ones((1, 1, 1)), np.array([2.0]))
    q = soft_policy_evaluation(m2, np.ones((1, 1, 1)), m2.r_task, gamma=0.5, temperature=1.0, discount="per-second")
    assert q[0, 0, 0] == pytest.approx(1 / (1 - 0.25))
    # two states: the soft Q of the soft-optimal policy is Q* itself
    mm = FiniteSMDP.random(2, 2, (1, 2), seed=1)
    star = soft_q_star(mm, alpha_m=1.0, temperature=0.5, gamma=0.8, tol=1e-12)
    q = soft_policy_evaluation(mm, star.policy(0.5), mm.reward(1.0), gamma=0.8, temperature=0.5)
    np.testing.assert_allclose(q, star.q, atol=1e-9)
