"""`lyap_rl.verify.falsify`: the sampled-then-local search finds minima, counts evaluations, stays in its box."""

import math
import numpy as np
import pytest
import casadi as ca
from lyap_rl.verify.falsify import FalsifyResult, falsify


def _bowl(x):
    return (x[0] - 0.3) ** 2 + (x[1] - 0.7) ** 2 - 0.01


def test_falsify_finds_the_minimum_and_counts_every_evaluation():
    r = falsify(_bowl, np.zeros(2), np.ones(2), n_samples=50, n_starts=3, seed=4)
    assert isinstance(r, FalsifyResult) and r.found
    assert r.min_margin == pytest.approx(-0.01, abs=1e-9)
    np.testing.assert_allclose(r.argmin, [0.3, 0.7], atol=1e-5)
    assert r.n_evaluated == 50 + 3


def test_falsify_without_local_search_returns_the_best_sample():
    # ipopt_iter = 0: every local search stays at its start, so the answer is the best of the seeded samples
    lb, ub = np.array([-1.0, 2.0]), np.array([1.0, 5.0])
    r = falsify(lambda x: (x[0] - 0.5) ** 2 + x[1], lb, ub, n_samples=40, n_starts=2, seed=7, ipopt_iter=0)
    samples = lb + (ub - lb) * np.random.default_rng(7).uniform(size=(40, 2))
    vals = (samples[:, 0] - 0.5) ** 2 + samples[:, 1]
    assert r.min_margin == pytest.approx(vals.min(), rel=1e-12)
    np.testing.assert_allclose(r.argmin, samples[np.argmin(vals)], rtol=1e-12)
    assert not r.found and r.n_evaluated == 42


def test_falsify_keeps_the_answer_in_the_box():
    # the unconstrained minimum (x = -1) is outside: the answer is the bound, never beyond it
    r = falsify(lambda x: (x[0] + 1.0) ** 2, np.array([0.0]), np.array([1.0]), n_samples=20, n_starts=2)
    assert r.argmin[0] == pytest.approx(0.0, abs=1e-8) and 0.0 <= r.argmin[0] <= 1.0
    assert r.min_margin == pytest.approx(1.0, abs=1e-7) and not r.found
    r = falsify(lambda x: (x[0] - 3.0) ** 2 - 5.0, np.array([0.0]), np.array([1.0]), n_samples=20, n_starts=2)
    assert r.argmin[0] == pytest.approx(1.0, abs=1e-8) and r.argmin[0] <= 1.0
    assert r.min_margin == pytest.approx(-1.0, abs=1e-7) and r.found


def test_falsify_is_seeded():
    a = falsify(_bowl, np.zeros(2), np.ones(2), n_samples=30, n_starts=0, seed=1)
    b = falsify(_bowl, np.zeros(2), np.ones(2), n_samples=30, n_starts=0, seed=1)
    c = falsify(_bowl, np.zeros(2), np.ones(2), n_samples=30, n_starts=0, seed=2)
    assert a.min_margin == b.min_margin and a.min_margin != c.min_margin and a.n_evaluated == 30


def test_falsify_defaults_and_its_silent_solver(capfd):
    r = falsify(_bowl, np.zeros(2), np.ones(2))
    assert r.n_evaluated == 2000 + 8  # n_samples, n_starts
    assert capfd.readouterr().out == ""  # IPOPT prints nothing (no banner, no timing)
    r0 = falsify(lambda x: x[0] + x[1], np.zeros(2), np.ones(2), n_starts=0)  # seed 0 by default
    samples = np.random.default_rng(0).uniform(size=(2000, 2))
    assert r0.min_margin == pytest.approx(samples.sum(1).min(), rel=1e-12)
    np.testing.assert_array_equal(r0.argmin, samples[np.argmin(samples.sum(1))])
    assert not falsify(lambda x: 0 * x[0], np.zeros(1), np.ones(1), n_samples=5, n_starts=1).found  # 0 is no violation


@pytest.mark.parametrize("shift", [-1.0, 1.0])
def test_falsify_local_search_respects_each_bound(shift):
    # the unconstrained minimum lies outside the box; clipping an unconstrained answer back into the box
    # would land on f = 3.5 instead of the constrained minimum f = 1 at (edge, edge + 0.5 shift)
    def f(x):
        return (x[0] - 1.0 - shift) ** 2 + 10 * (x[1] - x[0] + 0.5 * shift) ** 2 if shift > 0 else \
            (x[0] + 1.0) ** 2 + 10 * (x[1] - 0.5 - x[0]) ** 2

    lb, ub = np.zeros(2), np.ones(2)
    r = falsify(f, lb, ub, n_samples=200, n_starts=4)
    assert r.min_margin == pytest.approx(1.0, abs=1e-6)


def test_falsify_starts_each_local_search_at_its_sample():
    # sin(5x) - x/10 on [0.5, 4]: local minima near 0.94, 2.20 and 3.46 (the global one); a search started
    # at the box's edge would end in the first; started at the best samples it ends in the global one
    r = falsify(lambda x: ca.sin(5 * x[0]) - 0.1 * x[0], np.array([0.5]), np.array([4.0]), n_samples=200,
                n_starts=3, seed=0)
    from scipy.optimize import minimize_scalar

    ref = minimize_scalar(lambda x: math.sin(5 * x) - 0.1 * x, bounds=(3.2, 3.7), method="bounded",
                          options={"xatol": 1e-12})
    assert r.argmin[0] == pytest.approx(ref.x, abs=1e-6) and r.min_margin == pytest.approx(ref.fun, abs=1e-10)
