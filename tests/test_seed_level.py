"""Seed-level inference and failure-aware metrics, each against a hand computation on made-up data."""

from __future__ import annotations

import itertools
import math

import numpy as np
import pytest

from lyap_rl import seed_level
from lyap_rl.report import lap_rate_after_first_lap, probability_of_improvement


def _exact_permutation_p(x, y):
    """Two-sided p of the difference of means by enumerating every split of the pooled values: twice the
    smaller one-sided p, capped at 1."""
    pooled, n = np.r_[x, y], len(x)
    obs = np.mean(x) - np.mean(y)
    ge = le = total = 0
    for idx in itertools.combinations(range(len(pooled)), n):
        mask = np.zeros(len(pooled), bool)
        mask[list(idx)] = True
        d = pooled[mask].mean() - pooled[~mask].mean()
        ge += d >= obs - 1e-9
        le += d <= obs + 1e-9
        total += 1
    return min(1.0, 2 * min(ge, le) / total)


@pytest.mark.parametrize("x, y", [([1.0, 2.0, 3.0, 4.0, 5.0], [3.0, 4.0, 5.0, 6.0, 7.0]),
                                  ([0.9, 1.0, 0.8, 1.0, 0.7], [0.1, 0.0, 0.2, 0.3, 0.0]),
                                  ([5.0, 1.0, 3.0], [2.0, 4.0, 6.0, 8.0])])
def test_permutation_p_and_difference_by_enumeration(x, y):
    r = seed_level.seed_difference(x, y)
    assert r.difference == pytest.approx(np.mean(x) - np.mean(y))
    assert r.exact and r.p_value == pytest.approx(_exact_permutation_p(np.array(x), np.array(y)), abs=1e-12)
    assert (r.n_x, r.n_y, r.excluded_x, r.excluded_y) == (len(x), len(y), 0, 0)
    assert r.ci[0] <= r.difference <= r.ci[1]


def test_the_bootstrap_interval_matches_a_hand_bootstrap():
    x, y = np.array([0.2, 0.5, 0.9, 1.0, 0.4]), np.array([0.1, 0.3, 0.2, 0.6, 0.0])
    r = seed_level.seed_difference(x, y, seed=3)
    rng = np.random.default_rng(11)  # an independent bootstrap: resample each method's seeds on their own
    d = [rng.choice(x, 5).mean() - rng.choice(y, 5).mean() for _ in range(40_000)]
    lo, hi = np.percentile(d, [2.5, 97.5])
    assert r.ci[0] == pytest.approx(lo, abs=0.02) and r.ci[1] == pytest.approx(hi, abs=0.02)
    assert seed_level.seed_difference(x, y, seed=3).ci == r.ci  # the seed fixes it


def test_missing_values_are_left_out_and_counted():
    r = seed_level.seed_difference([100.0, math.nan, 120.0], [90.0, 95.0, math.nan, math.nan])
    assert (r.n_x, r.n_y, r.excluded_x, r.excluded_y) == (2, 2, 1, 2)
    assert r.difference == pytest.approx(110.0 - 92.5)
    one = seed_level.seed_difference([1.0], [2.0, 3.0])
    assert math.isnan(one.p_value) and one.ci is None and one.difference == pytest.approx(-1.5)
    none = seed_level.seed_difference([math.nan], [1.0, 2.0])
    assert math.isnan(none.difference) and none.n_x == 0


def test_equal_values_give_p_one_and_a_point_interval():
    r = seed_level.seed_difference([2.0, 2.0, 2.0], [2.0, 2.0])
    assert r.p_value == 1.0 and r.ci == (0.0, 0.0) and r.difference == 0.0


def test_many_seeds_use_monte_carlo_relabellings():
    rng = np.random.default_rng(0)
    x, y = rng.normal(1, 1, 12), rng.normal(0, 1, 12)  # C(24, 12) = 2.7M > EXACT_LIMIT
    r = seed_level.seed_difference(x, y, resamples=5000)
    assert not r.exact and r.p_value == pytest.approx(_mc_p(x, y), abs=0.03)


