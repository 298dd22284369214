"""Verification for users' objects: alpha_m schedule checker, family-exact step-size verdicts,
AlphaMSchedule at the edges, hypothesis strategies."""

import math
from collections import deque

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from lyap_rl import schedules as S
from lyap_rl.schedules import AlphaMSchedule, trend_slope
from lyap_rl.verify import check_robbins_monro, soft_q_star
from lyap_rl.verify.alpha_m import check_alpha_m_schedule
from lyap_rl.verify.strategies import alpha_m_params, duration_sets, finite_smdps, reward_streams, \
    step_size_schedules

P = dict(alpha_m0=1.0, psi=0.25, alpha_max=2.0, window=3)


class _Planted:
    """A schedule with one planted fault (drift, ulp, decrease, rising, early) on top of the textbook rule."""

    def __init__(self, fault, alpha_m0=1.0, psi=0.25, alpha_max=2.0, window=3):
        self.fault, self.a, self.psi, self.cap, self.w = fault, alpha_m0, psi, alpha_max, window
        self.win = deque(maxlen=window)

    def observe_episode(self, r):
        self.win.append(r)
        full = len(self.win) == self.w
        falling = full and stats.linregress(range(self.w), list(self.win)).slope < 0
        if self.fault == "rising":  # increases on a rising window
            falling = full and not falling
        if self.fault == "early":  # increases before the window is full
            falling = len(self.win) >= 2 and self.win[-1] < self.win[-2]
        if falling:
            if self.fault == "drift":  # accumulate and compare without tolerance: one increase too many
                if self.a < self.cap:
                    self.a += self.psi
            elif self.fault == "ulp":  # the cap, one ulp too high
                self.a = min(self.a + self.psi, math.nextafter(self.cap, math.inf))
            else:
                self.a = min(self.a + self.psi, self.cap)
            self.win.clear()
        elif self.fault == "decrease" and full and self.a > 1.0:  # gives back half an increase, staying >= alpha_m0
            self.a -= self.psi / 2
            self.win.clear()
        return self.a


def test_the_library_schedule_passes_the_search_and_the_cap_probe():
    r = check_alpha_m_schedule(lambda: AlphaMSchedule(**P), **P, max_examples=150)
    assert r.status == "inconclusive" and r.evidence["cap_probe"]
    r = check_alpha_m_schedule(lambda: AlphaMSchedule(1.0, 0.01, 10.0, 2), alpha_m0=1.0, psi=0.01, alpha_max=10.0,
                               window=2, max_examples=50)
    assert r.status == "inconclusive"  # the 901-increase drift of the first version is gone


@pytest.mark.parametrize("fault, prop", [("ulp", "bounded"), ("decrease", "monotone"), ("rising", "falling trend"),
                                         ("early", "full window")])
def test_planted_faults_are_refuted_with_a_stream_that_reproduces_them(fault, prop):
    r = check_alpha_m_schedule(lambda: _Planted(fault), **P, max_examples=300, seed=1)
    assert r.status == "refuted" and prop in r.counterexample["property"], r.counterexample
    # independent replay of the returned stream on a fresh planted schedule
    s, prev, bad = _Planted(fault), 1.0, False
    for x in r.counterexample["stream"]:
        a = s.observe_episode(x)
        bad |= a > 2.0 or a < prev
        prev = a
    if fault in ("ulp", "decrease"):
        assert bad


def test_accumulating_drift_is_caught_by_the_cap_probe():
    # psi = 0.1 from 1 to 2: 10 increases allowed; += drift leaves 1.9999999999999998 < 2 and allows an 11th
    kw = dict(alpha_m0=1.0, psi=0.1, alpha_max=2.0, window=2)
    r = check_alpha_m_schedule(lambda: _Planted("drift", **kw), **kw, max_examples=20)
    assert r.status == "refuted", r.to_dict()
    assert "bounded" in r.counterexample["property"] or "increases" in r.counterexample["property"]
    s = _Planted("drift", **kw)
    assert max(s.observe_episode(x) for x in r.counterexample["stream"]) > 2.0


def test_checker_arguments_are_validated():
    with pytest.raises(ValueError, match="psi"):
        check_alpha_m_schedule(lambda: AlphaMSchedule(), alpha_m0=1.0, psi=math.inf, alpha_max=2.0, window=3)
    with pytest.raises(ValueError, match="window"):
        check_alpha_m_schedule(lambda: AlphaMSchedule(), alpha_m0=1.0, psi=0.1, alpha_max=2.0, window=1)


# -- step sizes: behaviour, not class membership, earns the family's proof ------------------------------------

class FakePower(S.PowerDecay):
    def __call__(self, k):
        return 1e-3


class HonestPower(S.PowerDecay):
    """A subclass that changes nothing the verdict depends on."""


def test_a_subclass_that_overrides_call_gets_no_family_proof():
    fake = check_robbins_monro(FakePower(1e-3, 0.75))
    assert fake.status == "inconclusive" and "black-box" in fake.method
    assert fake.evidence["fitted_exponent"] == pytest.approx(0.0, abs=1e-9)  # it is a constant
    assert check_robbins_monro(HonestPower(1e-3, 0.75)).status == "holds"
    assert check_robbins_monro(S.Piecewise([S.PowerDecay(1e-3, 0.75), FakePower(1e-3, 0.75)], [100])).status \
        == "inconclusive"


@pytest.mark.parametrize("bad", [math.nan, math.inf, -1.0])
def test_black_box_step_sizes_must_be_finite_and_non_negative(bad):
    with pytest.raises(ValueError, match="finite"):
        check_robbins_monro(lambda k: bad)


