"""A run's logs: metrics.csv (one row per training episode), eval_metrics.csv (one row per
evaluation), TensorBoard events under tb/, and the progress bar.

Rows are appended and flushed as they come; the only rewrite, cutting the logs back to a
checkpoint on resume, is atomic (:mod:`lyap_rl.files`) and checked against the row counts the
checkpoint recorded, so a resume never continues from logs that do not match its state.
"""

from __future__ import annotations

import csv
import io
import math
from pathlib import Path
from typing import Any

from .evaluate import EvalResult
from .files import atomic_write, atomic_write_text
from .runfolder import CURVES, EVALS, EVALS_ACTOR, METRICS, TENSORBOARD

METRIC_FIELDS = ["decision", "episode", "return", "shaped_return", "energy", "sim_time", "success", "progress",
                 "alpha_m", "alpha_eps", "critic_loss", "actor_loss", "temperature", "entropy", "updates",
                 # diagnostics (see lyap_rl.train._Episode): the critic's value scale and TD error on the last
                 # batch, Q(s0, a0) against the episode's realised discounted return, saturation of the
                 # controls and of the duration, mean D
                 "q_mean", "td_abs", "q_start", "discounted_return", "act_saturation", "dur_saturation",
                 "mean_duration", "decisions_per_s", "wall_time"]
EVAL_FIELDS = ["decision", "episode", "mean_return", "success_rate", "energy_per_success", "time_per_success",
               "mean_energy", "mean_sim_time"]
_TB_TRAIN = ("return", "shaped_return", "energy", "sim_time", "success", "alpha_m", "alpha_eps", "critic_loss",
             "actor_loss", "temperature", "entropy", "q_mean", "td_abs", "q_start", "discounted_return",
             "act_saturation", "dur_saturation", "mean_duration", "decisions_per_s")


class LogMismatchError(ValueError):
    """The logs of a run folder do not match its checkpoint."""


def read_rows(path: str | Path) -> list[dict[str, str]]:
    """The rows of a run log (``metrics.csv``, ``eval_metrics.csv``) as dicts of strings; [] if it is absent."""
    path = Path(path)
    if not path.exists():
        return []
    with path.open(newline="") as f:
        return list(csv.DictReader(f))


def parse_rows(text: str) -> list[dict[str, str]]:
    """The rows of a run log's text (a packed study's copy of the file), as :func:`read_rows` reads the file."""
    return list(csv.DictReader(io.StringIO(text, newline="")))


def _rewrite(path: Path, fields: list[str], rows: list[dict[str, str]]) -> None:
    buf = io.StringIO()
    w = csv.DictWriter(buf, fieldnames=fields)
    w.writeheader()
    w.writerows(rows)
    atomic_write_text(path, buf.getvalue())


def truncate_to_checkpoint(out: Path, metric_rows: int, eval_rows: int, last_episode: int) -> None:
    """Cut metrics.csv and eval_metrics.csv (and eval_actor_metrics.csv, row for row with it) back to the
    rows a checkpoint recorded.

    Raises
    ------
    LogMismatchError
        A log has fewer rows than the checkpoint recorded, or its last kept episode is not
        ``last_episode`` (the logs were lost, truncated or belong to another run).
    """
    logs = [(METRICS, METRIC_FIELDS, metric_rows), (EVALS, EVAL_FIELDS, eval_rows)]
    if (out / EVALS_ACTOR).exists():
        logs.append((EVALS_ACTOR, EVAL_FIELDS, eval_rows))
    for name, fields, n in logs:
        path = out / name
        rows = read_rows(path)
        if len(rows) < n:
            raise LogMismatchError(f"{path}: {len(rows)} rows, but the checkpoint recorded {n}; the log was lost or "
                                   "truncated, so this run cannot be resumed consistently (start it again with "
                                   "--overwrite)")
        if name == METRICS and n and int(rows[n - 1]["episode"]) != last_episode:
            raise LogMismatchError(f"{path}: row {n} is episode {rows[n - 1]['episode']}, the checkpoint expects "
                                   f"episode {last_episode}; the log belongs to another run")
        if len(rows) != n or not path.exists():
            _rewrite(path, fields, rows[:n])


