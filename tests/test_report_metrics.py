"""lyap_rl.report.metrics.has_goal: which summaries are reported by their successes, on hand-made summaries."""

import math

from lyap_rl.report.metrics import has_goal


def method(final=(0.0, 0.0), best=(0.0, 0.0), train=(None, math.nan), evals=(math.nan, None), iqm_only=False):
    def rate(per_seed):
        return {"iqm": sorted(per_seed)[len(per_seed) // 2]} if iqm_only else {"iqm": 0.0, "per_seed": list(per_seed)}
    return {"final": {"success_rate": rate(final)}, "best": {"success_rate": rate(best)},
            "first_success_train": list(train), "first_success_eval": list(evals)}


def test_a_task_that_never_succeeds_has_no_goal():
    assert not has_goal({"methods": {"sac": method(), "moseac": method()}})
    assert not has_goal({"methods": {}})


def test_any_success_anywhere_makes_a_goal():
    # one seed of one method's best policy (the IQM over seeds is still 0)
    assert has_goal({"methods": {"sac": method(), "moseac": method(best=(0.0, 0.1))}})
    # a training episode, or a periodic evaluation, that succeeded once
    assert has_goal({"methods": {"sac": method(train=(None, 1200.0))}})
    assert has_goal({"methods": {"sac": method(evals=(5000.0, None))}})
    # a summary written before per-seed values were kept: its IQM
    assert has_goal({"methods": {"sac": method(final=(0.0, 0.9, 0.9), iqm_only=True)}})
    assert not has_goal({"methods": {"sac": method(final=(0.0, 0.0, 0.9), iqm_only=True)}})
