import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import stats

from lyap_rl.schedules import AlphaMSchedule, trend_slope

finite = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)


@given(st.lists(finite, min_size=2, max_size=40))
def test_trend_slope_matches_scipy(values):
    y = np.array(values)
    if np.ptp(y) == 0:
        assert trend_slope(y) == pytest.approx(0.0, abs=1e-9)
        return
    assert trend_slope(y) == pytest.approx(stats.linregress(np.arange(len(y)), y).slope, rel=1e-9, abs=1e-9)


@settings(max_examples=200)
@given(
    rewards=st.lists(finite, max_size=400),
    alpha_m0=st.floats(0.1, 5.0),
    psi=st.floats(1e-3, 1.0),
    span=st.floats(0.0, 3.0),
    window=st.integers(2, 25),
)
def test_alpha_m_bounded_monotone_and_counted(rewards, alpha_m0, psi, span, window):
    s = AlphaMSchedule(alpha_m0, psi, alpha_m0 + span, window)
    prev = s.alpha_m
    for r in rewards:
        a = s.observe_episode(r)
        assert a == s.alpha_m
        assert alpha_m0 <= a <= alpha_m0 + span + 1e-12
        assert a >= prev
        prev = a
    assert s.increases <= math.ceil(span / psi - 1e-12)
    assert s.increases <= len(rewards) // window


@given(st.lists(finite, min_size=1, max_size=19))
def test_no_increase_before_the_window_fills(values):
    # no zero padding: fewer than W episodes never trigger the test
    s = AlphaMSchedule(1.0, 0.1, 10.0, window=20)
    for v in values:
        s.observe_episode(v)
    assert s.alpha_m == 1.0


@given(st.floats(-100, 100), st.floats(1e-3, 10), st.integers(2, 30), st.integers(1, 200))
def test_no_increase_on_rising_trend(start, step, window, n):
    s = AlphaMSchedule(1.0, 0.5, 10.0, window)
    for k in range(n):
        s.observe_episode(start + step * k)
    assert s.alpha_m == 1.0


def test_falling_trend_raises_once_per_window_and_clears():
    s = AlphaMSchedule(1.0, 0.25, 1.6, window=4)
    falling = [4.0, 3.0, 2.0, 1.0]
    for v in falling:
        s.observe_episode(v)
    assert s.alpha_m == pytest.approx(1.25)
    # the window was cleared: three more falling values do not raise again
    for v in falling[:3]:
        s.observe_episode(v)
    assert s.alpha_m == pytest.approx(1.25)
    s.observe_episode(falling[3])
    assert s.alpha_m == pytest.approx(1.5)
    for v in falling:
        s.observe_episode(v)
    assert s.alpha_m == pytest.approx(1.6)  # capped
    assert s.increases == 3 == s.max_increases


def test_state_round_trip():
    s = AlphaMSchedule(1.0, 0.1, 3.0, 5)
    for v in [5, 4, 3, 2, 1, 0.5, 0.4]:
        s.observe_episode(v)
    t = AlphaMSchedule(1.0, 0.1, 3.0, 5)
    t.load_state_dict(s.state_dict())
    for v in [0.3, 0.2, 0.1]:
        assert s.observe_episode(v) == t.observe_episode(v)


@pytest.mark.parametrize(
    "kwargs, name",
    [({"psi": 0.0}, "psi"), ({"psi": -1.0}, "psi"), ({"alpha_max": 0.5}, "alpha_max"), ({"window": 1}, "window"),
     ({"alpha_m0": 0.0}, "alpha_m0")],
)
def test_bad_parameters_name_themselves(kwargs, name):
    with pytest.raises(ValueError, match=name):
        AlphaMSchedule(**kwargs)


def test_increase_count_bound_is_exact_in_floating_point():
    # accumulating alpha += 0.01 900 times lands below 10 and would allow a 901st increase
    s = AlphaMSchedule(1.0, 0.01, 10.0, window=2)
    for k in range(5000):
        s.observe_episode(-float(k % 2))  # every full window falls
    assert s.alpha_m == 10.0
    assert s.increases == 900 == s.max_increases


def test_cap_one_ulp_above_start_allows_no_increase():
    # found by hypothesis: alpha_max = alpha_m0 + 2.2e-16 used to allow one increase against a bound of 0
    s = AlphaMSchedule(1.0, 1.0, 1.0 + 2.220446049250313e-16, window=2)
    s.observe_episode(1.0)
    s.observe_episode(0.0)
    assert s.increases == 0 == s.max_increases


