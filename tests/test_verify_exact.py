"""Exact outputs of the verification checkers: the counterexample records, statements, methods and error
messages users read, and the tolerances at their edges. Each expected value is written out by hand."""

import math

import numpy as np
import pytest

from lyap_rl.schedules import AlphaMSchedule
from lyap_rl.verify.alpha_m import _violation, check_alpha_m_schedule


class Scripted:
    """A schedule that returns the given values, one per episode (then repeats the last)."""

    def __init__(self, values):
        self.values, self.t = list(values), 0

    def observe_episode(self, mean_reward):
        v = self.values[min(self.t, len(self.values) - 1)]
        self.t += 1
        return v


INC = "an increase is by psi, or to the cap when a_{t-1} + psi >= alpha_max"
WIN = "an increase needs a full window with a falling trend (exact slope)"


def _v(values, stream, *, alpha_m0=1.0, psi=0.5, alpha_max=2.0, window=2, rtol=1e-12):
    bound = max(0, math.ceil((alpha_max - alpha_m0) / psi))
    return _violation(lambda: Scripted(values), list(stream), alpha_m0=alpha_m0, psi=psi, alpha_max=alpha_max,
                      window=window, bound=bound, rtol=rtol)


def test_bounded_violation_record():
    over = math.nextafter(2.0, 3.0)
    assert _v([1.0, over], [0.0, -1.0]) == {"property": "bounded: alpha_m0 <= alpha_m <= alpha_max", "episode": 2,
                                            "alpha_m": over, "previous": 1.0}
    below = _v([0.5], [0.0])
    assert below == {"property": "bounded: alpha_m0 <= alpha_m <= alpha_max", "episode": 1, "alpha_m": 0.5,
                     "previous": 1.0}
    assert _v([math.nan], [0.0])["property"].startswith("bounded")  # NaN is out of bounds, not ignored
    assert _v([1.0, math.inf], [0.0, 0.0])["episode"] == 2


def test_monotone_violation_record():
    # a legitimate increase on a falling window, then a decrease
    assert _v([1.0, 1.5, 1.0], [1.0, 0.0, 0.0]) == {"property": "monotone: alpha_m never decreases", "episode": 3,
                                                    "alpha_m": 1.0, "previous": 1.5}


def test_increase_count_violation_record():
    # bound ceil((2 - 1) / 0.5) = 2; the steps are psi, psi (up to 1e-13) and a last one to the cap
    near = 2.0 - 1e-13
    rec = _v([1.0, 1.5, 1.5, near, near, 2.0], [1.0, 0.0, 1.0, 0.0, 1.0, 0.0])
    assert rec == {"property": "at most ceil((alpha_max - alpha_m0) / psi) = 2 increases", "increases": 3,
                   "episode": 6, "alpha_m": 2.0, "previous": near}


def test_increase_size_violation_record():
    assert _v([1.0, 1.25], [1.0, 0.0]) == {"property": INC, "step": 0.25, "episode": 2, "alpha_m": 1.25,
                                           "previous": 1.0}
    # a jump to the cap from further than psi below it (1.0 + 0.5 < 2.0)
    assert _v([1.0, 2.0], [1.0, 0.0])["property"] == INC


def test_window_violation_records():
    early = _v([1.5], [0.0])
    assert set(early) == {"property", "window_rewards", "slope", "slope_exact", "episode", "alpha_m", "previous"}
    assert early["property"] == WIN
    assert early["window_rewards"] == [0.0] and math.isnan(early["slope"]) and early["slope_exact"] is None
    assert (early["episode"], early["alpha_m"], early["previous"]) == (1, 1.5, 1.0)
    rising = _v([1.0, 1.5], [0.0, 0.5])
    assert rising == {"property": WIN, "window_rewards": [0.0, 0.5], "slope": 0.5, "slope_exact": "1/2",
                      "episode": 2, "alpha_m": 1.5, "previous": 1.0}
    flat = _v([1.0, 1.5], [1.0, 1.0])  # a zero slope is not a fall
    assert flat["property"] == WIN and flat["slope"] == 0.0 and flat["slope_exact"] == "0"
    # the window since the last increase only: a fall before it does not count
    rec = _v([1.0, 1.5, 2.0], [1.0, 0.0, -1.0], window=2)
    assert rec["window_rewards"] == [-1.0] and rec["episode"] == 3


def test_legal_increases_pass():
    assert _v([1.0, 1.5, 1.5, 2.0], [1.0, 0.0, 1.0, 0.0]) is None
    assert _v([1.0, 1.2], [1.0, 0.0], alpha_max=1.2) is None  # a step short of psi that lands on the cap
    assert _v([1.0, 1.2], [1.0, 0.0], alpha_max=1.2, rtol=0.0) is None  # exactly on the cap, zero tolerance
    assert _v([1.0, 1.0 + 0.5 * (1 + 1e-7)], [1.0, 0.0], rtol=1e-6) is None  # psi up to the relative rtol
    assert _v([1.0, 1.0 + 0.5 * (1 + 1e-7)], [1.0, 0.0])["property"] == INC  # ... and the default is 1e-12
    assert _v([1.0, 1.0 + 0.5 * 1.9], [1.0, 0.0], alpha_max=3.0)["step"] == pytest.approx(0.95)
    # psi = 1e-8: a step 5e-13 off is 5e-5 relative (over 1e-6) but within the absolute 1e-12
    assert _v([1.0, 1.0 + 1e-8 + 5e-13], [1.0, 0.0], psi=1e-8) is None
    # the absolute tolerance scales with alpha_max: 1e-12 * 1000 = 1e-9 (601 + 600 passes the cap)
    assert _v([1.0, 601.0, 601.0, 1000.0 - 5e-10], [1.0, 0.0, 1.0, 0.0], psi=600.0, alpha_max=1000.0) is None
    # ... and is 1e-12 (not more) for alpha_max <= 1: a step short of the cap by 1.5e-12 is no step to the cap
    rec = _v([0.5, 1.0 - 1.5e-12], [1.0, 0.0], alpha_m0=0.5, psi=0.6, alpha_max=1.0)
    assert rec["property"] == INC


