"""A sweep's report: ``lyap-rl report DIR`` (also written at the end of ``lyap-rl sweep``).

Across seeds, per (env, method): the interquartile mean (IQM) and median of each run's final- and
best-policy figures with 95% stratified-bootstrap confidence intervals, and the probability that
MOSEAC improves on each baseline (``rliable``, Agarwal et al. 2021). Energy and time per success
are undefined on a seed whose policy never succeeded: such seeds are left out of those two
metrics and the count used is reported. On the evaluation episodes of the best policies (shared
episode seeds, pooled over training seeds): N, mean, SD, SE, COV of energy and time per success,
Shapiro-Wilk of the paired differences and paired t-tests (df) against MOSEAC on the episodes both
succeeded in (:mod:`lyap_rl.stats`), as the paper reports them. Figures: learning curves (mean and
95% t-interval over seeds), box plots of energy and time per success, and for the racing task a
map of each method's best lap coloured by the chosen duration D.

Writes ``report.md``, ``summary.json`` (strict JSON) and the PNGs into the sweep folder.
"""

from __future__ import annotations

import csv
import math
import re
import warnings
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

import numpy as np

from . import inference
from .diagnostics import collapses, plot_diagnostics, value_ratio
from .evaluate import success_time
from .environments import env_slug
from .runfolder import CONFIG, RECORD_FILES, SWEEP_EVAL, run_name
from .io import atomic_write, atomic_write_text, read_json, remove_stale_temporaries, write_json
from .runlog import EVALS, EVALS_ACTOR, METRICS, read_rows
from .stats import describe, paired_test

METRICS_REPORTED = ("success_rate", "energy_per_success", "time_per_success", "mean_return")
# defined for every episode, so a seed whose policy never succeeded is counted, not dropped
FAILURE_AWARE = ("time_to_finish", "decisions_per_progress")
# per-episode figures of any task (one without a goal too): their IQMs over seeds, in the returns table
EPISODE_METRICS = ("mean_energy", "mean_sim_time")
LOWER_IS_BETTER = {"energy_per_success", "time_per_success", *FAILURE_AWARE}
REFERENCE = "moseac"
BOOTSTRAP_REPS = 5_000
LABELS = {"success_rate": "success (lap) rate", "energy_per_success": "energy per lap (decisions)",
          "time_per_success": "lap time (s)", "mean_return": "return",
          "time_to_finish": "time to finish (s; failure = time limit)",
          "decisions_per_progress": "decisions per lap of progress", "mean_energy": "decisions per episode",
          "mean_sim_time": "simulated time per episode (s)"}


@dataclass
class RunRecord:
    name: str
    method: str  # the sweep's method name: the algorithm, or ALGO@LABEL for a variant
    algo: str
    env: str
    seed: int
    metrics: list[dict[str, str]]
    evals: list[dict[str, str]]
    final: dict | None  # EvalResult.to_dict() of the final policy, None if missing
    best: dict | None
    snapshots: dict[int, dict] = field(default_factory=dict)  # decision -> EvalResult.to_dict() of its snapshot
    folder: Path | None = None  # the run folder (checkpoints), where it was loaded from
    time_limit: float = math.nan  # the episode time limit of its environment (NaN if it has none)


@dataclass
class Inventory:
    """Which runs a report used, and why each of the others was left out or used in part."""

    runs: list[RunRecord] = field(default_factory=list)
    missing: dict[str, str] = field(default_factory=dict)  # planned, no evaluation yet -> why (curves only)
    broken: dict[str, str] = field(default_factory=dict)  # a file cannot be read -> why (left out)
    unplanned: dict[str, str] = field(default_factory=dict)  # under runs/ but outside the plan -> why (left out)
    incomplete: dict[str, str] = field(default_factory=dict)  # used without some figures -> why

    def to_dict(self) -> dict[str, Any]:
        return {"used": sorted({r.name for r in self.runs if r.final is not None and not r.name.endswith(ACTOR)}),
                "missing": dict(self.missing), "broken": dict(self.broken), "unplanned": dict(self.unplanned),
                "incomplete": dict(self.incomplete)}


@dataclass
class Report:
    out: Path
    runs: list[RunRecord]
    missing: list[str]
    summary: dict[str, Any] = field(default_factory=dict)
    inventory: Inventory = field(default_factory=Inventory)


# -- loading ------------------------------------------------------------------------------------------

ACTOR = "~actor"  # method suffix of the trained actor of a TrainConfig.eval_actor run (no best checkpoint)


def _planned(out: Path) -> dict[str, str] | None:
    """Run name -> method of the plan in ``out/sweep.json`` (None without one)."""
    if not (out / "sweep.json").is_file():
        return None
    sw = read_json(out / "sweep.json", "sweep record")
    try:
        return {run_name(a, e, s): a for e in sw["envs"] for a in sw["algos"] for s in sw["seeds"]}
    except (KeyError, TypeError) as exc:
        raise ValueError(f"sweep record {out / 'sweep.json'}: not a sweep record ({type(exc).__name__}: {exc})") from None


