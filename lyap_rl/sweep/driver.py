"""Running a sweep: the plan of a folder, the serial and Ray backends, and ``lyap-rl sweep``."""

from __future__ import annotations

import dataclasses
import sys
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Callable

from ..config import check_range
from ..files import remove_stale_temporaries, write_json
from ..locks import folder_lock
from .progress import _table
from .schema import BACKENDS, RunSpec, SweepConfig
from .state import RunFolderMismatch, run_status
from .worker import run_one


@dataclass
class SweepResult:
    """What a sweep did: per run, its status (skipped/trained/evaluated/failed) and, if it failed, its log."""

    out: Path
    status: dict[str, str]
    logs: dict[str, Path]
    wall_time: float
    spans: dict[str, tuple[float, float]] = dataclasses.field(default_factory=dict)  # (start, end) epoch seconds

    @property
    def failed(self) -> list[str]:
        return [n for n, s in self.status.items() if s == "failed"]


def run_sweep(cfg: SweepConfig, out: str | Path, *, backend: str = "ray", address: str | None = None,
              cpus: int | None = None, poll_seconds: float = 30.0,
              echo: Callable[[str], None] | None = print) -> SweepResult:
    """Run every run of ``cfg`` into ``out/runs``; finished runs are skipped, partial ones resumed."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if cpus is not None:
        check_range("cpus", cpus, ge=1)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file, not a folder")
    from ..report.archive import ARCHIVE

    if (out / ARCHIVE).is_file():  # its runs would look absent and train again
        raise ValueError(f"--out {out} is a packed study ({ARCHIVE}): run `lyap-rl pack {out} --unpack` first to "
                         "continue it, or choose another --out")
    with folder_lock(out, "lyap-rl sweep"):
        return _run_sweep(cfg, out, backend, address, cpus, poll_seconds, echo or (lambda s: None))


@dataclass
class SweepPlan:
    """What a sweep will do, before it starts: each run's state, and the runs it cannot use."""

    states: dict[str, str]  # run name -> new / partial / trained / done
    broken: dict[str, str]  # run name -> why its folder cannot be used (reported as failed; the others run)
    reevaluate: dict[str, list[str]]  # finished runs evaluated again -> the evaluation fields that changed
    decisions: int  # decisions still to train
    decisions_per_s: float | None  # measured by the finished episodes of this folder's runs, if any

    def describe(self) -> str:
        count = {k: sum(v == k for v in self.states.values()) for k in ("new", "partial", "trained", "done")}
        line = (f"plan: {len(self.states) + len(self.broken)} runs (new {count['new']}, partial {count['partial']}, "
                f"to evaluate {count['trained']}, done {count['done']}, broken {len(self.broken)}); "
                f"{self.decisions:,} decisions to train")
        if self.decisions and self.decisions_per_s:
            line += (f", about {self.decisions / self.decisions_per_s / 3600:.1f} core-hours at the "
                     f"{self.decisions_per_s:.0f} decisions/s measured in this folder")
        elif self.decisions:
            line += " (no speed measured in this folder yet)"
        lines = [line]
        lines += [f"  {n}: evaluated again ({', '.join(f)} changed)" for n, f in self.reevaluate.items()]
        lines += [f"  {n}: BROKEN, not run: {why}" for n, why in self.broken.items()]
        return "\n".join(lines)


