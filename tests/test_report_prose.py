"""lyap_rl.report.prose: the generated reading, on a made-up summary, against hand-stated figures and rules."""

import itertools
import json
import math
from pathlib import Path

import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lyap_rl.report import reading, smallest_exact_p
from lyap_rl.report.prose import _verdict


def cell(iqm, lo, hi, n):
    return {"iqm": iqm, "iqm_ci": [lo, hi], "n": n}


def method(rate, energy, time, k, seeds):
    return {"final": {"success_rate": cell(rate, rate, rate, seeds), "energy_per_success": cell(energy, energy - 5, energy + 5, seeds),
                      "time_per_success": cell(time, time - 1, time + 1, seeds)},
            "stability": {"final_success_seeds": k, "seeds": seeds, "final_success_wilson": [0.2, 0.9], "threshold": 0.9}}


def seed_test(diff, lo, hi, p, n=5):
    return {"difference": diff, "ci": [lo, hi], "p_value": p, "exact": True, "n_x": n, "n_y": n}


SUMMARY = {"reference": "moseac", "envs": {"racing": {
    "methods": {"moseac": method(1.0, 160.0, 30.0, 5, 5), "seac": method(0.9, 140.0, 27.0, 4, 5),
                "sac": method(0.8, 640.0, 31.0, 2, 5)},
    "seed_level": {"moseac-seac": {"energy_per_success": seed_test(20.0, 5.0, 35.0, 0.008),
                                   "success_rate": seed_test(0.1, 0.02, 0.2, 0.17)},
                   "moseac-sac": {"time_per_success": seed_test(-1.0, -3.0, 1.5, 0.5)}}}}}


def test_the_reading_states_the_summary_with_its_n():
    text = reading(SUMMARY)
    assert "**seac**: 0.90 [0.90, 0.90] lap rate (n=5); 4 of 5 seeds at >= 90%" in text
    assert "140.0 [135.0, 145.0] decisions per lap (n=5)" in text
    # decisions per lap against the fixed-rate method: 160 / 640 and 140 / 640
    assert "relative to sac (ratio of the IQMs): moseac 0.25x, seac 0.22x." in text
    # Benjamini-Hochberg over the family's three tests (0.008, 0.17, 0.5): q = 3 * 0.008 / 1 = 0.024, by hand
    assert "+20.00 [5.00, 35.00] decisions per lap, p = 0.008, q = 0.024 (5 vs 5 seeds): seac better" in text
    assert "adjusted by Benjamini-Hochberg over the 3 tests below (q)" in text
    assert "(5 vs 5 seeds): the interval excludes 0 (moseac ahead) but the test does not reject" in text
    assert "-1.00 [-3.00, 1.50] s per lap, p = 0.5, q = 0.5 (5 vs 5 seeds): no difference shown" in text
    assert "p = 0.0079 for 5 vs 5 seeds" in text
    assert reading(SUMMARY, env="point_mass") == "(no point_mass runs)"


@pytest.mark.parametrize("metric, ci, p, want", [
    ("energy_per_success", [1, 2], 0.01, "b better"),       # lower is better, the reference higher
    ("energy_per_success", [-2, -1], 0.01, "a better"),
    ("success_rate", [1, 2], 0.01, "a better"),             # higher is better
    ("success_rate", [-2, -1], 0.01, "b better"),
    ("success_rate", [-1, 2], 0.5, "no difference shown"),
    ("success_rate", [-1, 2], 0.01, "the test rejects but the interval includes 0"),
    ("success_rate", [1, 2], 0.2, "the interval excludes 0 (a ahead) but the test does not reject"),
    ("success_rate", None, 0.2, "not tested"),
    ("mean_energy", [-30, -10], 0.01, "a fewer"),           # by direction only: an early end has fewer decisions
    ("mean_energy", [10, 30], 0.2, "the interval excludes 0 (b fewer) but the test does not reject"),
])
def test_one_rule_turns_a_difference_into_words(metric, ci, p, want):
    assert _verdict(metric, {"ci": ci, "p_value": p}, "a", "b") == want


