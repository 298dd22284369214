"""Regression tests of the second verification-soundness audit: each case is the audit's object, rebuilt."""

from __future__ import annotations

import math
import random
from fractions import Fraction

import numpy as np
import pytest
from hypothesis import HealthCheck, find, given, settings
from hypothesis import strategies as st
from scipy import stats

from lyap_rl.schedules import AlphaMSchedule, Exponential, Piecewise, PowerDecay, trend_sign, trend_slope
from lyap_rl.verify import check_alpha_m_schedule, check_robbins_monro, soft_bellman, soft_q_star
from lyap_rl.verify.alpha_m import _violation, exact_slope
from lyap_rl.verify.strategies import finite_smdps, reward_streams

finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)


# -- 1, 2: the trend's sign is decided exactly ------------------------------------------------------
def test_tiny_negative_slope_is_negative_in_schedule_and_checker():
    w = [1.1558e-232, 1.0, 0.0]
    assert stats.linregress(np.arange(3), w).slope == 0.0  # float rounding hides it
    assert exact_slope(w) == Fraction(-1.1558e-232) / 2  # by hand: slope = (y2 - y0) / 2
    assert trend_sign(w) == -1
    s = AlphaMSchedule(1.0, 0.1, 2.0, 3)
    assert [s.observe_episode(r) for r in w] == [1.0, 1.0, 1.1]
    kw = dict(alpha_m0=1.0, psi=0.1, alpha_max=2.0, window=3, bound=10, rtol=1e-12)
    assert _violation(lambda: AlphaMSchedule(1.0, 0.1, 2.0, 3), w, **kw) is None  # no false refutation


def test_zero_slope_window_does_not_raise_alpha_m():
    w = [0.1, 0.3, 0.3, 0.1]  # symmetric: the exact slope is 0 (weights -3, -1, 1, 3)
    assert exact_slope(w) == 0 and trend_sign(w) == 0
    s = AlphaMSchedule(1.0, 0.1, 1.5, 4)
    assert [s.observe_episode(r) for r in w] == [1.0, 1.0, 1.0, 1.0]


def test_checker_refutes_a_raise_on_a_zero_slope_window():
    class FloatSlope(AlphaMSchedule):  # decides the sign from the float slope (the old behaviour)
        def observe_episode(self, r):
            self._rewards.append(float(r))
            if len(self._rewards) == self.window and trend_slope(np.array(self._rewards)) < 0:
                self.increases += 1
                self.alpha_m = self._alpha_after(self.increases)
                self._rewards.clear()
            return self.alpha_m

    # a symmetric window has an exact slope of 0; which ones round to a negative float slope depends on the
    # machine's BLAS (0.1, 0.3, 0.3, 0.1 does on some, not on others), so find one here
    rng = np.random.default_rng(0)
    for _ in range(10_000):
        half = rng.uniform(0, 1, 2)
        w = [float(half[0]), float(half[1]), float(half[1]), float(half[0])]
        if trend_slope(np.array(w)) < 0:
            break
    assert trend_slope(np.array(w)) < 0 and exact_slope(w) == 0
    v = _violation(lambda: FloatSlope(1.0, 0.1, 1.5, 4), w, alpha_m0=1.0, psi=0.1, alpha_max=1.5, window=4,
                   bound=5, rtol=1e-12)
    assert v is not None and "falling trend" in v["property"] and v["slope"] == 0.0 and v["slope_exact"] == "0"


@given(st.lists(finite, min_size=2, max_size=30))
def test_trend_sign_matches_the_textbook_exact_slope(values):
    assert trend_sign(values) == (exact_slope(values) > 0) - (exact_slope(values) < 0)


@given(st.lists(st.integers(-50, 50), min_size=2, max_size=12))
def test_exact_slope_of_integers_by_hand(ys):
    n = len(ys)
    # integer data: scipy's float slope is exact up to rounding and the exact rational is its nearest
    assert float(exact_slope(ys)) == pytest.approx(stats.linregress(np.arange(n), ys).slope, abs=1e-9)


# -- 3: an increase to the cap only from within psi of it; rtol is the one used -----------------
def test_jump_straight_to_the_cap_is_refuted():
    class Jumper(AlphaMSchedule):
        def observe_episode(self, r):
            a = super().observe_episode(r)
            return self.alpha_max if a > self.alpha_m0 else a

    kw = dict(alpha_m0=1.0, psi=1e-4, alpha_max=10.0, window=3)
    res = check_alpha_m_schedule(lambda: Jumper(**kw), **kw, max_examples=50)
    assert res.status == "refuted" and "by psi" in res.counterexample["property"]
    assert res.counterexample["alpha_m"] == 10.0 and res.counterexample["previous"] == 1.0


