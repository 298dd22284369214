"""Every generated table in the README and the docs is what ``lyap-rl report --readme`` (or a benchmark script's
``--fill``) writes from its committed summary: no figure in a table was copied or edited by hand, and none went
stale."""

import importlib
import json
import re
import sys
from pathlib import Path

import pytest

from lyap_rl.default_tables import blocks as default_blocks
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
# the beyond-racing study's tasks by the name their blocks use
BEYOND_TASKS = {"pendulum": "gym:Pendulum-v1", "cartpole": "dmc:cartpole-swingup", "reacher": "dmc:reacher-easy",
                "halfcheetah": "gym:HalfCheetah-v5", "hopper": "gym:Hopper-v5"}
# the redo's tasks whose 30 runs are in (docs/results/beyond-standard.md has a section for each)
STANDARD_DONE = ("pendulum", "cartpole", "reacher", "halfcheetah", "hopper")
# (page, block) -> (results folder, table[, environment: racing unless given[, the earlier study's folder that a
# verdict-change table compares with]])
BLOCKS = {("README.md", "sweep-table"): ("paper-10", "headline"),
          ("docs/results/paper.md", "paper-table"): ("paper-10", "headline"),
          ("docs/results/paper.md", "paper-stability-table"): ("paper-10", "stability"),
          ("docs/results/paper.md", "paper-seed-level-table"): ("paper-10", "seed-level"),
          ("docs/results/paper.md", "paper-reading"): ("paper-10", "reading"),
          ("docs/results/paper.md", "heldout-table"): ("paper-10-heldout", "headline"),
          ("docs/results/paper.md", "heldout-reading"): ("paper-10-heldout", "reading"),
          ("docs/results/paper.md", "width-table"): ("width-256", "headline"),
          ("docs/results/paper.md", "width-seed-level-table"): ("width-256", "seed-level"),
          ("docs/results/paper.md", "width-reading"): ("width-256", "reading"),
          ("docs/results/paper.md", "width-change-stability"): ("moseac_width256", "stability"),
          ("docs/results/paper.md", "width-change-paired"): ("moseac_width256", "paired"),
          ("docs/results/paper.md", "width-confirm-stability"): ("moseac_width256_confirm", "stability"),
          ("docs/results/paper.md", "width-confirm-reading"): ("moseac_width256_confirm", "reading"),
          ("docs/results/paper.md", "width-temperature-stability"): ("moseac_width256_temperature", "stability"),
          ("docs/results/paper.md", "width-temperature-returns"): ("moseac_width256_temperature", "returns"),
          ("docs/studies/discount.md", "discount-table"): ("discount", "headline"),
          ("docs/studies/bfloat16.md", "bfloat16-table"): ("bfloat16", "stability"),
          ("README.md", "own-pendulum-table"): ("own-pendulum", "returns", "gym:Pendulum-v1"),
          ("README.md", "own-ip-table"): ("own-inverted-pendulum", "returns", "gym:InvertedPendulum-v5"),
          ("docs/results/own-tasks.md", "own-pendulum-returns"): ("own-pendulum", "returns", "gym:Pendulum-v1"),
          ("docs/results/own-tasks.md", "own-pendulum-seed-level"): ("own-pendulum", "seed-level", "gym:Pendulum-v1"),
          ("docs/results/own-tasks.md", "own-ip-returns"): ("own-inverted-pendulum", "returns", "gym:InvertedPendulum-v5"),
          ("docs/results/own-tasks.md", "own-ip-seed-level"): ("own-inverted-pendulum", "seed-level",
                                                                "gym:InvertedPendulum-v5"),
          **{("docs/results/beyond.md", f"beyond-budget-{name}"): ("beyond-pilot", "budget", env)
             for name, env in BEYOND_TASKS.items()},
          **{("docs/results/beyond.md", f"beyond-{name}-{part}"): (folder, table, BEYOND_TASKS[name])
             for name in BEYOND_TASKS
             for part, (folder, table) in {"returns": ("beyond", "returns"), "verdict": ("beyond", "verdict"),
                                           "moseac": ("beyond-moseac", "seed-level")}.items()},
          # whether the old study's SAC learned the two tasks it failed on (the baseline check)
          **{("docs/results/beyond.md", f"beyond-baseline-{name}"): ("beyond", "baseline", BEYOND_TASKS[name])
             for name in ("reacher", "hopper")},
          # every task's verdicts in one table, in the page's order
          ("docs/results/beyond.md", "beyond-overview"): ("beyond", "overview",
                                                          ",".join(BEYOND_TASKS.values())),
          # the redo on the standard-SAC preset, per finished task; the change against the first study's verdicts
          **{("docs/results/beyond-standard.md", f"standard-{name}-{part}"): (folder, table, BEYOND_TASKS[name], *old)
             for name in STANDARD_DONE
             for part, (folder, table, *old) in {
                 "baseline": ("beyond-standard", "baseline"), "returns": ("beyond-standard", "returns"),
                 "verdict": ("beyond-standard", "verdict"), "reading": ("beyond-standard", "reading"),
                 "change": ("beyond-standard", "verdict-change", "beyond"),
                 "moseac": ("beyond-standard-moseac", "reading")}.items()},
          # the finished tasks' verdicts in one table, in the first study's order
          ("docs/results/beyond-standard.md", "standard-overview"): (
              "beyond-standard", "overview", ",".join(env for name, env in BEYOND_TASKS.items() if name in STANDARD_DONE)),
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
BENCH_PROSE = {(page, block): part for page, block, part in SELF_TRIGGERED.PROSE_PAGES}
PARITY = _bench("parity_sb3")
PARITY_BLOCKS = set(PARITY.PAGES)
# the defaults' tables, generated from the configuration classes
DEFAULT_BLOCKS = default_blocks()


BLOCK = re.compile(r"<!-- ([a-z0-9-]+):begin -->\n(.*?)\n<!-- \1:end -->", re.S)


def _blocks(page: Path) -> dict[str, str]:
    return {m.group(1): m.group(2) for m in BLOCK.finditer(page.read_text())}


def test_every_generated_block_is_bound_to_its_summary():
    found = {(str(p.relative_to(ROOT)), b) for p in [ROOT / "README.md", *(ROOT / "docs").rglob("*.md")]
             for b in _blocks(p)}
    assert found == set(BLOCKS) | set(BENCH_BLOCKS) | set(BENCH_PROSE) | set(DEFAULT_BLOCKS) | PARITY_BLOCKS


@pytest.mark.parametrize("page, block", sorted(DEFAULT_BLOCKS), ids=lambda x: str(x))
def test_the_defaults_the_docs_print_are_the_codes(page, block):
    assert _blocks(ROOT / page)[block] == DEFAULT_BLOCKS[(page, block)], "run python -m lyap_rl.default_tables"


def test_the_defaults_pages_are_refilled_as_committed(tmp_path):
    import shutil

    from lyap_rl.default_tables import fill_pages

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


@pytest.mark.parametrize("page, block", sorted(BENCH_PROSE), ids=lambda x: str(x))
def test_the_benchmark_sentences_are_written_from_its_results(page, block):
    """The figures of docs/triggering.md's reading of the self-triggered benchmark (decisions, lap times, the
    savings against 20 Hz and against the periodic hold, the share of holds above the envelope, the point
    mass's periodic bound) are generated, not copied."""
    results = json.loads((SELF_TRIGGERED.RESULTS / "results.json").read_text())
    assert _blocks(ROOT / page)[block] == SELF_TRIGGERED.prose(results, BENCH_PROSE[(page, block)])


@pytest.mark.parametrize("page, block", sorted(PARITY_BLOCKS), ids=lambda x: str(x))
def test_the_parity_table_is_its_committed_summary_and_the_summary_its_records(page, block):
    summary = json.loads((PARITY.OUT / "summary.json").read_text())
    assert _blocks(ROOT / page)[block] == PARITY.table(summary)
    assert summary == json.loads(json.dumps(PARITY.summarise(PARITY.OUT)))  # no record added since it was written


@pytest.mark.parametrize("page, block", sorted(BLOCKS), ids=lambda x: str(x))
def test_a_generated_block_equals_the_table_of_its_summary(page, block):
    from lyap_rl.report.prose import verdict_changes

    folder, table, *env = BLOCKS[(page, block)]
    summary = read_summary(RESULTS / folder / "summary.json")
    if table == "verdict-change":
        want = verdict_changes(summary, read_summary(RESULTS / env[1] / "summary.json"), env[0])
    else:
        want = TABLES[table](summary, env[0] if env else "racing")
    assert _blocks(ROOT / page)[block] == want


# The paper's own figures that a results page may cite beside ours (MOSEAC over SAC at 20 Hz on Trackmania:
# decisions and lap time, Wang and Beltrame, the comparison table).
PAPER_FIGURES = {"0.72", "0.91"}
# pages whose prose (outside the generated blocks) may state a figure only where its sources hold it:
# page -> (the section to read, or None for the whole page; the results folders it draws on; strict)
# Strict: every result a page states is in a generated block (the sentences that carry figures are generated),
# so its prose may state only the studies' settings (sweep configs, the task's configuration), the smallest exact
# permutation p of the seed counts, and the paper's own figures. Not strict: a figure may round from any number of
# the summaries, a check that catches a stale or hand-made figure but not one bound to the wrong metric (the
# first five-task study's page, kept as the record of what the racing defaults did; its redo's page is strict).
PROSE = {"README.md": ("## Results", ["paper-10", "own-pendulum", "own-inverted-pendulum"], True),
         "docs/results/paper.md": (None, ["paper-10", "paper-10-heldout", "width-256", "moseac_width256",
                                          "moseac_width256_confirm", "moseac_width256_temperature"], True),
         "docs/results/beyond.md": (None, ["beyond-pilot", "beyond", "beyond-moseac"], False),
         "docs/results/beyond-standard.md": (None, ["beyond-standard", "beyond-standard-moseac"], True)}


def _numbers(value) -> list[float]:
    if isinstance(value, bool):
        return []
    if isinstance(value, (int, float)):
        return [float(value)]
    if isinstance(value, dict):
        return [x for v in value.values() for x in _numbers(v)]
    if isinstance(value, list):
        return [x for v in value for x in _numbers(v)]
    return []


def _held(folder: str, results: bool = True) -> list[float]:
    """Every number of a results folder's sweep config (and, with ``results``, of its summary), the period of each
    fixed rate, and the smallest exact permutation p of each pair of seed counts its seed-level tests use."""
    from lyap_rl.report import smallest_exact_p

    summary = json.loads((RESULTS / folder / "summary.json").read_text())
    nums = _numbers(summary) if results else []
    sweep = RESULTS / folder / "sweep.json"
    if sweep.exists():
        config = json.loads(sweep.read_text())
        nums += _numbers(config)
        nums += [1 / a["fixed_rate_hz"] for a in config.get("algos", {}).values() if a.get("fixed_rate_hz")]
    for env in summary.get("envs", {}).values():
        for pair in env.get("seed_level", {}).values():
            for t in pair.values():
                if isinstance(t, dict) and t.get("n_x") and t.get("n_y"):
                    nums.append(smallest_exact_p(t["n_x"], t["n_y"]))
    return nums


def _prose_figures(page: str, section: str | None) -> list[str]:
    text = BLOCK.sub("", (ROOT / page).read_text())
    if section:
        start = text.index(section)
        end = text.find("\n## ", start + len(section))
        text = text[start:end if end > 0 else None]
    text = re.sub(r"`[^`]*`", "", text)  # commands and paths, not figures
    return re.findall(r"(?<![\w.])\d+\.\d+(?![\w.])", text)


@pytest.mark.parametrize("page", sorted(PROSE))
def test_the_prose_states_no_figure_its_summaries_do_not_hold(page):
    """A decimal figure in the prose must round from a number its summaries or configs hold (or be the paper's):
    this catches a stale or hand-made figure, though not one that happens to equal another held number."""
    from lyap_rl.config import FixedSACConfig
    from lyap_rl.envs import RacingConfig

    section, folders, strict = PROSE[page]
    held = [x for f in folders for x in _held(f, results=not strict)]
    held += _numbers([v for v in vars(RacingConfig()).values() if isinstance(v, (int, float))])
    held.append(1 / FixedSACConfig().fixed_rate_hz)  # the fixed-rate method's default period
    unheld = []
    for fig in _prose_figures(page, section):
        decimals = len(fig.split(".")[1])
        if fig not in PAPER_FIGURES and not any(f"{x:.{decimals}f}" == fig for x in held):
            unheld.append(fig)
    assert not unheld, f"{page} states figures no summary holds: {unheld}"
