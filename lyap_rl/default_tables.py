"""The defaults as the documentation prints them, generated from the configuration classes.

One place holds each default: the dataclass field (:mod:`lyap_rl.config`), then the per-task preset table
:data:`~lyap_rl.config.ENV_PRESETS` on top of it, then a named preset (:data:`~lyap_rl.config.NAMED_PRESETS`).
:func:`defaults_table` writes them as one markdown table per algorithm, so the docs' tables are the code's
(a test compares the page's generated block with this function's output).
"""

from __future__ import annotations

import dataclasses
from pathlib import Path
from typing import Any

from .config import ALGORITHMS, ENV_PRESETS, NAMED_PRESETS, TrainConfig, algorithm

def _value(v: Any) -> str:
    if isinstance(v, tuple):
        return "(" + ", ".join(_value(x) for x in v) + ")"
    if isinstance(v, float):
        return f"{v:g}"
    return "None" if v is None else str(v)


def defaults_table(algo: str) -> str:
    """Markdown: every setting of ``algo``'s configuration with its dataclass default, and the value each
    per-task preset and each named preset sets (blank: it leaves the setting alone). The configuration used
    is the default, then the task's preset, then the named preset, then what the user gives
    (:func:`~lyap_rl.config.default_algo_config`).

    Parameters
    ----------
    algo
        One of :data:`~lyap_rl.config.ALGORITHMS`.
    """
    cls = algorithm(algo).config_cls
    default = cls()
    tasks = [t for t, p in ENV_PRESETS.items() if p.get(algo)]
    named = [n for n, p in NAMED_PRESETS.items() if p.get(algo)]
    columns = [(f"`{t}` preset", ENV_PRESETS[t][algo]) for t in tasks] + \
              [(f"`--preset {n}`", NAMED_PRESETS[n][algo]) for n in named]
    lines = ["| setting | default | " + " | ".join(c for c, _ in columns) + " |",
             "|---|---|" + "---|" * len(columns)]
    for f in dataclasses.fields(cls):
        base = getattr(default, f.name)
        cells = []
        for _, preset in columns:
            # through the dataclass, so a preset's list reads as the tuple the configuration holds
            cells.append(_value(getattr(cls.from_dict({f.name: preset[f.name]}, "algo"), f.name))
                         if f.name in preset else "")
        lines.append(f"| `{f.name}` | {_value(base)} | " + " | ".join(cells) + " |")
    return "\n".join(lines)


def train_defaults_table() -> str:
    """Markdown: every :class:`~lyap_rl.config.TrainConfig` setting with its default."""
    default = TrainConfig()
    lines = ["| setting | default |", "|---|---|"]
    lines += [f"| `{f.name}` | {_value(getattr(default, f.name))} |" for f in dataclasses.fields(TrainConfig)]
    return "\n".join(lines)


def blocks() -> dict[tuple[str, str], str]:
    """The generated blocks of the docs, by page: ``defaults-ALGO`` on ``docs/algorithms/ALGO.md`` and
    ``defaults-train`` on ``docs/algorithms/index.md``."""
    return {**{(f"docs/algorithms/{a}.md", f"defaults-{a}"): defaults_table(a) for a in ALGORITHMS},
            ("docs/algorithms/index.md", "defaults-train"): train_defaults_table()}


def fill_pages(root: str | Path = ".") -> list[Path]:
    """Write :func:`blocks` into their pages under ``root`` (the repository): ``python -m lyap_rl.default_tables``
    after a default or a preset changed. Returns the pages written."""
    from .report import fill_block

    pages = []
    for (page, block), table in blocks().items():
        fill_block(Path(root) / page, block, table)
        pages.append(Path(root) / page)
    return sorted(set(pages))


if __name__ == "__main__":
    print("\n".join(map(str, fill_pages())))
