"""Reading a committed summary and writing its tables into a page between block markers."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..files import atomic_write_text, read_json
from .prose import verdict_changes
from .tables import TABLES


def fill_block(page: str | Path, block: str, content: str) -> None:
    """Replace what lies between ``<!-- BLOCK:begin -->`` and ``<!-- BLOCK:end -->`` in ``page`` by ``content``
    (atomically); ValueError naming the page if it has no such block."""
    begin, end = f"<!-- {block}:begin -->", f"<!-- {block}:end -->"
    text = Path(page).read_text()
    if begin not in text or end not in text:
        raise ValueError(f"{page}: no {begin} ... {end} block to fill")
    head, rest = text.split(begin, 1)
    _, tail = rest.split(end, 1)
    atomic_write_text(page, f"{head}{begin}\n{content}\n{end}{tail}")


def read_summary(path: str | Path, env: str | None = None) -> dict[str, Any]:
    """A ``summary.json`` written by :func:`write_report`; ValueError (one line) for any other JSON."""
    summary = read_json(path, "sweep summary")
    if not (isinstance(summary, dict) and isinstance(summary.get("envs"), dict)
            and all(isinstance(e, dict) and isinstance(e.get("methods"), dict) for e in summary["envs"].values())):
        raise ValueError(f"sweep summary {path}: not a summary written by lyap-rl report (no envs/methods)")
    if env is not None and env not in summary["envs"]:
        raise ValueError(f"sweep summary {path}: no results for env {env!r} (it has {sorted(summary['envs'])})")
    return summary


def update_readme(summary_path: str | Path, readme: str | Path, env: str = "racing", block: str = "sweep-table",
                  table: str = "headline", against: str | Path | None = None) -> None:
    """Replace the block between ``<!-- BLOCK:begin -->`` and ``<!-- BLOCK:end -->`` in ``readme`` by the
    ``table`` (a name in :data:`TABLES`, or ``"verdict-change"``) of ``summary_path``; ``env`` names the task
    (``"overview"``: ``"all"`` or a comma-separated list). ``"verdict-change"`` compares each method's verdict with
    the one in the earlier summary ``against`` (:func:`~lyap_rl.report.prose.verdict_changes`)."""
    if table == "verdict-change":
        if against is None:
            raise ValueError("against: the verdict-change table needs the earlier study's summary.json (--against)")
        fill_block(readme, block, verdict_changes(read_summary(summary_path, env), read_summary(against, env), env))
        return
    if table not in TABLES:
        raise ValueError(f"table must be one of {sorted(TABLES)} or 'verdict-change', got {table!r}")
    # the overview's env is "all" or a list of tasks, which overview_table checks itself
    summary = read_summary(summary_path, None if table == "overview" else env)
    fill_block(readme, block, TABLES[table](summary, env))
