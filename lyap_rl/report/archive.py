"""A finished study's records as one file: ``runs.jsonl.gz`` beside its ``sweep.json``.

A sweep folder holds one folder per run (``runs/NAME/``), each with its configuration, its training and
evaluation logs, its evaluation and its provenance (:data:`lyap_rl.runfolder.RECORD_FILES`) beside the
checkpoints. Once a study is finished and its checkpoints are not wanted, :func:`pack` stores those records as
data: one gzip-compressed JSON-lines file, one line per run, ``{"run": NAME, "files": {FILE: TEXT}}``, the
files' text unchanged, in name order, written atomically and reproducibly (the same records give the same
bytes). :func:`lyap_rl.report.inventory` (and so ``lyap-rl report`` and ``--include``) reads a packed study as
it reads a folder of runs; :func:`unpack` gives the run folders back, to continue the sweep or to read them.
"""

from __future__ import annotations

import gzip
import io
import json
import shutil
from pathlib import Path

from ..files import atomic_write
from ..runfolder import RECORD_FILES

ARCHIVE = "runs.jsonl.gz"
RUNS = "runs"


def has_records(out: str | Path) -> bool:
    """Whether the sweep folder ``out`` holds runs: a ``runs/`` folder or a packed ``runs.jsonl.gz``."""
    out = Path(out)
    return (out / RUNS).is_dir() or (out / ARCHIVE).is_file()


def _encode(runs: dict[str, dict[str, str]]) -> bytes:
    lines = "".join(json.dumps({"run": name, "files": {f: runs[name][f] for f in sorted(runs[name])}},
                               ensure_ascii=False, sort_keys=False) + "\n" for name in sorted(runs))
    buf = io.BytesIO()
    # mtime=0 and no file name in the header: the same records give the same bytes
    with gzip.GzipFile(filename="", mode="wb", fileobj=buf, compresslevel=9, mtime=0) as gz:
        gz.write(lines.encode("utf-8"))
    return buf.getvalue()


def read_archive(path: str | Path) -> dict[str, dict[str, str]]:
    """Run name -> {record file name: its text} of a packed study; ValueError naming the file and line when it
    cannot be read."""
    path = Path(path)
    try:
        text = gzip.decompress(path.read_bytes()).decode("utf-8")
    except (OSError, EOFError, UnicodeDecodeError) as exc:
        raise ValueError(f"packed study {path}: cannot be read ({type(exc).__name__}: {exc})") from None
    runs: dict[str, dict[str, str]] = {}
    for i, line in enumerate(text.splitlines(), 1):
        try:
            entry = json.loads(line)
            name, files = entry["run"], entry["files"]
        except (json.JSONDecodeError, KeyError, TypeError) as exc:
            raise ValueError(f"packed study {path}, line {i}: not a run record ({type(exc).__name__}: {exc})") from None
        if not (isinstance(name, str) and isinstance(files, dict)
                and all(isinstance(k, str) and isinstance(v, str) for k, v in files.items())):
            raise ValueError(f"packed study {path}, line {i}: not a run record (run name and files as text)")
        if name in runs:
            raise ValueError(f"packed study {path}, line {i}: run {name!r} appears twice")
        runs[name] = files
    return runs


def _folder_records(runs_dir: Path) -> dict[str, dict[str, str]]:
    # bytes decoded as they are: the logs' csv line ends (\r\n) come back unchanged
    return {d.name: {f: (d / f).read_bytes().decode("utf-8") for f in RECORD_FILES if (d / f).is_file()}
            for d in sorted(runs_dir.iterdir()) if d.is_dir()}


def pack(out: str | Path) -> Path:
    """Store the records of every run under ``out/runs/`` in ``out/runs.jsonl.gz`` and remove the run folders.

    Refused (ValueError, nothing changed) when a run folder holds anything besides its records (checkpoints,
    snapshots, TensorBoard events, a curves figure: what packing would lose) or ``out`` is already packed. The
    archive is read back and compared with the folders before any folder is removed. Returns its path."""
    out = Path(out)
    runs_dir, dest = out / RUNS, out / ARCHIVE
    if dest.exists():
        raise ValueError(f"{out}: already packed ({ARCHIVE}); unpack it first to pack it again")
    if not runs_dir.is_dir():
        raise ValueError(f"{out}: not a sweep folder (no {RUNS}/)")
    extra = sorted(f"{d.name}/{p.name}" for d in runs_dir.iterdir() if d.is_dir() for p in d.iterdir()
                   if p.name not in RECORD_FILES)
    extra += sorted(p.name for p in runs_dir.iterdir() if not p.is_dir())
    if extra:
        shown = ", ".join(extra[:3]) + (f" and {len(extra) - 3} more" if len(extra) > 3 else "")
        raise ValueError(f"{out}: {RUNS}/ holds more than run records ({shown}); packing keeps only the records "
                         f"({', '.join(RECORD_FILES)}): remove the rest first")
    records = _folder_records(runs_dir)
    if not records:
        raise ValueError(f"{out}: {RUNS}/ holds no run folders")
    data = _encode(records)
    atomic_write(dest, lambda f: f.write(data))
    if read_archive(dest) != records:  # pragma: no cover - a disk that does not give back what it was given
        dest.unlink()
        raise ValueError(f"{dest}: read back differently from {runs_dir}; nothing removed")
    shutil.rmtree(runs_dir)
    return dest


def unpack(out: str | Path) -> list[Path]:
    """Write the runs of ``out/runs.jsonl.gz`` back into ``out/runs/NAME/`` and remove the archive (the inverse of
    :func:`pack`: the files come back byte for byte). Refused when ``out/runs/`` exists. Returns the files
    written."""
    out = Path(out)
    src, runs_dir = out / ARCHIVE, out / RUNS
    if not src.is_file():
        raise ValueError(f"{out}: not a packed study (no {ARCHIVE})")
    if runs_dir.exists():
        raise ValueError(f"{out}: {RUNS}/ exists beside {ARCHIVE}; move one of them away first")
    runs = read_archive(src)
    for name, files in runs.items():  # all checked before anything is written
        if Path(name).name != name or name in ("", ".", ".."):
            raise ValueError(f"{src}: run name {name!r} is not a folder name")
        if bad := sorted(set(files) - set(RECORD_FILES)):
            raise ValueError(f"{src}: run {name}: {bad[0]!r} is not a record file ({', '.join(RECORD_FILES)})")
    written = []
    for name, files in runs.items():
        (runs_dir / name).mkdir(parents=True)
        for f, text in files.items():
            path = runs_dir / name / f
            data = text.encode("utf-8")
            atomic_write(path, lambda fh, data=data: fh.write(data))
            written.append(path)
    src.unlink()
    return written