def test_check_alpha_m_schedule_result_fields():
    r = check_alpha_m_schedule(lambda: AlphaMSchedule(1.0, 0.5, 2.0, 2), alpha_m0=1.0, psi=0.5, alpha_max=2.0,
                               window=2, max_examples=5, seed=3, name="lib")
    assert r.claim_id == "alpha_m:lib" and r.status == "inconclusive" and math.isnan(r.margin) and r.seed == 3
    assert r.statement == ("alpha_m in [alpha_m0, alpha_max], monotone, at most 2 increases of psi, only on a falling "
                           "window (alpha_m0=1.0, psi=0.5, alpha_max=2.0, window=2)")
    assert r.method == ("hypothesis-driven adversarial search over reward streams (shrunk counterexample, re-checked "
                        "on a fresh schedule) + a falling probe stream reaching the cap")
    assert r.evidence == {"note": "no violation found; a black-box schedule can be tested, not proved",
                         "cap_probe": True, "cap_probe_episodes": 208,  # (2 bound + 100) * window
                         "cap_probe_windows": 104, "cap_probe_past_cap": True}
    assert r.counterexample is None and 1 < r.n_checked <= 6  # the probe plus at most max_examples streams


def test_check_alpha_m_schedule_without_the_probe():
    r = check_alpha_m_schedule(lambda: AlphaMSchedule(1.0, 0.5, 2.0, 2), alpha_m0=1.0, psi=0.5, alpha_max=2.0,
                               window=2, max_examples=3, probe_limit=1)  # shorter than a window: no probe
    assert not r.method.endswith("cap") and r.evidence["cap_probe"] is False and r.n_checked <= 3
    cut = check_alpha_m_schedule(lambda: AlphaMSchedule(1.0, 0.5, 2.0, 2), alpha_m0=1.0, psi=0.5, alpha_max=2.0,
                                 window=2, max_examples=3, probe_limit=5)  # cut before the cap (2 increases)
    assert cut.evidence["cap_probe"] and cut.evidence["cap_probe_episodes"] == 5
    assert cut.evidence["cap_probe_past_cap"] is False


def test_check_alpha_m_schedule_refutes_with_the_probe_stream():
    # steps by 2 psi on the probe's first full falling window
    r = check_alpha_m_schedule(lambda: Scripted([1.0, 1.5]), alpha_m0=1.0, psi=0.25, alpha_max=2.0, window=2)
    assert r.status == "refuted" and r.margin == -1.0 and r.n_checked == 1
    # the probe's prefix up to the violation (the probe is (2 bound + 100) windows long)
    assert r.counterexample["stream"] == [float(x) for x in np.linspace(1.0, -1.0, (2 * 4 + 100) * 2)][:2]
    assert {k: r.counterexample[k] for k in ("property", "episode", "alpha_m")} == {
        "property": INC, "episode": 2, "alpha_m": 1.5}


def test_check_alpha_m_schedule_refutes_by_search():
    r = check_alpha_m_schedule(lambda: Scripted([1.5]), alpha_m0=1.0, psi=0.5, alpha_max=2.0, window=2,
                               probe_limit=1, max_examples=20)
    assert r.status == "refuted" and r.counterexample["property"].startswith("an increase needs")
    assert r.counterexample["episode"] == 1 and 1 <= len(r.counterexample["stream"]) <= 2  # shrunk
    assert r.n_checked >= 1 and not r.method.endswith("cap")


@pytest.mark.parametrize("kw, message", [
    ({"alpha_m0": 0.0}, "alpha_m0 must be a finite number > 0, got 0.0"),
    ({"psi": -1.0}, "psi must be a finite number > 0, got -1.0"),
    ({"alpha_max": math.inf}, "alpha_max must be a finite number > 0, got inf"),
    ({"psi": "1"}, "psi must be a finite number > 0, got '1'"),
    ({"alpha_max": 0.5}, "alpha_max must be >= alpha_m0 = 1.0, got 0.5"),
    ({"window": 1}, "window must be an integer >= 2, got 1"),
    ({"window": True}, "window must be an integer >= 2, got True"),
    ({"window": 2.0}, "window must be an integer >= 2, got 2.0"),
])
def test_check_alpha_m_schedule_argument_errors(kw, message):
    args = {"alpha_m0": 1.0, "psi": 0.5, "alpha_max": 2.0, "window": 2, **kw}
    with pytest.raises(ValueError) as err:
        check_alpha_m_schedule(lambda: AlphaMSchedule(), **args)
    assert str(err.value) == message


def test_alpha_max_equal_to_alpha_m0_is_accepted():
    r = check_alpha_m_schedule(lambda: AlphaMSchedule(1.0, 0.5, 1.0, 2), alpha_m0=1.0, psi=0.5, alpha_max=1.0,
                               window=2, max_examples=3)
    assert r.status == "inconclusive" and "at most 0 increases" in r.statement


# -- Robbins-Monro and two-timescale checks: every certificate computed by hand ----------------------------
from lyap_rl.schedules import (Constant, Cosine, Exponential, LinearDecay, Piecewise, PowerDecay,  # noqa: E402
                               StepDecay, StepSize)
