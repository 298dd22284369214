"""Atomic checkpoint files, and loading that says in one line what is wrong."""

from __future__ import annotations

import pickle
import time
import zipfile
from pathlib import Path
from typing import Any

import torch

from .files import atomic_write
from .runfolder import BEST, CHECKPOINT


class CheckpointError(ValueError):
    """A checkpoint is missing or unreadable (truncated, not a checkpoint)."""


def save_atomic(obj: Any, path: str | Path) -> None:
    """Write ``obj`` with ``torch.save`` to a temporary file, fsync it, then rename over ``path``.

    A crash at any point leaves either the previous complete file or the new one.
    """
    atomic_write(path, lambda f: torch.save(obj, f))


def load(path: str | Path) -> Any:
    """Load a checkpoint written by :func:`save_atomic`.

    Raises
    ------
    CheckpointError
        The file is missing, truncated or not a checkpoint (one line naming the file).
    """
    path = Path(path)
    if not path.is_file():
        raise CheckpointError(f"checkpoint {path}: no such file")
    try:
        # weights_only=False: the checkpoint holds numpy RNG states and buffer arrays we wrote ourselves
        return torch.load(path, map_location="cpu", weights_only=False)
    except (RuntimeError, EOFError, pickle.UnpicklingError, zipfile.BadZipFile, OSError) as exc:
        raise CheckpointError(f"checkpoint {path}: unreadable ({type(exc).__name__}: "
                              f"{str(exc).splitlines()[0] if str(exc) else 'truncated'})") from None


class CheckpointManager:
    """When and where a run's checkpoints are written.

    A periodic checkpoint is due at the first episode end after every ``every`` decisions
    or ``seconds`` of wall time since the last one, whichever comes first. Saving consumes
    no randomness, so where checkpoints fall never changes the run.

    Parameters
    ----------
    out
        The run folder (``checkpoint.pt``, ``best_checkpoint.pt``).
    every
        Decisions between periodic checkpoints.
    seconds
        Wall-time seconds between periodic checkpoints.
    """

    def __init__(self, out: str | Path, every: int, seconds: float) -> None:
        self.out = Path(out)
        self.every, self.seconds = int(every), float(seconds)
        self._last = time.monotonic()

    @property
    def path(self) -> Path:
        return self.out / CHECKPOINT

    @property
    def best_path(self) -> Path:
        return self.out / BEST

    def first_due(self, decision: int) -> int:
        """The decision count at which the next decision-triggered checkpoint falls."""
        return (decision // self.every + 1) * self.every

    def due(self, decision: int, next_due: int) -> bool:
        return decision >= next_due or time.monotonic() - self._last >= self.seconds

    def save(self, state: dict[str, Any]) -> None:
        save_atomic(state, self.path)
        self._last = time.monotonic()

    def load(self) -> dict[str, Any]:
        if not self.path.is_file():
            raise CheckpointError(f"no checkpoint in {self.out}: the run stopped before its first checkpoint; "
                                  "start it again with --overwrite")
        state = load(self.path)
        if not isinstance(state, dict) or not {"agent", "loop", "torch_rng"} <= set(state):
            raise CheckpointError(f"checkpoint {self.path}: not a training checkpoint (missing agent/loop state)")
        return state