# -- AlphaMSchedule at the edges (found by fuzzing) ---------------------------------------------------------

@pytest.mark.parametrize("kw, name", [({"psi": math.inf}, "psi"), ({"alpha_max": math.inf}, "alpha_max"),
                                      ({"alpha_m0": math.nan}, "alpha_m0"), ({"window": True}, "window"),
                                      ({"window": 2.0}, "window")])
def test_infinite_or_mistyped_parameters_are_refused(kw, name):
    with pytest.raises(ValueError, match=name):
        AlphaMSchedule(**{**dict(alpha_m0=1.0, psi=0.1, alpha_max=2.0, window=2), **kw})


def test_max_increases_does_not_overflow():
    s = AlphaMSchedule(17976932.0, 1e-300, 197746252.0, 2)
    # exact: ceil((alpha_max - tol - alpha_m0) / psi) is about 1.8e308, an integer Python holds
    assert s.max_increases > 10**308 and s.max_increases < 2 * 10**308


def test_a_falling_window_of_huge_means_still_raises_alpha_m():
    y = np.array([1.7e308, 1.6e308, 1.5e308])
    assert trend_slope(y) < 0 and math.isfinite(trend_slope(y))
    assert trend_slope(y) == pytest.approx(-1e307, rel=1e-12)  # (1.5 - 1.7) / 2 e308
    s = AlphaMSchedule(1.0, 0.5, 2.0, 3)
    for r in y:
        a = s.observe_episode(r)
    assert a == 1.5


@pytest.mark.parametrize("state", [{"alpha_m": 3.0, "increases": 2, "rewards": []},
                                   {"alpha_m": 1.5, "increases": 0, "rewards": []},
                                   {"alpha_m": 2.0, "increases": 7, "rewards": []},
                                   {"alpha_m": 1.5, "increases": 1, "rewards": [math.nan]},
                                   {"alpha_m": 1.5, "increases": 1, "rewards": [1.0] * 4}])
def test_load_state_dict_refuses_unreachable_states(state):
    with pytest.raises(ValueError):
        AlphaMSchedule(1.0, 0.5, 2.0, 3).load_state_dict(state)


def test_load_state_dict_round_trip():
    a, b = AlphaMSchedule(1.0, 0.5, 2.0, 3), AlphaMSchedule(1.0, 0.5, 2.0, 3)
    for r in (3.0, 2.0, 1.0, 0.5):
        a.observe_episode(r)
    b.load_state_dict(a.state_dict())
    assert b.state_dict() == a.state_dict()


# -- strategies ------------------------------------------------------------------------------------------------

@settings(max_examples=25, deadline=None)
@given(finite_smdps())
def test_finite_smdps_are_valid_and_solvable(mdp):
    np.testing.assert_allclose(mdp.P.sum(-1), 1.0)
    q = soft_q_star(mdp, alpha_m=1.0, temperature=0.5, gamma=0.9)
    assert np.all(np.isfinite(q.q))


@settings(max_examples=40, deadline=None)
@given(alpha_m_params(), reward_streams(window=4, max_length=60))
def test_alpha_m_params_and_reward_streams_drive_the_library_schedule(params, stream):
    a0, psi, a_max, w = params
    s = AlphaMSchedule(a0, psi, a_max, w)
    prev = a0
    for r in stream:
        a = s.observe_episode(r)
        assert a0 <= a <= a_max and a >= prev
        prev = a


@settings(max_examples=30, deadline=None)
@given(step_size_schedules(), duration_sets())
def test_step_size_strategy_gives_exact_verdicts(schedule, durations):
    assert check_robbins_monro(schedule).status in ("holds", "refuted")
    assert np.all(np.diff(durations) > 0) and durations[0] >= 1


@settings(max_examples=15, deadline=None)
@given(finite_smdps(max_states=3, max_actions=2, max_durations=2), st.sampled_from([1e-2, 1e-4, 1e-8]))
def test_soft_q_star_certified_bound_against_a_newton_solution(mdp, tol):
    """The certified sup-norm bound holds against the fixed point found independently by scipy's root
    finder (Newton-type, on Q - T Q = 0), and it is not vacuous."""
    from scipy import optimize

    from lyap_rl.verify import soft_bellman

    g = mdp.discounts(0.8)
    r = mdp.reward(1.0)
    res = soft_q_star(mdp, alpha_m=1.0, temperature=0.3, gamma=0.8, tol=tol)

    def F(x):
        q = x.reshape(mdp.shape)
        return (q - soft_bellman(q, r, mdp.P, g, 0.3)).ravel()

    sol = optimize.root(F, np.zeros(int(np.prod(mdp.shape))), method="hybr", tol=1e-14)
    assert np.abs(F(sol.x)).max() < 1e-10  # a fixed point (unique: T contracts), whatever the solver reports
    err = np.abs(res.q - sol.x.reshape(mdp.shape)).max()
    assert err <= res.error_bound + 1e-10
    assert res.error_bound <= tol


def test_the_readme_example_runs(tmp_path):
    """The verification page's "Checking your own code" block is executed as written."""
    import re
    from pathlib import Path

    text = (Path(__file__).resolve().parents[1] / "docs" / "verification.md").read_text()
    section = text.split("## Checking your own code", 1)[1]
    code = re.search(r"```python\n(.*?)```", section, re.S).group(1)
    # from a file of its own: hypothesis reads the source of the block's functions (inspect), and compiled
    # under the page's name their line numbers would point into its prose
    script = tmp_path / "readme_example.py"
    script.write_text(code)
    exec(compile(code, str(script), "exec"), {"__name__": "readme_example"})