def test_landing_on_the_cap_from_within_psi_is_accepted():
    kw = dict(alpha_m0=1.0, psi=0.3, alpha_max=2.0, window=3)  # 1.0, 1.3, 1.6, then 2.0 (0.4 short of 1.9)
    s = AlphaMSchedule(**kw)
    assert [s.observe_episode(r) for r in np.linspace(1, -1, 12)][2::3] == [1.3, 1.6, 1.9, 2.0]
    assert check_alpha_m_schedule(lambda: AlphaMSchedule(**kw), **kw, max_examples=50).status == "inconclusive"


def test_rtol_sets_the_tolerance_of_an_increase():
    class Sloppy(AlphaMSchedule):  # every increase 1e-9 relative too large
        def _alpha_after(self, k):
            return min(self.alpha_m0 + k * self.psi * (1 + 1e-9), self.alpha_max)

    kw = dict(alpha_m0=1.0, psi=0.25, alpha_max=2.0, window=3)
    stream = list(np.linspace(1, -1, 3))
    common = dict(alpha_m0=1.0, psi=0.25, alpha_max=2.0, window=3, bound=4)
    assert _violation(lambda: Sloppy(**kw), stream, **common, rtol=1e-12)["property"].startswith("an increase is by psi")
    assert _violation(lambda: Sloppy(**kw), stream, **common, rtol=1e-6) is None


# -- 5: the cap probe and the strategy reach far past the cap ------------------------------------
class LateBreach(AlphaMSchedule):
    """The library's schedule, except that the 50th falling window lifts alpha_m over the cap."""

    def __init__(self, *a, **k):
        super().__init__(*a, **k)
        self.falling = 0

    def observe_episode(self, r):
        full = len(self._rewards) == self.window - 1
        before = list(self._rewards) + [float(r)]
        a = super().observe_episode(r)
        if full and trend_sign(before) < 0:
            self.falling += 1
            if self.falling >= 50:
                self.alpha_m = a = self.alpha_max + 0.5
        return a


LATE = dict(alpha_m0=1.0, psi=0.2, alpha_max=2.0, window=3)  # cap after 5 increases


def test_cap_probe_finds_a_breach_at_the_50th_falling_window():
    res = check_alpha_m_schedule(lambda: LateBreach(**LATE), **LATE, max_examples=10)
    assert res.status == "refuted" and res.counterexample["property"].startswith("bounded")
    assert res.counterexample["alpha_m"] == 2.5


def test_reward_streams_reach_a_breach_at_the_50th_falling_window_without_the_probe():
    res = check_alpha_m_schedule(lambda: LateBreach(**LATE), **LATE, probe_limit=0, seed=0)
    assert res.status == "refuted" and res.counterexample["episode"] >= 150


def test_correct_schedule_survives_the_long_probe():
    res = check_alpha_m_schedule(lambda: AlphaMSchedule(**LATE), **LATE, max_examples=50)
    assert res.status == "inconclusive" and res.evidence["cap_probe_past_cap"]
    assert res.evidence["cap_probe_windows"] == 2 * 5 + 100


# -- 6: finite_smdps reaches claim 3b's counterexample within hypothesis's default budget ----------
def _sum_sq_grows(mdp) -> bool:
    gamma, temp = 0.9, 0.1
    qs = soft_q_star(mdp, alpha_m=1.0, temperature=temp, gamma=gamma, tol=1e-12).q
    q = qs.copy()
    q[0] += 1.0
    q1 = soft_bellman(q, mdp.reward(1.0), mdp.P, mdp.discounts(gamma), temp)
    return float(((q1 - qs) ** 2).sum()) > float(((q - qs) ** 2).sum()) + 1e-9


@pytest.mark.parametrize("seed", range(5))
def test_finite_smdps_find_the_sum_of_squares_increase_by_default(seed):
    mdp = find(finite_smdps(), _sum_sq_grows, settings=settings(database=None, suppress_health_check=list(HealthCheck)),
               random=random.Random(seed))  # default max_examples (100)
    assert _sum_sq_grows(mdp)


def test_reward_streams_validate_window():
    with pytest.raises(ValueError, match="window must be an integer >= 1"):
        find(reward_streams(window=0), lambda s: True)