def sweep_plan(cfg: SweepConfig, out: str | Path, specs: list[RunSpec] | None = None) -> SweepPlan:
    """Inspect ``out`` for ``cfg``'s runs without changing anything.

    Raises
    ------
    RunFolderMismatch
        A run folder holds a run with a different configuration (nothing starts).
    """
    from ..runlog import METRICS, read_rows

    out = Path(out)
    states, broken, reevaluate = {}, {}, {}
    decisions, rates = 0, []
    for sp in cfg.runs() if specs is None else specs:
        run_dir = out / "runs" / sp.name
        try:
            st, done, changed = run_status(run_dir, sp.config, cfg.evaluation)
        except RunFolderMismatch:
            raise
        except ValueError as exc:
            broken[sp.name] = str(exc)
            continue
        states[sp.name] = st
        if changed:
            reevaluate[sp.name] = changed
        decisions += sp.config.train.steps - done if st in ("new", "partial") else 0
        try:
            rows = read_rows(run_dir / METRICS)
            rates += [float(r["decisions_per_s"]) for r in rows[-20:] if float(r["decisions_per_s"]) > 0]
        except (OSError, ValueError, KeyError):
            pass
    rate = float(sorted(rates)[len(rates) // 2]) if rates else None
    return SweepPlan(states, broken, reevaluate, decisions, rate)


def _run_sweep(cfg: SweepConfig, out: Path, backend: str, address: str | None, cpus: int | None,
               poll_seconds: float, echo: Callable[[str], None]) -> SweepResult:
    specs = cfg.runs()
    plan = sweep_plan(cfg, out, specs)  # a folder holding another run is refused before anything starts
    echo(plan.describe())
    specs = [sp for sp in specs if sp.name not in plan.broken]
    (out / "runs").mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(out)  # a report killed while writing its figures
    write_json(out / "sweep.json", {"algos": cfg.algos, "envs": cfg.envs, "seeds": list(cfg.seeds),
                                    "train": cfg.train, "evaluation": dataclasses.asdict(cfg.evaluation),
                                    "preset": cfg.preset, **({"per_env": cfg.per_env} if cfg.per_env else {})})
    args = {sp.name: (str(out / "runs" / sp.name), sp.config.to_dict(), dataclasses.asdict(cfg.evaluation),
                      str(out / "logs" / f"{sp.name}.log")) for sp in specs}
    status: dict[str, str] = {n: "failed" for n in plan.broken}
    spans: dict[str, tuple[float, float]] = {}
    logs = {n: Path(a[3]) for n, a in args.items()}
    for name, why in plan.broken.items():
        logs[name] = out / "logs" / f"{name}.log"
        logs[name].parent.mkdir(parents=True, exist_ok=True)
        logs[name].write_text(f"not run: {why}\n")
    t0, started = time.perf_counter(), time.time() - 1.0
    if backend == "serial":
        for sp in specs:
            echo(_table(specs, out, status, started))
            try:
                r = run_one(*args[sp.name])
                status[sp.name], spans[sp.name] = r["status"], (r["start"], r["end"])
            except Exception as exc:  # noqa: BLE001 - reported, the sweep goes on
                status[sp.name] = "failed"
                echo(f"  {sp.name} FAILED ({type(exc).__name__}: {exc}); log: {logs[sp.name]}")
    else:
        import ray

        ray.init(address=address, num_cpus=None if address else cpus, include_dashboard=False, log_to_driver=False,
                 ignore_reinit_error=True, configure_logging=False)
        try:
            task = ray.remote(num_cpus=1, max_retries=0)(run_one)
            pending = {task.remote(*args[sp.name]): sp.name for sp in specs}
            last = 0.0
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1, timeout=poll_seconds)
                for ref in ready:
                    name = pending.pop(ref)
                    try:
                        r = ray.get(ref)
                        status[name], spans[name] = r["status"], (r["start"], r["end"])
                    except Exception as exc:  # noqa: BLE001 - a RayTaskError wraps the run's exception
                        status[name] = "failed"
                        echo(f"  {name} FAILED ({type(exc).__name__}); log: {logs[name]}")
                if time.monotonic() - last >= poll_seconds or not pending:
                    echo(_table(specs, out, status, started))
                    last = time.monotonic()
        finally:
            ray.shutdown()
    return SweepResult(out, status, logs, time.perf_counter() - t0, spans)


def main_sweep(config: str, out: str, backend: str, address: str | None, cpus: int | None,
               force: bool = False) -> int:
    """``lyap-rl sweep``: run, then write the report; exit code 1 if any run failed."""
    from ..report import build_report, write_report

    cfg = SweepConfig.load(config, force=force)
    if Path(out).exists() and not Path(out).is_dir():
        raise ValueError(f"--out {out} is a file, not a folder")
    with folder_lock(out, "lyap-rl sweep"):  # held through the report: nobody writes the folder meanwhile
        res = run_sweep(cfg, out, backend=backend, address=address, cpus=cpus)
        report = build_report(out)
        write_report(report, out)
    print(f"sweep of {len(res.status)} runs in {res.wall_time:.0f} s: "
          + ", ".join(f"{s} {sum(v == s for v in res.status.values())}" for s in
                      ("trained", "evaluated", "skipped", "failed"))
          + f" -> {Path(out) / 'report.md'}")
    for name in res.failed:
        print(f"failed: {name}; log: {res.logs[name]}", file=sys.stderr)
    return 1 if res.failed else 0


