"""`lyap_rl.verify.stepsizes`: the Robbins-Monro and two-timescale verdicts, exact and black-box."""

import math
import numpy as np
import pytest
from lyap_rl.schedules import Constant, Cosine, Exponential, LinearDecay, Piecewise, PowerDecay, StepDecay, StepSize
from lyap_rl.verify.stepsizes import (STATEMENT, _exact, _power_divergence_index, check_robbins_monro,
    check_two_timescale, family_of)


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