@pytest.mark.parametrize("n_x, n_y", [(5, 5), (5, 3), (4, 2), (3, 3)])
def test_smallest_exact_p_by_enumeration(n_x, n_y):
    # values 0..n-1 for x above every y: the most extreme split; count relabellings at least as extreme
    data = list(range(n_x + n_y))
    obs = abs(sum(data[n_y:]) / n_x - sum(data[:n_y]) / n_y)
    extreme = sum(abs(sum(data[i] for i in c) / n_x - (sum(data) - sum(data[i] for i in c)) / n_y) >= obs - 1e-12
                  for c in itertools.combinations(range(n_x + n_y), n_x))
    assert smallest_exact_p(n_x, n_y) == pytest.approx(extreme / math.comb(n_x + n_y, n_x))


def test_a_task_without_successes_is_read_by_return_and_decisions():
    def m(ret, energy):
        return {"final": {"success_rate": cell(0.0, 0.0, 0.0, 3), "energy_per_success": {"iqm": None, "n": 0},
                          "time_per_success": {"iqm": None, "n": 0}, "mean_return": cell(ret, ret - 1, ret + 1, 3),
                          "mean_energy": cell(energy, energy - 2, energy + 2, 3)},
                "stability": {"final_success_seeds": 0, "seeds": 3, "final_success_wilson": [0.0, 0.56], "threshold": 0.9}}
    summary = {"reference": "moseac", "envs": {"gym:Pendulum-v1": {
        "methods": {"moseac": m(-140.0, 150.0), "sac": m(-120.0, 200.0)},
        "seed_level": {"moseac-sac": {"success_rate": seed_test(0.0, 0.0, 0.0, 1.0, 3),
                                      "mean_energy": seed_test(-50.0, -60.0, -40.0, 0.1, 3)}}}}}
    text = reading(summary, "gym:Pendulum-v1")
    assert "success rate" not in text and "seeds at >=" not in text
    assert "**moseac**: -140.0 [-141.0, -139.0] return (n=3); 150.0 [148.0, 152.0] decisions per episode (n=3)." in text
    assert "Decisions per episode relative to sac (ratio of the IQMs): moseac 0.75x." in text
    assert "-50.00 [-60.00, -40.00] decisions per episode, p = 0.1, q = 0.1 (3 vs 3 seeds): the interval excludes 0 " \
           "(moseac fewer) but the test does not reject" in text


def _task(energy: float, ret_diff, dec_diff, time_diff, poi: float = 0.2):
    """A method of a task without a goal and its tests against sac (sac minus it): (difference, lo, hi, p)."""
    return ({"final": {"mean_energy": cell(energy, energy, energy, 5)}},
            {"mean_return": seed_test(*ret_diff), "mean_energy": seed_test(*dec_diff),
             "mean_sim_time": seed_test(*time_diff)}, {"mean_return": poi})


def _verdict_cases() -> tuple[dict, dict]:
    """Made-up methods of one task against sac, each for one rule of the verdict: (summary, cases)."""
    none = (0.0, -0.1, 0.1, 1.0)
    cases = {  # method -> (decisions per episode, sac minus it in return, in decisions, in simulated time)
        "saver": _task(50.0, (1.0, -4.0, 6.0, 0.6), (150.0, 120.0, 170.0, 0.008), none, poi=0.3),
        "costly": _task(50.0, (30.0, 10.0, 50.0, 0.008), (150.0, 120.0, 170.0, 0.008), none),
        "better": _task(100.0, (-30.0, -50.0, -10.0, 0.016), (100.0, 80.0, 120.0, 0.008), none),
        "busy": _task(400.0, (0.0, -1.0, 1.0, 0.9), (-200.0, -250.0, -150.0, 0.008), none),
        # the interval excludes 0 but p = 0.1: not shown
        "unsure": _task(150.0, (0.0, -1.0, 1.0, 0.9), (50.0, 10.0, 90.0, 0.1), none),
        "faller": _task(20.0, (300.0, 200.0, 400.0, 0.008), (180.0, 150.0, 190.0, 0.008), (5.0, 4.0, 6.0, 0.008)),
        "survivor": _task(300.0, (-300.0, -400.0, -200.0, 0.008), (-100.0, -150.0, -50.0, 0.008),
                          (-5.0, -6.0, -4.0, 0.008)),
        # shown, but 0.68 of sac's 200 decisions: the verdict gives the size
        "thrifty": _task(199.3, (1.0, -4.0, 6.0, 0.6), (0.68, 0.36, 1.24, 0.008), none),
    }
    summary = {"reference": "sac", "envs": {"task": {
        "methods": {"sac": {"final": {"mean_energy": {**cell(200.0, 200.0, 200.0, 5), "per_seed": [200.0] * 5}}},
                    **{m: c[0] for m, c in cases.items()}},
        "seed_level": {f"sac-{m}": c[1] for m, c in cases.items()},
        "probability_of_improvement": {f"sac>{m}": c[2] for m, c in cases.items()}}}}
    return summary, cases


