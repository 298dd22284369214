"""Statistics over training seeds: interquartile means with stratified-bootstrap intervals, the probability of
improvement (``rliable``, Agarwal et al. 2021), stability counts, the seed-level inference
(:mod:`lyap_rl.seed_level`) and the paper's episode-level tests (:mod:`lyap_rl.episode_stats`); :func:`build_report`
puts them into a :class:`~lyap_rl.report.records.Report`'s summary."""

from __future__ import annotations

import math
import warnings
from collections.abc import Sequence
from pathlib import Path
from typing import Any

import numpy as np

from .. import seed_level
from ..diagnostics import collapses, value_ratio
from ..envs.registry import has_laps
from ..evaluate import success_time
from ..episode_stats import describe, paired_test
from .metrics import (BOOTSTRAP_REPS, EPISODE_METRICS, FAILURE_AWARE, LOWER_IS_BETTER, METRICS_REPORTED, REFERENCE,
                      at_resolution)
from .budget import choose_budget
from .learning import anchor_entry, learning_gain, read_anchor, read_parity
from ..methods import Method
from .archive import has_records
from .records import Report, RunRecord, code_versions, gather

# -- ---------------------------------------------------------------------------------------------

def iqm(x: np.ndarray) -> float:
    """Interquartile mean, as rliable computes it (``scipy.stats.trim_mean`` with 25% cut)."""
    from rliable import metrics

    return float(metrics.aggregate_iqm(np.asarray(x, dtype=np.float64).reshape(-1, 1)))


