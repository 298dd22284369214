"""Every generated table in the README and the docs is what ``lyap-rl report --readme`` (or a benchmark script's
``--fill``) writes from its committed summary: no figure in a table was copied or edited by hand, and none went
stale."""

import importlib
import json
import re
import sys
from pathlib import Path

import pytest

from lyap_rl.defaults import blocks as default_blocks
from lyap_rl.report import TABLES, read_summary

ROOT = Path(__file__).resolve().parents[1]
RESULTS = ROOT / "examples" / "results"
STABILITY = ["changes:tried_changes", "baseline-changes:baseline_changes", "layernorm:layernorm",
             "moseac-layernorm:moseac_layernorm", "step-size:step_size_decay", "ctco-layernorm:ctco_layernorm_decay",
             "moseac-stability:moseac_stability", "grad-clip:grad_clip", "ctco-n-basis:ctco_n_basis",
             "ctco-hold:ctco_hold", "batch-size:batch_size", "huber-delta:huber_delta",
             "huber-delta-small:huber_delta_small", "ctco-huber:ctco_huber", "target-entropy:target_entropy",
             "sac-entropy:sac_entropy", "eps-coef-small:eps_coef_small", "policy-average:policy_average",
             "policy-reg:policy_reg", "seac-rerun:seac_rerun", "width:width", "stability:paper"]
# (page, block) -> (results folder, table[, environment: racing unless given])
BLOCKS = {("README.md", "sweep-table"): ("paper", "headline"),
          ("docs/results/paper.md", "sweep-table"): ("paper", "headline"),
          ("docs/studies/discount.md", "discount-table"): ("discount", "headline"),
          ("docs/results/paper-heldout.md", "heldout-table"): ("paper-heldout", "headline"),
          ("docs/results/paper-heldout.md", "heldout-stability-table"): ("paper-heldout", "stability"),
          ("docs/results/paper-heldout.md", "heldout-seed-level-table"): ("paper-heldout", "seed-level"),
          ("docs/results/paper-heldout.md", "heldout-reading"): ("paper-heldout", "reading"),
          ("docs/studies/bfloat16.md", "bfloat16-table"): ("bfloat16", "stability"),
          ("README.md", "own-pendulum-table"): ("own-pendulum", "returns", "gym:Pendulum-v1"),
          ("README.md", "own-ip-table"): ("own-inverted-pendulum", "returns", "gym:InvertedPendulum-v5"),
          ("docs/results/own-tasks.md", "own-pendulum-returns"): ("own-pendulum", "returns", "gym:Pendulum-v1"),
          ("docs/results/own-tasks.md", "own-pendulum-seed-level"): ("own-pendulum", "seed-level", "gym:Pendulum-v1"),
          ("docs/results/own-tasks.md", "own-ip-returns"): ("own-inverted-pendulum", "returns", "gym:InvertedPendulum-v5"),
          ("docs/results/own-tasks.md", "own-ip-seed-level"): ("own-inverted-pendulum", "seed-level",
                                                                "gym:InvertedPendulum-v5"),
          ("docs/studies/stability.md", "policy-average-paired-table"): ("policy_average", "paired"),
          ("docs/studies/stability.md", "policy-reg-paired-table"): ("policy_reg", "paired"),
          **{("docs/studies/stability.md", f"{b.split(':')[0]}-table"): (b.split(":")[1], "stability")
             for b in STABILITY}}




def _bench(script: str):
    path = str(ROOT / "examples" / "benchmarks")
    sys.path.insert(0, path)
    try:
        return importlib.import_module(script)
    finally:
        sys.path.remove(path)


# blocks a benchmark script writes (its PAGES: page, block, part) from its committed results
SELF_TRIGGERED = _bench("bench_self_triggered")
BENCH_BLOCKS = {(page, block): part for page, block, part in SELF_TRIGGERED.PAGES}
# the defaults' tables, generated from the configuration classes
DEFAULT_BLOCKS = default_blocks()


def _blocks(page: Path) -> dict[str, str]:
    return {m.group(1): m.group(2) for m in
            re.finditer(r"<!-- ([a-z0-9-]+):begin -->\n(.*?)\n<!-- \1:end -->", page.read_text(), re.S)}


def test_every_generated_block_is_bound_to_its_summary():
    found = {(str(p.relative_to(ROOT)), b) for p in [ROOT / "README.md", *(ROOT / "docs").rglob("*.md")]
             for b in _blocks(p)}
    assert found == set(BLOCKS) | set(BENCH_BLOCKS) | set(DEFAULT_BLOCKS)


@pytest.mark.parametrize("page, block", sorted(DEFAULT_BLOCKS), ids=lambda x: str(x))
def test_the_defaults_the_docs_print_are_the_codes(page, block):
    assert _blocks(ROOT / page)[block] == DEFAULT_BLOCKS[(page, block)], "run python -m lyap_rl.defaults"


def test_the_defaults_pages_are_refilled_as_committed(tmp_path):
    import shutil

    from lyap_rl.defaults import fill_pages

    shutil.copytree(ROOT / "docs" / "algorithms", tmp_path / "docs" / "algorithms")
    page = tmp_path / "docs" / "algorithms" / "moseac.md"
    text = page.read_text()
    page.write_text(text.replace(_blocks(page)["defaults-moseac"], "stale"))
    written = fill_pages(tmp_path)
    assert page in written and page.read_text() == text  # byte for byte the committed page


@pytest.mark.parametrize("page, block", sorted(BENCH_BLOCKS), ids=lambda x: str(x))
def test_a_benchmark_block_equals_the_tables_of_its_results(page, block):
    results = json.loads((SELF_TRIGGERED.RESULTS / "results.json").read_text())
    assert _blocks(ROOT / page)[block] == SELF_TRIGGERED.tables(results, BENCH_BLOCKS[(page, block)])


@pytest.mark.parametrize("page, block", sorted(BLOCKS), ids=lambda x: str(x))
def test_a_generated_block_equals_the_table_of_its_summary(page, block):
    folder, table, *env = BLOCKS[(page, block)]
    summary = read_summary(RESULTS / folder / "summary.json")
    assert _blocks(ROOT / page)[block] == TABLES[table](summary, env[0] if env else "racing")
