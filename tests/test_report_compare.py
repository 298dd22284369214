"""lyap_rl.report.compare: fixed policies on shared episodes, against hand computations."""

import math

import numpy as np
import pytest
from scipy import stats

from lyap_rl.evaluate import EpisodeStats, EvalResult
from lyap_rl.report import compare_policies, wilcoxon_p

NAN = float("nan")


def ep(energy, success, t):
    return EpisodeStats(ret=0.0, energy=energy, sim_time=t, success=success, progress=1.0,
                        success_time=t if success else NAN)


# reference: 4 successes; other: fails episode 2 (at the 10 s limit), slower elsewhere
REF = EvalResult([ep(10, True, 5.0), ep(12, True, 6.0), ep(11, True, 5.5), ep(9, True, 4.0)])
OTHER = EvalResult([ep(8, True, 5.5), ep(7, True, 6.5), ep(40, False, 10.0), ep(9, True, 4.0)])


def test_success_counts_and_wilson():
    c = compare_policies({"ref": REF, "other": OTHER}, "ref", time_limit=10.0)
    o = c.runs["other"]
    assert (o["successes"], o["episodes"], o["success_rate"]) == (3, 4, 0.75)
    # Wilson 95% for 3/4 by hand: (p + z^2/2n -+ z sqrt(p(1-p)/n + z^2/4n^2)) / (1 + z^2/n)
    z, n, p = stats.norm.ppf(0.975), 4, 0.75
    centre, half = p + z * z / (2 * n), z * math.sqrt(p * (1 - p) / n + z * z / (4 * n * n))
    lo, hi = (centre - half) / (1 + z * z / n), (centre + half) / (1 + z * z / n)
    assert o["success_wilson"] == pytest.approx((lo, hi), abs=1e-9)


def test_failure_counted_at_the_time_limit():
    c = compare_policies({"ref": REF, "other": OTHER}, "ref", time_limit=10.0)
    o = c.runs["other"]
    assert o["time_to_finish"] == pytest.approx((5.5 + 6.5 + 10.0 + 4.0) / 4)
    assert o["decisions_per_episode"] == pytest.approx((8 + 7 + 40 + 9) / 4)
    t = o["time_to_finish_vs_reference"]
    d = np.array([0.5, 0.5, 4.5, 0.0])  # other - ref, every episode
    assert t["n"] == 4 and t["df"] == 3 and t["mean_difference"] == pytest.approx(d.mean())
    assert t["t"] == pytest.approx(d.mean() / (d.std(ddof=1) / 2))
    assert t["p_value"] == pytest.approx(2 * stats.t.sf(abs(t["t"]), 3))


def test_per_success_figures_pair_only_episodes_both_succeeded():
    c = compare_policies({"ref": REF, "other": OTHER}, "ref", time_limit=10.0)
    o = c.runs["other"]
    assert o["energy"]["n"] == 3 and o["energy"]["mean"] == pytest.approx(8.0)
    e = o["energy_vs_reference"]
    assert e["n"] == 3 and e["mean_difference"] == pytest.approx(((8 - 10) + (7 - 12) + (9 - 9)) / 3)
    assert "energy_vs_reference" not in c.runs["ref"] and "time_to_finish_vs_reference" not in c.runs["ref"]


def test_wilcoxon_against_scipy_and_by_hand():
    # differences 1, 2, -3, 4, 5: ranks 1..5, W+ = 1 + 2 + 4 + 5 = 12, W- = 3; exact two-sided p = 2 P(W- <= 3)
    a, b = np.array([2.0, 4, 0, 8, 10]), np.array([1.0, 2, 3, 4, 5])
    # of the 2^5 sign patterns, those with the negative ranks summing to <= 3: {}, {1}, {2}, {3}, {1,2}
    assert wilcoxon_p(a, b) == pytest.approx(2 * 5 / 32)
    assert math.isnan(wilcoxon_p(a, a)) and math.isnan(wilcoxon_p(a[:1], b[:1]))