def iqm_and_median(x: np.ndarray) -> np.ndarray:
    """``[IQM, median]`` of the values of ``x``: bit for bit rliable's ``aggregate_iqm`` (``scipy.stats.trim_mean``
    with 25% cut: the mean of the values left after cutting ``floor(n / 4)`` from each end, found by the same
    ``np.partition``) and ``np.median``.

    The bootstrap evaluates it once per resample, so scipy's per-call argument handling around ``trim_mean``
    is left out; the arithmetic is the same, so the intervals are too (``examples/benchmarks/bench_report.py``)."""
    a = np.asarray(x, dtype=np.float64).ravel()
    n = a.size
    low = int(0.25 * n)
    trimmed = np.partition(a, (low, n - low - 1))[low:n - low]
    s = np.sort(a)
    median = s[n // 2] if n % 2 else (s[n // 2 - 1] + s[n // 2]) / 2.0
    return np.array([np.mean(trimmed), median])


def interval_estimates(scores: dict[str, np.ndarray], seed: int = 0, reps: int = BOOTSTRAP_REPS) -> dict[str, dict]:
    """IQM and median over runs per method, with 95% stratified-bootstrap CIs (rliable); ``(n_seeds,)`` scores each."""
    from rliable import library as rly

    # rliable's aggregate_median is the median over tasks of per-task means; with one task that is the mean,
    # so the median over runs is taken directly (the bootstrap is still rliable's stratified one)
    fn = iqm_and_median
    usable = {k: np.asarray(v, dtype=np.float64).reshape(-1, 1) for k, v in scores.items() if len(v) >= 1}
    out = {k: {"n": int(len(scores[k])), "iqm": None, "iqm_ci": None, "median": None, "median_ci": None}
           for k in scores}
    if not usable:
        return out
    if all(np.all(v == v[0]) for v in usable.values()):
        # every method's values are one constant each (a success rate of 0 on a task without a goal, equal
        # episode lengths): every resample is the sample itself, so the point estimates and both bounds are the
        # sample's own, bit for bit what the bootstrap returns, without its 5,000 resamples per method
        for k, v in usable.items():
            iqm_v, med_v = (float(z) for z in iqm_and_median(v))
            out[k].update(iqm=iqm_v, median=med_v, iqm_ci=[iqm_v, iqm_v], median_ci=[med_v, med_v])
        return out
    # rliable 1.2's StratifiedBootstrap draws its resamples from numpy's global generator (update_indices calls
    # np.random.choice), not from the random_state it is given: without seeding that one the CIs change from
    # call to call (measured: 18 of 60 calls on the same five values gave other bounds). It is seeded here and
    # restored after, so the CIs follow ``seed`` alone and the caller's global stream is left as it was.
    state = np.random.get_state()
    np.random.seed(seed)
    try:
        with warnings.catch_warnings():  # arch deprecates the RandomState that rliable passes it
            warnings.simplefilter("ignore", FutureWarning)
            point, ci = rly.get_interval_estimates(usable, fn, reps=reps, random_state=np.random.RandomState(seed))
    finally:
        np.random.set_state(state)
    for k in usable:
        out[k].update(iqm=float(point[k][0]), median=float(point[k][1]),
                      iqm_ci=[float(ci[k][0, 0]), float(ci[k][1, 0])],
                      median_ci=[float(ci[k][0, 1]), float(ci[k][1, 1])])
    return out


def probability_of_improvement(x: np.ndarray, y: np.ndarray, lower_is_better: bool = False) -> float:
    """P(X > Y) over seeds (Mann-Whitney, ties count 1/2; rliable), with the sign flipped where lower is better."""
    from rliable import metrics

    sign = -1.0 if lower_is_better else 1.0
    return float(metrics.probability_of_improvement(sign * np.asarray(x, float).reshape(-1, 1),
                                                    sign * np.asarray(y, float).reshape(-1, 1)))


def first_success(rows: list[dict[str, str]], key: str) -> float:
    for r in rows:
        if float(r[key]) > 0:
            return float(r["decision"])
    return math.nan


def stays_lapped(rows: list[dict[str, str]], start: int = 0) -> float:
    """Fraction of the periodic evaluations after the first one with any success in which every episode
    succeeded (NaN if no evaluation succeeded, or none came after it).

    ``start`` > 0 counts only the later evaluations at ``decision >= start`` (the rows' ``decision``
    column): how steady training is in its late phase, apart from the learning phase."""
    rates = [float(r["success_rate"]) for r in rows]
    first = next((i for i, x in enumerate(rates) if x > 0), None)
    later = list(range(first + 1, len(rates))) if first is not None else []
    if start > 0:
        later = [i for i in later if float(rows[i]["decision"]) >= start]
    return float(np.mean([rates[i] == 1.0 for i in later])) if later else math.nan


def lap_rate_after_first_lap(rows: list[dict[str, str]]) -> float:
    """Mean per-episode success rate of the periodic evaluations after the first one with any success
    (NaN if no evaluation succeeded, or none came after it).

    Unlike :func:`stays_lapped` (evaluations in which *every* episode succeeded) it weighs every episode."""
    rates = [float(r["success_rate"]) for r in rows]
    first = next((i for i, x in enumerate(rates) if x > 0), None)
    if first is None:
        return math.nan
    later = rates[first + 1:]
    return float(np.mean(later)) if later else math.nan


def stability(runs: list[RunRecord], threshold: float = 0.9) -> dict[str, Any]:
    """Stability figures of a method over seeds: how many seeds' final policies succeed in at least
    ``threshold`` of their evaluation episodes, the mean over seeds of :func:`stays_lapped`, the median
    final-over-best lap time, and the median over seeds of the critic's
    :func:`~lyap_rl.diagnostics.value_ratio` (start value over realised return, last 10k decisions).

    Counts come with their n and a 95% Wilson interval; :func:`lap_rate_after_first_lap` is averaged over every
    seed, a seed that never succeeded in training counted as 0, with a bootstrap interval over seeds."""
    finals = [r.final["summary"]["success_rate"] for r in runs if r.final is not None]
    stay = [x for x in (stays_lapped(r.evals) for r in runs) if math.isfinite(x)]
    ratios = []  # final policy's time per success over the best checkpoint's, per seed where both succeed
    for r in runs:
        if r.final is not None and r.best is not None:
            f, b = r.final["summary"]["time_per_success"], r.best["summary"]["time_per_success"]
            if f is not None and b is not None and math.isfinite(f) and math.isfinite(b):
                ratios.append(f / b)
    values = [x for x in (value_ratio(r.metrics) for r in runs) if math.isfinite(x)]
    k = int(sum(f >= threshold - 1e-12 for f in finals))
    never = [not any(float(row["success_rate"]) > 0 for row in r.evals) for r in runs]
    # a seed that never succeeded in training counts as 0; one that succeeded only at its last evaluation has
    # no later evaluation and is left out (the n says so)
    after = [0.0 if nv else lap_rate_after_first_lap(r.evals) for r, nv in zip(runs, never)]
    return {"final_success_seeds": k, "seeds": len(finals),
            "final_success_wilson": seed_level.wilson_interval(k, len(finals)),
            "stays_lapped_seeds": len(stay), "never_lapped_in_training": int(sum(never)),
            "lap_rate_after_first_lap": seed_level.mean_ci(after),
            "lap_rate_after_first_lap_per_seed": after,
            "value_ratio": float(np.median(values)) if values else None, "value_ratio_per_seed": values,
            "threshold": threshold, "stays_lapped": float(np.mean(stay)) if stay else None,
            "stays_lapped_per_seed": stay, "final_over_best_time": float(np.median(ratios)) if ratios else None,
            "final_over_best_time_per_seed": ratios}


def paired_with_actor(runs: list[RunRecord], actor_runs: list[RunRecord]) -> dict[str, Any] | None:
    """A policy average against its own trained actor (``TrainConfig.eval_actor``), seed by seed on the same
    training runs: :func:`stays_lapped` of both counted from the same evaluation, the later of their first laps
    (the average, which lags the actor, often laps one evaluation later). None without pairs.

    Returns the seeds, both per-seed fractions and their means, and the common starts (decisions)."""
    actors = {r.seed: r for r in actor_runs}
    seeds, avg, act, starts = [], [], [], []
    for r in sorted(runs, key=lambda r: r.seed):
        a = actors.get(r.seed)
        if a is None:
            continue
        start = max(first_success(r.evals, "success_rate"), first_success(a.evals, "success_rate"))
        if not math.isfinite(start):
            continue
        x, y = stays_lapped(r.evals, start=int(start) + 1), stays_lapped(a.evals, start=int(start) + 1)
        if math.isfinite(x) and math.isfinite(y):
            seeds.append(r.seed), avg.append(x), act.append(y), starts.append(start)
    if not seeds:
        return None
    return {"seeds": seeds, "start": starts, "stays_lapped_average": avg, "stays_lapped_actor": act,
            "mean_average": float(np.mean(avg)), "mean_actor": float(np.mean(act))}


def failure_points(runs: list[RunRecord], width: float = 0.05) -> dict[str, int]:
    """Where the final policies' failed evaluation episodes ended: lap progress rounded down to a multiple of
    ``width``, counted over the runs (keys ``"0.35"`` etc., ascending). Failures piling up at one progress
    are one place on the track (a corner the policy cannot take from some starts), not a policy that
    fails anywhere."""
    counts: dict[float, int] = {}
    for r in runs:
        for ep in (r.final or {}).get("episodes", []):
            if not ep.get("success") and ep.get("progress") is not None and math.isfinite(ep["progress"]):
                key = round(math.floor(ep["progress"] / width + 1e-9) * width, 6)
                counts[key] = counts.get(key, 0) + 1
    return {f"{k:.2f}": counts[k] for k in sorted(counts)}


def snapshot_table(runs: list[RunRecord], seed: int = 0, threshold: float = 0.9) -> dict[int, dict[str, Any]]:
    """Per snapshot decision N: the methods' final policies of the N-decision budget (IQM [CI] over seeds
    of the lap rate, energy and time per success), how many seeds lap in >= ``threshold`` of episodes,
    and the mean over seeds of :func:`stays_lapped` from N on (``stays_lapped_from``)."""
    out: dict[int, dict[str, Any]] = {}
    for n in sorted({n for r in runs for n in r.snapshots}):
        rs = [r for r in runs if n in r.snapshots]
        entry: dict[str, Any] = {}
        for metric in ("success_rate", "energy_per_success", "time_per_success"):
            vals = [r.snapshots[n]["summary"][metric] for r in rs]
            arr = np.array([v for v in vals if v is not None and math.isfinite(v)], dtype=np.float64)
            entry[metric] = {**interval_estimates({"x": arr}, seed)["x"], "per_seed": arr.tolist()}
        rates = [r.snapshots[n]["summary"]["success_rate"] for r in rs]
        entry["final_success_seeds"], entry["seeds"] = int(sum(x >= threshold - 1e-12 for x in rates)), len(rs)
        entry["final_success_wilson"] = seed_level.wilson_interval(entry["final_success_seeds"], len(rs))
        late = [x for x in (stays_lapped(r.evals, start=n) for r in rs) if math.isfinite(x)]
        entry["stays_lapped_from"] = float(np.mean(late)) if late else None
        entry["stays_lapped_from_per_seed"] = late
        out[n] = entry
    return out


def _per_seed(runs: list[RunRecord], which: str, metric: str) -> np.ndarray:
    """Per-seed values of ``metric`` over the seeds that have one (energy and time per success: the seeds
    that succeeded); :func:`_per_seed_all` keeps every evaluated seed, NaN where there is no value."""
    v = _per_seed_all(runs, which, metric)
    return v[np.isfinite(v)]


def _per_seed_all(runs: list[RunRecord], which: str, metric: str) -> np.ndarray:
    out = []
    for r in runs:
        ev = r.__dict__[which]
        if ev is None:
            continue
        if metric == "time_to_finish":
            v = seed_level.time_to_finish(ev["episodes"], r.time_limit)
        elif metric == "decisions_per_progress":
            v = seed_level.decisions_per_progress(ev["episodes"])
        else:
            v = ev["summary"][metric]
        # seconds at the report's resolution: float rounding of summed holds is not a difference
        out.append(math.nan if v is None else at_resolution(metric, float(v)))
    return np.array(out, dtype=np.float64)


def best_episodes(runs: list[RunRecord]) -> dict[tuple[int, int], dict]:
    """Best-policy evaluation episodes keyed by (training seed, evaluation episode), each with its
    ``lap_time`` (:func:`success_time`)."""
    return {(r.seed, j): {**e, "lap_time": success_time(e)} for r in runs if r.best is not None
            for j, e in enumerate(r.best["episodes"])}


def build_report(out: str | Path, seed: int = 0, limit: bool = True, reference: str = REFERENCE,
                 include: Sequence[str | Path] = (), seeds: Sequence[int] | None = None,
                 methods: Sequence[str] | None = None, anchor: str | Path | None = None) -> Report:
    """Aggregate a sweep folder into a :class:`Report` (``report.summary`` is what summary.json holds).

    ``limit``: for the racing task, also solve the minimum-time lap (a few seconds) for the lap-time-limit row.
    ``reference``: the method the others are compared with (probability of improvement, paired tests).
    ``include``: further sweep folders whose runs join this one's (``out`` itself need not hold runs then;
    the report is written to ``out``). ``seeds``, ``methods``: report only these training seeds, these methods.
    ``anchor``: a parity study's ``summary.json`` whose Stable-Baselines3 returns on a task (at the reference's
    width and budget) anchor the check that a fixed-rate SAC reference learned it (:mod:`~lyap_rl.report.learning`).
    """
    out = Path(out)
    folders = ([out] if has_records(out) or not include else []) + [Path(p) for p in include]
    inv = gather(folders, seeds, methods)
    runs, missing = inv.runs, list(inv.missing)
    summary: dict[str, Any] = {"missing": missing, "reference": reference, "envs": {},
                               "sources": [str(p) for p in folders], "seeds": sorted({r.seed for r in runs}),
                               "runs": inv.to_dict()}
    parity = None
    if anchor is not None:
        summary["anchor"] = str(anchor)
        parity = read_parity(anchor)  # once: each task reads its cell from it
    evaluated = [r for r in runs if r.final is not None]
    summary.update(code=code_versions(evaluated), machines=code_versions(evaluated, "machine"))
    for env in sorted({r.env for r in runs}):
        by_algo: dict[str, list[RunRecord]] = {}
        for r in runs:
            if r.env == env:
                by_algo.setdefault(r.method, []).append(r)
        env_out: dict[str, Any] = {"methods": {}, "probability_of_improvement": {}, "episodes": {}}
        for algo, rs in by_algo.items():
            # the training figures count the finished (evaluated) runs: a run still training is not a failure
            done = [r for r in rs if r.final is not None]
            m = {"seeds": sorted(r.seed for r in done),
                 "first_success_train": [first_success(r.metrics, "success") for r in done],
                 "first_success_eval": [first_success(r.evals, "success_rate") for r in done]}
            for which in ("final", "best"):
                m[which] = {}
            m["stability"] = stability(done)
            m["snapshots"] = {str(n): v for n, v in snapshot_table(done, seed).items()}
            m["collapses"] = [len(collapses(r.evals)) for r in done]
            m["learning"] = learning_gain(done, seed=seed)
            m["final_failures_at"] = failure_points(rs)
            method = Method.parse(algo)
            actor = str(method.trained_actor)
            # an actor's own record is the pair's second half, not a policy average paired with itself
            if not method.actor and actor in by_algo and (pair := paired_with_actor(rs, by_algo[actor])) is not None:
                m["paired_with_actor"] = pair
            env_out["methods"][algo] = m
        per_seed = {(which, metric): {a: _per_seed_all(rs, which, metric) for a, rs in by_algo.items()}
                    for which in ("final", "best") for metric in (*METRICS_REPORTED, *FAILURE_AWARE, *EPISODE_METRICS)}
        for which in ("final", "best"):
            for metric in (*METRICS_REPORTED, *FAILURE_AWARE, *EPISODE_METRICS):
                everyone = per_seed[(which, metric)]
                scores = {a: v[np.isfinite(v)] for a, v in everyone.items()}
                est = interval_estimates(scores, seed)
                for a in by_algo:
                    env_out["methods"][a][which][metric] = {**est[a], "per_seed": scores[a].tolist(),
                                                            "seeds": int(len(everyone[a])),
                                                            "without_value": int(len(everyone[a]) - len(scores[a]))}
        env_out["seed_level"] = {}
        # the anchor is a maintained SAC's: it anchors a fixed-rate SAC reference only
        if parity is not None and reference in by_algo and Method.parse(reference).algo == "sac":
            found = read_anchor(parity, env, by_algo[reference])
            if found is not None:
                env_out["anchor"] = anchor_entry(found, per_seed[("final", "mean_return")][reference], seed=seed)
        if reference in by_algo:
            for algo in by_algo:
                if algo == reference:
                    continue
                poi, tests = {}, {}
                for metric in (*METRICS_REPORTED, *FAILURE_AWARE):
                    x, y = per_seed[("final", metric)][reference], per_seed[("final", metric)][algo]
                    # every seed counts: a seed that never succeeded is the worst outcome
                    low = metric in LOWER_IS_BETTER
                    poi[metric] = probability_of_improvement(seed_level.with_failures_worst(x, low),
                                                             seed_level.with_failures_worst(y, low), low) \
                        if len(x) and len(y) else None
                    tests[metric] = seed_level.seed_difference(x, y, seed=seed).to_dict()
                for metric in EPISODE_METRICS:  # decisions and time per episode: a test, no direction to prefer
                    x, y = per_seed[("final", metric)][reference], per_seed[("final", metric)][algo]
                    tests[metric] = seed_level.seed_difference(x, y, seed=seed).to_dict()
                env_out["probability_of_improvement"][f"{reference}>{algo}"] = poi
                env_out["seed_level"][f"{reference}-{algo}"] = tests
            ref_eps = best_episodes(by_algo[reference])
        for algo, rs in by_algo.items():
            eps = best_episodes(rs)
            ok = [e for e in eps.values() if e["success"]]
            entry: dict[str, Any] = {"episodes": len(eps), "successes": len(ok)}
            for metric, key in (("energy", "energy"), ("time", "lap_time")):
                if len(ok) >= 2:
                    entry[metric] = describe(np.array([e[key] for e in ok])).__dict__
                if reference in by_algo and algo != reference:
                    pairs = [(eps[k][key], ref_eps[k][key]) for k in eps
                             if k in ref_eps and eps[k]["success"] and ref_eps[k]["success"]]
                    if len(pairs) >= 2:
                        a, b = np.array(pairs).T
                        entry[f"{metric}_vs_{reference}"] = paired_test(a, b).to_dict()
            env_out["episodes"][algo] = entry
        try:  # were the runs long enough? (the rule a pilot's budget is chosen by)
            env_out["budget"] = choose_budget(runs, env).to_dict()
        except ValueError:  # no curves to read (records without periodic evaluations)
            pass
        if has_laps(env) and limit:  # a lap's time limit: the task declares its laps (EnvEntry.laps)
            env_out["lap_time_limit"] = _lap_time_limit(env_out)
        summary["envs"][env] = env_out
    return Report(out, runs, missing, summary, inv)


def _lap_time_limit(env_out: dict) -> dict[str, Any]:
    """T* of the default track and car (standing start, :func:`lyap_rl.envs.min_time.min_time_lap`) and each
    method's best-policy lap time (IQM over seeds) divided by it."""
    from ..envs.min_time import min_time_lap

    lap = min_time_lap(start="standing")
    ratios = {a: (m["best"]["time_per_success"]["iqm"] / lap.lap_time
                  if m["best"]["time_per_success"]["iqm"] is not None else None)
              for a, m in env_out["methods"].items()}
    return {"t_star": lap.lap_time, "solver_status": lap.status, "solve_time": lap.solve_time,
            "best_lap_over_t_star": ratios}
