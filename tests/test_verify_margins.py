"""`lyap_rl.verify.margins`: margins by hand, computed in float64."""

import math
import numpy as np
import pytest
from lyap_rl.verify import margins as M
from lyap_rl.verify.smdp import FiniteSMDP
from lyap_rl.verify.smdp_env import SMDPEnv
from lyap_rl import rewards as R


def test_margins_by_hand():
    assert M.interval_margin([0.2, 0.9], 0.0, 1.0) == pytest.approx(0.1)  # min(0.2, 0.8, 0.9, 0.1)
    assert M.interval_margin([1.5], 0.0, 1.0) == pytest.approx(-0.5)
    assert M.interval_margin([-0.25], 0.0, 1.0) == pytest.approx(-0.25)
    assert M.monotone_margin([1.0, 3.0, 3.5]) == pytest.approx(0.5)
    assert M.monotone_margin([1.0, 0.0]) == -1.0
    assert M.monotone_margin([2.0]) == math.inf and M.monotone_margin([]) == math.inf
    assert M.count_margin(3, 5) == 2.0 and M.count_margin(6, 5) == -1.0
    assert M.contraction_margin(2.0, 1.0, 0.9) == pytest.approx(0.8)
    assert M.decrease_margin(2.0, 1.0) == 1.0 and M.decrease_margin(2.0, 1.0, kappa=0.25) == pytest.approx(0.5)
    assert M.psd_margin(np.array([[2.0, 1.0], [1.0, 2.0]])) == pytest.approx(1.0)
    assert M.psd_margin(np.array([[1.0, 4.0], [0.0, 1.0]])) == pytest.approx(-1.0)  # symmetric part [[1, 2], [2, 1]]
    assert M.bound_margin(0.3, 1.0) == pytest.approx(0.7)
    # cos = (1*1 + 0*1) / sqrt(2) = 0.7071...
    assert M.cosine_margin([1.0, 0.0], [1.0, 1.0]) == pytest.approx(math.sqrt(0.5) - (1 - 1e-9), rel=1e-12)
    assert M.cosine_margin([1.0, 2.0], [2.0, 4.0]) == pytest.approx(1e-9, abs=1e-15)
    assert M.cosine_margin([1.0, 2.0], [2.0, 4.0], tol=0.5) == pytest.approx(0.5, rel=1e-12)
    assert M.cosine_margin([1.0, 0.0], [-3.0, 0.0], tol=0.0) == pytest.approx(-2.0)
    assert M.cosine_margin([0.0, 0.0], [1.0, 0.0]) == 0.0 and M.cosine_margin([1.0], [0.0]) == 0.0
    assert M.cosine_margin([3.0, 4.0], [3.0, 4.0], tol=0.0) == pytest.approx(0.0, abs=1e-15)


def test_float32_inputs_are_computed_in_float64():
    r32, dt32 = np.array([0.1, 0.3], np.float32), np.array([0.1, 0.2], np.float32)
    r, dt = r32.astype(np.float64), dt32.astype(np.float64)
    t = np.array([0.0, dt[0]])
    want = float(np.sum(r / dt * np.exp(-0.5 * t) * (-np.expm1(-0.5 * dt)) / 0.5))
    assert R.ctco_option_reward(r32, dt32, rho=0.5, duration_penalty=0.0) == pytest.approx(want, rel=1e-13)
    g1, g2 = np.array([1.0, 1e-4], np.float32), np.array([1.0, 2e-4], np.float32)
    a, b = g1.astype(np.float64), g2.astype(np.float64)
    want = float(a @ b / (np.linalg.norm(a) * np.linalg.norm(b)) - (1 - 1e-9))
    assert M.cosine_margin(g1, g2) == pytest.approx(want, abs=1e-15)
    assert M.cosine_margin(g1, g2.astype(np.float64)) == pytest.approx(want, abs=1e-15)


def test_psd_margin_in_float64():
    m = np.array([[1.0, 1e-4], [1e-4, 1e-8 + 1e-12]], np.float32)
    want = np.linalg.eigvalsh(m.astype(np.float64)).min()
    assert M.psd_margin(m) == pytest.approx(want, rel=1e-9, abs=0)


def test_third_round_edges():
    # margins computed in float64 from float32 input (float32 arithmetic would round 0.3 - 0.1 to 0.2)
    v32 = np.array([0.3], np.float32)
    assert M.interval_margin(v32, 0.1, 1.0) == pytest.approx(float(v32[0]) - 0.1, rel=1e-12)
    w32 = np.array([1e-8, 1.0], np.float32)
    assert M.monotone_margin(w32) == pytest.approx(1.0 - float(w32[0]), rel=1e-12)
    # FiniteSMDP.random's defaults: seed 0, concentration 1, durations 1, 2, 3
    a, b = FiniteSMDP.random(2, 2), FiniteSMDP.random(2, 2, (1, 2, 3), seed=0, concentration=1.0)
    np.testing.assert_array_equal(a.P, b.P)
    np.testing.assert_array_equal(a.r_task, b.r_task)
    # the env's configuration errors name their section
    with pytest.raises(ValueError) as err:
        SMDPEnv(n_statez=3)
    assert str(err.value).startswith("env: unknown SMDPEnvConfig parameters ['n_statez']")
    import lyap_rl.verify as V

    with pytest.raises(AttributeError) as err:
        V.no_such_checker  # noqa: B018
    assert str(err.value) == "module 'lyap_rl.verify' has no attribute 'no_such_checker'"
