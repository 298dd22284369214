"""Crash-safe files: every rewrite goes to a temporary file, is fsynced, then renamed over the target.

A crash at any moment leaves either the previous complete file or the new one, never a
truncated mix; the temporary files a crash can leave behind (``NAME.*.tmp``) are removed
by :func:`remove_stale_temporaries` at the next start. JSON is written strictly: NaN and
infinities become ``null`` (bare ``NaN`` is not JSON).
"""

from __future__ import annotations

import json
import math
import os
import tempfile
from pathlib import Path
from typing import Any, Callable, IO

TMP_SUFFIX = ".tmp"


def atomic_write(path: str | Path, write: Callable[[IO[bytes]], None]) -> None:
    """Call ``write(f)`` on a temporary file beside ``path``, fsync it, then rename it over ``path``."""
    path = Path(path)
    fd, tmp = tempfile.mkstemp(prefix=path.name + ".", suffix=TMP_SUFFIX, dir=path.parent)
    try:
        os.fchmod(fd, 0o666 & ~_umask())  # mkstemp makes 0600; give the file the permissions open() would
        with os.fdopen(fd, "wb") as f:
            write(f)
            f.flush()
            os.fsync(f.fileno())
        os.replace(tmp, path)
    except BaseException:
        if os.path.exists(tmp):
            os.unlink(tmp)
        raise
    _fsync_dir(path.parent)


def _umask() -> int:
    mask = os.umask(0)
    os.umask(mask)
    return mask


def _fsync_dir(folder: Path) -> None:
    # the rename itself is durable only once the directory entry is on disk
    try:
        fd = os.open(folder, os.O_RDONLY)
    except OSError:
        return
    try:
        os.fsync(fd)
    except OSError:
        pass
    finally:
        os.close(fd)


def atomic_write_text(path: str | Path, text: str) -> None:
    """Atomically replace ``path`` with ``text`` (UTF-8)."""
    atomic_write(path, lambda f: f.write(text.encode("utf-8")))


def strict_json(obj: Any, nonfinite: str = "null") -> Any:
    """``obj`` as strict-JSON values, recursively through dicts (keys as strings), lists, tuples and arrays:
    numpy/torch scalars and arrays become Python numbers and lists, and a non-finite float becomes ``None``
    (``nonfinite="null"``, the run folders' and reports' rule) or its name ``"nan"``, ``"inf"``, ``"-inf"``
    (``nonfinite="string"``, the verification reports', which tell an infinite bound from a missing one)."""
    if nonfinite not in ("null", "string"):
        raise ValueError(f"nonfinite must be 'null' or 'string', got {nonfinite!r}")
    if isinstance(obj, bool) or obj is None or isinstance(obj, (str, int)):
        return obj
    if isinstance(obj, float):
        return obj if math.isfinite(obj) else (None if nonfinite == "null" else str(obj))
    if isinstance(obj, dict):
        return {str(k): strict_json(v, nonfinite) for k, v in obj.items()}
    if isinstance(obj, (list, tuple)):
        return [strict_json(v, nonfinite) for v in obj]
    if hasattr(obj, "tolist") and getattr(obj, "ndim", 0) > 0:  # numpy / torch arrays
        return strict_json(obj.tolist(), nonfinite)
    if hasattr(obj, "item") and callable(obj.item) and getattr(obj, "ndim", 1) == 0:  # numpy/torch scalars
        return strict_json(obj.item(), nonfinite)
    return obj


def dumps_json(obj: Any) -> str:
    """Strict JSON text (NaN/inf -> null), indented."""
    return json.dumps(strict_json(obj), indent=2, allow_nan=False)


def write_json(path: str | Path, obj: Any) -> None:
    """Atomically write ``obj`` as strict JSON."""
    atomic_write_text(path, dumps_json(obj) + "\n")


def read_json(path: str | Path, what: str = "file") -> Any:
    """Read a JSON file; a missing file or malformed JSON is a ValueError naming the file."""
    path = Path(path)
    if not path.is_file():
        raise ValueError(f"{what} {path}: no such file")
    try:
        text = path.read_text()
    except UnicodeDecodeError as exc:
        raise ValueError(f"{what} {path}: not valid JSON ({exc})") from None
    return parse_json(text, what, path)


def parse_json(text: str, what: str, where: str | Path) -> Any:
    """``text`` as JSON; malformed JSON is a ValueError naming ``where`` it came from (:func:`read_json`'s)."""
    try:
        return json.loads(text)
    except json.JSONDecodeError as exc:
        raise ValueError(f"{what} {where}: not valid JSON ({exc})") from None


def remove_stale_temporaries(folder: str | Path) -> list[Path]:
    """Delete the ``*.tmp`` files an interrupted :func:`atomic_write` left in ``folder``; returns them."""
    folder = Path(folder)
    if not folder.is_dir():
        return []
    stale = [p for p in folder.glob("*" + TMP_SUFFIX) if p.is_file()]
    for p in stale:
        p.unlink(missing_ok=True)
    return stale
