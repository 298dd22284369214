"""lyap_rl.report.aggregate: the statistics over seeds (IQM, bootstrap intervals, probability of improvement,
stability, snapshots, failure points) against hand computations."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lyap_rl.report import interval_estimates, iqm, probability_of_improvement


def test_iqm_by_hand():
    # 8 values: the middle 50% are the 3rd..6th smallest
    x = np.array([100.0, 1.0, 7.0, 3.0, 5.0, 4.0, -50.0, 6.0])
    assert iqm(x) == pytest.approx(np.mean([3.0, 4.0, 5.0, 6.0]))
    # 5 values: trim 25% = 1.25 values each side -> scipy.stats.trim_mean drops 1 each side
    assert iqm(np.array([0.0, 1.0, 2.0, 3.0, 10.0])) == pytest.approx(2.0)


def test_bootstrap_interval_against_numpy():
    rng = np.random.default_rng(0)
    x = rng.normal(size=10)
    est = interval_estimates({"a": x}, seed=1, reps=20_000)["a"]
    # independent percentile bootstrap of the IQM (resample the 10 runs with replacement)
    from scipy import stats

    boots = np.array([stats.trim_mean(rng.choice(x, size=10, replace=True), 0.25) for _ in range(20_000)])
    lo, hi = np.percentile(boots, [2.5, 97.5])
    assert est["iqm"] == pytest.approx(stats.trim_mean(x, 0.25))
    assert est["iqm_ci"][0] == pytest.approx(lo, abs=0.05) and est["iqm_ci"][1] == pytest.approx(hi, abs=0.05)
    assert est["median"] == pytest.approx(np.median(x))


def test_bootstrap_interval_follows_its_seed_alone():
    # rliable's stratified bootstrap resamples with numpy's global generator; the interval must not depend on
    # that generator's state, and computing it must leave that state as it found it
    x = {"a": np.array([29.9, 30.8, 28.9, 30.5, 29.2]), "b": np.array([27.0, 28.4, 28.1, 26.8])}
    seen = set()
    for outer in range(5):
        np.random.seed(outer)
        before = np.random.get_state()[1].copy()
        est = interval_estimates(x, seed=3, reps=500)
        assert np.array_equal(np.random.get_state()[1], before)
        seen.add(tuple(est["a"]["iqm_ci"] + est["b"]["iqm_ci"] + est["a"]["median_ci"]))
    assert len(seen) == 1
    # and another seed gives another resampling (500 resamples of 5 values: the bounds move)
    other = interval_estimates(x, seed=4, reps=500)
    assert tuple(other["a"]["iqm_ci"] + other["b"]["iqm_ci"] + other["a"]["median_ci"]) not in seen


def test_probability_of_improvement_by_hand():
    x, y = np.array([1.0, 2.0, 3.0]), np.array([2.0, 2.0, 0.0])
    # wins x_i > y_j: 1 > 0; 2 > 0; 3 > 2, 2, 0 -> 5; ties: 2 = 2 twice -> (5 + 2 / 2) / 9
    assert probability_of_improvement(x, y) == pytest.approx(6 / 9)
    # lower is better: x_i < y_j: 1 < 2 twice -> 2 wins, the same 2 ties -> (2 + 1) / 9
    assert probability_of_improvement(x, y, lower_is_better=True) == pytest.approx(3 / 9)


def test_failure_points_count_where_failed_final_episodes_ended():
    from lyap_rl.report import RunRecord, failure_points

    def run(seed, *episodes):
        final = {"episodes": [{"success": ok, "progress": p} for ok, p in episodes]}
        return RunRecord(f"r{seed}", "sac", "sac", "racing", seed, [], [], final, None)

    runs = [run(0, (False, 0.389), (True, 1.0), (False, 0.35)),  # 0.35 / 0.05 is 6.999...: still the 0.35 bin
            run(1, (False, 0.384), (False, float("nan")), (False, 0.61)),
            RunRecord("r2", "sac", "sac", "racing", 2, [], [], None, None)]  # a run without its evaluation
    assert failure_points(runs) == {"0.35": 3, "0.60": 1}
    assert list(failure_points(runs, width=0.1)) == ["0.30", "0.60"]
    assert failure_points([run(3, (True, 1.0))]) == {}


def test_stability_figures_by_hand():
    from lyap_rl.report import RunRecord, stability, stays_lapped

    rows = lambda *rates: [{"success_rate": str(x)} for x in rates]  # noqa: E731
    assert stays_lapped(rows(0, 0, 0.33, 1, 1, 0.67, 1)) == pytest.approx(3 / 4)  # after the first lap: 1,1,.67,1
    assert math.isnan(stays_lapped(rows(0, 0))) and math.isnan(stays_lapped(rows(0, 1)))
    timed = [{"decision": str(2500 * (i + 1)), "success_rate": str(x)} for i, x in enumerate((0, 1, 0, 1, 0.67, 1))]
    assert stays_lapped(timed, start=10_000) == pytest.approx(2 / 3)  # decisions 10k, 12.5k, 15k: 1, .67, 1
    assert stays_lapped(timed, start=5_000) == pytest.approx(2 / 4)  # the first lap (5k) itself is not counted
    assert math.isnan(stays_lapped(timed, start=20_000))
    runs = [RunRecord(f"r{i}", "moseac", "moseac", "racing", i, [], rows(*ev), {"summary": {"success_rate": fin}}, None)
            for i, (fin, ev) in enumerate([(1.0, (0, 1, 1)), (0.9, (1, 0)), (0.0, (0, 0))])]
    st_ = stability(runs)
    assert st_["final_success_seeds"] == 2 and st_["seeds"] == 3 and st_["stays_lapped"] == pytest.approx(0.5)
    assert st_["value_ratio"] is None  # logs without the critic columns
    # per-episode lap rate after the first lap: 1 (run 0), 0 (run 1), never lapped counted 0 (run 2)
    assert st_["lap_rate_after_first_lap"]["mean"] == pytest.approx(1 / 3) and st_["lap_rate_after_first_lap"]["n"] == 3
    assert st_["never_lapped_in_training"] == 1 and st_["stays_lapped_seeds"] == 2
    lo, hi = st_["final_success_wilson"]  # 2 of 3, by the Wilson formula
    z = 1.959963984540054
    c, h = (2 / 3 + z * z / 6) / (1 + z * z / 3), z / (1 + z * z / 3) * math.sqrt(2 / 9 / 3 + z * z / 36)
    assert (lo, hi) == (pytest.approx(c - h), pytest.approx(c + h))
    # value ratios 0.5, 2.0 and NaN (G <= 0): the median of the two that exist
    logs = [[{"decision": "10", "q_start": str(q), "discounted_return": str(g)}] for q, g in [(1, 2), (4, 2), (1, 0)]]
    for r, m in zip(runs, logs):
        r.metrics = m
    st_ = stability(runs)
    assert st_["value_ratio"] == pytest.approx(1.25) and st_["value_ratio_per_seed"] == pytest.approx([0.5, 2.0])


def test_paired_with_actor_counts_both_from_the_later_first_lap():
    from lyap_rl.report import RunRecord, paired_with_actor

    def rec(seed, *rates):
        rows = [{"decision": str(2500 * (i + 1)), "success_rate": str(x)} for i, x in enumerate(rates)]
        return RunRecord(f"r{seed}", "m", "sac", "racing", seed, [], rows, None, None)

    # seed 0: the actor laps first at 2.5k, the average at 5k, so both count from 7.5k on: 1, 1, .67 / 1, .67, .67
    # seed 1: neither laps (left out); seed 2: both from 2.5k: 1, 1 / 0, 1
    avg = [rec(0, 0, 1, 1, 1, 0.67), rec(1, 0, 0), rec(2, 1, 1, 1)]
    act = [rec(0, 1, 0.33, 1, 0.67, 0.67), rec(1, 0, 0), rec(2, 1, 0, 1)]
    p = paired_with_actor(avg, act)
    assert p["seeds"] == [0, 2] and p["start"] == [5000, 2500]
    assert p["stays_lapped_average"] == pytest.approx([2 / 3, 1.0]) and p["stays_lapped_actor"] == pytest.approx([1 / 3, 0.5])
    assert p["mean_average"] == pytest.approx(5 / 6) and p["mean_actor"] == pytest.approx(5 / 12)
    assert paired_with_actor(avg, []) is None
    from lyap_rl.report import paired_table

    summary = {"envs": {"racing": {"methods": {"m": {"paired_with_actor": p}, "m~actor": {}}}}}
    assert paired_table(summary).splitlines()[2] == "| m | 2 | 0.83 | 0.42 | 0: 0.67 / 0.33, 2: 1.00 / 0.50 |"


def test_snapshot_table_by_hand():
    """Per budget: seeds whose snapshot laps >= 90%, the IQM of the snapshot lap rates, and stays lapped from
    that budget on (mean over seeds)."""
    from lyap_rl.report import RunRecord, snapshot_table

    def ev(*rates):
        return [{"decision": str(10_000 * (i + 1)), "success_rate": str(x)} for i, x in enumerate(rates)]

    def snap(rate):
        return {"summary": {"success_rate": rate, "energy_per_success": 100.0, "time_per_success": 30.0}}

    runs = [RunRecord("a", "m", "moseac", "racing", 0, [], ev(0, 1, 0.67, 1, 1, 1), None, None, {40_000: snap(1.0)}),
            RunRecord("b", "m", "moseac", "racing", 1, [], ev(1, 1, 1, 0.33, 0, 1), None, None, {40_000: snap(0.8)}),
            RunRecord("c", "m", "moseac", "racing", 2, [], ev(0, 0, 0, 0, 0, 0), None, None, {40_000: snap(0.0)})]
    t = snapshot_table(runs)[40_000]
    assert t["final_success_seeds"] == 1 and t["seeds"] == 3
    # from 40k: seed 0 laps at 40k, 50k, 60k (1.0); seed 1 at 60k only of 40k-60k (1/3); seed 2 never lapped
    assert t["stays_lapped_from"] == pytest.approx((1.0 + 1 / 3) / 2)
    assert t["stays_lapped_from_per_seed"] == pytest.approx([1.0, 1 / 3])


@settings(max_examples=300, deadline=None)
@given(st.lists(st.floats(-1e9, 1e9, allow_nan=False), min_size=1, max_size=40))
def test_the_bootstraps_statistic_is_rliables_iqm_and_numpys_median_bit_for_bit(values):
    from rliable import metrics

    from lyap_rl.report.aggregate import iqm_and_median

    x = np.array(values).reshape(-1, 1)  # a bootstrap resample as rliable hands it over: (runs, 1 task)
    got = iqm_and_median(x)
    assert got[0] == metrics.aggregate_iqm(x) and got[1] == np.median(x)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.tuples(st.floats(-1e6, 1e6, allow_nan=False, allow_infinity=False), st.integers(1, 8)),
                min_size=1, max_size=4), st.integers(0, 3))
def test_constant_samples_take_the_exact_path_bit_for_bit_as_the_bootstrap(methods, seed):
    """Where every method's values are one constant each, the estimates are the bootstrap's (rliable's
    stratified bootstrap run here on the same samples), bit for bit: every resample is the sample."""
    import warnings

    from rliable import library as rly

    from lyap_rl.report.aggregate import iqm_and_median

    scores = {f"m{i}": np.full(n, c) for i, (c, n) in enumerate(methods)}
    got = interval_estimates(scores, seed=seed, reps=50)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore", FutureWarning)
        point, ci = rly.get_interval_estimates({k: v.reshape(-1, 1) for k, v in scores.items()}, iqm_and_median,
                                               reps=50, random_state=np.random.RandomState(seed))
    for k in scores:
        assert got[k]["n"] == len(scores[k])
        assert [got[k]["iqm"], got[k]["median"]] == [float(point[k][0]), float(point[k][1])]
        assert got[k]["iqm_ci"] == [float(ci[k][0, 0]), float(ci[k][1, 0])]
        assert got[k]["median_ci"] == [float(ci[k][0, 1]), float(ci[k][1, 1])]
