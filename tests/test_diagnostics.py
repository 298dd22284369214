"""Collapse detection and precursor windows of lyap_rl.diagnostics, against hand-made logs."""

import math

import pytest

from lyap_rl.diagnostics import Collapse, collapses, plot_diagnostics, precursors, value_ratio, window_mean


def _evals(*rates, step=100):
    return [{"decision": str(step * (i + 1)), "success_rate": str(r)} for i, r in enumerate(rates)]


def test_collapses_start_after_the_first_all_success_evaluation():
    # zeros before the first full success are learning, not a collapse; partial successes end a collapse
    ev = _evals(0, 0, 0.5, 1, 0, 0, 0.33, 1, 0)
    assert collapses(ev) == [Collapse(500, 600), Collapse(900, 900)]
    assert collapses(_evals(0, 0.5, 0)) == []
    assert collapses(_evals(1, 1, 0.67)) == []


def test_window_means_and_precursors_by_hand():
    metrics = [{"decision": str(d), "q_mean": str(q), "success": str(s)}
               for d, q, s in [(50, 1.0, 1), (150, 3.0, 1), (250, "nan", 0), (350, 5.0, 0), (450, 7.0, 0)]]
    assert window_mean(metrics, "q_mean", 0, 200) == pytest.approx(2.0)
    assert window_mean(metrics, "q_mean", 200, 300) != window_mean(metrics, "q_mean", 200, 300)  # only NaN: NaN
    ev = _evals(1, 1, 0, 0.5)  # one collapse: the evaluation at 300
    (p,) = precursors(metrics, ev, window=100)
    assert (p["start"], p["end"]) == (300, 300)
    assert p["q_mean"]["earlier"] == pytest.approx(3.0)  # episodes ending in (100, 200]
    assert math.isnan(p["q_mean"]["before"])  # (200, 300]: the NaN row only
    assert p["q_mean"]["during"] == pytest.approx(5.0)  # (300, 400]: to the evaluation after the collapse
    assert p["success"]["during"] == 0.0


def test_plot_diagnostics_writes_a_png(tmp_path):
    keys = ("q_mean", "td_abs", "q_start", "discounted_return", "act_saturation", "dur_saturation", "mean_duration",
            "entropy", "temperature", "critic_loss", "success")
    metrics = [{"decision": str(d), **{k: str(0.01 * d) for k in keys}} for d in range(10, 400, 10)]
    path = plot_diagnostics([("s0", metrics, _evals(1, 0, 1))], tmp_path / "d.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    # logs written before the diagnostics existed have nothing to plot
    assert plot_diagnostics([("old", [{"decision": "1", "return": "0"}], [])], tmp_path / "e.png") is None


def test_value_ratio_is_the_mean_start_value_over_the_mean_return_of_the_last_window():
    rows = [{"decision": str(d), "q_start": str(q), "discounted_return": str(g)}
            for d, q, g in [(1000, 9.0, 1.0), (15000, 1.0, 4.0), (20000, 2.0, 6.0), (25000, "nan", 2.0)]]
    # last 10k decisions: episodes ending in (15000, 25000]; q mean 2 (NaN skipped), G mean (6 + 2) / 2 = 4
    assert value_ratio(rows) == pytest.approx(0.5)
    # a window reaching back to the second row: q (1 + 2) / 2, G (4 + 6 + 2) / 3
    assert value_ratio(rows, last=10_001) == pytest.approx(1.5 / 4.0)
    assert math.isnan(value_ratio([{"decision": "5", "q_start": "1", "discounted_return": "-1"}]))  # G <= 0
    assert math.isnan(value_ratio([{"decision": "5", "return": "1"}]))  # logs without the columns
    assert math.isnan(value_ratio([]))


def test_read_rows_takes_a_path_or_a_string_and_an_absent_log_is_empty(tmp_path):
    from lyap_rl.runlog import read_rows

    log = tmp_path / "eval_metrics.csv"
    log.write_text("decision,success_rate\n2500,0.0\n5000,1.0\n")
    assert read_rows(log) == read_rows(str(log)) == [{"decision": "2500", "success_rate": "0.0"},
                                                     {"decision": "5000", "success_rate": "1.0"}]
    assert read_rows(str(tmp_path / "missing.csv")) == []