from lyap_rl.verify.stepsizes import (STATEMENT, _exact, _power_divergence_index,  # noqa: E402
                                      check_robbins_monro, check_two_timescale, family_of)

PS = "p-series: sum (k+k0)^-p diverges iff p <= 1, sum (k+k0)^-2p converges iff 2p > 1"


@pytest.mark.parametrize("schedule, status, violated, cert, why", [
    (lambda: Constant(0.1), "refuted", ["sum a_k^2 < inf"], {"sum_a2_exceeds": 1e6, "by_index": 100_000_000},
     "a_k = a > 0: both series diverge"),
    (lambda: PowerDecay(1.0, 0.75), "holds", None, {"p": 0.75}, PS),
    # sum_k 2/(k+2)^2 <= 2 (2^-2 + 2^-1 / 1) = 1.5 (the true sum is 2 (pi^2/6 - 1) = 1.29)
    (lambda: PowerDecay(2.0, 2.0, 2.0), "refuted", ["sum a_k = inf"], {"p": 2.0, "sum_a_at_most": 1.5}, PS),
    # 2p = 1/2: the partial sum of (k+1)^-1/2 is >= 2 (sqrt(N+1) - 1) = 1e6 at N = 500001^2 - 1
    (lambda: PowerDecay(1.0, 0.25), "refuted", ["sum a_k^2 < inf"],
     {"p": 0.25, "sum_a2_exceeds": 1e6, "by_index": 500_001**2 - 1}, PS),
    (lambda: PowerDecay(1.0, 0.5), "refuted", ["sum a_k^2 < inf"], {"p": 0.5, "sum_a2_exceeds": 1e6, "by_index": -1}, PS),
    (lambda: PowerDecay(1.0, 1.5), "refuted", ["sum a_k = inf"], {"p": 1.5, "sum_a_at_most": 3.0}, PS),
    (lambda: PowerDecay(1.0, 0.0), "refuted", ["sum a_k^2 < inf"], {"p": 0.0, "sum_a2_exceeds": 1e6, "by_index": 1_000_000},
     PS),
    (lambda: Exponential(2.0, 0.5), "refuted", ["sum a_k = inf"], {"sum_a_equals": 4.0}, "geometric series"),
    (lambda: Exponential(2.0, 1.0), "refuted", ["sum a_k^2 < inf"], {"sum_a2_exceeds": 1e6, "by_index": 250_000},
     "a_k = a > 0: both series diverge"),
    (lambda: StepDecay(1.0, 0.5, 3), "refuted", ["sum a_k = inf"], {"sum_a_equals": 6.0}, "geometric blocks"),
    (lambda: StepDecay(0.5, 1.0, 3), "refuted", ["sum a_k^2 < inf"], {"sum_a2_exceeds": 1e6, "by_index": 4_000_000},
     "a_k = a > 0: both series diverge"),
    (lambda: Cosine(1.0, 4, 0.2), "refuted", ["sum a_k^2 < inf"],
     {"tail_constant": 0.2, "sum_a2_exceeds": 1e6, "by_index": 4 + 25_000_000}, "constant tail after T"),
    (lambda: Cosine(1.0, 4), "refuted", ["sum a_k = inf"], {"sum_a_equals": 2.5}, "zero after T steps: finite sum"),
    (lambda: LinearDecay(1.0, 4), "refuted", ["sum a_k = inf"], {"sum_a_equals": 2.5}, "zero after T steps: finite sum"),
    (lambda: LinearDecay(1.0, 4, 0.5), "refuted", ["sum a_k^2 < inf"],
     {"tail_constant": 0.5, "sum_a2_exceeds": 1e6, "by_index": 4 + 4_000_000}, "constant tail after T"),
    (lambda: Piecewise([Constant(1.0), PowerDecay(1.0, 0.75)], [10]), "holds", None, {"p": 0.75, "decided_by": "last piece"},
     "a finite prefix of finite terms does not change convergence; " + PS),
])
def test_robbins_monro_exact_verdicts(schedule, status, violated, cert, why):
    schedule = schedule()  # built inside the test (see test_step_size_values_by_hand)
    r = check_robbins_monro(schedule, name="s")
    assert (r.claim_id, r.statement, r.status, r.n_checked) == ("robbins-monro:s", STATEMENT, status, 1)
    assert r.method == f"exact: closed form of {type(schedule).__name__} ({why})"
    assert math.isnan(r.margin)
    _same(r.evidence, cert)
    if violated is None:
        assert r.counterexample is None
    else:
        ce = dict(r.counterexample)
        assert ce.pop("violated") == violated
        _same(ce, cert)


def _same(got, expected):
    """Equal dicts; floats to 1e-12 relative, everything else exactly (an int stays an int)."""
    assert set(got) == set(expected)
    for k, v in expected.items():
        if isinstance(v, float):
            assert got[k] == pytest.approx(v, rel=1e-12), k
        else:
            assert got[k] == v and type(got[k]) is type(v), k


def test_power_divergence_indices_reach_the_level():
    # p = 1 (the square of p = 1/2): c log((N + k0) / k0) >= level at N = ceil(k0 e^(level / c) - k0)
    n = _power_divergence_index(1e5, 1.0, 1.0, 1e6)
    assert n == math.ceil(math.exp(10.0) - 1) == 22026
    assert 1e5 * np.sum(1.0 / np.arange(1, n + 1)) >= 1e6
    n = _power_divergence_index(1.0, 0.5, 4.0, 100.0)  # (100 * 0.5 + 2)^2 - 4 = 2700
    assert n == 2700 and np.sum(1.0 / np.sqrt(np.arange(n) + 4.0)) >= 100.0
    assert _power_divergence_index(1e-300, 0.25, 1.0, 1e6) == -1  # beyond floating point
    assert _power_divergence_index(1e-3, 1.0, 1.0, 1e6) == -1


