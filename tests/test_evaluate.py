"""lyap_rl.evaluate: the per-episode record and its summary, against hand computations."""

import math

import numpy as np
import pytest

from lyap_rl.evaluate import EpisodeStats, EvalResult, episode_outcome, evaluate, success_time


def test_summary_by_hand():
    eps = [EpisodeStats(10.0, 100, 30.0, True, 1.0, 29.5), EpisodeStats(4.0, 50, 12.0, False, 0.4),
           EpisodeStats(12.0, 120, 31.0, True, 1.0, 30.9)]
    s = EvalResult(eps).summary()
    assert s["episodes"] == 3 and s["mean_return"] == pytest.approx(26 / 3) and s["success_rate"] == pytest.approx(2 / 3)
    assert s["energy_per_success"] == pytest.approx(110.0) and s["energy_per_success_sd"] == pytest.approx(np.std([100, 120], ddof=1))
    assert s["time_per_success"] == pytest.approx((29.5 + 30.9) / 2)  # the time of the success, not the episode's end
    assert s["mean_energy"] == pytest.approx(90.0) and s["mean_sim_time"] == pytest.approx(73 / 3)
    none = EvalResult([EpisodeStats(1.0, 5, 2.0, False, 0.1)]).summary()
    assert math.isnan(none["energy_per_success"]) and math.isnan(none["time_per_success"])
    assert math.isnan(none["energy_per_success_sd"])  # one episode: no spread


def test_success_time_of_stored_episodes():
    assert success_time({"success": True, "success_time": 29.5, "sim_time": 30.0}) == 29.5
    assert success_time({"success": True, "sim_time": 30.0}) == 30.0  # stored before success_time existed
    assert math.isnan(success_time({"success": False, "sim_time": 30.0}))
    assert episode_outcome({"success": True}) and not episode_outcome({})


def test_evaluate_refuses_a_bad_episode_count():
    for bad in (0, -1, 2.0, True):
        with pytest.raises(ValueError, match="episodes must be an integer >= 1"):
            evaluate(None, None, bad, 0)
