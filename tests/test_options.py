"""lyap_rl.options: how an option's parameters become the controls of a hold."""

import numpy as np
import pytest
from hypothesis import given
from hypothesis import strategies as st

from lyap_rl.options import OptionSpec


def test_segments_by_hand():
    assert OptionSpec(substep=5).segments(12).tolist() == [5, 5, 2]
    assert OptionSpec(substep=5).segments(10).tolist() == [5, 5]
    assert OptionSpec(substep=5).segments(3).tolist() == [3]
    assert OptionSpec(substep=1).segments(4).tolist() == [1, 1, 1, 1]


def test_hold_option_repeats_its_control_scaled_to_the_bounds():
    spec = OptionSpec("hold", substep=2)
    c = spec.controls(np.array([0.0, 1.0]), np.array([-2.0, 0.0]), np.array([2.0, 10.0]), np.array([2, 2, 1]))
    np.testing.assert_allclose(c, [[0.0, 10.0]] * 3)  # z = 0 is the middle of [-2, 2], z = 1 the top of [0, 10]
    assert spec.z_dim(2) == 2 and OptionSpec("rbf", n_basis=3).z_dim(2) == 6


def test_rbf_option_at_its_first_segment_by_hand():
    """Segment k uses phase t_k / D; with all weights equal the control is that weight, whatever the phase."""
    spec = OptionSpec("rbf", n_basis=4, substep=1)
    c = spec.controls(np.full(4, 0.5), np.array([-1.0]), np.array([1.0]), np.array([1, 1, 1]))
    np.testing.assert_allclose(c, 0.5)  # the features sum to 1


@given(st.lists(st.floats(-1, 1), min_size=6, max_size=6), st.integers(1, 20))
def test_rbf_controls_stay_in_bounds(z, n):
    """A convex combination of in-bounds weights is in bounds."""
    spec = OptionSpec("rbf", n_basis=3, substep=2)
    low, high = np.array([-2.0, 0.0]), np.array([1.0, 5.0])
    c = spec.controls(np.array(z), low, high, spec.segments(n))
    assert c.shape == (len(spec.segments(n)), 2)
    assert np.all(c >= low - 1e-12) and np.all(c <= high + 1e-12)


def test_bad_options_name_the_parameter():
    with pytest.raises(ValueError, match="option kind must be one of"):
        OptionSpec("spline")
    with pytest.raises(ValueError, match="substep"):
        OptionSpec(substep=0)
    with pytest.raises(ValueError, match="n_basis"):
        OptionSpec(n_basis=0)
    with pytest.raises(ValueError, match=r"option parameters must have shape \(8,\)"):
        OptionSpec("rbf", n_basis=4).controls(np.zeros(3), -np.ones(2), np.ones(2), np.array([1]))


@given(st.integers(1, 6), st.integers(1, 8), st.sampled_from(["rbf", "hold"]))
def test_ctrl_dim_inverts_z_dim(ctrl, n_basis, kind):
    opt = OptionSpec(kind=kind, n_basis=n_basis)
    assert opt.ctrl_dim(opt.z_dim(ctrl)) == ctrl


def test_ctrl_dim_refuses_a_size_no_control_count_gives():
    with pytest.raises(ValueError, match="z_dim must be a positive multiple of 4"):
        OptionSpec(kind="rbf", n_basis=4).ctrl_dim(6)