def test_the_verdicts_against_the_fixed_rate_follow_the_readings_rule():
    from lyap_rl.report import verdict_table

    summary, cases = _verdict_cases()
    rows = {line.split(" | ")[0][2:]: line for line in verdict_table(summary, "task").splitlines()[2:]}
    # decisions per episode over sac's 200; return as the method minus sac; P(method > sac) = 1 - P(sac > method);
    # a shown difference in decisions as a share of sac's mean of 200 over its seeds (150 / 200 = 75%)
    assert rows["saver"] == ("| saver | 5 vs 5 | 0.25x | -1.0 [-6.0, +4.0] | 0.70 | saves 75% of decisions, return "
                             "not shown to differ |")
    assert rows["costly"].endswith("| saves 75% of decisions, lower return |")
    assert rows["better"].endswith("| 0.50x | +30.0 [+10.0, +50.0] | 0.80 | saves 50% of decisions, higher return |")
    assert rows["busy"].endswith("| 2.00x | +0.0 [-1.0, +1.0] | 0.80 | 100% more decisions, return not shown to "
                                 "differ |")
    assert rows["unsure"].endswith("| no saving shown, return not shown to differ |")
    assert rows["faller"].endswith("| shorter episodes (it fails earlier): 90% fewer decisions, lower return |")
    assert rows["survivor"].endswith("| longer episodes (sac fails earlier): 50% more decisions, higher return |")
    assert rows["thrifty"].endswith("| 1.00x | -1.0 [-6.0, +4.0] | 0.80 | saves 0.34% of decisions, return not shown "
                                    "to differ |")
    # a summary without the reference's per-seed values: the verdict without the size
    bare = {**summary, "envs": {"task": {**summary["envs"]["task"], "methods": {
        **summary["envs"]["task"]["methods"], "sac": {"final": {"mean_energy": cell(200.0, 200.0, 200.0, 5)}}}}}}
    assert "| saves decisions, lower return |" in verdict_table(bare, "task")
    # one seed each: nothing is tested
    one = {"reference": "sac", "envs": {"task": {
        "methods": summary["envs"]["task"]["methods"],
        "seed_level": {"sac-saver": {k: {**v, "ci": None, "p_value": None, "n_x": 1, "n_y": 1}
                                     for k, v in cases["saver"][1].items()}}}}}
    assert verdict_table(one, "task").splitlines()[2].endswith("| - | not tested (1 vs 1 seeds) |")
    assert "--reference sac" in verdict_table({**summary, "reference": "moseac"}, "task")
    # a task whose sac runs are not in (yet)
    without = {"reference": "sac", "envs": {"task": {"methods": {"saver": cases["saver"][0]}, "seed_level": {}}}}
    assert verdict_table(without, "task") == "(no sac runs on task: nothing to compare with)"


