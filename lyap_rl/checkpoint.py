"""Atomic checkpoint files, and loading that says in one line what is wrong."""

from __future__ import annotations

import pickle
import zipfile
from pathlib import Path
from typing import Any

import torch

from .io import atomic_write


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
