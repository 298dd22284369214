"""The teaching notebooks are committed executed: every code cell has run, in order, without an error.

(The notebooks themselves are executed, and their outputs compared, by ``test_notebook_outputs.py``.)
"""

import json
import re
from pathlib import Path

import pytest

NOTEBOOKS = sorted((Path(__file__).resolve().parents[1] / "examples").glob("*.ipynb"))


def test_the_eight_lessons_are_there():
    assert [p.name[:3] for p in NOTEBOOKS] == ["01_", "02_", "03_", "04_", "05_", "06_", "07_", "08_"]


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_every_lesson_states_objectives_prerequisites_time_and_references(path):
    cells = [c for c in json.loads(path.read_text())["cells"] if c["cell_type"] == "markdown"]
    text = ["".join(c["source"]) for c in cells]
    assert text[1].startswith("**Learning objectives.**") and "**Prerequisites**" in text[1] and "**Time**" in text[1]
    assert text[-1].startswith("## References") and text[-1].count("\n- ") >= 1


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_notebook_is_committed_with_its_outputs(path):
    nb = json.loads(path.read_text())
    code = [c for c in nb["cells"] if c["cell_type"] == "code"]
    assert code, "a lesson without code"
    assert [c["execution_count"] for c in code] == list(range(1, len(code) + 1)), "not executed top to bottom"
    for c in code:
        assert not [o for o in c["outputs"] if o["output_type"] == "error"], "committed with an error"
    figures = sum("image/png" in o.get("data", {}) for c in code for o in c["outputs"])
    assert figures >= 1, "a lesson without a figure"
    # every cell that shows a figure has it in its outputs (a library that switched the backend lost some)
    lost = [i for i, c in enumerate(nb["cells"]) if c["cell_type"] == "code" and "plt.show()" in "".join(c["source"])
            and not any("image/png" in o.get("data", {}) for o in c["outputs"])]
    assert not lost, f"cells {lost} show a figure but have none in their outputs"
    markdown = "".join("".join(c["source"]) for c in nb["cells"] if c["cell_type"] == "markdown")
    assert "## Exercises" in markdown


SOLUTIONS = Path(__file__).resolve().parents[1] / "examples" / "solutions"


@pytest.mark.parametrize("path", NOTEBOOKS, ids=lambda p: p.name)
def test_every_lesson_has_a_solution_key_answering_each_exercise(path):
    key = SOLUTIONS / path.name
    assert key.exists(), f"no solution key {key.name} in examples/solutions/"
    lesson = "".join("".join(c["source"]) for c in json.loads(path.read_text())["cells"] if c["cell_type"] == "markdown")
    exercises = lesson.split("## Exercises", 1)[1].split("\n## ", 1)[0]
    n = len(re.findall(r"^\d+\. ", exercises, re.M))
    cells = json.loads(key.read_text())["cells"]
    answers = [c for c in cells if c["cell_type"] == "markdown" and "".join(c["source"]).startswith("**Answer.**")]
    assert n >= 3 and len(answers) == n, f"{n} exercises, {len(answers)} answers"