class RunLog:
    """Append-only CSV logs, TensorBoard and a progress bar for one training run.

    Parameters
    ----------
    out
        The run folder.
    total, initial
        Decisions in all and already done (progress bar, TensorBoard purge step).
    progress
        Show a progress bar.
    metric_rows, eval_rows
        Rows already in the logs (after :func:`truncate_to_checkpoint`).
    purge_tensorboard
        Resuming: discard TensorBoard events from ``initial`` on.
    actor_evals
        Also keep ``eval_actor_metrics.csv`` (:meth:`evaluation` with ``actor=True``).
    """

    def __init__(self, out: Path, total: int, initial: int, progress: bool, metric_rows: int = 0,
                 eval_rows: int = 0, purge_tensorboard: bool = False, actor_evals: bool = False) -> None:
        self.out = out
        self.metric_rows, self.eval_rows = metric_rows, eval_rows
        self._files: dict[str, Any] = {}  # by file name
        self._metrics = self._open(METRICS, METRIC_FIELDS)
        self._evals = self._open(EVALS, EVAL_FIELDS)
        self._actor_evals = self._open(EVALS_ACTOR, EVAL_FIELDS) if actor_evals else None
        # on resume, TensorBoard drops the events a crashed run wrote after the checkpoint
        self.tb = _tensorboard(out / TENSORBOARD, purge_step=initial if purge_tensorboard else None)
        self.bar = _progress(total, initial) if progress else None
        self._any_success = False  # the progress bar shows success once an episode reached one

    def _open(self, name: str, fields: list[str]) -> csv.DictWriter:
        f = (self.out / name).open("a", newline="")
        self._files[name] = f
        w = csv.DictWriter(f, fieldnames=fields)
        if f.tell() == 0:
            w.writeheader()
            f.flush()
        return w

    def episode(self, row: dict[str, Any]) -> None:
        """One training episode (``row`` has :data:`METRIC_FIELDS`)."""
        self._metrics.writerow(row)
        self._files[METRICS].flush()
        self.metric_rows += 1
        if self.tb is not None:
            for k in _TB_TRAIN:
                if isinstance(row[k], (int, float)) and math.isfinite(row[k]):
                    self.tb.add_scalar(f"train/{k}", row[k], row["decision"])
        if self.bar is not None:
            # the return always; alpha_m only for MOSEAC (NaN for the others); success once an episode reached one
            self._any_success = self._any_success or bool(row["success"])
            post = {"ret": f"{row['return']:.2f}"}
            if isinstance(row["alpha_m"], (int, float)) and math.isfinite(row["alpha_m"]):
                post["alpha_m"] = f"{row['alpha_m']:.3f}"
            if self._any_success:
                post["success"] = row["success"]
            self.bar.set_postfix(**post, refresh=False)

    def evaluation(self, res: EvalResult, decision: int, episode: int, actor: bool = False) -> None:
        """One evaluation of the deployed policy, or (``actor``) of the trained actor beside it."""
        s = res.summary()
        if actor and self._actor_evals is None:
            raise ValueError("actor: this RunLog keeps no actor evaluations (actor_evals=False)")
        writer, f = (self._actor_evals, self._files[EVALS_ACTOR]) if actor else (self._evals, self._files[EVALS])
        writer.writerow({"decision": decision, "episode": episode, **{k: s[k] for k in EVAL_FIELDS[2:]}})
        f.flush()
        if not actor:
            self.eval_rows += 1
        if self.tb is not None:
            for k in EVAL_FIELDS[2:]:
                self.tb.add_scalar(f"{'eval_actor' if actor else 'eval'}/{k}", s[k], decision)

    def advance(self, n: int = 1) -> None:
        if self.bar is not None:
            self.bar.update(n)

    def close(self) -> None:
        if self.bar is not None:
            self.bar.close()
        for f in self._files.values():
            f.close()
        if self.tb is not None:
            self.tb.close()

    def __enter__(self) -> "RunLog":
        return self

    def __exit__(self, *exc) -> None:
        self.close()


def _tensorboard(path: Path, purge_step: int | None):
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:  # tensorboard is a dependency; tolerate a minimal install
        return None
    return SummaryWriter(str(path), purge_step=purge_step)


def _progress(total: int, initial: int):
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=initial, unit="dec", dynamic_ncols=True, mininterval=1.0)


def plot_curves(run_dir: str | Path) -> Path | None:
    """Write run_dir/curves.png: episode return (training and evaluation) and alpha_m against decisions."""
    # a Figure of its own, not pyplot: the caller's backend (a notebook's inline one) is left alone
    from matplotlib.figure import Figure
    import numpy as np

    run_dir = Path(run_dir)
    rows = read_rows(run_dir / METRICS)
    if not rows:
        return None
    x = np.array([float(r["decision"]) for r in rows])
    fig = Figure(figsize=(10, 3.5))
    axes = fig.subplots(1, 2)
    axes[0].plot(x, [float(r["return"]) for r in rows], lw=0.8, label="train (task return)")
    ev = read_rows(run_dir / EVALS)
    if ev:
        axes[0].plot([float(r["decision"]) for r in ev], [float(r["mean_return"]) for r in ev], "o-", label="eval")
    axes[0].set_xlabel("decisions")
    axes[0].set_ylabel("episode return")
    axes[0].legend()
    axes[1].plot(x, [float(r["alpha_m"]) for r in rows])
    axes[1].set_xlabel("decisions")
    axes[1].set_ylabel("alpha_m")
    fig.tight_layout()
    out = run_dir / CURVES
    atomic_write(out, lambda f: fig.savefig(f, format="png", dpi=90))
    return out