def test_family_of_and_exact_refuse_what_they_cannot_prove():
    class Override(PowerDecay):
        def __call__(self, k):
            return 1e-3

    class Custom(StepSize):
        def __call__(self, k):
            return 1.0

    assert family_of(PowerDecay(1.0, 1.0)) is PowerDecay and family_of(Override(1.0, 1.0)) is None
    assert family_of(Piecewise([Constant(1.0), Override(1.0, 1.0)], [3])) is None
    assert family_of(Piecewise([Override(1.0, 1.0), Constant(1.0)], [3])) is Piecewise  # the prefix is free
    assert family_of(Piecewise([Constant(1.0), Override(1.0, 1.0), Constant(1.0)], [3, 6])) is Piecewise
    assert family_of(Custom()) is None and family_of(lambda k: 1.0) is None
    with pytest.raises(TypeError) as err:
        _exact(Custom())
    assert str(err.value) == "no exact rule for Custom"


@pytest.mark.parametrize("fn, p, lean, near", [
    (lambda k: (k + 1.0) ** -0.75, 0.75, "holds", False),
    (lambda k: (k + 1.0) ** -0.55, 0.55, "none", True),  # no lean within 0.15 of a boundary
    (lambda k: (k + 1.0) ** -0.95, 0.95, "none", True),
    (lambda k: (k + 1.0) ** -0.3, 0.3, "refuted", False),
    (lambda k: (k + 1.0) ** -2.0, 2.0, "refuted", False),
    (lambda k: 0.01, 0.0, "refuted", False),
    (lambda k: (k + 1.0) ** -0.92 if k % 2 else 0.0, 0.92, "none", True),  # zeros are left out of the fit
])
def test_black_box_tail_fit(fn, p, lean, near):
    r = check_robbins_monro(fn, name="bb", k_max=10**5)
    ks = np.unique(np.logspace(3, 5, 60).astype(np.int64))
    assert (r.claim_id, r.status, r.n_checked) == ("robbins-monro:bb", "inconclusive", len(ks))
    assert r.method == "numerical tail analysis of a black-box callable (no proof possible)"
    assert r.counterexample is None and math.isnan(r.margin)
    assert r.evidence["fitted_exponent"] == pytest.approx(p, abs=2e-3)
    assert (r.evidence["evidence_leans"], r.evidence["near_boundary"]) == (lean, near)
    assert r.evidence["k_range"] == [1000, 100_000]


def test_black_box_edge_cases():
    r = check_robbins_monro(lambda k: 0.0)
    assert r.evidence["fitted_exponent"] == math.inf and r.evidence["evidence_leans"] == "refuted"
    assert r.evidence["near_boundary"] is False and r.evidence["k_range"] == [1000, 10**7]
    assert r.claim_id == "robbins-monro:schedule"
    for bad in (lambda k: math.nan, lambda k: -1e-3, lambda k: math.inf):
        with pytest.raises(ValueError) as err:
            check_robbins_monro(bad, name="mine")
        assert str(err.value) == "mine: step sizes must be finite and >= 0"
    assert check_robbins_monro(lambda k: 1e-3 if k < 10**6 else 0.0).evidence["fitted_exponent"] == pytest.approx(0)


def test_two_timescale_exact():
    r = check_two_timescale(PowerDecay(1.0, 0.8), PowerDecay(2.0, 0.6), name="ac")
    assert (r.claim_id, r.statement, r.status, r.method, r.n_checked) == (
        "two-timescale:ac", "b_k / a_k -> 0 (actor slower than critic)", "holds", "exact: ratio of power laws", 1)
    assert r.margin == pytest.approx(0.2) and r.counterexample is None
    assert r.evidence == pytest.approx({"p_actor": 0.8, "p_critic": 0.6})
    r = check_two_timescale(Constant(1e-4), Constant(1e-3))
    assert r.claim_id == "two-timescale:actor/critic" and r.status == "refuted"
    assert r.margin == pytest.approx(-0.1)
    assert r.counterexample == pytest.approx({"p_actor": 0.0, "p_critic": 0.0, "limit_of_ratio": 0.1,
                                              "ratio_at_k=1e9": 0.1})
    r = check_two_timescale(PowerDecay(1.0, 0.5), PowerDecay(1.0, 0.7))  # actor faster: the ratio grows
    assert r.status == "refuted" and r.margin == -math.inf
    assert r.counterexample["limit_of_ratio"] == math.inf
    assert r.counterexample["ratio_at_k=1e9"] == pytest.approx((1e9 + 1) ** 0.2, rel=1e-9)
    assert check_two_timescale(Constant(1.0), PowerDecay(1.0, 0.5)).margin == -math.inf
    with pytest.raises(TypeError) as err:
        check_two_timescale(Exponential(1.0, 0.5), Constant(1.0))
    assert str(err.value) == "two-timescale check needs Constant or PowerDecay, got Exponential"
    with pytest.raises(TypeError):
        check_two_timescale(Constant(1.0), StepDecay(1.0, 0.5, 2))


# -- falsify: the sampler, the multi-start and the clipping pinned against independent computations -------
import casadi as ca  # noqa: E402

from lyap_rl.verify.falsify import FalsifyResult, falsify  # noqa: E402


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


# -- margin functions: hand values --------------------------------------------------------------------------
from lyap_rl.verify import margins as M  # noqa: E402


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


# -- the hypothesis strategies: every documented range is respected and reached ---------------------------
from hypothesis import HealthCheck, find, given, settings  # noqa: E402
from hypothesis import strategies as st  # noqa: E402