def test_benjamini_hochberg_by_hand_and_a_verdict_it_withdraws():
    from lyap_rl.report import verdict_table
    from lyap_rl.report.prose import adjusted_p

    summary, cases = _verdict_cases()
    q = adjusted_p(summary["envs"]["task"]["seed_level"], ("mean_return", "mean_energy", "mean_sim_time"))
    # 24 tests: twelve p = 0.008 (q = 24 * 0.008 / 12), one 0.016 (24 * 0.016 / 13), one 0.1 (24 * 0.1 / 14),
    # two 0.6 (24 * 0.6 / 16), two 0.9 (24 * 0.9 / 18 > the 1.0s' 24 * 1 / 24), six 1.0
    assert len(q) == 24
    assert q[("sac-costly", "mean_energy")] == pytest.approx(0.016)
    assert q[("sac-better", "mean_return")] == pytest.approx(24 * 0.016 / 13)
    assert q[("sac-unsure", "mean_energy")] == pytest.approx(24 * 0.1 / 14)
    assert q[("sac-saver", "mean_return")] == pytest.approx(24 * 0.6 / 16)
    assert q[("sac-busy", "mean_return")] == pytest.approx(1.0) and q[("sac-saver", "mean_sim_time")] == 1.0
    # one difference at p = 0.02 among 15 tests of one task: shown alone, withdrawn by the family (q = 0.3)
    lone = _task(50.0, (0.0, -1.0, 1.0, 0.9), (150.0, 120.0, 170.0, 0.02), (0.0, -0.1, 0.1, 0.5))
    others = {f"m{i}": _task(200.0, (0.0, -1.0, 1.0, 0.5), (0.0, -1.0, 1.0, 0.5), (0.0, -0.1, 0.1, 0.5))
              for i in range(4)}
    family = {"reference": "sac", "envs": {"task": {
        "methods": {"sac": summary["envs"]["task"]["methods"]["sac"], "lone": lone[0],
                    **{k: v[0] for k, v in others.items()}},
        "seed_level": {"sac-lone": lone[1], **{f"sac-{k}": v[1] for k, v in others.items()}}}}}
    assert "| lone | 5 vs 5 | 0.25x |" in verdict_table(family, "task")
    assert verdict_table(family, "task").splitlines()[2].endswith("| no saving shown, return not shown to differ |")
    single = {"reference": "sac", "envs": {"task": {**family["envs"]["task"], "seed_level": {"sac-lone": lone[1]}}}}
    # alone (3 tests: 0.02 -> q = 0.06) it is not shown either; with a p of 0.01 (q = 0.03) it is
    assert verdict_table(single, "task").splitlines()[2].endswith("| no saving shown, return not shown to differ |")
    sure = _task(50.0, (0.0, -1.0, 1.0, 0.9), (150.0, 120.0, 170.0, 0.01), (0.0, -0.1, 0.1, 0.5))
    single["envs"]["task"]["seed_level"] = {"sac-lone": sure[1]}
    assert verdict_table(single, "task").splitlines()[2].endswith("| saves 75% of decisions, return not shown to "
                                                                  "differ |")


def test_the_overview_gives_each_tasks_verdicts_in_one_table(tmp_path):
    from lyap_rl.report import overview_table, update_readme

    summary, cases = _verdict_cases()
    task = summary["envs"]["task"]
    # a second task: only two of the methods ran, and its sac runs are not in
    other = {"methods": {"saver": cases["saver"][0], "busy": cases["busy"][0]}, "seed_level": {}}
    # a third: sac and one method, one seed each
    single = {"methods": {"sac": task["methods"]["sac"], "saver": cases["saver"][0]},
              "seed_level": {"sac-saver": {k: {**v, "ci": None, "p_value": None, "n_x": 1, "n_y": 1}
                                           for k, v in cases["saver"][1].items()}}}
    both = {**summary, "envs": {"task": task, "other": other, "single": single}}
    lines = overview_table(both, "all").splitlines()
    assert lines[0] == "| method (against sac) | `task` | `other` | `single` |"
    rows = {(c := line[2:-2].split(" | "))[0]: c[1:] for line in lines[2:]}
    assert list(rows) == list(cases)  # every method with a verdict somewhere, in the summary's order
    # the cells are the verdict table's ratio and words (hand-stated there), with the seeds compared
    assert rows["saver"] == ["0.25x: saves 75% of decisions, return not shown to differ (5 vs 5)", "-",
                             "0.25x: not tested (1 vs 1 seeds)"]
    assert rows["faller"][0] == "0.10x: shorter episodes (it fails earlier): 90% fewer decisions, lower return (5 vs 5)"
    assert rows["busy"][:2] == ["2.00x: 100% more decisions, return not shown to differ (5 vs 5)", "-"]
    # a chosen list of tasks, in the order given
    assert overview_table(both, "single, task").splitlines()[0] == "| method (against sac) | `single` | `task` |"
    with pytest.raises(ValueError, match=r"env must be 'all' or a comma-separated list .* got 'nowhere'"):
        overview_table(both, "nowhere")
    assert "--reference sac" in overview_table({**both, "reference": "moseac"}, "all")
    # a page's block, filled from a summary file (lyap-rl report --table overview --env task,other)
    (tmp_path / "summary.json").write_text(json.dumps(both))
    page = tmp_path / "page.md"
    page.write_text("text\n<!-- o:begin -->\nold\n<!-- o:end -->\nmore\n")
    update_readme(tmp_path / "summary.json", page, env="task,other", block="o", table="overview")
    assert page.read_text() == f"text\n<!-- o:begin -->\n{overview_table(both, 'task,other')}\n<!-- o:end -->\nmore\n"


