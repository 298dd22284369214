import math

import numpy as np
import pytest

from lyap_rl.episode_stats import describe, paired_test


def test_describe_by_hand():
    d = describe(np.array([1.0, 2.0, 3.0, 4.0]))
    sd = math.sqrt(((1.5**2) * 2 + (0.5**2) * 2) / 3)
    assert (d.n, d.mean) == (4, 2.5)
    assert d.sd == pytest.approx(sd)
    assert d.se == pytest.approx(sd / 2)
    assert d.cov == pytest.approx(sd / 2.5)


def test_paired_test_by_hand():
    a = np.array([5.0, 6.0, 7.0, 9.0])
    b = np.array([4.0, 4.0, 6.0, 6.0])
    d = a - b  # 1, 2, 1, 3
    t = d.mean() / (d.std(ddof=1) / math.sqrt(4))
    r = paired_test(a, b)
    assert r.t == pytest.approx(t) and r.df == 3 and r.mean_difference == pytest.approx(1.75)
    assert 0 < r.p_value < 0.05
    assert 0 < r.shapiro_w <= 1


def test_bad_samples_rejected():
    with pytest.raises(ValueError, match="a and b"):
        paired_test(np.ones(3), np.ones(4))
    with pytest.raises(ValueError, match="x must"):
        describe(np.ones(1))