from lyap_rl.verify.strategies import (alpha_m_params, duration_sets, finite_smdps, reward_streams,  # noqa: E402
                                       step_size_schedules)

# derandomized: the same search every run (an unseeded one missed Constant.a = 1.0 once in a full suite run)
_FIND = settings(max_examples=3000, database=None, derandomize=True, suppress_health_check=list(HealthCheck))

STEP_RANGES = {  # family: {attribute: (lo, hi)}
    Constant: {"a": (1e-6, 1.0)},
    PowerDecay: {"c": (1e-6, 1.0), "p": (0.05, 2.0), "k0": (1.0, 1e4)},
    Exponential: {"a0": (1e-6, 1.0), "r": (0.5, 1.0)},
    StepDecay: {"a0": (1e-6, 1.0), "gamma": (0.1, 1.0), "every": (1, 1000)},
}


# the strategies are drawn inside the tests (st.data), so that a mutation tool sees which test uses them
@settings(max_examples=200, deadline=None)
@given(st.data())
def test_step_size_schedules_stay_in_their_ranges(data):
    s = data.draw(step_size_schedules())
    ranges = STEP_RANGES[type(s)]
    for attr, (lo, hi) in ranges.items():
        assert lo <= getattr(s, attr) <= hi, attr


@pytest.mark.parametrize("family, attr, end", [(f, a, e) for f, r in STEP_RANGES.items() for a in r for e in (0, 1)])
def test_step_size_schedules_reach_both_ends(family, attr, end):
    target = STEP_RANGES[family][attr][end]
    found = find(step_size_schedules(), lambda s: type(s) is family and getattr(s, attr) == target, settings=_FIND)
    assert getattr(found, attr) == target
    # ... and never go beyond it
    from hypothesis.errors import NoSuchExample

    beyond = (lambda v: v < target) if end == 0 else (lambda v: v > target)
    with pytest.raises(NoSuchExample):
        find(step_size_schedules(), lambda s: type(s) is family and beyond(getattr(s, attr)),
             settings=settings(_FIND, max_examples=1000))


@settings(max_examples=200, deadline=None)
@given(st.data())
def test_alpha_m_params_are_valid(data):
    a0, psi, a_max, w = data.draw(alpha_m_params(max_window=7))
    assert 1e-3 <= a0 <= 100.0 and 1e-6 <= psi <= 10.0 and 0.0 <= a_max - a0 <= 1000.0 + 1e-9 and 2 <= w <= 7
    AlphaMSchedule(a0, psi, a_max, w)


@pytest.mark.parametrize("pred", [
    lambda p: p[0] == 1e-3, lambda p: p[0] == 100.0, lambda p: p[1] == 1e-6, lambda p: p[1] == 10.0,
    lambda p: p[2] == p[0], lambda p: p[2] - p[0] == pytest.approx(1000.0), lambda p: p[3] == 2, lambda p: p[3] == 7,
])
def test_alpha_m_params_reach_their_ends(pred):
    find(alpha_m_params(max_window=7), pred, settings=_FIND)


def test_alpha_m_params_default_window_reaches_30():
    assert find(alpha_m_params(), lambda p: p[3] == 30, settings=_FIND)[3] == 30


@settings(max_examples=200, deadline=None)
@given(st.data())
def test_duration_sets_are_sorted_distinct_multiples(data):
    d = data.draw(duration_sets(max_size=3, unit=0.5, max_multiple=4))
    assert 1 <= len(d) <= 3 and np.all(np.diff(d) > 0) and d.dtype == np.float64
    k = d / 0.5
    assert np.all(k == np.round(k)) and k.min() >= 1 and k.max() <= 4


def test_duration_sets_reach_their_ends():
    assert len(find(duration_sets(max_size=3), lambda d: len(d) == 3, settings=_FIND)) == 3
    assert find(duration_sets(max_multiple=4), lambda d: d.max() == 4.0, settings=_FIND).max() == 4.0
    assert find(duration_sets(), lambda d: d.min() == 1.0, settings=_FIND).min() == 1.0
    assert find(duration_sets(), lambda d: len(d) == 4, settings=_FIND).max() <= 6.0  # the defaults: 4 and 6


@settings(max_examples=60, deadline=None)
@given(st.data())
def test_finite_smdps_respect_their_sizes(data):
    m = data.draw(finite_smdps(max_states=3, max_actions=2, max_durations=2, reward_bound=0.5))
    n_s, n_a, n_d = m.r_task.shape
    assert 1 <= n_s <= 3 and 1 <= n_a <= 2 and 1 <= n_d <= 2 and m.P.shape == (n_s, n_a, n_d, n_s)
    assert np.all(np.abs(m.r_task) <= 0.5) and np.all(m.P >= 0)
    np.testing.assert_allclose(m.P.sum(-1), 1.0, rtol=1e-12)


@pytest.mark.parametrize("pred", [
    lambda m: m.r_task.shape[0] == 4, lambda m: m.r_task.shape[1] == 3, lambda m: m.r_task.shape[2] == 3,
    lambda m: m.r_task.shape[0] == 1, lambda m: np.max(m.r_task) == 1.0, lambda m: np.min(m.r_task) == -1.0,
])
def test_finite_smdps_reach_their_ends(pred):
    find(finite_smdps(), pred, settings=_FIND)


@settings(max_examples=200, deadline=None)
@given(st.data())
def test_reward_streams_are_bounded_blocks(data):
    s = data.draw(reward_streams(window=4, max_length=30))
    assert len(s) <= 30 and all(-1e3 - 4 * 10.0 <= r <= 1e3 + 4 * 10.0 for r in s)