def _load_run(d: Path, name: str, method: str | None) -> tuple[list[RunRecord], str | None, str | None]:
    """(records, missing reason, incomplete reason) of one run folder; ValueError if a file is unreadable."""
    cfg = read_json(d / CONFIG, "run config")
    try:
        seed, env, algo = int(cfg["train"]["seed"]), str(cfg["env_name"]), str(cfg["algo_name"])
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"{d / CONFIG}: not a run configuration (no {exc})") from None
    ev = None
    if (d / SWEEP_EVAL).is_file():
        ev = read_json(d / SWEEP_EVAL, "run evaluation")
        if not (isinstance(ev, dict) and all(isinstance(ev.get(k), dict) and isinstance(ev[k].get("episodes"), list)
                                             for k in ("final", "best"))):
            raise ValueError(f"{d / SWEEP_EVAL}: not a sweep evaluation (no final/best episodes)")
    if method is None:  # without a plan, the method is read back from the run's name
        suffix = run_name("", env, seed)
        method = name[:-len(suffix)] if name.endswith(suffix) else algo
    try:
        metrics, evals = read_rows(d / METRICS), read_rows(d / EVALS)
        actor_evals = read_rows(d / EVALS_ACTOR) if ev and "final_actor" in ev else []
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ValueError(f"{d}: a training log cannot be read ({exc})") from None
    lost = [f for f in (METRICS, EVALS) if not (d / f).is_file()]
    incomplete = (f"{' and '.join(lost)} missing: its training figures (curves, stability, collapses, first "
                  "success) leave this run out") if lost and ev is not None else None
    limit = time_limit_of(env, cfg.get("env", {}))
    records = [RunRecord(name, method, algo, env, seed, metrics, evals, ev["final"] if ev else None,
                         ev["best"] if ev else None,
                         {int(k): v for k, v in ev.get("snapshots", {}).items()} if ev else {}, d, limit)]
    if ev and "final_actor" in ev:  # an eval_actor run: its trained actor, paired with the average above
        records.append(RunRecord(name + ACTOR, method + ACTOR, algo, env, seed, metrics, actor_evals,
                                 ev["final_actor"], None,
                                 {int(k): v for k, v in ev.get("snapshots_actor", {}).items()}, d, limit))
    missing = None if ev is not None else "trained in part or not evaluated yet (no sweep_eval.json)"
    return records, missing, incomplete


def inventory(out: str | Path) -> Inventory:
    """Every run of the sweep folder ``out``, with the reason for each run left out or used in part.

    The plan is ``out/sweep.json`` (every folder under ``out/runs`` when there is none). A planned run
    without its evaluation is *missing* (its training logs still enter the learning curves); a run whose
    files cannot be read is *broken* and left out; a folder outside the plan (a seed or method dropped
    from the config, an unrelated folder) is *unplanned* and left out. A run that evaluated its trained
    actor beside a policy average (``TrainConfig.eval_actor``) gives two records: the deployed average
    under its method's name, and the actor under the name + ``"~actor"``, with the same training logs,
    its own evaluations on the same episodes, and no best checkpoint."""
    out = Path(out)
    if not (out / "runs").is_dir():
        raise ValueError(f"{out}: not a sweep folder (no runs/)")
    planned = _planned(out)
    present = sorted(p.name for p in (out / "runs").iterdir() if p.is_dir())
    inv = Inventory()
    for name in present:
        if planned is not None and name not in planned:
            inv.unplanned[name] = "not in this folder's plan (sweep.json): a seed or method dropped from the config?"
        elif planned is None and not (out / "runs" / name / CONFIG).is_file():
            inv.unplanned[name] = "not a run folder (no config.json)"
    for name in (list(planned) if planned is not None else [n for n in present if n not in inv.unplanned]):
        d = out / "runs" / name
        if not (d / CONFIG).is_file():
            inv.missing[name] = "not started (no run folder)" if not d.is_dir() else "not started (no config.json)"
            continue
        try:
            records, missing, incomplete = _load_run(d, name, planned[name] if planned is not None else None)
        except ValueError as exc:
            inv.broken[name] = str(exc)
            continue
        inv.runs += records
        if missing:
            inv.missing[name] = missing
        if incomplete:
            inv.incomplete[name] = incomplete
    return inv




def export_records(out: str | Path, dest: str | Path) -> list[Path]:
    """Copy what a report reads of the sweep folder ``out`` (``sweep.json`` and, per run, ``RECORD_FILES``;
    no checkpoints or TensorBoard events) to ``dest``, which :func:`build_report` then reads as a sweep folder.

    A few hundred kilobytes a run instead of tens of megabytes: the form in which a sweep's results can be
    committed and re-derived. Only the racing duration maps need the checkpoints. Returns the files written."""
    import shutil

    out, dest = Path(out), Path(dest)
    inv = inventory(out)
    written = []
    if (out / "sweep.json").is_file():
        dest.mkdir(parents=True, exist_ok=True)
        shutil.copy2(out / "sweep.json", dest / "sweep.json")
        written.append(dest / "sweep.json")
    for name in sorted({r.name.removesuffix(ACTOR) for r in inv.runs}):
        (dest / "runs" / name).mkdir(parents=True, exist_ok=True)
        for f in RECORD_FILES:
            if (out / "runs" / name / f).is_file():
                shutil.copy2(out / "runs" / name / f, dest / "runs" / name / f)
                written.append(dest / "runs" / name / f)
    return written


def load_runs(out: str | Path) -> tuple[list[RunRecord], list[str]]:
    """The runs of a sweep folder and the names of the planned runs without an evaluation (:func:`inventory`)."""
    inv = inventory(out)
    return inv.runs, list(inv.missing)


# -- aggregates ---------------------------------------------------------------------------------------------

def iqm(x: np.ndarray) -> float:
    """Interquartile mean, as rliable computes it (``scipy.stats.trim_mean`` with 25% cut)."""
    from rliable import metrics

    return float(metrics.aggregate_iqm(np.asarray(x, dtype=np.float64).reshape(-1, 1)))


