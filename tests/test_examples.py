"""The teaching notebook's code cells run as written (slow: it trains for half a minute)."""

import json
from pathlib import Path

import pytest

NOTEBOOK = Path(__file__).resolve().parents[1] / "examples" / "01_elastic_time_steps.ipynb"


@pytest.mark.slow
def test_notebook_cells_run(tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    nb = json.loads(NOTEBOOK.read_text())
    env: dict = {}
    for cell in nb["cells"]:
        if cell["cell_type"] == "code":
            exec(compile("".join(cell["source"]), str(NOTEBOOK), "exec"), env)
    assert env["res"].final_eval.summary()["success_rate"] >= 0.8
    assert (tmp_path / "runs/notebook/metrics.csv").exists()
