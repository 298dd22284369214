"""lyap_rl.report.learning: did a baseline learn its task, by hand-stated figures and rules, and a comparison that
draws no verdict from one that did not."""

import copy
import json
from pathlib import Path

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lyap_rl.report import RunRecord, verdict_table, reading
from lyap_rl.report.learning import (baseline_table, below_anchor, learned, learning_gain, read_anchor,
                                     read_parity, sign_flip_p)
from lyap_rl.report.prose import verdict_changes

from test_report_prose import _verdict_cases

ROOT = Path(__file__).resolve().parents[1]


@pytest.mark.parametrize("gains, want", [
    ([1.0, 2.0, 3.0], 1 / 8),       # only the observed signs reach the observed mean
    ([3.0, -1.0], 2 / 4),           # means 1, 2, -2, -1 of the four sign patterns: two are >= 1
    ([1.0, 1.0, 1.0, 1.0, 1.0], 1 / 32),
    ([-1.0, -2.0], 1.0),            # every pattern's mean is >= the lowest one
])
def test_the_sign_flip_p_by_hand(gains, want):
    p, exact = sign_flip_p(gains)
    assert exact and p == pytest.approx(want)


def _enumerated_p(gains) -> float:
    """The one-sided sign-flip p by enumerating every sign pattern (the definition, written out)."""
    g = np.array(gains, dtype=float)
    # pattern k flips the sign of gain i where bit i of k is set: all 2^n patterns
    signs = 1 - 2 * ((np.arange(2 ** len(g))[:, None] >> np.arange(len(g))) & 1)
    return float(np.mean(signs @ g / len(g) >= g.mean() - 1e-12))


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-100, 100, allow_nan=False).filter(lambda v: abs(v) > 1e-3), min_size=2, max_size=9))
def test_the_sign_flip_p_is_the_enumeration_of_every_sign_pattern(gains):
    assert sign_flip_p(gains)[0] == pytest.approx(_enumerated_p(gains), abs=1e-12)


def test_the_sign_flip_p_past_enumeration_is_a_monte_carlo_estimate():
    gains = list(np.linspace(-1.0, 3.0, 20))
    p, exact = sign_flip_p(gains, resamples=20_000)
    assert not exact and abs(p - _enumerated_p(gains)) < 0.01
    with pytest.raises(ValueError, match="gains must be"):
        sign_flip_p([1.0, float("nan")])


def _run(seed, first, final, env="dmc:reacher-easy", hidden=(64, 64), steps=100_000, settings=None):
    evals = [{"decision": "5000", "mean_return": str(first)}, {"decision": "10000", "mean_return": "7.0"}]
    cfg = {"algo": {"hidden": list(hidden)}, "train": {"steps": steps}, "env": settings or {}}
    return RunRecord(f"sac-{seed}", "sac", "sac", env, seed, [], evals, {"summary": {"mean_return": final}}, None,
                     config=cfg)


def test_the_gain_is_each_seeds_final_return_minus_its_first_evaluation():
    runs = [_run(s, first, final) for s, (first, final) in enumerate([(10, 500), (20, 420), (5, 610)])]
    runs.append(RunRecord("sac-9", "sac", "sac", "dmc:reacher-easy", 9, [], [], None, None))  # not evaluated
    g = learning_gain(runs)
    assert g["first_per_seed"] == [10.0, 20.0, 5.0] and g["final_per_seed"] == [500.0, 420.0, 610.0]
    assert g["n"] == 3 and g["improved"] == 3
    assert g["mean"] == pytest.approx((490 + 400 + 605) / 3)
    assert g["p_one_sided"] == pytest.approx(1 / 8) and g["exact"]
    v = learned(g)
    assert v.ok is True and v.reason == "learned" and v.why.startswith("learned: return +498.3") and v.answer == "yes"
    assert not v.below_anchor and v.why == f"{v.reason}: {v.evidence}"


def test_the_rule_no_gain_below_an_anchor_or_too_few_seeds():
    flat = learning_gain([_run(s, first, final) for s, (first, final) in enumerate([(90, 10), (80, 200), (100, 95)])])
    assert learned(flat).ok is False and learned(flat).reason == "no gain shown" and learned(flat).answer == "no"
    one = learning_gain([_run(0, 10, 500)])
    assert learned(one).ok is None and learned(one).reason == "not tested" and learned(one).answer == "not tested"
    rising = learning_gain([_run(s, 10, 100 + 10 * s) for s in range(5)])
    below = {"label": "sb3", "test": {"difference": -400.0, "ci": [-500.0, -300.0], "p_value": 0.008, "n_x": 5,
                                      "n_y": 5}}
    # rising on its own, but shown below what SB3 reaches on the same task: not learned
    assert learned(rising).ok is True and below_anchor(below) is True
    v = learned(rising, below)
    assert v.ok is False and v.below_anchor and v.reason == "below sb3"
    assert "-400.0 [-500.0, -300.0] against sb3's" in v.evidence
    # an interval below 0 that the test does not reject: not shown below
    unsure = {**below, "test": {**below["test"], "p_value": 0.2}}
    assert below_anchor(unsure) is False and learned(rising, unsure).ok is True