def interval_estimates(scores: dict[str, np.ndarray], seed: int = 0, reps: int = BOOTSTRAP_REPS) -> dict[str, dict]:
    """IQM and median over runs per method, with 95% stratified-bootstrap CIs (rliable); ``(n_seeds,)`` scores each."""
    from rliable import library as rly
    from rliable import metrics

    # rliable's aggregate_median is the median over tasks of per-task means; with one task that is the mean,
    # so the median over runs is taken directly (the bootstrap is still rliable's stratified one)
    fn = lambda x: np.array([metrics.aggregate_iqm(x), np.median(x)])  # noqa: E731
    usable = {k: np.asarray(v, dtype=np.float64).reshape(-1, 1) for k, v in scores.items() if len(v) >= 1}
    out = {k: {"n": int(len(scores[k])), "iqm": None, "iqm_ci": None, "median": None, "median_ci": None}
           for k in scores}
    if not usable:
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
            "final_success_wilson": inference.wilson_interval(k, len(finals)),
            "stays_lapped_seeds": len(stay), "never_lapped_in_training": int(sum(never)),
            "lap_rate_after_first_lap": inference.mean_ci(after),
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
        entry["final_success_wilson"] = inference.wilson_interval(entry["final_success_seeds"], len(rs))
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


def time_limit_of(env: str, settings: dict) -> float:
    """The episode time limit of environment ``env`` with a run's ``env`` settings (NaN if they do not say)."""
    from .environments import env_source

    try:
        return env_source(env).time_limit(settings)
    except ValueError:  # a callable of an earlier process, a factory that no longer imports
        return math.nan


def _per_seed_all(runs: list[RunRecord], which: str, metric: str) -> np.ndarray:
    out = []
    for r in runs:
        ev = r.__dict__[which]
        if ev is None:
            continue
        if metric == "time_to_finish":
            v = inference.time_to_finish(ev["episodes"], r.time_limit)
        elif metric == "decisions_per_progress":
            v = inference.decisions_per_progress(ev["episodes"])
        else:
            v = ev["summary"][metric]
        out.append(math.nan if v is None else float(v))
    return np.array(out, dtype=np.float64)


def _episodes(runs: list[RunRecord]) -> dict[tuple[int, int], dict]:
    """Best-policy evaluation episodes keyed by (training seed, evaluation episode), each with its
    ``lap_time`` (:func:`success_time`)."""
    return {(r.seed, j): {**e, "lap_time": success_time(e)} for r in runs if r.best is not None
            for j, e in enumerate(r.best["episodes"])}


def gather(folders: Sequence[str | Path], seeds: Sequence[int] | None = None,
           methods: Sequence[str] | None = None) -> Inventory:
    """The :func:`inventory` of several sweep folders together, optionally only the runs of ``seeds`` and of
    ``methods`` (sweep method names, e.g. ``"seac"`` or ``"seac@layernorm"``).

    This compares a sweep of variants with the default runs of an earlier sweep without training them again.
    A (method, env, seed) found in two folders is an error: which of the two to report is not ours to guess.
    """
    if not folders:
        raise ValueError("folders must name at least one sweep folder")
    out, where = Inventory(), {}
    keep = set(seeds) if seeds is not None else None

    def wanted(name: str) -> bool:
        return (keep is None or any(name.endswith(f"-s{k}") for k in keep)) and \
            (methods is None or any(name.startswith(f"{a}-") for a in methods))

    for folder in folders:
        inv = inventory(folder)
        for r in inv.runs:
            if (keep is not None and r.seed not in keep) or (methods is not None and r.method not in methods):
                continue
            key = (r.method, r.env, r.seed)
            if key in where:
                raise ValueError(f"run {r.name} is in both {where[key]} and {folder}; include it once")
            where[key] = folder
            out.runs.append(r)
        for kind in ("missing", "broken", "unplanned", "incomplete"):
            getattr(out, kind).update({n: why for n, why in getattr(inv, kind).items() if wanted(n)})
    return out


def gather_runs(folders: Sequence[str | Path], seeds: Sequence[int] | None = None,
                methods: Sequence[str] | None = None) -> tuple[list[RunRecord], list[str]]:
    """The runs of several sweep folders and the missing ones' names (:func:`gather`)."""
    inv = gather(folders, seeds, methods)
    return inv.runs, list(inv.missing)