@pytest.mark.parametrize("pred", [
    lambda s: len(s) == 30,  # reaches max_length
    lambda s: len(s) >= 4 and all(b - a == pytest.approx(-10.0) for a, b in zip(s[:4], s[1:4])),  # steepest fall
    lambda s: len(s) >= 4 and all(b - a == pytest.approx(1e-3) for a, b in zip(s[:4], s[1:4])),  # gentlest rise
    lambda s: len(s) >= 4 and len(set(s[:4])) == 1,  # a flat block
    lambda s: len(s) == 1,  # a free block of one value
    lambda s: len(s) >= 1 and s[0] == 1e3, lambda s: len(s) >= 1 and s[0] == -1e3,
])
def test_reward_streams_reach_each_kind(pred):
    find(reward_streams(window=4, max_length=30), pred, settings=_FIND)


def test_reward_streams_can_be_empty_and_default_to_window_20():
    assert find(reward_streams(), lambda s: len(s) == 0, settings=_FIND) == []
    s = find(reward_streams(), lambda s: len(s) >= 20 and len(set(np.sign(np.diff(s[:20])))) == 1
             and s[1] < s[0], settings=_FIND)
    assert len(s) >= 20


# -- the finite-SMDP environment: exact config checks, spaces, infos and the seeded draws -----------------
from lyap_rl.verify.smdp import FiniteSMDP  # noqa: E402
from lyap_rl.verify.smdp_env import SMDPEnv, SMDPEnvConfig, action_centres, action_index  # noqa: E402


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


# -- finite SMDPs and soft Q*: closed forms of one- and two-action SMDPs ----------------------------------
from lyap_rl.verify.smdp import soft_bellman, soft_policy_evaluation, soft_q_star, soft_value  # noqa: E402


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


# -- rewards: exact messages and hand values -----------------------------------------------------------------
from lyap_rl import rewards as R  # noqa: E402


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


# -- the elastic LQ testbed by hand -----------------------------------------------------------------------
from lyap_rl.verify.lq import ElasticLQ, closed_loop, riccati_by_iteration, zoh, zoh_control  # noqa: E402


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


# -- results, and AlphaMSchedule / trend_slope at their edges ---------------------------------------------
from lyap_rl.schedules import trend_slope  # noqa: E402
from lyap_rl.verify.result import VerificationResult, _jsonable, timed, verdict_from_margins  # noqa: E402


def test_verification_result_checks_and_json():
    with pytest.raises(ValueError) as err:
        VerificationResult("c", "s", "maybe", 0.0, "m", 1)
    assert str(err.value) == "status must be one of ('holds', 'refuted', 'inconclusive'), got 'maybe'"
    with pytest.raises(ValueError) as err:
        VerificationResult("c", "s", "refuted", -1.0, "m", 1)
    assert str(err.value) == "a refuted claim needs its counterexample"
    r = VerificationResult("c", "s", "refuted", -1.0, "m", 2, seed=None, counterexample={"x": np.array([1.5])})
    assert r.to_dict() == {"claim_id": "c", "statement": "s", "status": "refuted", "margin": -1.0, "method": "m",
                           "n_checked": 2, "seed": None, "counterexample": {"x": [1.5]}, "runtime": 0.0,
                           "evidence": {}}
    j = _jsonable({1: (np.float32(0.5), np.int64(3), np.bool_(True), math.inf, -math.inf, math.nan, "s", None)})
    assert j == {"1": [0.5, 3, True, "inf", "-inf", "nan", "s", None]}
    assert type(j["1"][1]) is int and type(j["1"][2]) is bool and type(j["1"][0]) is float
    assert _jsonable(np.arange(2).reshape(1, 2)) == [[0, 1]]
    assert verdict_from_margins(np.array([0.0, 1.0]), exhaustive=True) == "holds"  # a zero margin holds
    assert verdict_from_margins(np.array([-1e-300]), exhaustive=True) == "refuted"
    with timed() as box:
        pass
    assert box["runtime"] >= 0.0 and "t0" in box
    with pytest.raises(KeyError):
        with timed() as box:
            raise KeyError("x")
    assert box["runtime"] >= 0.0


def test_trend_slope_by_hand():
    assert trend_slope(np.array([1.0, 3.0, 5.0])) == pytest.approx(2.0)
    assert trend_slope(np.array([2.0, 1.0])) == pytest.approx(-1.0)
    assert trend_slope(np.array([0.0, 0.0, 0.0])) == 0.0
    # scaled by max|y| so that huge finite means keep their sign
    assert trend_slope(np.array([1.7e308, 1.6e308, 1.5e308])) == pytest.approx(-1e307, rel=1e-9)
    assert trend_slope(np.array([-4.0, 0.0, 4.0, 8.0])) == pytest.approx(4.0)
    assert isinstance(trend_slope(np.array([1.0, 2.0])), float)


@pytest.mark.parametrize("kw, message", [
    ({"alpha_m0": 0.0}, "alpha_m0 must be a finite number > 0, got 0.0"),
    ({"psi": 0.0}, "psi must be a finite number > 0, got 0.0"),
    ({"psi": math.inf}, "psi must be a finite number > 0, got inf"),
    ({"alpha_max": 0.5}, "alpha_max must be a finite number >= 1.0 (alpha_m0), got 0.5"),
    ({"alpha_max": math.inf}, "alpha_max must be a finite number >= 1.0 (alpha_m0), got inf"),
    ({"window": 1}, "window must be an integer >= 2, got 1"),
    ({"window": True}, "window must be an integer >= 2, got True"),
    ({"window": 2.0}, "window must be an integer >= 2, got 2.0"),
])
def test_alpha_m_schedule_errors_are_exact(kw, message):
    with pytest.raises(ValueError) as err:
        AlphaMSchedule(**kw)
    assert str(err.value) == message


