"""`lyap_rl.verify.lq`: the zero-order hold, the elastic LQ problem and its Riccati solution against python-control."""

import numpy as np
import pytest
from lyap_rl.verify.lq import ElasticLQ, closed_loop, riccati_by_iteration, zoh, zoh_control


def test_zoh_by_hand_and_against_python_control():
    A, B = zoh(0.5)
    np.testing.assert_array_equal(A, [[1.0, 0.5], [0.0, 1.0]])
    np.testing.assert_array_equal(B, [[0.125], [0.5]])
    Ac, Bc = zoh_control(0.5)
    np.testing.assert_allclose(Ac, A, atol=1e-14)
    np.testing.assert_allclose(Bc, B, atol=1e-14)
    with pytest.raises(ValueError) as err:
        zoh(0.0)
    assert str(err.value) == "D must be > 0, got 0.0"
    K = np.array([[2.0, 3.0]])
    np.testing.assert_allclose(closed_loop(0.5, K), [[1 - 0.25, 0.5 - 0.375], [-1.0, 1 - 1.5]])


def test_elastic_lq_defaults_and_checks():
    lq = ElasticLQ()
    np.testing.assert_array_equal(lq.Q, np.eye(2))
    np.testing.assert_array_equal(lq.R, [[0.1]])
    assert lq.gamma == 0.99 and ElasticLQ(gamma=1.0).gamma == 1.0
    custom = ElasticLQ(Q=[[2, 0], [0, 1]], R=[[1]])
    np.testing.assert_array_equal(custom.Q, [[2.0, 0.0], [0.0, 1.0]])
    assert custom.Q.dtype == np.float64 and custom.R.dtype == np.float64 and custom.R.tolist() == [[1.0]]
    for g in (0.0, 1.5):
        with pytest.raises(ValueError) as err:
            ElasticLQ(gamma=g)
        assert str(err.value) == f"gamma must be in (0, 1], got {g}"


def test_riccati_gain_and_q_star_against_the_iteration():
    lq = ElasticLQ(Q=np.diag([1.0, 0.5]), R=np.array([[0.2]]), gamma=0.9)
    D = 0.2
    A, B = zoh(D)
    P_it = riccati_by_iteration(A, B, lq.Q, lq.R, lq.gamma)
    P, K = lq.riccati(D)
    np.testing.assert_allclose(P, P_it, rtol=1e-9)
    np.testing.assert_allclose(K, np.linalg.solve(lq.R + 0.9 * B.T @ P_it @ B, 0.9 * B.T @ P_it @ A), rtol=1e-9)
    x, u = np.array([[1.0, -0.5]]), np.array([[0.3]])
    xn = A @ x[0] + B @ u[0]
    want = x[0] @ lq.Q @ x[0] + 0.2 * 0.09 + 0.9 * xn @ P_it @ xn
    assert lq.q_star(D, x, u)[0] == pytest.approx(want, rel=1e-9)
    # the greedy control u = -K x attains the value x' P x (Bellman optimality)
    xs = ElasticLQ.probe_states(3, 1.0)
    np.testing.assert_allclose(lq.q_star(D, xs, -xs @ K.T), np.einsum("ni,ij,nj->n", xs, P_it, xs), rtol=1e-8)
    assert lq.q_star(D, x[0], u[0]).shape == (1,)  # one state as a 1-D array
    with pytest.raises(RuntimeError) as err:
        riccati_by_iteration(A, B, lq.Q, lq.R, lq.gamma, max_iter=2)
    assert str(err.value) == "Riccati iteration did not converge"
    loose = riccati_by_iteration(A, B, lq.Q, lq.R, lq.gamma, tol=1e-2)
    assert 0 < np.abs(loose - P_it).max() < 1.0


def test_probe_states_grid():
    np.testing.assert_array_equal(ElasticLQ.probe_states(3, 1.0), [[-1, -1], [0, -1], [1, -1], [-1, 0], [0, 0],
                                                                    [1, 0], [-1, 1], [0, 1], [1, 1]])
    g = ElasticLQ.probe_states()
    assert g.shape == (81, 2) and g.min() == -1.5 and g.max() == 1.5