def build_report(out: str | Path, seed: int = 0, limit: bool = True, reference: str = REFERENCE,
                 include: Sequence[str | Path] = (), seeds: Sequence[int] | None = None,
                 methods: Sequence[str] | None = None) -> Report:
    """Aggregate a sweep folder into a :class:`Report` (``report.summary`` is what summary.json holds).

    ``limit``: for the racing task, also solve the minimum-time lap (a few seconds) for the lap-time-limit row.
    ``reference``: the method the others are compared with (probability of improvement, paired tests).
    ``include``: further sweep folders whose runs join this one's (``out`` itself need not hold runs then;
    the report is written to ``out``). ``seeds``, ``methods``: report only these training seeds, these methods.
    """
    out = Path(out)
    folders = ([out] if (out / "runs").is_dir() or not include else []) + [Path(p) for p in include]
    inv = gather(folders, seeds, methods)
    runs, missing = inv.runs, list(inv.missing)
    summary: dict[str, Any] = {"missing": missing, "reference": reference, "envs": {},
                               "sources": [str(p) for p in folders], "seeds": sorted({r.seed for r in runs}),
                               "runs": inv.to_dict()}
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
            m["final_failures_at"] = failure_points(rs)
            if algo + ACTOR in by_algo and (pair := paired_with_actor(rs, by_algo[algo + ACTOR])) is not None:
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
        if reference in by_algo:
            for algo in by_algo:
                if algo == reference:
                    continue
                poi, tests = {}, {}
                for metric in (*METRICS_REPORTED, *FAILURE_AWARE):
                    x, y = per_seed[("final", metric)][reference], per_seed[("final", metric)][algo]
                    # every seed counts: a seed that never succeeded is the worst outcome
                    low = metric in LOWER_IS_BETTER
                    poi[metric] = probability_of_improvement(inference.with_failures_worst(x, low),
                                                             inference.with_failures_worst(y, low), low) \
                        if len(x) and len(y) else None
                    tests[metric] = inference.seed_difference(x, y, seed=seed).to_dict()
                for metric in EPISODE_METRICS:  # decisions and time per episode: a test, no direction to prefer
                    x, y = per_seed[("final", metric)][reference], per_seed[("final", metric)][algo]
                    tests[metric] = inference.seed_difference(x, y, seed=seed).to_dict()
                env_out["probability_of_improvement"][f"{reference}>{algo}"] = poi
                env_out["seed_level"][f"{reference}-{algo}"] = tests
            ref_eps = _episodes(by_algo[reference])
        for algo, rs in by_algo.items():
            eps = _episodes(rs)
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
        if env == "racing" and limit:
            env_out["lap_time_limit"] = _lap_time_limit(env_out)
        summary["envs"][env] = env_out
    return Report(out, runs, missing, summary, inv)


def _lap_time_limit(env_out: dict) -> dict[str, Any]:
    """T* of the default track and car (standing start, :func:`lyap_rl.envs.min_time.min_time_lap`) and each
    method's best-policy lap time (IQM over seeds) divided by it."""
    from .envs.min_time import min_time_lap

    lap = min_time_lap(start="standing")
    ratios = {a: (m["best"]["time_per_success"]["iqm"] / lap.lap_time
                  if m["best"]["time_per_success"]["iqm"] is not None else None)
              for a, m in env_out["methods"].items()}
    return {"t_star": lap.lap_time, "solver_status": lap.status, "solve_time": lap.solve_time,
            "best_lap_over_t_star": ratios}


# -- figures ------------------------------------------------------------------------------------------------

def _t_band(y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    from scipy import stats

    mean = np.nanmean(y, axis=0)
    n = np.sum(np.isfinite(y), axis=0)
    sd = np.nanstd(y, axis=0, ddof=1) if y.shape[0] > 1 else np.zeros_like(mean)
    half = np.where(n > 1, stats.t.ppf(0.975, np.maximum(n - 1, 1)) * sd / np.sqrt(np.maximum(n, 1)), 0.0)
    return mean, mean - half, mean + half


def plot_learning_curves(report: Report, env: str, path: Path) -> Path:
    # a Figure of its own, not pyplot: the caller's backend (a notebook's inline one) is left alone
    from matplotlib.figure import Figure

    fig = Figure(figsize=(14, 3.8))
    axes = fig.subplots(1, 3)
    for algo in sorted({r.method for r in report.runs if r.env == env}):
        rs = [r for r in report.runs if r.env == env and r.method == algo and r.evals]
        if not rs:
            continue
        grid = sorted({int(row["decision"]) for r in rs for row in r.evals})
        for ax, key in zip(axes[:2], ("mean_return", "success_rate")):
            y = np.full((len(rs), len(grid)), np.nan)
            for i, r in enumerate(rs):
                d = {int(row["decision"]): float(row[key]) for row in r.evals}
                y[i] = [d.get(g, np.nan) for g in grid]
            mean, lo, hi = _t_band(y)
            if key == "success_rate":  # a rate: the band is clipped to [0, 1]
                lo, hi = np.clip(lo, 0.0, 1.0), np.clip(hi, 0.0, 1.0)
            ax.plot(grid, mean, label=f"{algo} ({len(rs)} seeds)")
            ax.fill_between(grid, lo, hi, alpha=0.2)
        if rs[0].algo == "moseac":
            xs = np.linspace(0, max(float(r.metrics[-1]["decision"]) for r in rs if r.metrics), 200)
            y = np.array([np.interp(xs, [float(m["decision"]) for m in r.metrics],
                                    [float(m["alpha_m"]) for m in r.metrics]) for r in rs if r.metrics])
            mean, lo, hi = _t_band(y)
            axes[2].plot(xs, mean, label=algo)
            axes[2].fill_between(xs, lo, hi, alpha=0.2)
    for ax, lab in zip(axes, ("evaluation return", "evaluation success (lap) rate", "alpha_m (MOSEAC)")):
        ax.set_xlabel("decisions")
        ax.set_ylabel(lab)
    axes[0].legend(fontsize=8)
    fig.suptitle(f"{env}: mean and 95% t-interval over seeds")
    fig.tight_layout()
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=90))
    return path


def plot_boxes(report: Report, env: str, path: Path) -> Path | None:
    # a Figure of its own, not pyplot: the caller's backend (a notebook's inline one) is left alone
    from matplotlib.figure import Figure

    algos = sorted({r.method for r in report.runs if r.env == env})
    data = {a: [e for e in _episodes([r for r in report.runs if r.env == env and r.method == a]).values()
                if e["success"]] for a in algos}
    algos = [a for a in algos if data[a]]
    if not algos:
        return None
    fig = Figure(figsize=(10, 3.8))
    axes = fig.subplots(1, 2)
    for ax, key, lab in ((axes[0], "energy", "energy per lap (decisions)"), (axes[1], "lap_time", "lap time (s)")):
        ax.boxplot([[e[key] for e in data[a]] for a in algos], tick_labels=algos)
        ax.set_ylabel(lab)
    fig.suptitle(f"{env}: best policies, successful evaluation episodes pooled over seeds")
    fig.tight_layout()
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=90))
    return path