def test_alpha_m_schedule_defaults_steps_and_state():
    s = AlphaMSchedule()
    assert (s.alpha_m0, s.psi, s.alpha_max, s.window, s.alpha_m, s.increases) == (1.0, 1e-4, 10.0, 20, 1.0, 0)
    assert type(s.window) is int and AlphaMSchedule(window=np.int64(3)).window == 3
    s = AlphaMSchedule(1.0, 0.25, 2.0, 3)
    assert [s.observe_episode(r) for r in (3.0, 2.0)] == [1.0, 1.0]  # window not full yet
    assert s.observe_episode(1.0) == 1.25 and s.increases == 1 and s.state_dict()["rewards"] == []  # cleared
    assert [s.observe_episode(r) for r in (1.0, 1.0, 1.0)] == [1.25, 1.25, 1.25]  # flat: no fall
    assert s.state_dict() == {"alpha_m": 1.25, "increases": 1, "rewards": [1.0, 1.0, 1.0]}  # full, kept
    assert s.observe_episode(0.0) == 1.5
    with pytest.raises(ValueError) as err:
        s.observe_episode(math.nan)
    assert str(err.value) == "mean_reward must be finite, got nan"
    assert AlphaMSchedule(1.0, 0.3, 2.0, 2).max_increases == 4  # ceil(1 / 0.3)
    assert AlphaMSchedule(1.0, 0.5, 2.0, 2).max_increases == 2  # exactly 2: no extra increase
    # the last increase lands exactly on the cap, not above it
    c = AlphaMSchedule(1.0, 0.3, 2.0, 2)
    vals = [c.observe_episode(r) for r in (1.0, 0.0) * 6]
    assert vals[1::2] == pytest.approx([1.3, 1.6, 1.9, 2.0, 2.0, 2.0]) and vals[-1] == 2.0 and c.increases == 4


@pytest.mark.parametrize("state, message", [
    ({"alpha_m": 1.0, "increases": -1, "rewards": []}, "increases must be an integer in [0, 4], got -1"),
    ({"alpha_m": 1.0, "increases": 5, "rewards": []}, "increases must be an integer in [0, 4], got 5"),
    ({"alpha_m": 1.0, "increases": True, "rewards": []}, "increases must be an integer in [0, 4], got True"),
    ({"alpha_m": 1.0, "increases": 1.0, "rewards": []}, "increases must be an integer in [0, 4], got 1.0"),
    ({"alpha_m": 1.5, "increases": 1, "rewards": []},
     "alpha_m = 1.5 does not follow from 1 increases of psi = 0.3 from alpha_m0 = 1.0 capped at alpha_max = 2.0"),
    ({"alpha_m": 2.5, "increases": 4, "rewards": []},
     "alpha_m = 2.5 does not follow from 4 increases of psi = 0.3 from alpha_m0 = 1.0 capped at alpha_max = 2.0"),
    ({"alpha_m": 0.5, "increases": 0, "rewards": []},
     "alpha_m = 0.5 does not follow from 0 increases of psi = 0.3 from alpha_m0 = 1.0 capped at alpha_max = 2.0"),
    ({"alpha_m": 1.0, "increases": 0, "rewards": [1.0, 2.0, 3.0]},
     "rewards must be at most window = 2 finite values, got 3"),
    ({"alpha_m": 1.0, "increases": 0, "rewards": [math.inf]}, "rewards must be at most window = 2 finite values, got 1"),
])
def test_alpha_m_load_state_errors_are_exact(state, message):
    with pytest.raises(ValueError) as err:
        AlphaMSchedule(1.0, 0.3, 2.0, 2).load_state_dict(state)
    assert str(err.value) == message


def test_alpha_m_load_state_accepts_reachable_states():
    s = AlphaMSchedule(1.0, 0.3, 2.0, 2)
    s.load_state_dict({"alpha_m": 2.0, "increases": 4, "rewards": [0.5, 0.25]})
    assert (s.alpha_m, s.increases, list(s._rewards)) == (2.0, 4, [0.5, 0.25])
    assert type(s.increases) is int and s._rewards.maxlen == 2
    s.load_state_dict({"alpha_m": 1.0 + 0.3, "increases": np.int64(1), "rewards": []})
    assert s.alpha_m == 1.3 and s.increases == 1


# -- second round: survivors of the first mutation run --------------------------------------------------------
def test_a_margin_that_could_not_be_evaluated_proves_nothing():
    assert verdict_from_margins(np.array([1.0, math.nan]), exhaustive=True) == "inconclusive"
    assert verdict_from_margins([1.0, None], exhaustive=True) == "inconclusive"
    assert verdict_from_margins([math.nan, -1.0], exhaustive=True) == "refuted"


def test_checkers_time_themselves():
    for r in (check_robbins_monro(PowerDecay(1.0, 0.75)), check_robbins_monro(lambda k: 1.0 / (k + 1), k_max=10**4),
              check_two_timescale(PowerDecay(1.0, 0.8), Constant(1.0))):
        assert 0.0 < r.runtime < 60.0


def test_black_box_statement_and_integer_indices():
    r = check_robbins_monro(lambda k: 1.0 / (k + 1), k_max=1040)
    assert r.statement == STATEMENT
    # the log-spaced indices are rounded to integers and deduplicated: fewer than 60 between 1000 and 1040
    assert r.n_checked == len(np.unique(np.logspace(3, math.log10(1040), 60).astype(np.int64))) < 60


