"""Exclusive locks on run and sweep folders, so two processes never write one folder.

A lock is an OS file lock (``filelock.FileLock``: ``fcntl.flock`` on Linux) on ``FOLDER/.lock``, held
for the lifetime of the run or sweep. The OS releases it when its process dies, however it dies, so
a stale lock of a dead process never blocks: the next process simply acquires it. Beside the lock,
``FOLDER/.lock.json`` names the holder (host, PID, start time); a process refused the lock reads it
for its one-line error. Locks are re-entrant within a process (a sweep run holds its folder's lock
across training and evaluation, and the trainer takes it again inside).
"""

from __future__ import annotations

import contextlib
import os
import socket
import threading
import time
from pathlib import Path
from typing import Iterator

from filelock import FileLock, Timeout

from .files import read_json, write_json

LOCK_FILE = ".lock"
HOLDER_FILE = ".lock.json"

_held: dict[Path, int] = {}  # lock path -> depth held by this process
_guard = threading.Lock()


class FolderLockedError(ValueError):
    """The folder is locked by another live process (the CLI's exit code 2)."""


def holder(folder: str | Path) -> dict | None:
    """The holder record of ``folder``'s lock (host, pid, started, command), or None if there is none."""
    path = Path(folder) / HOLDER_FILE
    if not path.is_file():
        return None
    try:
        rec = read_json(path, "lock holder")
    except ValueError:
        return None
    return rec if isinstance(rec, dict) else None


def _holder_of_refused(folder: Path, wait: float = 1.0) -> dict | None:
    """The holder record, waited for up to ``wait`` seconds: a process that has just acquired the lock writes its
    record a moment later, so a refusal in that moment would otherwise name no one."""
    deadline = time.monotonic() + wait
    while True:
        rec = holder(folder)
        if rec is not None or time.monotonic() >= deadline:
            return rec
        time.sleep(0.02)


def _describe(rec: dict | None) -> str:
    if not rec:
        return "another process (no holder record)"
    started = rec.get("started")
    when = time.strftime("%Y-%m-%d %H:%M:%S", time.localtime(started)) if isinstance(started, (int, float)) else "?"
    return f"PID {rec.get('pid', '?')} on {rec.get('host', '?')} since {when} ({rec.get('what', '?')})"


@contextlib.contextmanager
def folder_lock(folder: str | Path, what: str, *, timeout: float = 0.0) -> Iterator[None]:
    """Hold ``folder``'s lock for the ``with`` block.

    Parameters
    ----------
    folder
        The run or sweep folder (created if missing).
    what
        What the holder does, for the other process's error (e.g. ``"lyap-rl sweep"``).
    timeout
        Seconds to wait for a held lock (0: refuse at once). A sweep's runs wait a little, so that a
        worker of a killed driver that is still finishing its last write is waited for, not overrun.

    Raises
    ------
    FolderLockedError
        Another live process holds the lock; the message names it.
    """
    folder = Path(folder)
    folder.mkdir(parents=True, exist_ok=True)
    path = (folder / LOCK_FILE).resolve()
    with _guard:
        depth = _held.get(path, 0)
        if depth:
            _held[path] = depth + 1
    if depth:  # re-entrant: this process holds it already
        try:
            yield
        finally:
            with _guard:
                _held[path] -= 1
        return
    lock = FileLock(str(path), timeout=timeout, thread_local=False)
    try:
        lock.acquire()
    except Timeout:
        raise FolderLockedError(f"{folder} is in use by {_describe(_holder_of_refused(folder))}; wait for it to finish or stop "
                                "it (a lock of a process that has died is released by the system)") from None
    try:
        write_json(folder / HOLDER_FILE, {"host": socket.gethostname(), "pid": os.getpid(), "started": time.time(),
                                          "what": what})
        with _guard:
            _held[path] = 1
        try:
            yield
        finally:
            with _guard:
                _held.pop(path, None)
            with contextlib.suppress(OSError):
                (folder / HOLDER_FILE).unlink()
    finally:
        lock.release()