@settings(max_examples=200, deadline=None)
@given(k=st.integers(1, 1000), n=st.integers(1, 10_000))
def test_a_sum_of_holds_is_compared_at_a_microsecond(k, n):
    from lyap_rl.report.metrics import at_resolution

    # n holds of k ms summed one by one, as an episode's clock sums them, against the exact n k / 1000 s
    total = 0.0
    for _ in range(n):
        total += k / 1000
    assert at_resolution("mean_sim_time", total) == (n * k) / 1000
    assert at_resolution("mean_return", total) == total  # only figures in seconds are rounded


@given(x=st.floats(0.0, 1e4), gap=st.floats(2e-6, 1e3))
def test_a_real_difference_in_seconds_survives_the_resolution(x, gap):
    from lyap_rl.report.metrics import at_resolution

    assert at_resolution("time_to_finish", x + gap) > at_resolution("time_to_finish", x)


def test_episodes_of_equal_length_are_not_told_apart_by_float_rounding(tmp_path):
    """cartpole-swingup's episodes last 10 s for every method; SAC's 1,000 holds of 0.01 s sum to
    9.999999999999831, SEAC's to about 9.99999999999998 (the committed records): at the report's resolution
    the lengths are equal, so the verdict reads the saving as a saving, not as SAC failing earlier."""
    from lyap_rl.report import build_report, verdict_table

    records = Path(__file__).resolve().parents[1] / "examples" / "results" / "beyond"
    report = build_report(tmp_path, include=[records], methods=["sac", "seac"], seeds=[0, 1, 2, 3], limit=False,
                          reference="sac")
    env = "dmc:cartpole-swingup"
    raw = {r.method: r.final["summary"]["mean_sim_time"] for r in report.runs if r.env == env and r.seed == 1}
    assert raw["sac"] != raw["seac"] and abs(raw["sac"] - raw["seac"]) < 1e-12  # the rounding, in the records
    t = report.summary["envs"][env]["seed_level"]["sac-seac"]["mean_sim_time"]
    assert t["difference"] == 0.0 and t["ci"] == [0.0, 0.0] and t["p_value"] == 1.0
    row = verdict_table(report.summary, env).splitlines()[2]
    assert row.startswith("| seac | 4 vs 4 |") and "saves 90% of decisions" in row and "fails earlier" not in row
    # report.md opens with every task's verdicts in one table, before the tasks' own sections
    from lyap_rl.report import overview_table, write_report

    text = write_report(report, figures=False).read_text()
    head, first_task = text.split("## Every task against the fixed rate (sac)")[1], text.index("## dmc:cartpole")
    assert overview_table(report.summary, "all") in head and text.index("## Every task") < first_task
    assert "| seac | 0.10x: saves 90% of decisions, higher return (4 vs 4) |" in head


def test_the_reading_and_the_verdict_give_one_test_one_q():
    """Against the fixed rate the reading's family is the verdict table's (return, decisions and simulated time of
    every method): each test reads with the same q in both, so the two never disagree on a verdict (the five-task
    study's cartpole summary, where MOSEAC's return test has p = 0.04)."""
    import json
    import re
    from pathlib import Path

    from lyap_rl.report import reading, verdict_table
    from lyap_rl.report.prose import VERDICT_METRICS, adjusted_p

    env = "dmc:cartpole-swingup"
    summary = json.loads((Path(__file__).resolve().parents[1] / "examples/results/beyond/summary.json").read_text())
    q = adjusted_p(summary["envs"][env]["seed_level"], VERDICT_METRICS)
    text = reading(summary, env)
    assert f"over the task's {len(q)} tests (those below and each method's simulated time" in text
    for line in (x for x in text.splitlines() if x.startswith("- sac vs **")):
        other = line.split("**")[1]
        shown = re.search(r"in return, p = [^,]+, q = ([0-9.e-]+)", line).group(1)
        assert float(shown) == pytest.approx(q[(f"sac-{other}", "mean_return")], rel=0.05)
        row = next(r for r in verdict_table(summary, env).splitlines() if r.startswith(f"| {other} |"))
        assert ("higher return" in row) == (f"{other} better" in line.split("in return")[1].split(";")[0])
