"""Which code, on which machine, trained a run: the library's version and source commit, Python, the packages
that decide its numbers, and the CPU.

The same seed gives the same run *at the same code on the same machine*: a change to the training (a fixed
schedule, a new default) changes every run after it, and another CPU can too (torch picks its kernels by the
instruction set, AVX2 or AVX-512, and their rounding differs, which a run's chaos amplifies). A run folder
therefore records, each time training starts or resumes, :func:`code_provenance` in ``provenance.json``
(:data:`lyap_rl.runfolder.PROVENANCE`), and the report says which code and which machines trained the runs it
compares, so a table whose runs come from two versions says so instead of mixing them silently.
"""

from __future__ import annotations

import datetime
import importlib.metadata
import os
import platform
import subprocess
from functools import lru_cache
from pathlib import Path
from typing import Any

# the packages whose versions can change a run's numbers
PACKAGES = ("torch", "numpy", "scipy", "mujoco", "dm_control", "gymnasium")


def _git(root: Path, *args: str) -> str | None:
    try:
        out = subprocess.run(["git", "-C", str(root), *args], capture_output=True, text=True, timeout=10)
    except (OSError, subprocess.SubprocessError):  # no git on this machine, or it hung
        return None
    return out.stdout.strip() if out.returncode == 0 else None


@lru_cache(maxsize=4)
def source_commit(root: Path | None = None) -> str | None:
    """The git commit of the source tree ``root`` (default: the one lyap_rl is imported from, in an editable
    install or a checkout), with ``"-dirty"`` appended where tracked files differ from it; None where it is not
    a git work tree of a project (a wheel in site-packages, a copy). Read once per process and tree: training
    does not change it."""
    root = Path(__file__).resolve().parent.parent if root is None else Path(root)
    if not (root / ".git").exists() or not (root / "pyproject.toml").is_file():
        return None  # not this project's checkout (a site-packages folder inside someone else's repository)
    commit = _git(root, "rev-parse", "HEAD")
    if commit is None:
        return None
    dirty = _git(root, "status", "--porcelain", "--untracked-files=no")
    return commit + ("-dirty" if dirty else "")


def _version(package: str) -> str | None:
    try:
        return importlib.metadata.version(package)
    except importlib.metadata.PackageNotFoundError:
        return None


def cpu() -> dict[str, Any]:
    """The CPU: its model name (``/proc/cpuinfo``; ``platform.processor()`` elsewhere), the instruction set
    torch's kernels use (``torch.backends.cpu.get_cpu_capability()``), and the logical cores."""
    import torch

    model = platform.processor() or None
    try:
        with open("/proc/cpuinfo", encoding="utf-8") as f:
            model = next((line.split(":", 1)[1].strip() for line in f if line.startswith("model name")), model)
    except OSError:
        pass
    return {"model": model, "torch_capability": torch.backends.cpu.get_cpu_capability(), "cores": os.cpu_count()}


def code_provenance() -> dict[str, Any]:
    """``{"lyap_rl": version, "commit": source_commit(), "python": ..., "platform": ..., "packages": {name:
    version}, "cpu": cpu()}`` of this process (a package not installed has None)."""
    from . import __version__

    return {"lyap_rl": __version__, "commit": source_commit(), "python": platform.python_version(),
            "platform": platform.platform(), "packages": {p: _version(p) for p in PACKAGES}, "cpu": cpu()}


def provenance_entry(decision: int) -> dict[str, Any]:
    """One line of a run's history: training (re)started at ``decision`` now, by this code."""
    now = datetime.datetime.now(datetime.timezone.utc).isoformat(timespec="seconds")
    return {"decision": int(decision), "started": now, **code_provenance()}


def machine_label(entry: dict[str, Any]) -> str:
    """A short name of the machine of one provenance entry: ``MODEL, torch CAPABILITY, N cores``."""
    c = entry.get("cpu") or {}
    return f"{c.get('model') or 'CPU unknown'}, torch {c.get('torch_capability', '?')}, {c.get('cores', '?')} cores"


def code_label(entry: dict[str, Any]) -> str:
    """A short name of the code of one provenance entry: ``lyap_rl VERSION @ COMMIT[:10]`` (with ``-dirty``), or
    the version alone where the commit is unknown."""
    commit = entry.get("commit")
    if not commit:
        return f"lyap_rl {entry.get('lyap_rl', '?')} (commit unknown)"
    return f"lyap_rl {entry.get('lyap_rl', '?')} @ {commit[:10]}" + ("-dirty" if commit.endswith("-dirty") else "")