def test_exact_certificates_use_c_squared_and_the_last_of_several_pieces():
    # sum (2 / (k+1)^0.25)^2 = 4 sum (k+1)^-1/2 >= 8 (sqrt(N+1) - 1): 1e6 at N = 125001^2 - 1
    assert check_robbins_monro(PowerDecay(2.0, 0.25)).evidence["by_index"] == 125_001**2 - 1
    r = check_robbins_monro(Piecewise([Constant(1.0), Constant(2.0), PowerDecay(1.0, 0.75)], [3, 5]))
    assert r.status == "holds" and r.evidence == {"p": 0.75, "decided_by": "last piece"}


def test_linear_decay_ends_exactly_at_a_end():
    # 0.3 + (0.05 - 0.3) * 3 / 3 is 0.04999999999999999: from T on the value is a_end itself
    assert LinearDecay(0.3, 3, 0.05)(3) == 0.05 and LinearDecay(0.3, 3, 0.05)(5) == 0.05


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


class Counting:
    """A factory of library schedules that counts the schedules made and the longest stream one saw."""

    def __init__(self, make):
        self.make, self.made, self.longest = make, 0, 0

    def __call__(self):
        self.made += 1
        inner, box = self.make(), self

        class Seen:
            n = 0

            def observe_episode(self, r):
                Seen.n += 1
                box.longest = max(box.longest, Seen.n)
                return inner.observe_episode(r)

        return Seen()


def test_alpha_m_checker_counts_what_it_ran_and_respects_its_budget():
    f = Counting(lambda: AlphaMSchedule(1.0, 0.5, 2.0, 2))
    r = check_alpha_m_schedule(f, alpha_m0=1.0, psi=0.5, alpha_max=2.0, window=2, max_examples=20, probe_limit=8)
    assert r.evidence["cap_probe"] is True and r.evidence["cap_probe_episodes"] == 8  # probe_len <= probe_limit
    assert r.n_checked == f.made  # the probe plus every searched stream
    assert 0 < r.runtime < 60
    f = Counting(lambda: AlphaMSchedule(1.0, 0.5, 2.0, 2))
    r = check_alpha_m_schedule(f, alpha_m0=1.0, psi=0.5, alpha_max=2.0, window=2, max_examples=50, max_length=5,
                               probe_limit=1)
    assert r.n_checked == f.made and f.longest <= 5
    f = Counting(lambda: AlphaMSchedule(1.0, 0.5, 2.0, 2))
    check_alpha_m_schedule(f, alpha_m0=1.0, psi=0.5, alpha_max=2.0, window=2, probe_limit=1)
    assert f.made <= 300 and f.longest <= 200  # the default budget


def test_alpha_m_checker_refutation_fields_and_seeding():
    def run(seed):
        f = Counting(lambda: Scripted([1.0, 1.0, 1.5]))
        return check_alpha_m_schedule(f, alpha_m0=1.0, psi=0.5, alpha_max=2.0, window=3, probe_limit=1, seed=seed), f

    r, f = run(0)
    assert (r.claim_id, r.status, r.seed) == ("alpha_m:schedule", "refuted", 0)
    assert r.statement == ("alpha_m in [alpha_m0, alpha_max], monotone, at most 2 increases of psi, only on a falling "
                           "window (alpha_m0=1.0, psi=0.5, alpha_max=2.0, window=3)")
    assert r.method == ("hypothesis-driven adversarial search over reward streams (shrunk counterexample, re-checked "
                        "on a fresh schedule)")
    assert r.n_checked == f.made - 1 and 0 < r.runtime < 60  # the re-check on a fresh schedule is not counted
    assert run(0)[0].n_checked == r.n_checked and run(0)[0].counterexample == r.counterexample  # seeded
    assert len({run(s)[0].n_checked for s in range(5)}) > 1  # and the seed matters
    # an increase at episode 3 of a window of 3 that is not falling
    assert r.counterexample["episode"] == 3 and r.counterexample["property"].startswith("an increase needs")


def test_a_partial_window_has_no_slope():
    rec = _v([1.0, 1.5], [1.0, 0.0], window=3)  # increase at episode 2, before the window of 3 is full
    assert rec["window_rewards"] == [1.0, 0.0] and math.isnan(rec["slope"])


def test_psd_margin_in_float64():
    m = np.array([[1.0, 1e-4], [1e-4, 1e-8 + 1e-12]], np.float32)
    want = np.linalg.eigvalsh(m.astype(np.float64)).min()
    assert M.psd_margin(m) == pytest.approx(want, rel=1e-9, abs=0)


def test_falsify_starts_each_local_search_at_its_sample():
    # sin(5x) - x/10 on [0.5, 4]: local minima near 0.94, 2.20 and 3.46 (the global one); a search started
    # at the box's edge would end in the first; started at the best samples it ends in the global one
    r = falsify(lambda x: ca.sin(5 * x[0]) - 0.1 * x[0], np.array([0.5]), np.array([4.0]), n_samples=200,
                n_starts=3, seed=0)
    from scipy.optimize import minimize_scalar

    ref = minimize_scalar(lambda x: math.sin(5 * x) - 0.1 * x, bounds=(3.2, 3.7), method="bounded",
                          options={"xatol": 1e-12})
    assert r.argmin[0] == pytest.approx(ref.x, abs=1e-6) and r.min_margin == pytest.approx(ref.fun, abs=1e-10)


def test_alpha_m_checker_default_seed():
    r = check_alpha_m_schedule(lambda: Scripted([1.5]), alpha_m0=1.0, psi=0.5, alpha_max=2.0, window=2, probe_limit=1,
                               max_examples=5)
    assert r.seed == 0 and r.claim_id == "alpha_m:schedule"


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
