"""The sweep's progress line: runs done, running (with their speed and last success rate), queued, failed."""

from __future__ import annotations

import time
from pathlib import Path

from ..runfolder import CHECKPOINT
from .schema import RunSpec


def _live_row(run_dir: Path) -> tuple[str, str]:
    """Decisions per second of the last training episode and the last evaluation's success rate."""
    from ..runlog import EVALS, METRICS, read_rows

    m, e = read_rows(run_dir / METRICS), read_rows(run_dir / EVALS)
    dps = f"{float(m[-1]['decisions_per_s']):.0f}" if m else "-"
    lap = f"{float(e[-1]['success_rate']):.2f}" if e else "-"
    return dps, lap


def _table(specs: list[RunSpec], out: Path, status: dict[str, str], started: float) -> str:
    counts = {"done": 0, "running": 0, "queued": 0, "failed": 0}
    lines = []
    for sp in specs:
        run_dir = out / "runs" / sp.name
        st = status.get(sp.name)
        if st is None:
            ck = run_dir / CHECKPOINT
            st = "running" if ck.exists() and ck.stat().st_mtime >= started else "queued"
        key = st if st in counts else "done"
        counts[key] += 1
        if key == "running":
            dps, lap = _live_row(run_dir)
            lines.append(f"  {sp.name:<28} running  {dps:>6} decisions/s  last success rate {lap}")
    head = ", ".join(f"{k} {v}" for k, v in counts.items())
    return "\n".join([f"[{time.strftime('%H:%M:%S')}] {head}", *lines])


