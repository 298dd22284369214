"""Inference at the level of the training seed, the unit a comparison of RL methods replicates.

Each training run (one seed) gives one value per metric; the evaluation episodes of one run, and the
episode starts shared by all runs, are repeated measurements of that run, not replicates. So:

* the difference of two methods is the difference of their means over seeds, with a 95% percentile
  interval from a bootstrap that resamples each method's seeds on their own (stratified by method, as
  rliable's stratified bootstrap does; :func:`scipy.stats.bootstrap`);
* its test is a permutation test of that difference over the seeds (:func:`scipy.stats.permutation_test`,
  exact when the relabellings can be enumerated): the null is that the method labels are exchangeable
  between seeds, it needs no normality (ten per-seed values cannot show it) and it is exact for small n;
* a seed whose policy never succeeded has no energy or time per success: in the probability of
  improvement (rliable's, in :mod:`lyap_rl.report`) it counts as the worst outcome
  (:func:`with_failures_worst`), and the failure-aware
  metrics (:func:`time_to_finish`, :func:`decisions_per_progress`) are defined for every episode;
* a count of seeds (e.g. final policies that succeed in at least 9 of 10 episodes) gets a Wilson
  interval (:func:`scipy.stats.binomtest`).
"""

from __future__ import annotations

import math
from collections.abc import Mapping, Sequence
from dataclasses import asdict, dataclass
from typing import Any

import numpy as np
from scipy import stats

from .evaluate import success_time

EXACT_LIMIT = 200_000  # relabellings enumerated exactly up to this many (10 vs 10 seeds: 184,756)
RESAMPLES = 20_000  # Monte Carlo relabellings and bootstrap resamples otherwise


@dataclass(frozen=True)
class SeedDifference:
    """``mean(x) - mean(y)`` over seeds with its bootstrap interval and permutation p-value.

    ``n_x``, ``n_y``: seeds with a value; ``excluded_x``, ``excluded_y``: seeds without one (NaN, e.g. no
    success), which this statistic leaves out and says so."""

    difference: float
    ci: tuple[float, float] | None
    p_value: float
    exact: bool
    n_x: int
    n_y: int
    excluded_x: int
    excluded_y: int
    test: str = "permutation test of the difference of means over seeds (two-sided: twice the smaller one-sided p)"

    def to_dict(self) -> dict:
        d = asdict(self)
        d["ci"] = None if self.ci is None else [float(self.ci[0]), float(self.ci[1])]
        return d


def _mean_difference(x: np.ndarray, y: np.ndarray, axis: int = -1) -> np.ndarray:
    return np.mean(x, axis=axis) - np.mean(y, axis=axis)


def seed_difference(x: Sequence[float], y: Sequence[float], *, seed: int = 0,
                    resamples: int = RESAMPLES) -> SeedDifference:
    """Compare two methods' per-seed values (NaN entries are left out and counted).

    Parameters
    ----------
    x, y
        One value per training seed of each method.
    seed
        Seeds the bootstrap and, when the relabellings are too many to enumerate, the permutation test.
    resamples
        Bootstrap resamples; Monte Carlo relabellings when not exact.
    """
    xa, ya = np.asarray(x, dtype=np.float64), np.asarray(y, dtype=np.float64)
    if xa.ndim != 1 or ya.ndim != 1:
        raise ValueError("x and y must be 1-D sequences of per-seed values")
    fx, fy = xa[np.isfinite(xa)], ya[np.isfinite(ya)]
    ex, ey = len(xa) - len(fx), len(ya) - len(fy)
    if len(fx) < 1 or len(fy) < 1:
        return SeedDifference(math.nan, None, math.nan, False, len(fx), len(fy), ex, ey)
    diff = float(fx.mean() - fy.mean())
    rng = np.random.default_rng(seed)
    ci = None
    if len(fx) >= 2 and len(fy) >= 2:
        if np.ptp(fx) == 0 and np.ptp(fy) == 0:
            ci = (diff, diff)  # every resample gives the same difference
        else:
            boot = stats.bootstrap((fx, fy), _mean_difference, n_resamples=resamples, confidence_level=0.95,
                                   method="percentile", vectorized=True, random_state=rng)
            ci = (float(boot.confidence_interval.low), float(boot.confidence_interval.high))
    exact = math.comb(len(fx) + len(fy), len(fx)) <= EXACT_LIMIT
    if len(fx) < 2 or len(fy) < 2:
        p = math.nan  # too few seeds for a test
    elif np.ptp(np.concatenate([fx, fy])) == 0:
        p = 1.0  # all values equal: every relabelling gives the observed difference
    else:
        res = stats.permutation_test((fx, fy), _mean_difference, permutation_type="independent", vectorized=True,
                                     n_resamples=np.inf if exact else resamples, alternative="two-sided",
                                     random_state=rng)
        p = float(res.pvalue)
    return SeedDifference(diff, ci, p, exact, len(fx), len(fy), ex, ey)


