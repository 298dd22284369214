"""Statistics of evaluation runs, as the paper reports them: descriptives (N, mean, SD, SE, COV),
Shapiro-Wilk normality of paired differences, and paired-sample t-tests (scipy.stats)."""

from __future__ import annotations

from dataclasses import asdict, dataclass

import numpy as np
from scipy import stats


@dataclass(frozen=True)
class Descriptives:
    n: int
    mean: float
    sd: float
    se: float
    cov: float  # coefficient of variation sd / |mean|


def describe(x: np.ndarray) -> Descriptives:
    """N, mean, sample SD (ddof 1), SE = SD / sqrt(N) and COV = SD / |mean| of ``x``."""
    x = np.asarray(x, dtype=np.float64)
    if x.ndim != 1 or len(x) < 2:
        raise ValueError(f"x must be a 1-D sample of size >= 2, got shape {x.shape}")
    m, sd = float(x.mean()), float(x.std(ddof=1))
    return Descriptives(len(x), m, sd, sd / np.sqrt(len(x)), sd / abs(m) if m != 0 else float("inf"))


@dataclass(frozen=True)
class PairedTest:
    """Paired comparison of two samples measured on the same episodes."""

    n: int
    mean_difference: float
    t: float
    df: int
    p_value: float
    shapiro_w: float
    shapiro_p: float

    def to_dict(self) -> dict:
        return asdict(self)


def paired_test(a: np.ndarray, b: np.ndarray) -> PairedTest:
    """Paired-sample t-test of ``a - b`` (df = n - 1) and Shapiro-Wilk normality of the differences.

    With fewer than 3 pairs Shapiro-Wilk is undefined and reported as NaN; constant
    differences give t = +-inf (or NaN when all are zero), as scipy does.
    """
    a, b = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    if a.shape != b.shape or a.ndim != 1 or len(a) < 2:
        raise ValueError(f"a and b must be 1-D samples of equal size >= 2, got {a.shape} and {b.shape}")
    d = a - b
    with np.errstate(divide="ignore", invalid="ignore"):
        t = stats.ttest_rel(a, b)
    if len(d) >= 3 and np.ptp(d) > 0:
        w, p_w = stats.shapiro(d)
    else:
        w, p_w = float("nan"), float("nan")
    return PairedTest(len(d), float(d.mean()), float(t.statistic), len(d) - 1, float(t.pvalue), float(w), float(p_w))