# -- step-size families: hand-computed values and exact messages (each formula and each check pinned) --------
from lyap_rl.schedules import (Constant, Cosine, Exponential, LinearDecay, Piecewise,  # noqa: E402
                               PowerDecay, StepDecay, StepSize, trainer_step_sizes)


@pytest.mark.parametrize("schedule, ks, expected", [
    (lambda: Constant(0.3), [0, 7], [0.3, 0.3]),
    (lambda: PowerDecay(2.0, 0.5, 3.0), [0, 1, 6], [2 / math.sqrt(3), 1.0, 2 / 3]),
    (lambda: PowerDecay(2.0, 1.0), [0, 3], [2.0, 0.5]),  # k0 defaults to 1
    (lambda: Exponential(2.0, 0.5), [0, 1, 3], [2.0, 1.0, 0.25]),
    (lambda: Exponential(2.0, 1.0), [0, 50], [2.0, 2.0]),
    (lambda: StepDecay(1.0, 0.5, 3), [0, 2, 3, 5, 6], [1.0, 1.0, 0.5, 0.5, 0.25]),
    # a_min + (a0 - a_min) (1 + cos(pi k / T)) / 2 with a0 = 1, a_min = 0.2, T = 4
    (lambda: Cosine(1.0, 4, 0.2), [0, 1, 2, 3, 4, 9], [1.0, 0.2 + 0.4 * (1 + math.sqrt(0.5)), 0.6,
                                                0.2 + 0.4 * (1 - math.sqrt(0.5)), 0.2, 0.2]),
    (lambda: Cosine(1.0, 2), [1, 2], [0.5, 0.0]),  # a_min defaults to 0
    (lambda: LinearDecay(1.0, 4, 0.2), [0, 1, 3, 4, 10], [1.0, 0.8, 0.4, 0.2, 0.2]),
    (lambda: LinearDecay(1.0, 2), [1, 2], [0.5, 0.0]),
    # pieces restart their index at each boundary
    (lambda: Piecewise([Constant(1.0), LinearDecay(1.0, 2), Constant(0.1)], [2, 4]), [0, 1, 2, 3, 4, 100],
     [1.0, 1.0, 1.0, 0.5, 0.1, 0.1]),
    (lambda: Piecewise([StepDecay(1.0, 0.5, 1), Exponential(4.0, 0.5)], [3]), [2, 3, 4], [0.25, 4.0, 2.0]),
    (lambda: Piecewise([Constant(0.7)], []), [0, 9], [0.7, 0.7]),
])
def test_step_size_values_by_hand(schedule, ks, expected):
    schedule = schedule()  # built inside the test, so that the constructor is exercised here
    assert [schedule(k) for k in ks] == pytest.approx(expected, rel=1e-12, abs=0)


def test_factor_divides_by_the_base():
    f = LinearDecay(0.4, 4).factor(0.4)
    assert [f(k) for k in (0, 1, 4)] == pytest.approx([1.0, 0.75, 0.0], abs=1e-15)
    with pytest.raises(NotImplementedError):
        StepSize()(0)


