"""lyap_rl.report.prose: the generated reading, on a made-up summary, against hand-stated figures and rules."""

import itertools
import math

import pytest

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
    assert "+20.00 [5.00, 35.00] decisions per lap, p = 0.008 (5 vs 5 seeds): seac better" in text
    assert "(5 vs 5 seeds): the interval excludes 0 (moseac ahead) but the test does not reject" in text
    assert "-1.00 [-3.00, 1.50] s per lap, p = 0.5 (5 vs 5 seeds): no difference shown" in text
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
    assert "-50.00 [-60.00, -40.00] decisions per episode, p = 0.1 (3 vs 3 seeds): the interval excludes 0 " \
           "(moseac fewer) but the test does not reject" in text
