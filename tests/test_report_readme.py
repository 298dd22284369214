"""lyap_rl.report.readme: a page's generated blocks filled from a summary."""

import json

import pytest

from lyap_rl.report import update_readme


def test_readme_block_is_filled_from_the_summary(tmp_path):
    summary = {"envs": {"racing": {"methods": {"moseac": {
        "seeds": [0, 1], "first_success_train": [10.0, 20.0], "first_success_eval": [15.0, 25.0],
        **{w: {m: {"iqm": 1.0, "iqm_ci": [0.5, 1.5], "n": 2} for m in
               ("success_rate", "energy_per_success", "time_per_success", "mean_return")} for w in ("final", "best")}}},
        "probability_of_improvement": {}, "episodes": {}}}, "missing": []}
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    readme = tmp_path / "README.md"
    readme.write_text("intro\n<!-- sweep-table:begin -->\nold\n<!-- sweep-table:end -->\nafter\n")
    update_readme(tmp_path / "summary.json", readme)
    text = readme.read_text()
    assert "old" not in text and "| moseac | 2 | final | 1.00 [0.50, 1.50] (n=2)" in text
    assert "time to finish" not in text  # a summary without the failure-aware figures gets no such columns
    assert text.startswith("intro\n") and text.endswith("after\n")
    from lyap_rl.report import headline_table

    summary["envs"]["racing"]["lap_time_limit"] = {"t_star": 20.0, "best_lap_over_t_star": {"moseac": 1.0 / 20.0}}
    table = headline_table(summary)
    assert "| lap-time limit T* (car model, casadi) | - | standing start | - | - | 20.00 | - |" in table
    assert "1.00 [0.50, 1.50] (n=2) = 0.05 T*" in table
    # the stability table into a second block, with a snapshot budget column
    m = summary["envs"]["racing"]["methods"]["moseac"]
    m["stability"] = {"final_success_seeds": 1, "seeds": 2, "stays_lapped": 0.75, "final_over_best_time": 1.04,
                      "value_ratio": 0.25}
    m["collapses"] = [2, 1]
    m["snapshots"] = {"40000": {"final_success_seeds": 2, "seeds": 2, "stays_lapped_from": 0.9}}
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    readme.write_text("<!-- stab:begin -->\n<!-- stab:end -->\n")
    update_readme(tmp_path / "summary.json", readme, block="stab", table="stability")
    text = readme.read_text()
    assert "at 40,000: laps >= 90%" in text and "stays lapped from 40,000" in text
    # a summary from before the Wilson intervals and the lap rate after the first lap: plain cells, no new column
    assert ("| moseac | 2 | 1.00 [0.50, 1.50] (n=2) | 1.00 [0.50, 1.50] (n=2) | 1 of 2 | 2 of 2 | 0.75 | 0.90 | 3 "
            "| 1.040 | 0.25 |") in text
    with pytest.raises(ValueError, match="no <!-- other:begin -->"):
        update_readme(tmp_path / "summary.json", readme, block="other")