def plot_duration_maps(report: Report, path: Path) -> Path | None:
    """Racing: each method's best policy, one evaluation lap, the driven line coloured by D."""
    # a Figure of its own, not pyplot: the caller's backend (a notebook's inline one) is left alone
    from matplotlib.figure import Figure

    from .checkpoint import BEST
    from .train import load_agent

    # runs whose checkpoints were not kept (a committed record of config, logs and evaluations) are left out
    rs = [r for r in report.runs if r.env == "racing" and r.best is not None
          and ((r.folder or report.out / "runs" / r.name) / BEST).is_file()]
    algos = sorted({r.method for r in rs})
    if not algos:
        return None
    fig = Figure(figsize=(4.2 * len(algos), 4))
    axes = fig.subplots(1, len(algos), squeeze=False)
    for ax, algo in zip(axes[0], algos):
        # the seed whose best policy has the highest evaluation return
        best = max((r for r in rs if r.method == algo), key=lambda r: r.best["summary"]["mean_return"])
        agent, env, _ = load_agent(best.folder or report.out / "runs" / best.name, best=True)
        try:
            inner = env.unwrapped.env
            track = inner.track
            obs, info = env.reset(seed=0)
            xy, ds, done = [inner.physics.car_xy()], [], False
            while not done:
                obs, _, term, trunc, info = env.step(agent.act(obs, True))
                xy.append(inner.physics.car_xy())
                ds.append(info["duration"])
                done = term or trunc
        finally:
            env.close()
        for side in (-1, 1):
            wall = track.points + side * track.width / 2 * track.normals()
            ax.plot(*np.vstack([wall, wall[:1]]).T, color="0.6", lw=0.8)
        xy = np.array(xy)
        sc = ax.scatter(xy[1:, 0], xy[1:, 1], c=ds, cmap="viridis", s=6, vmin=1 / 30, vmax=0.2)
        ax.set_title(f"{algo} (seed {best.seed}): {len(ds)} decisions, "
                     f"{info['lap_time'] if info.get('success') else info['sim_time']:.1f} s"
                     + ("" if info.get("success") else ", no lap"), fontsize=9)
        ax.set_aspect("equal")
        ax.axis("off")
    fig.colorbar(sc, ax=axes[0].tolist(), label="D (s)", shrink=0.8)
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=90))
    return path


# -- output -------------------------------------------------------------------------------------------------

def _fmt(v: Any, d: int = 2) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.{d}f}" if isinstance(v, float) else str(v)


def _cell(entry: dict | None, d: int) -> str:
    if not entry or entry.get("iqm") is None:
        return "-"
    lo, hi = entry["iqm_ci"]
    return f"{entry['iqm']:.{d}f} [{lo:.{d}f}, {hi:.{d}f}] (n={entry['n']})"


def headline_table(summary: dict, env: str = "racing") -> str:
    """Markdown: per method, IQM [95% CI] over seeds of the final- and best-policy figures."""
    e = summary["envs"].get(env)
    if e is None:
        return f"(no {env} runs)"
    # the failure-aware columns where the summary has them (summaries written before them do not)
    aware = any("time_to_finish" in m["final"] for m in e["methods"].values())
    lines = ["| method | seeds | policy | lap rate | energy per lap | lap time (s) | "
             + ("time to finish (s) | decisions per lap of progress | " if aware else "") + "first lap (train / eval) |",
             "|---|---|---|---|---|---|---|" + ("---|---|" if aware else "")]
    for algo, m in e["methods"].items():
        # a seed that never succeeded is NaN here, and null in a summary.json read back (strict JSON)
        fs_t = [x for x in m["first_success_train"] or [] if x is not None and math.isfinite(x)]
        fs_e = [x for x in m["first_success_eval"] or [] if x is not None and math.isfinite(x)]
        first = (f"{np.median(fs_t):,.0f} / {np.median(fs_e):,.0f} (median of {len(fs_t)}/{len(fs_e)})"
                 if fs_t and fs_e else "-")
        for which in ("final", "best"):
            t_cell = _cell(m[which]["time_per_success"], 2)
            ratio = e.get("lap_time_limit", {}).get("best_lap_over_t_star", {}).get(algo)
            if which == "best" and ratio is not None:
                t_cell += f" = {ratio:.2f} T*"
            lines.append(f"| {algo} | {len(m['seeds'])} | {which} | {_cell(m[which]['success_rate'], 2)} | "
                         f"{_cell(m[which]['energy_per_success'], 1)} | {t_cell} | "
                         + (f"{_cell(m[which].get('time_to_finish'), 2)} | "
                            f"{_cell(m[which].get('decisions_per_progress'), 1)} | " if aware else "")
                         + f"{first if which == 'final' else ''} |")
    if "lap_time_limit" in e:
        lines.append(f"| lap-time limit T* (car model, casadi) | - | standing start | - | - | "
                     f"{e['lap_time_limit']['t_star']:.2f} | " + ("- | - | " if aware else "") + "- |")
    return "\n".join(lines)


