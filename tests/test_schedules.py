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
