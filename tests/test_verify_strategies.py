"""`lyap_rl.verify.strategies`: the hypothesis strategies stay in their ranges and reach both ends."""

import numpy as np
import pytest
from lyap_rl.schedules import AlphaMSchedule
from lyap_rl.schedules import Constant, Exponential, PowerDecay, StepDecay
from hypothesis import HealthCheck, find, given, settings
from hypothesis import strategies as st
from lyap_rl.verify.strategies import alpha_m_params, duration_sets, finite_smdps, reward_streams, step_size_schedules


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