@pytest.mark.parametrize("make, message", [
    (lambda: Constant(0.0), "a must be > 0, got 0.0"),
    (lambda: PowerDecay(0.0, 1.0), "c must be > 0, got 0.0"),
    (lambda: PowerDecay(1.0, -0.1), "p must be >= 0, got -0.1"),
    (lambda: PowerDecay(1.0, 1.0, 0.0), "k0 must be > 0, got 0.0"),
    (lambda: Exponential(0.0, 0.5), "a0 must be > 0, got 0.0"),
    (lambda: Exponential(1.0, 0.0), "r must be in (0, 1], got 0.0"),
    (lambda: Exponential(1.0, 1.5), "r must be in (0, 1], got 1.5"),
    (lambda: StepDecay(0.0, 0.5, 1), "a0 must be > 0, got 0.0"),
    (lambda: StepDecay(1.0, 0.0, 1), "gamma must be in (0, 1], got 0.0"),
    (lambda: StepDecay(1.0, 1.5, 1), "gamma must be in (0, 1], got 1.5"),
    (lambda: StepDecay(1.0, 0.5, 0), "every must be an integer >= 1, got 0"),
    (lambda: StepDecay(1.0, 0.5, 1.5), "every must be an integer >= 1, got 1.5"),
    (lambda: Cosine(0.0, 2), "a0 must be > 0, got 0.0"),
    (lambda: Cosine(1.0, 0), "T must be an integer >= 1, got 0"),
    (lambda: Cosine(1.0, 2.5), "T must be an integer >= 1, got 2.5"),
    (lambda: Cosine(1.0, 2, -0.1), "a_min must be in [0, a0], got -0.1"),
    (lambda: Cosine(1.0, 2, 1.5), "a_min must be in [0, a0], got 1.5"),
    (lambda: LinearDecay(0.0, 2), "a0 must be > 0, got 0.0"),
    (lambda: LinearDecay(1.0, 0), "T must be an integer >= 1, got 0"),
    (lambda: LinearDecay(1.0, 2.5), "T must be an integer >= 1, got 2.5"),
    (lambda: LinearDecay(1.0, 2, -0.1), "a_end must be in [0, a0], got -0.1"),
    (lambda: LinearDecay(1.0, 2, 1.5), "a_end must be in [0, a0], got 1.5"),
    (lambda: Piecewise([Constant(1.0)], [3]), "pieces must have one more entry than boundaries"),
    (lambda: Piecewise([Constant(1.0)] * 3, [3, 3]), "boundaries must be increasing positive integers, got [3, 3]"),
    (lambda: Piecewise([Constant(1.0)] * 3, [3, 2]), "boundaries must be increasing positive integers, got [3, 2]"),
    (lambda: Piecewise([Constant(1.0)] * 2, [0]), "boundaries must be increasing positive integers, got [0]"),
])
def test_step_size_errors_are_exact(make, message):
    with pytest.raises(ValueError) as err:
        make()
    assert str(err.value) == message


@pytest.mark.parametrize("make", [
    lambda: PowerDecay(1.0, 0.0), lambda: Exponential(1.0, 1.0), lambda: StepDecay(1.0, 1.0, 1),
    lambda: Cosine(1.0, 1, 1.0), lambda: Cosine(1.0, 1, 0.0), lambda: LinearDecay(1.0, 1, 1.0),
    lambda: LinearDecay(1.0, 1, 0.0), lambda: Piecewise([Constant(1.0)] * 2, [1]),
    lambda: Piecewise([Constant(1.0)] * 3, [1, 2]),
])
def test_step_size_parameters_at_their_bounds_are_accepted(make):
    assert make()(0) == 1.0  # constructed, and a_0 = a0 for every family


def test_stored_parameters_are_floats_and_ints():
    s = StepDecay(1, 0.5, 2.0)
    assert (type(s.a0), type(s.gamma), type(s.every)) == (float, float, int)
    c = Cosine(2, 3.0, 1)
    assert (type(c.a0), type(c.T), type(c.a_min)) == (float, int, float)
    lin = LinearDecay(2, 3.0, 1)
    assert (type(lin.a0), type(lin.T), type(lin.a_end)) == (float, int, float)
    assert Piecewise([Constant(1)] * 2, [np.int64(3)]).boundaries == [3]
    assert type(Piecewise([Constant(1)] * 2, [np.int64(3)]).boundaries[0]) is int
    e = Exponential(1, 1)
    assert (type(e.a0), type(e.r)) == (float, float)


# k0 = 9, p = 1/2: k0^p = 3 differs from k0 p = 4.5 (k0 = 4 would not tell them apart)
@pytest.mark.parametrize("power, k0, expected", [(0.0, 1000, [3e-4, 3e-4]), (0.5, 9, [3e-4, 3e-4 * math.sqrt(9 / 21)])])
def test_trainer_step_sizes_by_hand(power, k0, expected):
    from lyap_rl import SACConfig

    cfg = SACConfig(actor_lr=3e-4, critic_lr=1e-3, lr_decay_power_actor=power, lr_decay_k0=k0)
    steps = trainer_step_sizes(cfg)
    # lr_k = lr (k0 / (k + k0))^p: k = 0 gives lr, k = 12 with k0 = 9 gives lr (9 / 21)^p
    assert [steps["actor"](0), steps["actor"](12)] == pytest.approx(expected, rel=1e-12)
    assert isinstance(steps["actor"], Constant if power == 0 else PowerDecay)
    assert steps["critic"](12) == pytest.approx(1e-3, rel=1e-12) and isinstance(steps["critic"], Constant)


# -- exact values by hand --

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


def test_linear_decay_ends_exactly_at_a_end():
    # 0.3 + (0.05 - 0.3) * 3 / 3 is 0.04999999999999999: from T on the value is a_end itself
    assert LinearDecay(0.3, 3, 0.05)(3) == 0.05 and LinearDecay(0.3, 3, 0.05)(5) == 0.05
