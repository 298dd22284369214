"""Loading a sweep folder: the runs it holds (:class:`RunRecord`), which were left out and why
(:class:`Inventory`), several folders together (:func:`gather`), and exporting a finished run's records."""

from __future__ import annotations

import csv
import math
from collections.abc import Sequence
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from ..files import parse_json, read_json
from ..methods import ACTOR, Method
from ..provenance import code_label, machine_label
from ..runfolder import CONFIG, PROVENANCE, RECORD_FILES, SWEEP_EVAL, run_name
from ..runlog import EVALS, EVALS_ACTOR, METRICS, parse_rows, read_rows
from .archive import ARCHIVE, RUNS, read_archive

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
    code: list[str] = field(default_factory=list)  # which code trained it, per start or resume (provenance.code_label)
    machine: list[str] = field(default_factory=list)  # and on which machines (provenance.machine_label)
    config: dict = field(default_factory=dict)  # its config.json (the settings it was trained with)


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



def _planned(out: Path) -> dict[str, str] | None:
    """Run name -> method of the plan in ``out/sweep.json`` (None without one)."""
    if not (out / "sweep.json").is_file():
        return None
    sw = read_json(out / "sweep.json", "sweep record")
    try:
        return {run_name(a, e, s): a for e in sw["envs"] for a in sw["algos"] for s in sw["seeds"]}
    except (KeyError, TypeError) as exc:
        raise ValueError(f"sweep record {out / 'sweep.json'}: not a sweep record ({type(exc).__name__}: {exc})") from None


class _RunFiles:
    """The record files of one run, in a run folder (``folder``) or in a packed study (``packed``: its files'
    text); the same reads and the same errors either way."""

    def __init__(self, where: str, folder: Path | None = None, packed: dict[str, str] | None = None) -> None:
        self.where, self.folder, self.packed = where, folder, packed

    def label(self, f: str) -> str:
        return f"{self.where}/{f}"

    def has(self, f: str) -> bool:
        return f in self.packed if self.packed is not None else (self.folder / f).is_file()

    def json(self, f: str, what: str) -> Any:
        if self.packed is None:
            return read_json(self.folder / f, what)
        if f not in self.packed:
            raise ValueError(f"{what} {self.label(f)}: no such file")
        return parse_json(self.packed[f], what, self.label(f))

    def rows(self, f: str) -> list[dict[str, str]]:
        if self.packed is None:
            return read_rows(self.folder / f)
        return parse_rows(self.packed[f]) if f in self.packed else []


def _load_run(src: _RunFiles, name: str, method: str | None) -> tuple[list[RunRecord], str | None, str | None]:
    """(records, missing reason, incomplete reason) of one run; ValueError if a file is unreadable."""
    cfg = src.json(CONFIG, "run config")
    try:
        seed, env, algo = int(cfg["train"]["seed"]), str(cfg["env_name"]), str(cfg["algo_name"])
    except (KeyError, TypeError, ValueError) as exc:
        raise ValueError(f"{src.label(CONFIG)}: not a run configuration (no {exc})") from None
    ev = None
    if src.has(SWEEP_EVAL):
        ev = src.json(SWEEP_EVAL, "run evaluation")
        if not (isinstance(ev, dict) and all(isinstance(ev.get(k), dict) and isinstance(ev[k].get("episodes"), list)
                                             for k in ("final", "best"))):
            raise ValueError(f"{src.label(SWEEP_EVAL)}: not a sweep evaluation (no final/best episodes)")
    if method is None:  # without a plan, the method is read back from the run's name
        suffix = run_name("", env, seed)
        method = name[:-len(suffix)] if name.endswith(suffix) else algo
    try:
        metrics, evals = src.rows(METRICS), src.rows(EVALS)
        actor_evals = src.rows(EVALS_ACTOR) if ev and "final_actor" in ev else []
    except (OSError, UnicodeDecodeError, csv.Error) as exc:
        raise ValueError(f"{src.where}: a training log cannot be read ({exc})") from None
    lost = [f for f in (METRICS, EVALS) if not src.has(f)]
    incomplete = (f"{' and '.join(lost)} missing: its training figures (curves, stability, collapses, first "
                  "success) leave this run out") if lost and ev is not None else None
    limit = time_limit_of(env, cfg.get("env", {}))
    code, machine = _provenance(src)
    d = src.folder
    records = [RunRecord(name, method, algo, env, seed, metrics, evals, ev["final"] if ev else None,
                         ev["best"] if ev else None,
                         {int(k): v for k, v in ev.get("snapshots", {}).items()} if ev else {}, d, limit, code, machine,
                         cfg)]
    if ev and "final_actor" in ev:  # an eval_actor run: its trained actor, paired with the average above
        records.append(RunRecord(name + ACTOR, str(Method.parse(method).trained_actor), algo, env, seed, metrics, actor_evals,
                                 ev["final_actor"], None,
                                 {int(k): v for k, v in ev.get("snapshots_actor", {}).items()}, d, limit, code, machine,
                                 cfg))
    missing = None if ev is not None else "trained in part or not evaluated yet (no sweep_eval.json)"
    return records, missing, incomplete


def _provenance(src: _RunFiles) -> tuple[list[str], list[str]]:
    """The code and the machines that trained the run, one label per distinct one in the order they trained
    it; [] where the run predates ``provenance.json``."""
    if not src.has(PROVENANCE):
        return [], []
    history = src.json(PROVENANCE, "run provenance")
    if not (isinstance(history, list) and all(isinstance(e, dict) for e in history)):
        raise ValueError(f"{src.label(PROVENANCE)}: not a provenance record (a list of entries)")
    return list(dict.fromkeys(code_label(e) for e in history)), list(dict.fromkeys(machine_label(e) for e in history))


