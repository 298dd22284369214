"""lyap_rl.report.budget: the rule a study's budget is chosen by from a pilot's curves, against hand computations."""

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lyap_rl.report import RunRecord, update_readme
from lyap_rl.report.budget import budget_table, choose_budget, mean_curve, rise_point, settle_point, trailing_mean


def test_trailing_mean_by_hand():
    assert trailing_mean([1.0, 2.0, 3.0, 4.0], 2).tolist() == pytest.approx([1.0, 1.5, 2.5, 3.5])
    assert trailing_mean([3.0, 0.0, 6.0, 3.0], 3).tolist() == pytest.approx([3.0, 1.5, 3.0, 3.0])
    for bad in (0, 2.5, True):
        with pytest.raises(ValueError, match="window"):
            trailing_mean([1.0], bad)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-1e6, 1e6), min_size=1, max_size=30), st.integers(1, 6))
def test_trailing_mean_is_the_mean_of_each_window(values, window):
    # an independent loop over the windows
    expected = [np.mean(values[max(0, i - window + 1): i + 1]) for i in range(len(values))]
    assert trailing_mean(values, window) == pytest.approx(expected, rel=1e-9, abs=1e-6)


def test_rise_point_by_hand():
    d = [1000, 2000, 3000, 4000, 5000]
    # unsmoothed: first 0, best 10, 90% of the way is 9: reached at the third evaluation
    assert rise_point(d, [0.0, 0.0, 10.0, 10.0, 10.0], window=1) == 3000
    # smoothed over 3: 0, 0, 10/3, 20/3, 10 -> 9 is reached at the fifth
    assert rise_point(d, [0.0, 0.0, 10.0, 10.0, 10.0], window=3) == 5000
    # a curve that only falls has risen at once (its best is its first value)
    assert rise_point(d, [5.0, 4.0, 3.0, 2.0, 1.0], window=1) == 1000
    # costs (negative returns): -1800 to -200, 90% of the way is -360
    assert rise_point(d, [-1800.0, -700.0, -300.0, -250.0, -200.0], window=1) == 3000


def test_settle_point_by_hand():
    d = [1000, 2000, 3000, 4000, 5000]
    # range 80, last 20: the band is 0.1 * 80 = 8; |v - 20| = 80, 30, 0, 1, 0 -> settled from the third
    assert settle_point(d, [100.0, 50.0, 20.0, 21.0, 20.0], window=1) == 3000
    # a small drift against the level: 200 -> 197 (range 3, band 0.1 * 197 = 19.7) is settled from the start
    assert settle_point(d, [200.0, 200.0, 199.0, 198.0, 197.0], window=1) == 1000
    # still moving at the end: settled only at the last evaluation
    assert settle_point(d, [200.0, 200.0, 200.0, 150.0, 90.0], window=1) == 5000
    assert settle_point(d, [7.0] * 5) == 1000
    with pytest.raises(ValueError, match="fraction"):
        settle_point(d, [1.0] * 5, fraction=0.0)
    with pytest.raises(ValueError, match="one length"):
        settle_point(d, [1.0] * 4)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-1e4, 1e4), min_size=1, max_size=25), st.floats(0.05, 1.0), st.integers(1, 5))
def test_points_are_evaluations_and_the_curve_stays_in_the_band_after_settling(values, fraction, window):
    d = [500 * (i + 1) for i in range(len(values))]
    r, s = rise_point(d, values, fraction, window), settle_point(d, values, fraction, window)
    assert r in d and s in d
    sm = trailing_mean(values, window)
    band = (1 - fraction) * max(sm.max() - sm.min(), abs(sm[-1]))
    after = sm[d.index(s):]
    assert np.all(np.abs(after - sm[-1]) <= band + 1e-9 * max(1.0, abs(sm[-1])))
    assert sm[d.index(r)] >= sm[0] + fraction * (sm.max() - sm[0]) - 1e-9 * max(1.0, abs(sm.max()))