def returns_table(summary: dict, env: str = "racing") -> str:
    """Markdown: per method, IQM [95% CI] over seeds of the return, the decisions and the simulated time per
    episode of the final and best policies: the figures of any task, one without a goal too."""
    e = summary["envs"].get(env)
    if e is None:
        return f"(no {env} runs)"
    lines = ["| method | seeds | policy | return | decisions per episode | simulated time per episode (s) |",
             "|---|---|---|---|---|---|"]
    for algo, m in e["methods"].items():
        for which in ("final", "best"):
            lines.append(f"| {algo} | {len(m['seeds'])} | {which} | {_cell(m[which].get('mean_return'), 1)} | "
                         f"{_cell(m[which].get('mean_energy'), 1)} | {_cell(m[which].get('mean_sim_time'), 2)} |")
    return "\n".join(lines)


def stability_table(summary: dict, env: str = "racing") -> str:
    """Markdown: per method, the final policy's lap rate and time, and the training-stability figures
    (with the seeds lapping at each shorter budget, where the runs kept policy snapshots)."""
    e = summary["envs"].get(env)
    if e is None:
        return f"(no {env} runs)"
    budgets = sorted({int(n) for m in e["methods"].values() for n in m.get("snapshots", {})})
    aware = any("lap_rate_after_first_lap" in m["stability"] for m in e["methods"].values())
    head = ("| method | seeds | final lap rate | final lap time (s) | final laps >= 90% | "
            + "".join(f"at {n:,}: laps >= 90% | " for n in budgets)
            + "stays lapped | " + ("lap rate after first lap | " if aware else "")
            + "".join(f"stays lapped from {n:,} | " for n in budgets)
            + "collapses | final / best lap time | Q(s0) / G |")
    lines = [head, "|" + "---|" * (9 + aware + 2 * len(budgets))]

    def count(t: dict) -> str:
        w = t.get("final_success_wilson")
        return f"{t['final_success_seeds']} of {t['seeds']}" + (f" [{w[0]:.2f}, {w[1]:.2f}]" if w else "")

    def stays(st_: dict) -> str:
        if "stays_lapped_seeds" not in st_:
            return _fmt(st_["stays_lapped"])
        return f"{_fmt(st_['stays_lapped'])} (n={st_['stays_lapped_seeds']})"

    def after(st_: dict) -> str:
        a = st_.get("lap_rate_after_first_lap")
        if not a or a.get("mean") is None:
            return "-"
        ci = f" [{a['ci'][0]:.2f}, {a['ci'][1]:.2f}]" if a.get("ci") else ""
        return f"{a['mean']:.2f}{ci} (n={a['n']})"

    for algo, m in e["methods"].items():
        st_ = m["stability"]
        snaps = "".join((f"{count(t)} | " if (t := m.get("snapshots", {}).get(str(n))) else "- | ") for n in budgets)
        late = "".join(f"{_fmt(t.get('stays_lapped_from'))} | " if (t := m.get("snapshots", {}).get(str(n)))
                       else "- | " for n in budgets)
        lines.append(f"| {algo} | {len(m['seeds'])} | {_cell(m['final']['success_rate'], 2)} | "
                     f"{_cell(m['final']['time_per_success'], 2)} | {count(st_)} | "
                     f"{snaps}{stays(st_)} | " + (f"{after(st_)} | " if aware else "")
                     + f"{late}{sum(m.get('collapses', []))} | "
                     f"{_fmt(st_.get('final_over_best_time'), 3)} | {_fmt(st_.get('value_ratio'))} |")
    return "\n".join(lines)


def paired_table(summary: dict, env: str = "racing") -> str:
    """Markdown: per method with a policy average and its trained actor (:func:`paired_with_actor`), the mean
    and per-seed fractions of evaluations that lapped in every episode, both from the later first lap."""
    e = summary["envs"].get(env)
    pairs = {a: m["paired_with_actor"] for a, m in (e or {}).get("methods", {}).items() if m.get("paired_with_actor")}
    if not pairs:
        return f"(no {env} runs with a policy average and its trained actor)"
    lines = ["| method | seeds | stays lapped, average | stays lapped, actor | per seed (average / actor) |",
             "|---|---|---|---|---|"]
    lines += [f"| {a} | {len(p['seeds'])} | {p['mean_average']:.2f} | {p['mean_actor']:.2f} | "
              + ", ".join(f"{k}: {x:.2f} / {y:.2f}" for k, x, y in
                          zip(p["seeds"], p["stays_lapped_average"], p["stays_lapped_actor"])) + " |"
              for a, p in pairs.items()]
    return "\n".join(lines)


def seed_level_table(summary: dict, env: str = "racing") -> str:
    """Markdown: per pair (reference - method) and metric of the final policies, the difference of means
    over seeds with its 95% bootstrap interval, the permutation test's p, and the seeds used (and left out)."""
    e = summary["envs"].get(env)
    if not e or not e.get("seed_level"):
        return f"(no {env} comparison at the seed level)"
    lines = ["| pair | metric | difference of means [95% CI] | p (permutation) | seeds (left out: no value) |",
             "|---|---|---|---|---|"]
    for pair, tests in e["seed_level"].items():
        for metric, t in tests.items():
            if t["n_x"] == 0 and t["n_y"] == 0:  # a metric neither method has (energy per lap on a task without laps)
                continue
            ci = f" [{t['ci'][0]:.2f}, {t['ci'][1]:.2f}]" if t.get("ci") else ""
            kind = "" if t["exact"] else " (Monte Carlo)"
            left = (f" ({t['excluded_x']} / {t['excluded_y']})" if t["excluded_x"] or t["excluded_y"] else "")
            lines.append(f"| {pair} | {LABELS.get(metric, metric)} | {_fmt(t['difference'])}{ci} | "
                         f"{_fmt(t['p_value'], 3)}{kind} | {t['n_x']} / {t['n_y']}{left} |")
    return "\n".join(lines)