def with_failures_worst(values: Sequence[float], lower_is_better: bool) -> np.ndarray:
    """Per-seed values with a missing one (NaN: the seed never succeeded) replaced by the worst outcome
    (``+inf`` where lower is better, ``-inf`` otherwise), so rank statistics count every seed."""
    v = np.asarray(values, dtype=np.float64).copy()
    v[~np.isfinite(v)] = math.inf if lower_is_better else -math.inf
    return v


def wilson_interval(k: int, n: int) -> tuple[float, float] | None:
    """95% Wilson score interval of a proportion ``k / n`` (None for n = 0)."""
    if n == 0:
        return None
    ci = stats.binomtest(int(k), int(n)).proportion_ci(confidence_level=0.95, method="wilson")
    return float(ci.low), float(ci.high)


def mean_ci(values: Sequence[float], *, seed: int = 0, resamples: int = RESAMPLES) -> dict:
    """Mean over seeds with a 95% percentile bootstrap interval over seeds, and n (NaN entries left out)."""
    v = np.asarray(values, dtype=np.float64)
    v = v[np.isfinite(v)]
    out = {"mean": float(v.mean()) if len(v) else None, "ci": None, "n": int(len(v))}
    if len(v) >= 2:
        if np.ptp(v) == 0:
            out["ci"] = [float(v[0]), float(v[0])]
        else:
            b = stats.bootstrap((v,), np.mean, n_resamples=resamples, confidence_level=0.95, method="percentile",
                                random_state=np.random.default_rng(seed))
            out["ci"] = [float(b.confidence_interval.low), float(b.confidence_interval.high)]
    return out


# -- failure-aware per-run metrics from evaluation episodes -------------------------------------------------

def finish_time(episode: Mapping[str, Any], time_limit: float) -> float:
    """One episode's time to succeed, the time limit if it failed. ``episode``: an
    :class:`~lyap_rl.evaluate.EpisodeStats` dict (``success``, ``success_time``, or for older evaluations
    ``sim_time``)."""
    return success_time(episode) if episode["success"] else float(time_limit)


def time_to_finish(episodes: Sequence[dict], time_limit: float) -> float:
    """Mean over episodes of :func:`finish_time`: the time to succeed, a failed episode counted at the time
    limit."""
    if not episodes:
        return math.nan
    return float(np.mean([finish_time(e, time_limit) for e in episodes]))


def decisions_per_progress(episodes: Sequence[dict]) -> float:
    """Decisions per unit of task progress (racing: per lap of track covered), over all episodes:
    ``sum energy / sum progress``; ``inf`` when the episodes made no progress at all."""
    if not episodes:
        return math.nan
    values = [e.get("progress") for e in episodes]
    if any(v is None or not math.isfinite(float(v)) for v in values):
        return math.nan  # an environment without a notion of progress
    energy = float(sum(e["energy"] for e in episodes))
    progress = float(sum(max(float(v), 0.0) for v in values))
    return energy / progress if progress > 0 else math.inf
