"""Every notebook (the lessons and their solution keys) runs top to bottom, and its committed outputs are current.

Each notebook is executed afresh in a scratch copy of its folder (every entry linked except ``runs/``, so what an
earlier execution left there cannot change what it prints) and, cell by cell, the text it prints (stdout and the text of
its results and displays) is compared with the committed text: the words exactly, the numbers to a relative
1e-6. A cell tagged ``machine-dependent`` (it trains, times or solves iteratively, so its figures depend on the
CPU) is compared with its numbers masked; a cell tagged ``output-not-compared`` (a third-party solver's log) is
only run. A stale output fails with the cell and the first difference; re-execute the notebook and commit it::

    jupyter nbconvert --to notebook --execute --inplace examples/NAME.ipynb
"""

from __future__ import annotations

import math
import re
from pathlib import Path

import nbformat
import pytest
from nbclient import NotebookClient

EXAMPLES = Path(__file__).resolve().parents[1] / "examples"
NOTEBOOKS = sorted(EXAMPLES.glob("*.ipynb")) + sorted((EXAMPLES / "solutions").glob("*.ipynb"))
NUMBER = re.compile(r"[-+]?(?:\d+\.\d*|\.\d+|\d+)(?:[eE][-+]?\d+)?")
MACHINE, NOT_COMPARED = "machine-dependent", "output-not-compared"


def cell_text(cell) -> str:
    """The text a code cell printed: stdout, and the plain text of its results and displays."""
    out = []
    for o in cell.get("outputs", []):
        if o["output_type"] == "stream" and o["name"] == "stdout":
            out.append(o["text"])
        elif o["output_type"] in ("execute_result", "display_data"):
            out.append(o.get("data", {}).get("text/plain", ""))
    return "".join(out)


def text_difference(committed: str, fresh: str, numbers: bool = True, rtol: float = 1e-6) -> str | None:
    """None if ``fresh`` matches ``committed``: the same text with the numbers masked and, if ``numbers``,
    every number within ``rtol`` (relative) or 1e-9 (absolute); else a description of the first difference."""
    if NUMBER.sub("#", committed) != NUMBER.sub("#", fresh):
        a, b = committed.splitlines(), fresh.splitlines()
        j = next((i for i, (x, y) in enumerate(zip(a, b)) if NUMBER.sub("#", x) != NUMBER.sub("#", y)),
                 min(len(a), len(b)))
        return f"text differs at line {j}: committed {a[j] if j < len(a) else '<end>'!r}, " \
               f"now {b[j] if j < len(b) else '<end>'!r}"
    if numbers:
        for x, y in zip(NUMBER.findall(committed), NUMBER.findall(fresh)):
            if not math.isclose(float(x), float(y), rel_tol=rtol, abs_tol=1e-9):
                return f"number differs: committed {x}, now {y}"
    return None


def test_text_difference_by_hand():
    assert text_difference("lap 31.85 s in 637", "lap 31.85 s in 637") is None
    assert text_difference("x = 0.30000000000000004", "x = 0.3") is None  # float noise within rtol
    assert "number differs" in text_difference("lap 32.05 s", "lap 31.91 s")
    assert "text differs" in text_difference("laps 5/5", "crashed 5/5")
    assert text_difference("27 s (112 decisions/s)", "31 s (97 decisions/s)", numbers=False) is None
    assert "text differs" in text_difference("a\nb 1", "a\nc 1")


def scratch_examples(root: Path) -> Path:
    """A copy of ``examples/`` under ``root`` made of links to its entries, without the ``runs/`` folders the
    notebooks write to, so each execution starts from a clean clone's state."""
    def link(src: Path, dst: Path) -> None:
        dst.mkdir(parents=True)
        for child in src.iterdir():
            if child.name == "runs":
                continue
            if child.name == "solutions" and child.is_dir():
                link(child, dst / child.name)
            else:
                (dst / child.name).symlink_to(child, target_is_directory=child.is_dir())
    link(EXAMPLES, root / "examples")
    return root / "examples"


def test_scratch_examples_leaves_out_runs(tmp_path):
    scratch = scratch_examples(tmp_path)
    assert not (scratch / "runs").exists() and not (scratch / "solutions" / "runs").exists()
    assert (scratch / "06_train_and_compare.ipynb").resolve() == EXAMPLES / "06_train_and_compare.ipynb"
    assert (scratch / "results").resolve() == EXAMPLES / "results"


@pytest.mark.slow
@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: str(p.relative_to(EXAMPLES)))
def test_notebook_runs_and_its_committed_outputs_are_current(path, tmp_path):
    committed = nbformat.read(path, as_version=4)
    fresh = nbformat.read(path, as_version=4)
    folder = scratch_examples(tmp_path) / path.parent.relative_to(EXAMPLES)
    NotebookClient(fresh, timeout=900, kernel_name="python3",
                   resources={"metadata": {"path": str(folder)}}).execute()
    stale = []
    for i, (old, new) in enumerate(zip(committed.cells, fresh.cells)):
        if old.cell_type != "code":
            continue
        tags = set(old.get("metadata", {}).get("tags", []))
        if NOT_COMPARED in tags:
            continue
        diff = text_difference(cell_text(old), cell_text(new), numbers=MACHINE not in tags)
        if diff:
            stale.append(f"cell {i}: {diff}")
    assert not stale, f"{path.name}: committed outputs are stale (re-execute and commit it): " + "; ".join(stale)