TABLES = {"headline": headline_table, "stability": stability_table, "paired": paired_table,
          "seed-level": seed_level_table, "returns": returns_table}


def episodes_table(summary: dict, env: str = "racing") -> str:
    e = summary["envs"].get(env)
    if e is None:
        return ""
    ref = summary.get("reference", REFERENCE)
    lines = ["| method | laps | energy N / mean / SD / SE / COV | lap time N / mean / SD / SE / COV | "
             f"energy vs {ref}: t (df), p, Shapiro-Wilk p | time vs {ref}: t (df), p, Shapiro-Wilk p |",
             "|---|---|---|---|---|---|"]

    def desc(d):
        return "-" if not d else f"{d['n']} / {d['mean']:.2f} / {d['sd']:.2f} / {d['se']:.2f} / {d['cov']:.3f}"

    def test(t):
        return "-" if not t else f"{_fmt(t['t'])} ({t['df']}), {t['p_value']:.2g}, {_fmt(t['shapiro_p'], 3)}"

    for algo, ep in e["episodes"].items():
        lines.append(f"| {algo} | {ep['successes']}/{ep['episodes']} | {desc(ep.get('energy'))} | "
                     f"{desc(ep.get('time'))} | {test(ep.get(f'energy_vs_{ref}'))} | "
                     f"{test(ep.get(f'time_vs_{ref}'))} |")
    return "\n".join(lines)


def runs_section(inv: Inventory) -> list[str]:
    """The report's account of its runs: how many it used, and each one left out or used in part, with why."""
    used = inv.to_dict()["used"]
    lines = [f"**Runs used**: {len(used)} evaluated runs; missing {len(inv.missing)}, broken {len(inv.broken)}, "
             f"outside the plan {len(inv.unplanned)}, used in part {len(inv.incomplete)}.", ""]
    for title, part in (("Missing (training logs in the curves only)", inv.missing), ("Broken (left out)", inv.broken),
                        ("Outside the plan (left out)", inv.unplanned), ("Used in part", inv.incomplete)):
        if part:
            lines += [f"{title}:", ""] + [f"- `{n}`: {why}" for n, why in part.items()] + [""]
    return lines