def test_table_states_n_and_the_reference():
    c = compare_policies({"ref": REF, "other": OTHER}, "ref", time_limit=10.0, seed=7)
    text = c.table()
    assert "3/4" in text and "(n=3)" in text and "(n=4)" in text
    assert c.to_dict()["seed"] == 7 and c.to_dict()["reference"] == "ref"


def test_bad_input_names_the_parameter():
    with pytest.raises(ValueError, match="reference"):
        compare_policies({"a": REF}, "b", time_limit=10.0)
    with pytest.raises(ValueError, match="time_limit"):
        compare_policies({"a": REF}, "a", time_limit=math.inf)
    with pytest.raises(ValueError, match="results"):
        compare_policies({"a": REF, "b": EvalResult(REF.episodes[:2])}, "a", time_limit=10.0)


def test_without_a_time_limit_the_time_to_finish_is_left_out():
    c = compare_policies({"ref": REF, "other": OTHER}, "ref", time_limit=None)
    o = c.runs["other"]
    assert "time_to_finish" not in o and "time_to_finish_vs_reference" not in o
    assert o["decisions_vs_reference"]["n"] == 4 and c.to_dict()["time_limit"] is None
    assert "3/4" in c.table()


def test_a_task_without_a_goal_is_compared_by_its_return():
    """No episode succeeds (Pendulum): the table leads with the return and its paired test (scipy's ttest_rel
    and wilcoxon, computed here) and prints no success columns; with a success they follow the return."""
    def free(ret, energy):
        return EpisodeStats(ret=ret, energy=energy, sim_time=10.0, success=False, progress=NAN)

    a = EvalResult([free(r, 200) for r in (-900.0, -850.0, -1200.0, -700.0, -1000.0)])
    b = EvalResult([free(r, 200) for r in (-300.0, -420.0, -380.0, -150.0, -600.0)])
    c = compare_policies({"a": a, "b": b}, "a", time_limit=None)
    t = c.runs["b"]["return_vs_reference"]
    ra, rb = np.array([e.ret for e in a.episodes]), np.array([e.ret for e in b.episodes])
    assert t["p_value"] == pytest.approx(stats.ttest_rel(rb, ra).pvalue, rel=1e-12)
    assert t["wilcoxon_p"] == pytest.approx(stats.wilcoxon(rb - ra).pvalue, rel=1e-12)
    assert c.runs["b"]["return"]["mean"] == pytest.approx(rb.mean()) and not c.has_goal
    header = c.table().splitlines()[0].split()
    assert header[:3] == ["run", "return", "p"] and "success" not in header
    with_goal = compare_policies({"ref": REF, "other": OTHER}, "ref", time_limit=10.0)
    assert with_goal.has_goal and with_goal.table().splitlines()[0].split()[:2] == ["run", "return"]
    assert "success" in with_goal.table().splitlines()[0]


def test_the_progress_bar_shows_alpha_m_and_success_only_where_they_mean_something():
    from lyap_rl.runlog import RunLog

    class Bar:
        def __init__(self):
            self.posts = []

        def set_postfix(self, refresh=False, **kw):
            self.posts.append(kw)

    row = {"return": -5.0, "alpha_m": NAN, "success": 0}
    import tempfile
    from pathlib import Path

    with tempfile.TemporaryDirectory() as tmp, RunLog(Path(tmp), 10, 0, False, 0, 0) as log:
        log.bar = Bar()
        from lyap_rl.runlog import METRIC_FIELDS

        full = {k: 0 for k in METRIC_FIELDS}
        log.episode({**full, **row})
        log.episode({**full, **row, "alpha_m": 1.25, "success": 1})
        log.episode({**full, **row, "alpha_m": 1.25})
        posts = log.bar.posts
        log.bar = None
    assert posts == [{"ret": "-5.00"}, {"ret": "-5.00", "alpha_m": "1.250", "success": 1},
                     {"ret": "-5.00", "alpha_m": "1.250", "success": 0}]
