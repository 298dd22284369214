"""Two or more fixed policies compared on the same evaluation episodes (``lyap-rl compare``).

The unit here is the evaluation episode: each policy is run from the same starts (shared episode seeds), so the
episodes pair, and the question is how *these policies* differ. It is not a comparison of methods: a policy is
one training run, and another seed gives another policy; the sweep's report (:func:`build_report`) makes that
inference over training seeds.

Per policy: the mean return over every episode with the paired test against the reference (the figure every
task has, and the one a task without a goal is compared by); the success rate as a count with its 95% Wilson
interval; decisions and time per success over the
successful episodes (their n stated); and two figures that a failure does not remove, the time to finish (a
failed episode counted at the time limit) and the decisions per episode. Against the reference policy, paired
over every episode for the failure-aware figures and over the episodes both succeeded in for the per-success
ones (which flatters the policy that fails more: its successes are the easier starts), each with the paired
t-test, the Wilcoxon signed-rank test (the episode differences are rarely normal; Shapiro-Wilk is reported)
and the number of pairs.
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass, field
from typing import Any, Callable, Mapping

import numpy as np
from scipy import stats

from ..evaluate import EpisodeStats, EvalResult
from ..seed_level import finish_time, time_to_finish, wilson_interval
from ..episode_stats import describe, paired_test

PER_SUCCESS = {"energy": lambda e: e.energy, "time": lambda e: e.success_time}


def wilcoxon_p(a: np.ndarray, b: np.ndarray) -> float:
    """Two-sided p of the Wilcoxon signed-rank test of ``a - b`` (scipy's default zero handling); NaN when
    every difference is zero or there are fewer than 2 pairs."""
    d = np.asarray(a, dtype=np.float64) - np.asarray(b, dtype=np.float64)
    if len(d) < 2 or not np.any(d != 0):
        return math.nan
    return float(stats.wilcoxon(d).pvalue)


def _paired(a: list[float], b: list[float]) -> dict[str, Any] | None:
    if len(a) < 2:
        return None
    x, y = np.asarray(a, dtype=np.float64), np.asarray(b, dtype=np.float64)
    return {**paired_test(x, y).to_dict(), "wilcoxon_p": wilcoxon_p(x, y)}


@dataclass(frozen=True)
class PolicyComparison:
    """The result of :func:`compare_policies`: ``runs`` maps each policy's name to its figures (see the
    module's docstring), the reference's without the ``*_vs_reference`` entries."""

    reference: str
    episodes: int
    seed: int | None
    time_limit: float | None
    runs: dict[str, dict[str, Any]] = field(default_factory=dict)

    def to_dict(self) -> dict[str, Any]:
        return {"episodes": self.episodes, "seed": self.seed, "reference": self.reference,
                "time_limit": self.time_limit, "runs": self.runs}

    @property
    def has_goal(self) -> bool:
        """Whether any episode of any policy succeeded (else the success columns say nothing)."""
        return any(r["successes"] for r in self.runs.values())

    def table(self) -> str:
        """Plain text: one line per policy, led by the mean return and its paired p against the reference
        (t-test / Wilcoxon, n pairs), then decisions per episode; where an episode succeeded, success k/n and
        the per-success and time-to-finish figures follow."""
        def num(v: Any, d: int = 3) -> str:
            return "-" if v is None or (isinstance(v, float) and not math.isfinite(v)) else f"{v:.{d}f}"

        def ps(t: dict | None) -> str:
            if t is None:
                return "-"
            p = [f"{v:.2g}" if v is not None and math.isfinite(v) else "-" for v in (t["p_value"], t["wilcoxon_p"])]
            return f"{p[0]} / {p[1]} (n={t['n']})"

        rows = [("run", "return", "p return", "decisions per episode", "p decisions")]
        if self.has_goal:
            rows[0] += ("success", "energy per success", "time per success", "time to finish", "p time to finish",
                        "p energy (both succeeded)")
        for name, r in self.runs.items():
            row = (name, f"{num(r['return']['mean'])} (n={r['return']['n']})", ps(r.get("return_vs_reference")),
                   num(r["decisions_per_episode"], 1), ps(r.get("decisions_vs_reference")))
            if self.has_goal:
                e, t = r.get("energy"), r.get("time")
                row += (f"{r['successes']}/{r['episodes']}",
                        "-" if e is None else f"{num(e['mean'])} (n={e['n']})",
                        "-" if t is None else f"{num(t['mean'])} (n={t['n']})",
                        num(r.get("time_to_finish")), ps(r.get("time_to_finish_vs_reference")),
                        ps(r.get("energy_vs_reference")))
            rows.append(row)
        widths = [max(len(row[i]) for row in rows) for i in range(len(rows[0]))]
        lines = ["  ".join(c.rjust(w) for c, w in zip(row, widths)) for row in rows]
        lines.insert(1, "  ".join("-" * w for w in widths))
        return "\n".join(lines)


def compare_policies(results: Mapping[str, EvalResult], reference: str, *, time_limit: float | None,
                     seed: int | None = None) -> PolicyComparison:
    """Compare policies evaluated on the same episodes with the ``reference`` one.

    Parameters
    ----------
    results
        Each policy's :class:`~lyap_rl.evaluate.EvalResult`, episode ``j`` of every one from the same start.
    reference
        The key of ``results`` the others are compared with.
    time_limit
        The episode time limit in seconds: a failed episode's time to finish; None where the task has none
        that its settings state (then the time to finish is left out).
    seed
        The evaluation seed the episodes were drawn from (recorded only).

    Returns
    -------
    PolicyComparison
        Per policy: ``return`` (:func:`~lyap_rl.episode_stats.describe` of the return over every episode),
        ``success_rate``, ``successes``, ``episodes``, ``success_wilson``; ``energy`` and ``time``
        (:func:`~lyap_rl.episode_stats.describe` of decisions and time over successful episodes, absent below 2);
        ``time_to_finish`` and ``decisions_per_episode`` (means over every episode); and, against the
        reference, ``return_vs_reference``, ``time_to_finish_vs_reference`` and ``decisions_vs_reference`` paired
        over every episode,
        ``energy_vs_reference`` and ``time_vs_reference`` paired over the episodes both succeeded in: each a
        :class:`~lyap_rl.episode_stats.PairedTest` dict with ``wilcoxon_p``, absent below 2 pairs.

    Examples
    --------
    Two policies on the same four episodes of a task without a goal, compared by their return:

    >>> from lyap_rl.evaluate import EpisodeStats, EvalResult
    >>> from lyap_rl.report import compare_policies
    >>> def episode(ret, decisions):
    ...     return EpisodeStats(ret=ret, energy=decisions, sim_time=10.0, success=False, progress=float("nan"))
    >>> a = EvalResult([episode(r, n) for r, n in ((-900.0, 200), (-850.0, 190), (-1200.0, 210), (-700.0, 180))])
    >>> b = EvalResult([episode(r, n) for r, n in ((-300.0, 40), (-420.0, 55), (-380.0, 38), (-150.0, 61))])
    >>> c = compare_policies({"a": a, "b": b}, "a", time_limit=None)
    >>> c.runs["b"]["return"]["mean"], round(c.runs["b"]["return_vs_reference"]["p_value"], 4), c.has_goal
    (-312.5, 0.0052, False)
    """
    if reference not in results:
        raise ValueError(f"reference must be one of {sorted(results)}, got {reference!r}")
    if time_limit is not None and not (isinstance(time_limit, (int, float)) and not isinstance(time_limit, bool)
                                       and math.isfinite(time_limit) and time_limit > 0):
        raise ValueError(f"time_limit must be a finite number of seconds > 0 or None, got {time_limit!r}")
    n = {len(r.episodes) for r in results.values()}
    if len(n) != 1 or 0 in n:
        raise ValueError(f"results must hold the same number (>= 1) of episodes for every policy, got "
                         f"{ {k: len(r.episodes) for k, r in results.items()} }")
    ref = results[reference].episodes
    runs: dict[str, dict[str, Any]] = {}
    for name, res in results.items():
        eps, ok = res.episodes, res.successes()
        k = len(ok)
        entry: dict[str, Any] = {"return": describe(np.array([e.ret for e in eps], dtype=np.float64)).__dict__,
                                 "success_rate": k / len(eps), "successes": k, "episodes": len(eps),
                                 "success_wilson": wilson_interval(k, len(eps))}
        for metric, get in PER_SUCCESS.items():
            if k >= 2:
                entry[metric] = describe(np.array([get(e) for e in ok])).__dict__
        if time_limit is not None:
            entry["time_to_finish"] = time_to_finish([asdict(e) for e in eps], time_limit)
        entry["decisions_per_episode"] = float(np.mean([e.energy for e in eps]))
        if name != reference:
            every: dict[str, Callable[[EpisodeStats], float]] = {"return": lambda e: e.ret,
                                                                 "decisions": lambda e: e.energy}
            if time_limit is not None:
                every["time_to_finish"] = lambda e: finish_time(asdict(e), time_limit)
            for metric, get in every.items():
                t = _paired([get(x) for x in eps], [get(y) for y in ref])
                if t is not None:
                    entry[f"{metric}_vs_reference"] = t
            both = [(x, y) for x, y in zip(eps, ref) if x.success and y.success]
            for metric, get in PER_SUCCESS.items():
                t = _paired([get(x) for x, _ in both], [get(y) for _, y in both])
                if t is not None:
                    entry[f"{metric}_vs_reference"] = t
        runs[name] = entry
    return PolicyComparison(reference, len(ref), seed, None if time_limit is None else float(time_limit), runs)