def _mc_p(x, y, n=20_000):
    rng = np.random.default_rng(1)
    pooled, obs = np.r_[x, y], x.mean() - y.mean()
    d = np.array([(p := rng.permutation(pooled))[:len(x)].mean() - p[len(x):].mean() for _ in range(n)])
    return min(1.0, 2 * min((np.sum(d >= obs) + 1) / (n + 1), (np.sum(d <= obs) + 1) / (n + 1)))


def test_failures_count_as_the_worst_outcome_in_the_probability_of_improvement():
    # energy per lap (lower is better): the other method's seed 0 never lapped (NaN)
    ref = [100.0, 110.0, 120.0, 130.0, 140.0]
    other = [math.nan, 90.0, 95.0, 150.0, 160.0]
    # by hand, P(ref < other): vs the failure 5 wins; vs 90, 95: none; vs 150, 160: 5 each -> 15 / 25
    low = True
    p = probability_of_improvement(seed_level.with_failures_worst(ref, low), seed_level.with_failures_worst(other, low),
                                   low)
    assert p == pytest.approx(15 / 25)
    # dropping the failed seed instead (the old report) flatters the other method: 10 / 20
    assert probability_of_improvement(np.array(ref), np.array(other[1:]), low) == pytest.approx(10 / 20)
    # higher is better: a failure is -inf; two failures tie
    assert list(seed_level.with_failures_worst([1.0, math.nan], False)) == [1.0, -math.inf]
    both = probability_of_improvement(seed_level.with_failures_worst([math.nan], low),
                                      seed_level.with_failures_worst([math.nan], low), low)
    assert both == 0.5


@pytest.mark.parametrize("k, n", [(4, 5), (0, 10), (10, 10), (7, 10)])
def test_wilson_interval_by_the_formula(k, n):
    z = 1.959963984540054
    p = k / n
    centre = (p + z * z / (2 * n)) / (1 + z * z / n)
    half = z / (1 + z * z / n) * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    lo, hi = seed_level.wilson_interval(k, n)
    assert lo == pytest.approx(max(0.0, centre - half), abs=1e-9) and hi == pytest.approx(min(1.0, centre + half),
                                                                                           abs=1e-9)
    assert seed_level.wilson_interval(0, 0) is None


def test_mean_ci_counts_its_seeds():
    out = seed_level.mean_ci([0.5, math.nan, 0.7, 0.9])
    assert out["n"] == 3 and out["mean"] == pytest.approx(0.7) and 0.5 <= out["ci"][0] <= out["ci"][1] <= 0.9


# -- failure-aware per-run metrics ---------------------------------------------------------------------------

EPISODES = [{"success": True, "success_time": 30.2, "sim_time": 30.4, "energy": 150, "progress": 1.0},
            {"success": False, "success_time": math.nan, "sim_time": 12.0, "energy": 60, "progress": 0.4},
            {"success": True, "sim_time": 29.0, "energy": 140, "progress": 1.0}]  # stored before success_time


def test_time_to_finish_counts_a_failure_at_the_time_limit():
    assert seed_level.time_to_finish(EPISODES, 45.0) == pytest.approx((30.2 + 45.0 + 29.0) / 3)
    assert math.isnan(seed_level.time_to_finish([], 45.0))


def test_decisions_per_lap_of_progress():
    assert seed_level.decisions_per_progress(EPISODES) == pytest.approx((150 + 60 + 140) / 2.4)
    assert seed_level.decisions_per_progress([{**EPISODES[1], "progress": 0.0}]) == math.inf
    assert math.isnan(seed_level.decisions_per_progress([{**EPISODES[0], "progress": None}]))


