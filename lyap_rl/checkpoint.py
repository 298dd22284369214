"""Atomic checkpoint files, and loading that executes nothing and says in one line what is wrong.

A checkpoint is read with ``torch.load(..., weights_only=True)``: tensors, containers and plain Python values,
plus exactly the numpy globals that rebuild a numeric array or scalar (:data:`NUMPY_GLOBALS`; checkpoints
written before the replay buffer was stored as tensors hold numpy arrays). A file that asks the unpickler for
anything else (a function to call, a class to build) is refused before any of it runs.
"""

from __future__ import annotations

import pickle
import time
import zipfile
from pathlib import Path
from typing import Any

import numpy as np
import torch

from .files import atomic_write
from .runfolder import BEST, CHECKPOINT


class CheckpointError(ValueError):
    """A checkpoint is missing or unreadable (truncated, not a checkpoint, or asking to run code)."""


# what pickling a numeric numpy array or scalar names (numpy 2: numpy._core; numpy 1: numpy.core), nothing more:
# an object array's items would still have to pass the same restricted unpickler
NUMPY_GLOBALS = [np.dtype, np.ndarray, np._core.multiarray._reconstruct, np._core.multiarray.scalar,
                 *(type(np.dtype(t)) for t in ("bool", "int8", "int16", "int32", "int64", "uint8", "uint16",
                                               "uint32", "uint64", "float16", "float32", "float64"))]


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
        with torch.serialization.safe_globals(NUMPY_GLOBALS):
            return torch.load(path, map_location="cpu", weights_only=True)
    except pickle.UnpicklingError as exc:
        try:  # a zip checkpoint that names globals beyond the allowed ones; anything else is just unreadable
            named = [g for g in torch.serialization.get_unsafe_globals_in_checkpoint(path)
                     if g not in {f"{f.__module__}.{f.__name__}" for f in NUMPY_GLOBALS}]
        except (ValueError, RuntimeError, EOFError, pickle.UnpicklingError, zipfile.BadZipFile, OSError):
            named = None
        if named is None or "Weights only load failed" not in str(exc):
            raise CheckpointError(f"checkpoint {path}: unreadable (UnpicklingError: {str(exc).splitlines()[0]})") \
                from None
        raise CheckpointError(f"checkpoint {path}: refused, it asks to import {', '.join(named) or 'objects'} "
                              "beyond tensors, plain values and numeric numpy arrays, which no lyap_rl checkpoint "
                              "holds (nothing from it was run)") from None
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
                                  "start it again (run(overwrite=True), lyap-rl train --overwrite)")
        state = load(self.path)
        if not isinstance(state, dict) or not {"agent", "loop", "torch_rng"} <= set(state):
            raise CheckpointError(f"checkpoint {self.path}: not a training checkpoint (missing agent/loop state)")
        return state
