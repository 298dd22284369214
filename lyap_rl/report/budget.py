"""Choosing a study's decision budget from a pilot's learning curves, by one stated rule applied to every
method alike.

A pilot trains each method once (one seed) for more decisions than the study is expected to need. On each of
its evaluation curves, smoothed by a trailing mean over ``window`` evaluations (:func:`trailing_mean`):

- the **return** has *risen* at the first evaluation where the smoothed return reaches
  ``s_0 + fraction (max s - s_0)``, the given fraction of the way from its first value to its best
  (:func:`rise_point`);
- the **decisions per episode** (the duration a method learns to hold, or, where episodes end on a failure, how
  long it survives) have *settled* at the first evaluation from which the smoothed curve stays within
  ``(1 - fraction) max(max s - min s, |s_last|)`` of its last value ``s_last`` (:func:`settle_point`).

The study's budget is the latest of these points over the task's methods, rounded up to a multiple of
``grid`` and never beyond the pilot's own length (:func:`choose_budget`). Where the latest point is the pilot's
last evaluation, some curve was still moving when the pilot stopped: the choice says so (``at_end``), since the
pilot cannot tell how much longer it would have needed; where the budget is the pilot's whole length, the table
says that the curves show nothing past it.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from typing import Any

import numpy as np

from ..methods import Method
from .records import RunRecord


def trailing_mean(values: Sequence[float], window: int = 3) -> np.ndarray:
    """The mean of each value and the ``window - 1`` before it (fewer at the start):
    ``s_i = mean(v_max(0, i - window + 1) .. v_i)``."""
    if isinstance(window, bool) or not isinstance(window, (int, np.integer)) or window < 1:
        raise ValueError(f"window must be an integer >= 1, got {window!r}")
    v = np.asarray(values, float)
    c = np.concatenate([[0.0], np.cumsum(v)])
    i = np.arange(len(v))
    lo = np.maximum(0, i - window + 1)
    return (c[i + 1] - c[lo]) / (i + 1 - lo)


def _check(decisions: Sequence[int], values: Sequence[float], fraction: float) -> None:
    if len(decisions) != len(values) or len(values) == 0:
        raise ValueError(f"decisions and values must be non-empty and of one length, got {len(decisions)} "
                         f"and {len(values)}")
    if not 0.0 < fraction <= 1.0:
        raise ValueError(f"fraction must lie in (0, 1], got {fraction!r}")
    if not np.all(np.isfinite(np.asarray(values, float))):
        raise ValueError("values must be finite")


def rise_point(decisions: Sequence[int], values: Sequence[float], fraction: float = 0.9, window: int = 3) -> int:
    """The first decision count at which the smoothed ``values`` reach ``s_0 + fraction (max s - s_0)``
    (higher is better; a curve that never rises has risen at its first evaluation)."""
    _check(decisions, values, fraction)
    s = trailing_mean(values, window)
    target = s[0] + fraction * (s.max() - s[0])
    return int(decisions[int(np.argmax(s >= target - 1e-12 * max(1.0, abs(target))))])


def settle_point(decisions: Sequence[int], values: Sequence[float], fraction: float = 0.9, window: int = 3) -> int:
    """The first decision count from which the smoothed ``values`` stay within ``(1 - fraction) max(max s - min s,
    |s_last|)`` of their last smoothed value ``s_last``: a direction-free settling, in which a change small
    against the curve's level (200 decisions per episode becoming 197) does not count as movement, and a
    constant curve settles at its first evaluation."""
    _check(decisions, values, fraction)
    s = trailing_mean(values, window)
    band = (1.0 - fraction) * max(s.max() - s.min(), abs(s[-1]))
    outside = np.nonzero(np.abs(s - s[-1]) > band + 1e-12 * max(1.0, abs(s[-1])))[0]
    return int(decisions[0 if outside.size == 0 else outside[-1] + 1])


@dataclass
class BudgetChoice:
    """The budget :func:`choose_budget` chose for one task, and the points it rests on."""

    env: str
    budget: int  # decisions per run, the same for every method
    pilot: int  # the last evaluation the methods' curves share (the pilot's length)
    at_end: bool  # the latest point is the pilot's last evaluation: some curve was still moving
    points: dict[str, dict[str, int]] = field(default_factory=dict)  # method -> {"return": .., "decisions": ..}
    runs: dict[str, int] = field(default_factory=dict)  # method -> how many runs its mean curve averages
    deciding: tuple[str, str] = ("", "")  # the (method, curve) whose point set the budget
    rule: dict[str, Any] = field(default_factory=dict)  # grid, fraction, window

    def to_dict(self) -> dict[str, Any]:
        return {"env": self.env, "budget": self.budget, "pilot": self.pilot, "at_end": self.at_end,
                "points": self.points, "runs": self.runs, "deciding": list(self.deciding), "rule": self.rule}


def mean_curve(runs: Sequence[RunRecord], key: str) -> tuple[list[int], np.ndarray]:
    """``key`` of the runs' periodic evaluations, averaged over the runs at the decision counts where every
    run has a finite value (one run: its own curve)."""
    tables = [{int(row["decision"]): v for row in r.evals
               if math.isfinite(v := float(row.get(key, "nan") or "nan"))} for r in runs]
    shared = sorted(set.intersection(*(set(t) for t in tables))) if tables else []
    return shared, np.array([np.mean([t[d] for t in tables]) for d in shared])


def choose_budget(runs: Sequence[RunRecord], env: str, grid: int = 10_000, fraction: float = 0.9,
                  window: int = 3) -> BudgetChoice:
    """The decision budget for ``env`` from the pilot ``runs`` (see the module's docstring).

    Parameters
    ----------
    runs
        The pilot's runs; those of ``env`` with periodic evaluations are used. A method with several runs
        (seeds) is read by its mean curve over them (:func:`mean_curve`).
    env
        The task.
    grid
        The budget is a multiple of it (capped at the pilot's length).
    fraction, window
        The rule's fraction of the way and its smoothing window, in evaluations.
    """
    if not isinstance(grid, int) or grid < 1:
        raise ValueError(f"grid must be an integer >= 1, got {grid!r}")
    by_method: dict[str, list[RunRecord]] = {}
    for r in runs:
        if r.env == env and r.evals and not Method.parse(r.method).actor:  # the actor's evaluations repeat its run's
            by_method.setdefault(r.method, []).append(r)
    if not by_method:
        raise ValueError(f"env: no run of {env!r} with evaluations among the {len(runs)} given")
    points: dict[str, dict[str, int]] = {}
    latest, deciding, pilot = -1, ("", ""), 0
    for method, rs in by_method.items():
        d, ret = mean_curve(rs, "mean_return")
        d2, dec = mean_curve(rs, "mean_energy")
        if not d or not d2:  # an older record without the column, or runs that share no evaluation
            continue
        pilot = max(pilot, d[-1])
        points[method] = {"return": rise_point(d, ret, fraction, window),
                          "decisions": settle_point(d2, dec, fraction, window)}
        for curve, at in points[method].items():
            if at > latest:
                latest, deciding = at, (method, curve)
    if not points:
        raise ValueError(f"runs: no method of {env!r} has a return and decisions curve its runs share")
    budget = min(pilot, int(math.ceil(latest / grid)) * grid)
    return BudgetChoice(env=env, budget=budget, pilot=pilot, at_end=latest >= pilot, points=points,
                        runs={m: len(by_method[m]) for m in points}, deciding=deciding,
                        rule={"grid": grid, "fraction": fraction, "window": window})


def budget_table(summary: dict, env: str = "racing") -> str:
    """Markdown: the budget of ``env`` in ``summary`` (its ``budget`` entry, from :func:`choose_budget`): per
    method the decisions at which its return rose and its decisions per episode settled, and the budget."""
    e = summary["envs"].get(env)
    b = (e or {}).get("budget")
    if not b:
        return f"(no budget for {env}: its runs have no periodic evaluations)"
    r = b["rule"]
    lines = ["| method | runs | return rose at | decisions per episode settled at |", "|---|---|---|---|"]
    for m, p in b["points"].items():
        mark = lambda c: " (set the budget)" if [m, c] == b["deciding"] else ""  # noqa: E731
        lines.append(f"| {m} | {b['runs'][m]} | {p['return']:,}{mark('return')} | "
                     f"{p['decisions']:,}{mark('decisions')} |")
    if b["at_end"]:
        tail = ". The latest point is the curves' last evaluation: some curve was still moving at the end."
    elif b["budget"] >= b["pilot"]:
        tail = ", the curves' whole length: they show nothing past it."
    else:
        tail = "."
    lines += ["", f"Budget: **{b['budget']:,} decisions** (the latest point rounded up to a multiple of "
                  f"{r['grid']:,}, at most the {b['pilot']:,} the curves reach; fraction {r['fraction']:g}, "
                  f"trailing mean over {r['window']} evaluations){tail}"]
    return "\n".join(lines)
