"""lyap_rl.runlog: append-only run logs, cutting them back to a checkpoint, and the curves figure."""

import csv
import math

import matplotlib
import pytest

from lyap_rl.evaluate import EpisodeStats, EvalResult
from lyap_rl.runlog import (EVAL_FIELDS, METRIC_FIELDS, LogMismatchError, RunLog, plot_curves, read_rows,
                            truncate_to_checkpoint)


def row(episode: int) -> dict:
    r = {k: 0.0 for k in METRIC_FIELDS}
    r.update(decision=10 * episode, episode=episode, success=0, **{"return": float(episode)})
    return r


def result() -> EvalResult:
    return EvalResult([EpisodeStats(1.0, 4, 2.0, True, 1.0, 1.8), EpisodeStats(0.0, 9, 5.0, False, 0.4)])


def write_log(out, episodes: int, evals: int, actor: bool = False) -> None:
    with RunLog(out, total=100, initial=0, progress=False, actor_evals=actor) as log:
        for e in range(1, episodes + 1):
            log.episode(row(e))
        for j in range(evals):
            log.evaluation(result(), decision=10 * j, episode=j)
            if actor:
                log.evaluation(result(), decision=10 * j, episode=j, actor=True)


def test_rows_are_appended_under_one_header(tmp_path):
    write_log(tmp_path, 3, 1)
    with RunLog(tmp_path, total=100, initial=30, progress=False, metric_rows=3, eval_rows=1) as log:  # a resume
        log.episode(row(4))
    lines = (tmp_path / "metrics.csv").read_text().splitlines()
    assert lines[0] == ",".join(METRIC_FIELDS) and len(lines) == 5
    assert [int(r["episode"]) for r in read_rows(tmp_path / "metrics.csv")] == [1, 2, 3, 4]
    ev = read_rows(tmp_path / "eval_metrics.csv")
    assert list(ev[0]) == EVAL_FIELDS
    # the evaluation's summary by hand: success 1/2, energy and time per success from the one success
    assert float(ev[0]["success_rate"]) == 0.5 and float(ev[0]["energy_per_success"]) == 4.0
    assert float(ev[0]["time_per_success"]) == 1.8 and float(ev[0]["mean_energy"]) == 6.5
    assert read_rows(tmp_path / "absent.csv") == []


def test_truncate_cuts_every_log_back_to_the_checkpoint(tmp_path):
    write_log(tmp_path, 5, 3, actor=True)
    truncate_to_checkpoint(tmp_path, metric_rows=2, eval_rows=1, last_episode=2)
    assert [int(r["episode"]) for r in read_rows(tmp_path / "metrics.csv")] == [1, 2]
    assert len(read_rows(tmp_path / "eval_metrics.csv")) == 1
    assert len(read_rows(tmp_path / "eval_actor_metrics.csv")) == 1  # row for row with the evaluations
    with open(tmp_path / "metrics.csv", newline="") as f:
        assert next(csv.reader(f)) == METRIC_FIELDS


def test_truncate_refuses_logs_that_do_not_match(tmp_path):
    write_log(tmp_path, 3, 1)
    with pytest.raises(LogMismatchError, match="4 rows|3 rows"):
        truncate_to_checkpoint(tmp_path, metric_rows=4, eval_rows=1, last_episode=4)
    with pytest.raises(LogMismatchError, match="another run"):
        truncate_to_checkpoint(tmp_path, metric_rows=2, eval_rows=1, last_episode=7)
    assert len(read_rows(tmp_path / "metrics.csv")) == 3  # a refusal rewrites nothing


def test_actor_evaluations_need_their_log(tmp_path):
    with RunLog(tmp_path, total=10, initial=0, progress=False) as log:
        with pytest.raises(ValueError, match="actor"):
            log.evaluation(result(), 0, 0, actor=True)


def test_plot_curves_writes_the_figure_and_leaves_the_backend(tmp_path):
    assert plot_curves(tmp_path) is None  # no episodes yet
    write_log(tmp_path, 4, 2)
    before = matplotlib.get_backend()
    path = plot_curves(tmp_path)
    assert path == tmp_path / "curves.png" and path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert matplotlib.get_backend() == before
    assert math.isfinite(float(read_rows(tmp_path / "metrics.csv")[0]["return"]))