def write_report(report: Report, out: str | Path | None = None, figures: bool = True) -> Path:
    """Write report.md, summary.json and the figures; returns the report.md path."""
    out = Path(out or report.out)
    out.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(out)  # a report killed while writing its figures leaves NAME.*.tmp behind
    s = report.summary
    figs: dict[str, list[str]] = {}
    if figures:
        for env in s["envs"]:
            slug = env_slug(env)  # gym:ID, a factory path: no ':' or '/' in a file name
            figs[env] = [p.name for p in (plot_learning_curves(report, env, out / f"curves_{slug}.png"),
                                          plot_boxes(report, env, out / f"boxes_{slug}.png")) if p is not None]
            for method in s["envs"][env]["methods"]:
                rs = sorted((r for r in report.runs if r.env == env and r.method == method), key=lambda r: r.seed)
                safe = re.sub(r"[^A-Za-z0-9_.-]", "_", method)
                p = plot_diagnostics([(f"seed {r.seed}", r.metrics, r.evals) for r in rs],
                                     out / f"diagnostics_{slug}_{safe}.png")
                if p is not None:
                    figs[env].append(p.name)
        if "racing" in s["envs"]:
            m = plot_duration_maps(report, out / "duration_map_racing.png")
            if m is not None:
                figs["racing"].append(m.name)
    s["figures"] = figs
    write_json(out / "summary.json", s)
    lines = ["# Sweep report", "",
             "IQM [95% stratified-bootstrap CI] over training seeds (rliable); energy = control decisions per "
             "lap (CTCO: option starts); energy and lap time only over seeds whose policy lapped (n); lap time at "
             "the moment the car crosses the line (interpolated between physics steps; the episode ends with "
             "that hold); time to finish counts a failed episode at the time limit and decisions per lap of "
             "progress count every episode, so both cover every seed.", ""]
    if len(s.get("sources", [])) > 1:
        lines += ["Runs from the sweep folders " + ", ".join(f"`{p}`" for p in s["sources"]) + "; training seeds "
                  + ", ".join(map(str, s["seeds"])) + ".", ""]
    lines += runs_section(report.inventory)
    for env, e in s["envs"].items():
        lines += [f"## {env}", "", headline_table(s, env), "",
                  "Return, decisions and simulated time per episode (IQM [95% CI] over seeds, every evaluated seed):",
                  "", returns_table(s, env), ""]
        if e["probability_of_improvement"]:
            keys = (*METRICS_REPORTED, *FAILURE_AWARE)
            lines += [f"Probability that {s.get('reference', REFERENCE)}'s final policy improves on the other method, "
                      "over seeds, every seed counted (a seed that never succeeded is the worst outcome of energy and "
                      "time per success; lower is better for energy and times):", "",
                      "| pair | " + " | ".join(LABELS[m] for m in keys) + " |", "|---" * (len(keys) + 1) + "|"]
            for pair, poi in e["probability_of_improvement"].items():
                lines.append(f"| {pair} | " + " | ".join(_fmt(poi.get(m)) for m in keys) + " |")
            lines.append("")
        if e.get("seed_level"):
            lines += ["Seed-level inference (the training seed is the unit of replication): difference of the "
                      "methods' means over seeds of each final-policy figure, 95% percentile interval of a bootstrap "
                      "that resamples each method's seeds, and a two-sided permutation test over seeds (exact when "
                      "the relabellings can be enumerated); energy and time per success leave out the seeds without "
                      "a success, the time to finish and decisions per lap of progress count every seed:", "",
                      seed_level_table(s, env), ""]
        if "lap_time_limit" in e:
            lt = e["lap_time_limit"]
            lines += [f"Lap-time limit T* = {lt['t_star']:.2f} s (standing start, the point-mass car model of "
                      "`lyap_rl.envs.min_time`); best-policy lap time (IQM) / T*: "
                      + ", ".join(f"{a} {_fmt(r)}" for a, r in lt["best_lap_over_t_star"].items()), ""]
        lines += ["Training stability: seeds whose final policy lapped in >= 90% of its evaluation episodes, the "
                  "fraction of periodic evaluations after the first lap in which every episode lapped (mean over "
                  "seeds), collapses (stretches of evaluations without a lap after the first all-lap one, summed over "
                  "seeds; `lyap_rl.diagnostics`), the final policy's lap time over the best checkpoint's, and "
                  "Q(s0) / G: the critic's value of the start over the realised discounted return of the same training "
                  "episodes, last 10k decisions, median over seeds (about 1 for a critic that knows its returns):",
                  "",
                  stability_table(s, env), ""]
        budgets = sorted({int(n) for m in e["methods"].values() for n in m.get("snapshots", {})})
        if budgets:
            lines += ["Final policies at shorter budgets (policy snapshots of the same runs, which equal the final "
                      "policies of runs of that length):", "",
                      "| budget | method | lap rate | energy per lap | lap time (s) | seeds lapping >= 90% |",
                      "|---|---|---|---|---|---|"]
            for n in budgets:
                for algo, m in e["methods"].items():
                    t = m.get("snapshots", {}).get(str(n))
                    if t is not None:
                        lines.append(f"| {n:,} | {algo} | {_cell(t['success_rate'], 2)} | "
                                     f"{_cell(t['energy_per_success'], 1)} | {_cell(t['time_per_success'], 2)} | "
                                     f"{t['final_success_seeds']} of {t['seeds']} |")
            lines.append("")
        if any(m.get("paired_with_actor") for m in e["methods"].values()):
            lines += ["A policy average against its own trained actor (`~actor`, the same training runs): the fraction "
                      "of periodic evaluations in which every episode lapped, both counted from the later of their "
                      "first laps:", "", paired_table(s, env), ""]
        fails = {a: m["final_failures_at"] for a, m in e["methods"].items() if m.get("final_failures_at")}
        if fails:
            lines += ["Where the final policies' failed evaluation episodes ended (lap progress, bins of 0.05: "
                      "count over seeds):", "", "| method | failed episodes | ended at progress |", "|---|---|---|"]
            lines += [f"| {a} | {sum(f.values())} | " + ", ".join(f"{k}: {n}" for k, n in f.items()) + " |"
                      for a, f in fails.items()]
            lines.append("")
        lines += ["The paper's protocol, for comparison only: best policies on the shared evaluation episodes, "
                  "pooled over seeds and paired on episodes both methods lapped. These t-tests treat the repeated "
                  "starts and the episodes of one training run as independent, so their p-values overstate the "
                  "evidence; the Shapiro-Wilk p beside each is the normality test of the paired differences that "
                  "the t-test assumes. Use the seed-level table above for inference.", "",
                  episodes_table(s, env), ""]
        lines += [f"![{f}]({f})" for f in figs.get(env, [])] + [""]
    atomic_write_text(out / "report.md", "\n".join(lines))
    return out / "report.md"




def read_summary(path: str | Path, env: str | None = None) -> dict[str, Any]:
    """A ``summary.json`` written by :func:`write_report`; ValueError (one line) for any other JSON."""
    summary = read_json(path, "sweep summary")
    if not (isinstance(summary, dict) and isinstance(summary.get("envs"), dict)
            and all(isinstance(e, dict) and isinstance(e.get("methods"), dict) for e in summary["envs"].values())):
        raise ValueError(f"sweep summary {path}: not a summary written by lyap-rl report (no envs/methods)")
    if env is not None and env not in summary["envs"]:
        raise ValueError(f"sweep summary {path}: no results for env {env!r} (it has {sorted(summary['envs'])})")
    return summary


def update_readme(summary_path: str | Path, readme: str | Path, env: str = "racing", block: str = "sweep-table",
                  table: str = "headline") -> None:
    """Replace the block between ``<!-- BLOCK:begin -->`` and ``<!-- BLOCK:end -->`` in ``readme`` by the
    ``table`` (:data:`TABLES`: ``"headline"`` or ``"stability"``) of ``summary_path``."""
    if table not in TABLES:
        raise ValueError(f"table must be one of {sorted(TABLES)}, got {table!r}")
    begin, end = f"<!-- {block}:begin -->", f"<!-- {block}:end -->"
    summary = read_summary(summary_path, env)
    text = Path(readme).read_text()
    if begin not in text or end not in text:
        raise ValueError(f"{readme}: no {begin} ... {end} block to fill")
    head, rest = text.split(begin, 1)
    _, tail = rest.split(end, 1)
    atomic_write_text(readme, f"{head}{begin}\n{TABLES[table](summary, env)}\n{end}{tail}")