UNRECORDED = "not recorded (trained before runs kept provenance.json)"


def code_versions(runs: Sequence[RunRecord], of: str = "code") -> dict[str, list[str]]:
    """Which code (``of="code"``) or which machines (``of="machine"``) trained which runs: label -> run names (a
    run stopped and resumed across a change is listed under both); runs without a record under
    :data:`UNRECORDED`."""
    out: dict[str, list[str]] = {}
    for r in sorted(runs, key=lambda r: r.name):
        if r.name.endswith(ACTOR):  # the same training as its average's record
            continue
        for label in getattr(r, of) or [UNRECORDED]:
            out.setdefault(label, []).append(r.name)
    return out


def inventory(out: str | Path) -> Inventory:
    """Every run of the sweep folder ``out``, with the reason for each run left out or used in part.

    The plan is ``out/sweep.json`` (every folder under ``out/runs`` when there is none). A planned run
    without its evaluation is *missing* (its training logs still enter the learning curves); a run whose
    files cannot be read is *broken* and left out; a folder outside the plan (a seed or method dropped
    from the config, an unrelated folder) is *unplanned* and left out. A run that evaluated its trained
    actor beside a policy average (``TrainConfig.eval_actor``) gives two records: the deployed average
    under its method's name, and the actor under the name + ``"~actor"``, with the same training logs,
    its own evaluations on the same episodes, and no best checkpoint.

    A packed study (``out/runs.jsonl.gz``, :func:`lyap_rl.report.archive.pack`) is read the same way, its runs'
    records from the archive (no checkpoints: ``RunRecord.folder`` is None)."""
    out = Path(out)
    sources = _run_sources(out)
    planned = _planned(out)
    present = sorted(sources)
    inv = Inventory()
    for name in present:
        if planned is not None and name not in planned:
            inv.unplanned[name] = "not in this folder's plan (sweep.json): a seed or method dropped from the config?"
        elif planned is None and not sources[name].has(CONFIG):
            inv.unplanned[name] = "not a run folder (no config.json)"
    for name in (list(planned) if planned is not None else [n for n in present if n not in inv.unplanned]):
        src = sources.get(name)
        if src is None or not src.has(CONFIG):
            inv.missing[name] = "not started (no run folder)" if src is None else "not started (no config.json)"
            continue
        try:
            records, missing, incomplete = _load_run(src, name, planned[name] if planned is not None else None)
        except ValueError as exc:
            inv.broken[name] = str(exc)
            continue
        inv.runs += records
        if missing:
            inv.missing[name] = missing
        if incomplete:
            inv.incomplete[name] = incomplete
    return inv


def _run_sources(out: Path) -> dict[str, _RunFiles]:
    """Run name -> its record files, from ``out/runs/`` or a packed ``out/runs.jsonl.gz`` (not both)."""
    runs_dir, packed = out / RUNS, out / ARCHIVE
    if runs_dir.is_dir() and packed.is_file():
        raise ValueError(f"{out}: holds both {RUNS}/ and {ARCHIVE}; a study's runs live in one of them")
    if runs_dir.is_dir():
        return {p.name: _RunFiles(str(p), folder=p) for p in runs_dir.iterdir() if p.is_dir()}
    if packed.is_file():
        return {name: _RunFiles(f"{packed}:{name}", packed=files) for name, files in read_archive(packed).items()}
    raise ValueError(f"{out}: not a sweep folder (no {RUNS}/ or {ARCHIVE})")


def export_records(out: str | Path, dest: str | Path, *, evaluated_only: bool = False) -> list[Path]:
    """Copy what a report reads of the sweep folder ``out`` (``sweep.json`` and, per run, ``RECORD_FILES``;
    no checkpoints or TensorBoard events) to ``dest``, which :func:`build_report` then reads as a sweep folder
    (a packed study's ``runs.jsonl.gz`` is copied as it is).

    A few hundred kilobytes a run instead of tens of megabytes: the form in which a sweep's results can be
    committed and re-derived. Only the racing duration maps need the checkpoints. With ``evaluated_only``, a run
    still training (no evaluation yet: :func:`inventory`'s *missing*) is left out, so that a study exported as its
    runs finish never commits a partial record that a later copy would then have to tell from a finished one.
    Returns the files written."""
    import shutil

    out, dest = Path(out), Path(dest)
    inv = inventory(out)
    written = []
    if (out / "sweep.json").is_file():
        dest.mkdir(parents=True, exist_ok=True)
        shutil.copy2(out / "sweep.json", dest / "sweep.json")
        written.append(dest / "sweep.json")
    if (out / ARCHIVE).is_file():  # a packed study is its records already
        dest.mkdir(parents=True, exist_ok=True)
        shutil.copy2(out / ARCHIVE, dest / ARCHIVE)
        return [*written, dest / ARCHIVE]
    for name in sorted({r.name.removesuffix(ACTOR) for r in inv.runs}):
        if evaluated_only and name in inv.missing:
            continue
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


def time_limit_of(env: str, settings: dict) -> float:
    """The episode time limit of environment ``env`` with a run's ``env`` settings (NaN if they do not say)."""
    from ..environments import env_source

    try:
        return env_source(env).time_limit(settings)
    except ValueError:  # a callable of an earlier process, a factory that no longer imports
        return math.nan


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