# -- 4: step sizes judged as they are at check time -----------------------------------------------
def test_black_box_prefix_with_an_infinite_step_is_not_holds():
    sched = Piecewise([lambda k: math.inf, PowerDecay(1, 0.75)], [10])
    with pytest.raises(ValueError, match="piece 0 gives a_0 = inf"):
        check_robbins_monro(sched)


def test_finite_black_box_prefix_is_evaluated_and_the_tail_decides():
    res = check_robbins_monro(Piecewise([lambda k: 1.0 / (k + 1), PowerDecay(1, 0.75)], [10]))
    assert res.status == "holds" and "black-box prefix pieces: 1, 10 terms" in res.method


def test_long_black_box_prefix_makes_the_whole_schedule_a_black_box():
    res = check_robbins_monro(Piecewise([lambda k: 0.1, PowerDecay(1, 0.75)], [10**7]), k_max=10**5)
    assert res.status == "inconclusive"


@pytest.mark.parametrize("make, attr, value, name", [
    (lambda: PowerDecay(1.0, 0.75), "c", 0.0, "c must be > 0"),
    (lambda: Exponential(1.0, 0.5), "r", 1.5, "r must be in (0, 1]"),
    (lambda: Piecewise([PowerDecay(1.0, 2.0), PowerDecay(1.0, 0.75)], [5]), "boundaries", [0], "boundaries"),
])
def test_parameters_changed_after_construction_are_checked_at_check_time(make, attr, value, name):
    s = make()
    setattr(s, attr, value)
    with pytest.raises(ValueError, match=name.replace("(", r"\(").replace("]", r"\]")):
        check_robbins_monro(s)


def test_a_changed_piece_of_a_piecewise_is_checked():
    tail = PowerDecay(1.0, 0.75)
    s = Piecewise([PowerDecay(1.0, 2.0), tail], [5])
    tail.c = 0.0
    with pytest.raises(ValueError, match="PowerDecay: c must be > 0"):
        check_robbins_monro(s)


# -- 8: no lean near the boundary, log factors detected -------------------------------------------
@pytest.mark.parametrize("f", [lambda k: 1 / ((k + 2) * math.log(k + 2)),  # holds (sum diverges, squares converge)
                               lambda k: 1 / ((k + 2) * math.log(k + 2) ** 2),  # refuted (sum converges)
                               lambda k: 1 / ((k + 1) ** 0.75 * math.log(k + 2))])
def test_log_factors_get_no_lean(f):
    ev = check_robbins_monro(f).evidence
    assert ev["evidence_leans"] == "none" and ev["log_factor_suspected"]


@pytest.mark.parametrize("c, b, p, lean", [(5.0, 100.0, 0.7, "holds"), (0.1, 5000.0, 0.75, "holds"),
                                           (1.0, 300.0, 0.3, "refuted"), (2.0, 1000.0, 1.0, "none")])
def test_an_offset_power_law_leans_by_its_exponent(c, b, p, lean):
    """c / (k + b)^p: its exponent against k alone drifts from p k / (k + b) towards p along the tail, which read
    as a log factor (no lean for 5 / (k + 100)^0.7); the fitted offset takes it out."""
    ev = check_robbins_monro(lambda k: c / (k + b) ** p).evidence
    assert ev["fitted_offset"] == pytest.approx(b, rel=0.05)
    assert ev["fitted_exponent"] == pytest.approx(p, abs=5e-3)
    assert ev["evidence_leans"] == lean and not ev["log_factor_suspected"]


@pytest.mark.parametrize("p, lean", [(0.75, "holds"), (2.0, "refuted"), (0.3, "refuted"), (1.0, "none")])
def test_pure_power_laws_lean_by_their_exponent(p, lean):
    ev = check_robbins_monro(lambda k: (k + 1.0) ** -p).evidence
    assert ev["evidence_leans"] == lean and not ev["log_factor_suspected"]


# -- 9: a config file is validated as written, before flags override it -----------------------------
def test_bad_file_value_is_refused_even_when_a_flag_overrides_it(tmp_path, capsys):
    from lyap_rl.cli import main

    cfg = tmp_path / "c.json"
    cfg.write_text('{"train": {"steps": true}}')
    assert main(["train", "--env", "point_mass", "--algo", "sac", "--config", str(cfg), "--steps", "50",
                 "--out", str(tmp_path / "run"), "--no-progress", "--eval-episodes", "0"]) == 2
    err = capsys.readouterr().err
    assert str(cfg) in err and "steps must be an integer, got True" in err
    assert not (tmp_path / "run").exists()