def test_lap_rate_after_the_first_lap_by_hand():
    rows = [{"success_rate": r, "decision": str(i)} for i, r in enumerate(["0", "0", "0.33", "1", "0.67", "0"])]
    assert lap_rate_after_first_lap(rows) == pytest.approx((1 + 0.67 + 0) / 3)
    assert math.isnan(lap_rate_after_first_lap(rows[:2]))  # never lapped
    assert math.isnan(lap_rate_after_first_lap(rows[:3]))  # lapped only at the last evaluation


def test_the_report_gives_seed_level_inference_with_n_in_every_cell(tmp_path):
    from lyap_rl.report import build_report, write_report
    from lyap_rl.sweep import SweepConfig, run_sweep

    net = {"hidden": [16, 16], "batch_size": 32, "k_init": 50}
    cfg = {"algos": {"sac": net, "seac": net}, "envs": ["point_mass"], "seeds": [0, 1],
           "train": {"steps": 200, "eval_every": 100, "eval_episodes": 1, "checkpoint_every": 100},
           "evaluation": {"final_episodes": 2, "best_episodes": 2, "seed": 7}}
    run_sweep(SweepConfig.from_dict(cfg), tmp_path, backend="serial", echo=None)
    report = build_report(tmp_path, limit=False, reference="sac")
    e = report.summary["envs"]["point_mass"]
    t = e["seed_level"]["sac-seac"]
    for metric in ("success_rate", "mean_return", "time_to_finish"):
        assert t[metric]["n_x"] + t[metric]["excluded_x"] == 2 and t[metric]["n_y"] + t[metric]["excluded_y"] == 2
    # by hand from the stored per-seed returns
    ret = {a: [r.final["summary"]["mean_return"] for r in sorted(report.runs, key=lambda r: r.seed) if r.method == a]
           for a in ("sac", "seac")}
    assert t["mean_return"]["difference"] == pytest.approx(np.mean(ret["sac"]) - np.mean(ret["seac"]))
    m = e["methods"]["seac"]
    assert m["final"]["time_to_finish"]["seeds"] == 2 and m["final"]["success_rate"]["n"] == 2
    st = m["stability"]
    assert st["seeds"] == 2 and st["lap_rate_after_first_lap"]["n"] <= 2 and "final_success_wilson" in st
    text = write_report(report, figures=False).read_text()
    assert "Seed-level inference" in text and "| sac-seac | return |" in text
    assert "The paper's protocol, for comparison only" in text and "overstate the evidence" in text


def test_a_task_without_a_goal_is_reported_by_return_and_decisions(tmp_path):
    from lyap_rl.report import build_report, write_report
    from lyap_rl.sweep import SweepConfig, run_sweep

    net = {"hidden": [16, 16], "batch_size": 32, "k_init": 50}
    cfg = {"algos": {"sac": {**net, "fixed_rate_hz": 20.0}, "moseac": net}, "envs": ["gym:Pendulum-v1"],
           "seeds": [0, 1], "train": {"steps": 150, "eval_every": 75, "eval_episodes": 1, "checkpoint_every": 75},
           "evaluation": {"final_episodes": 1, "best_episodes": 2, "seed": 7}}
    run_sweep(SweepConfig.from_dict(cfg), tmp_path, backend="serial", echo=None)
    report = build_report(tmp_path, limit=False, reference="sac")
    text = write_report(report, figures=True).read_text()
    section = text.split("## gym:Pendulum-v1")[1]
    assert "No episode succeeded on this task" in section and "| method | seeds | policy | return |" in section
    # nothing that counts successes: no lap table, no stability table, no success rows, no episode-level t-tests
    for absent in ("lap rate", "success (lap) rate", "Training stability", "The paper's protocol"):
        assert absent not in section
    assert "| pair | return |" in section and "| sac-moseac | return |" in section
    assert "curves_gym_Pendulum-v1.png" in section and "pareto_gym_Pendulum-v1.png" in section
