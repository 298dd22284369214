"""lyap_rl.durations: the admissible holds, their quantisation, and the normalised-duration map."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from lyap_rl.durations import DurationSpec, action_bounds, parse_action, to_normalised, to_seconds


def test_quantise_rounds_to_whole_steps_and_clips_by_hand():
    spec = DurationSpec(0.05, 0.25, 0.05)
    assert (spec.n_min, spec.n_max) == (1, 5)
    # round(D / dt): 0.12 -> 2.4 -> 2; 0.13 -> 2.6 -> 3; beyond the bounds it clips to n_min, n_max
    for d, n in ((0.05, 1), (0.12, 2), (0.13, 3), (0.25, 5), (1.0, 5), (0.0, 1), (-3.0, 1)):
        got_n, got_d = spec.quantise(d)
        assert got_n == n and got_d == pytest.approx(n * 0.05)
    with pytest.raises(ValueError, match="duration must be finite"):
        spec.quantise(float("nan"))
    fixed = DurationSpec(0.05, 0.25, 0.05, fixed_duration=0.1)
    assert fixed.quantise(0.25) == (2, pytest.approx(0.1))  # the fixed rate ignores the request


@pytest.mark.parametrize("kwargs, message", [
    ({"d_min": 0.07, "d_max": 0.25, "physics_dt": 0.05}, "d_min=0.07 must be a whole multiple"),
    ({"d_min": 0.05, "d_max": 0.26, "physics_dt": 0.05}, "d_max=0.26 must be a whole multiple"),
    ({"d_min": 0.25, "d_max": 0.05, "physics_dt": 0.05}, "need 0 < d_min < d_max"),
    ({"d_min": 0.05, "d_max": 0.25, "physics_dt": 0.0}, "physics_dt must be > 0"),
    ({"d_min": 0.05, "d_max": 0.25, "physics_dt": 0.05, "fixed_duration": 0.5}, "must lie in"),
    ({"d_min": True, "d_max": 0.25, "physics_dt": 0.05}, "d_min must be a finite number of seconds"),
])
def test_bad_specs_name_the_parameter(kwargs, message):
    with pytest.raises(ValueError, match=message):
        DurationSpec(**kwargs)


@given(st.floats(-1, 1), st.floats(0.01, 1.0), st.floats(0.01, 5.0))
def test_the_normalised_map_is_affine_and_inverts(y, d_min, width):
    d_max = d_min + width
    d = to_seconds(y, d_min, d_max)
    assert d_min - 1e-12 <= d <= d_max + 1e-12
    assert to_normalised(d, d_min, d_max) == pytest.approx(y, abs=1e-9)
    assert to_seconds(-1.0, d_min, d_max) == pytest.approx(d_min) and to_seconds(1.0, d_min, d_max) == pytest.approx(d_max)


def test_action_bounds_and_parse_action():
    spec = DurationSpec(0.05, 0.25, 0.05)
    lo, hi = action_bounds(spec, 2, "seconds")
    np.testing.assert_allclose(lo, [-1, -1, 0.05], rtol=1e-7)  # float32, the spaces' dtype
    np.testing.assert_allclose(hi, [1, 1, 0.25], rtol=1e-7)
    lo, hi = action_bounds(spec, 2, "normalised")
    np.testing.assert_array_equal(lo, [-1, -1, -1])
    a, requested, n, d = parse_action([0.5, -0.5, 0.0], (3,), spec, "normalised")  # y = 0: the middle, 0.15 s
    assert requested == pytest.approx(0.15) and n == 3 and d == pytest.approx(0.15)
    _, requested, n, _ = parse_action([0.5, 0.9], (2,), DurationSpec(0.05, 0.25, 0.05, 0.1), "seconds")
    assert requested is None and n == 2
    with pytest.raises(ValueError, match=r"action must have shape \(3,\), got \(2,\)"):
        parse_action([0.0, 0.1], (3,), spec, "seconds")
    with pytest.raises(ValueError, match="action must be finite"):
        parse_action([0.0, np.inf, 0.1], (3,), spec, "seconds")
    with pytest.raises(ValueError, match="duration_action must be"):
        action_bounds(spec, 1, "ms")