def _run(method: str, seed: int, curve: list[tuple[int, float, float]], env: str = "task") -> RunRecord:
    evals = [{"decision": str(d), "mean_return": str(r), "mean_energy": str(e), "success_rate": "0.0"}
             for d, r, e in curve]
    return RunRecord(name=f"{method}-s{seed}", method=method, algo=method.split("@")[0], env=env, seed=seed,
                     metrics=[], evals=evals, final=None, best=None)


def test_choose_budget_takes_the_latest_point_rounded_up_and_averages_seeds():
    a = _run("a", 0, [(10_000, -10.0, 100.0), (20_000, 0.0, 100.0), (30_000, 0.0, 100.0), (40_000, 0.0, 100.0)])
    # b: its return rises at 10k; its decisions settle at 30k (100, 100, 40, 40 unsmoothed) -> 30k, the latest
    b0 = _run("b", 0, [(10_000, 0.0, 100.0), (20_000, 0.0, 100.0), (30_000, 0.0, 40.0), (40_000, 0.0, 40.0)])
    # a second seed of b moves its mean curve: decisions 100, 100, 70, 40 -> settles only at 40k
    b1 = _run("b", 1, [(10_000, 0.0, 100.0), (20_000, 0.0, 100.0), (30_000, 0.0, 100.0), (40_000, 0.0, 40.0)])
    c = choose_budget([a, b0, _run("z", 0, [(10_000, 0.0, 1.0)], env="other")], "task", grid=25_000, window=1)
    assert c.points == {"a": {"return": 20_000, "decisions": 10_000}, "b": {"return": 10_000, "decisions": 30_000}}
    assert (c.budget, c.pilot, c.at_end, c.deciding) == (40_000, 40_000, False, ("b", "decisions"))  # 30k -> 50k, capped
    assert c.runs == {"a": 1, "b": 1}
    both = choose_budget([a, b0, b1], "task", grid=10_000, window=1)
    assert mean_curve([b0, b1], "mean_energy")[1].tolist() == [100.0, 100.0, 70.0, 40.0]
    assert both.points["b"]["decisions"] == 40_000 and both.at_end and both.runs["b"] == 2
    with pytest.raises(ValueError, match="env"):
        choose_budget([a], "elsewhere")
    with pytest.raises(ValueError, match="grid"):
        choose_budget([a], "task", grid=0)


def test_the_budget_block_is_written_from_the_summary(tmp_path):
    a = _run("a", 0, [(10_000, -10.0, 100.0), (20_000, 0.0, 100.0), (30_000, 0.0, 100.0)])
    summary = {"envs": {"task": {"methods": {"a": {}}, "budget": choose_budget([a], "task", window=1).to_dict()}}}
    table = budget_table(summary, "task")
    assert "| a | 1 | 20,000 (set the budget) | 10,000 |" in table and "**20,000 decisions**" in table
    assert "still moving" not in table and "whole length" not in table  # 20,000 of the curves' 30,000
    b = summary["envs"]["task"]["budget"]
    at_end = budget_table({"envs": {"task": {"budget": {**b, "budget": 30_000}}}}, "task")
    assert at_end.endswith("at most the 30,000 the curves reach; fraction 0.9, trailing mean over 1 evaluations), "
                           "the curves' whole length: they show nothing past it.")
    moving = budget_table({"envs": {"task": {"budget": {**b, "budget": 30_000, "at_end": True}}}}, "task")
    assert moving.endswith("some curve was still moving at the end.")
    assert budget_table({"envs": {"task": {"methods": {}}}}, "task").startswith("(no budget")
    import json

    (tmp_path / "summary.json").write_text(json.dumps(summary))
    page = tmp_path / "page.md"
    page.write_text("x\n<!-- b:begin -->\nold\n<!-- b:end -->\ny\n")
    update_readme(tmp_path / "summary.json", page, env="task", block="b", table="budget")
    assert page.read_text() == f"x\n<!-- b:begin -->\n{table}\n<!-- b:end -->\ny\n"