def test_the_anchor_is_the_parity_cell_of_the_same_task_width_and_budget(tmp_path):
    path = ROOT / "examples" / "results" / "parity" / "summary.json"
    cells = {(c["env"], c["width"]): c for c in json.loads(path.read_text())["cells"]}
    parity = read_parity(path)
    runs = [_run(s, 10, 500) for s in range(5)]
    a = read_anchor(parity, "dmc:reacher-easy", runs)
    assert a["label"] == "sb3" and a["per_seed"] == cells[("dmc:reacher-easy", 64)]["final_returns"]["sb3"]
    # Hopper at SB3's width has its own cell
    wide = [_run(s, 10, 500, env="gym:Hopper-v5", hidden=(256, 256), settings={"d_max": 0.04}) for s in range(5)]
    assert read_anchor(parity, "gym:Hopper-v5", wide)["per_seed"] == cells[("gym:Hopper-v5", 256)]["final_returns"]["sb3"]
    # another budget, width or task setting is another task: no anchor
    assert read_anchor(parity, "dmc:reacher-easy", [_run(0, 10, 500, steps=60_000)]) is None
    assert read_anchor(parity, "dmc:reacher-easy", [_run(0, 10, 500, hidden=(128, 128))]) is None
    assert read_anchor(parity, "gym:HalfCheetah-v5",
                       [_run(0, 10, 500, env="gym:HalfCheetah-v5", settings={"frame_skip": 1})]) is None
    bad = tmp_path / "summary.json"
    bad.write_text(json.dumps({"envs": {}}))
    with pytest.raises(ValueError, match="not a parity study's summary.json"):
        read_parity(bad)


def _with_learning(summary, ok: bool):
    """``summary`` with a learning check on every method: sac's gain shown (``ok``) or not."""
    s = copy.deepcopy(summary)
    for name, m in s["envs"]["task"]["methods"].items():
        shown = ok or name != "sac"
        m.setdefault("stability", {})  # a task without a goal reads none of it
        m["learning"] = {"first_per_seed": [10.0] * 5, "final_per_seed": [500.0 if shown else 12.0] * 5, "n": 5,
                         "improved": 5 if shown else 1, "mean": 490.0 if shown else 2.0,
                         "ci": [480.0, 500.0] if shown else [-5.0, 9.0], "p_one_sided": 0.031 if shown else 0.4,
                         "exact": True}
    return s


def test_a_verdict_needs_a_reference_that_learned():
    summary, _ = _verdict_cases()
    learned_, failed = _with_learning(summary, True), _with_learning(summary, False)
    assert verdict_table(learned_, "task") == verdict_table(summary, "task")  # no change where sac learned
    rows = verdict_table(failed, "task").splitlines()[2:]
    assert rows and all(r.endswith("| no verdict: sac did not learn the task |") for r in rows)
    text = reading(failed, "task")
    assert "Did sac learn the task? No (return +2.0 [-5.0, +9.0] from its first evaluation" in text
    assert "draw no verdict from it" in text and "): no verdict (sac did not learn)" in text
    pair_lines = [line for line in text.splitlines() if line.startswith("- sac vs")]
    assert pair_lines and all(part.split("; ")[0].rstrip(".") == "no verdict (sac did not learn)"
                              for line in pair_lines for part in line.split("seeds): ")[1:])
    assert "Did sac learn the task? Yes" in reading(learned_, "task")
    table = baseline_table(failed, "task")
    assert "| sac | 5 | 10.0 | 12.0 | +2.0 [-5.0, +9.0] | 1 of 5 | 0.4 | - | no |" in table


def test_the_verdict_changes_compare_what_the_verdicts_say():
    summary, _ = _verdict_cases()
    old, new = _with_learning(summary, False), _with_learning(summary, True)
    rows = {r.split(" | ")[0][2:]: r for r in verdict_changes(new, old, "task").splitlines()[2:]}
    # the earlier study's own verdicts, marked withdrawn; the redo's the same: nothing changed but the baseline
    assert rows["saver"] == ("| saver | 0.25x: saves 75% of decisions, return not shown to differ (5 vs 5); "
                             "withdrawn: sac did not learn | 0.25x: saves 75% of decisions, return not shown to "
                             "differ (5 vs 5) | no |")
    # a redo whose baseline failed: no verdict, a change from what the earlier study said
    back = {r.split(" | ")[0][2:]: r for r in verdict_changes(old, new, "task").splitlines()[2:]}
    assert back["better"].endswith("| fewer decisions, higher return -> no verdict (sac did not learn) |")
    # the same study against itself: nothing changed, whatever the sizes
    assert all(r.endswith("| no |") for r in verdict_changes(new, new, "task").splitlines()[2:])
    # a saving that became more decisions
    flipped = copy.deepcopy(new)
    t = flipped["envs"]["task"]["seed_level"]["sac-saver"]["mean_energy"]
    t.update(difference=-150.0, ci=[-170.0, -120.0])
    row = [r for r in verdict_changes(flipped, new, "task").splitlines() if r.startswith("| saver")][0]
    assert row.endswith("| fewer decisions, return not shown to differ -> more decisions, return not shown to "
                        "differ |")
    with pytest.raises(ValueError, match="env must be a task of the old summary"):
        verdict_changes(new, {"envs": {}}, "task")


def test_the_cli_fills_a_verdict_change_block(tmp_path, capsys):
    from lyap_rl.cli import main

    summary, _ = _verdict_cases()
    for name, ok in (("old", False), ("new", True)):
        (tmp_path / name).mkdir()
        (tmp_path / name / "summary.json").write_text(json.dumps(_with_learning(summary, ok)))
    page = tmp_path / "page.md"
    page.write_text("x\n<!-- change:begin -->\n<!-- change:end -->\n")
    assert main(["report", str(tmp_path / "new"), "--from-summary", "--readme", str(page), "--block", "change",
                 "--table", "verdict-change", "--env", "task", "--against", str(tmp_path / "old" / "summary.json")]) == 0
    assert "(5 vs 5); withdrawn: sac did not learn |" in page.read_text()
    assert main(["report", str(tmp_path / "new"), "--from-summary", "--readme", str(page), "--block", "change",
                 "--table", "verdict-change", "--env", "task"]) == 2
    assert "against: the verdict-change table needs the earlier study's summary.json" in capsys.readouterr().err
