"""Training diagnostics of a run: where its evaluations collapse and what the critic and policy did before.

A *collapse* is a stretch of periodic evaluations in which no episode succeeded, after the run's first
evaluation in which every episode did. For each collapse, :func:`precursors` compares the run's logged
diagnostics (see :data:`lyap_rl.runlog.METRIC_FIELDS`) over the training episodes of the
``window`` decisions before it with those of the lapped stretch before that: the value scale
(``q_mean``), the critic's estimate at the start ``Q(s0, a0)`` against the realised discounted return
of the same episode, the TD error, the saturation of controls and durations, the policy entropy
and the temperature. :func:`plot_diagnostics` draws them with the collapses shaded.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from pathlib import Path

import numpy as np

from .files import atomic_write

DIAGNOSTICS = ("q_mean", "td_abs", "q_start", "discounted_return", "act_saturation", "dur_saturation",
               "mean_duration", "entropy", "temperature", "critic_loss", "success")


@dataclass(frozen=True)
class Collapse:
    """Evaluations ``start`` .. ``end`` (decisions, inclusive) in which no episode succeeded."""

    start: int
    end: int


def _f(x: str) -> float:
    try:
        return float(x)
    except (TypeError, ValueError):
        return math.nan


def collapses(evals: list[dict[str, str]]) -> list[Collapse]:
    """Maximal runs of zero-success evaluations after the first all-success one."""
    out, start, seen = [], None, False
    prev = None
    for row in evals:
        d, rate = int(row["decision"]), _f(row["success_rate"])
        if not seen:
            seen = rate >= 1.0
        elif rate == 0.0:
            start = d if start is None else start
        elif start is not None:
            out.append(Collapse(start, prev))
            start = None
        prev = d
    if start is not None:
        out.append(Collapse(start, prev))
    return out


def window_mean(metrics: list[dict[str, str]], key: str, lo: float, hi: float) -> float:
    """Mean of ``key`` over the training episodes that ended in decisions ``(lo, hi]`` (NaN entries skipped)."""
    v = [_f(r[key]) for r in metrics if lo < _f(r["decision"]) <= hi and key in r]
    v = [x for x in v if math.isfinite(x)]
    return float(np.mean(v)) if v else math.nan


def value_ratio(metrics: list[dict[str, str]], last: float = 10_000.0) -> float:
    """How well the critic knows the value of the start: ``mean Q(s0, a0) / mean G`` over the training
    episodes that ended in the run's last ``last`` decisions.

    ``G = sum_t (prod_{i<t} gamma_i) R_t`` is the realised discounted return of the same episode under the
    algorithm's own discount (``discounted_return``), so an accurate critic of the behaviour policy gives
    about 1 (a little less from the clipped double-Q minimum, a little more from the entropy bonus); a
    critic still climbing towards its targets gives much less. NaN without the columns, or if
    ``mean G <= 0`` (a ratio to a non-positive return says nothing about the scale).
    """
    if not metrics or "q_start" not in metrics[0]:
        return math.nan
    end = max(_f(r["decision"]) for r in metrics)
    q = window_mean(metrics, "q_start", end - last, end)
    g = window_mean(metrics, "discounted_return", end - last, end)
    return q / g if math.isfinite(q) and math.isfinite(g) and g > 0 else math.nan


def precursors(metrics: list[dict[str, str]], evals: list[dict[str, str]], window: int = 5000) -> list[dict]:
    """Per collapse: each diagnostic's mean over the ``window`` decisions before it (``before``), over the
    ``window`` decisions before that (``earlier``), and over the training episodes from its first
    collapsed evaluation to the evaluation after its last (``during``)."""
    ed = [int(r["decision"]) for r in evals]
    step = int(np.median(np.diff(ed))) if len(ed) > 1 else window
    out = []
    for c in collapses(evals):
        row: dict = {"start": c.start, "end": c.end}
        for key in DIAGNOSTICS:
            row[key] = {"earlier": window_mean(metrics, key, c.start - 2 * window, c.start - window),
                        "before": window_mean(metrics, key, c.start - window, c.start),
                        "during": window_mean(metrics, key, c.start, c.end + step)}
        out.append(row)
    return out


PANELS = (("evaluation / training success", ("eval_success", "success")),
          ("Q(s0, a0) vs realised discounted return", ("q_start", "discounted_return")),
          ("batch mean Q and |TD error|", ("q_mean", "td_abs")),
          ("saturation (controls, duration)", ("act_saturation", "dur_saturation")),
          ("entropy", ("entropy",)))


def _smooth(x: np.ndarray, y: np.ndarray, width: float) -> tuple[np.ndarray, np.ndarray]:
    """Mean of ``y`` over bins of ``width`` decisions (training episodes are irregular in x)."""
    ok = np.isfinite(y)
    x, y = x[ok], y[ok]
    if not len(x):
        return x, y
    edges = np.arange(0.0, x.max() + width, width)
    idx = np.digitize(x, edges)
    bins = np.unique(idx)
    return np.array([x[idx == i].mean() for i in bins]), np.array([y[idx == i].mean() for i in bins])


def plot_diagnostics(runs: list[tuple[str, list[dict[str, str]], list[dict[str, str]]]], path: str | Path,
                     width: float = 1000.0) -> Path | None:
    """One row per run ``(label, metrics rows, eval rows)``: the :data:`PANELS`, collapses shaded red."""
    runs = [r for r in runs if r[1] and "q_start" in r[1][0]]
    if not runs:
        return None
    # a Figure of its own, not pyplot: the caller's backend (a notebook's inline one) is left alone
    from matplotlib.figure import Figure

    fig = Figure(figsize=(3.6 * len(PANELS), 2.3 * len(runs)))
    axes = fig.subplots(len(runs), len(PANELS), squeeze=False)
    for i, (label, metrics, evals) in enumerate(runs):
        x = np.array([_f(r["decision"]) for r in metrics])
        ed = np.array([_f(r["decision"]) for r in evals])
        half = float(np.median(np.diff(ed))) / 2 if len(ed) > 1 else 0.0
        for j, (title, keys) in enumerate(PANELS):
            ax = axes[i, j]
            for key in keys:
                if key == "eval_success":
                    ax.plot([_f(r["decision"]) for r in evals], [_f(r["success_rate"]) for r in evals], "o-", ms=3,
                            label="evaluation")
                    continue
                xs, ys = _smooth(x, np.array([_f(r[key]) for r in metrics]), width)
                ax.plot(xs, ys, lw=1.0, label=key)
            for c in collapses(evals):
                ax.axvspan(c.start - half, c.end + half, color="red", alpha=0.12, lw=0)
            if i == 0:
                ax.set_title(title, fontsize=9)
                ax.legend(fontsize=6)
            if j == 0:
                ax.set_ylabel(label, fontsize=8)
            ax.tick_params(labelsize=7)
    fig.tight_layout()
    path = Path(path)
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=80))
    return path
