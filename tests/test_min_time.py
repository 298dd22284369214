"""The minimum-time lap (casadi + IPOPT) against the analytic circle, and its basic sanity."""

import math

import numpy as np
import pytest

from lyap_rl.envs.min_time import car_limits, min_time_lap
from lyap_rl.envs.racing_model import CarParams
from lyap_rl.envs.track import Track


@pytest.mark.parametrize("radius, width", [(10.0, 3.5), (6.0, 2.5)])
def test_flying_lap_on_a_circle_hugs_the_inner_radius(radius, width):
    """At the friction limit a circle of radius r takes 2 pi sqrt(r / (mu g)), which grows with r: the optimum
    drives the innermost admissible radius r = R - (w/2 - half width) at sqrt(mu g r) (below the top speed)."""
    lim = car_limits(CarParams())
    r = radius - (width / 2 - lim["half_width"])
    assert math.sqrt(lim["mu_g"] * r) < lim["v_top"]  # the top speed does not bind
    res = min_time_lap(Track(segments=[("arc", radius, 2 * math.pi)], width=width), start="flying", n=120)
    assert res.status == "Solve_Succeeded"
    assert res.lap_time == pytest.approx(2 * math.pi * math.sqrt(r / lim["mu_g"]), rel=0.01)
    np.testing.assert_allclose(res.offset, width / 2 - lim["half_width"], atol=1e-3)  # on the inner wall


@pytest.mark.slow
def test_the_racing_track_standing_start_is_slower_than_the_flying_lap():
    stand, fly = min_time_lap(start="standing"), min_time_lap(start="flying")
    assert stand.status == fly.status == "Solve_Succeeded"
    assert stand.speed[0] == pytest.approx(0.0, abs=1e-6) and fly.speed[0] > 1.0
    assert fly.lap_time < stand.lap_time < 45.0
    lim = car_limits(CarParams())
    assert np.all(np.abs(stand.offset) <= Track().width / 2 - lim["half_width"] + 1e-6)
    assert stand.speed.max() <= lim["v_top"] + 1e-6
    # the lap is at least the track length at the top speed, and the racing line is closed for the flying lap
    assert stand.lap_time > Track().length / lim["v_top"]
    np.testing.assert_allclose(fly.racing_line[0], fly.racing_line[-1], atol=1e-6)


def test_bad_arguments():
    with pytest.raises(ValueError, match="start"):
        min_time_lap(start="rolling")
    with pytest.raises(ValueError, match="width"):
        min_time_lap(Track(segments=[("arc", 10.0, 2 * math.pi)], width=0.5), start="flying")


@pytest.mark.slow
def test_the_reference_driver_can_track_the_optimal_line_at_reduced_speed():
    """Measured: the LQR driver laps on the line at 0.8 of its speed at 30 Hz (README); its references are the line's."""
    from lyap_rl.envs import RacingConfig, make_racing
    from lyap_rl.envs.driver import ReferenceDriver, drive_lap

    lap = min_time_lap(start="standing")
    env = make_racing(RacingConfig(fixed_rate_hz=30.0), seed=1)
    drv = ReferenceDriver(env, line=lap, speed_scale=0.8)
    np.testing.assert_allclose(drv.e_ref[0], lap.offset[0], atol=1e-9)
    res = drive_lap(env, drv)
    assert res.lap_completed and lap.lap_time < res.lap_time < 45.0


@pytest.mark.slow
def test_the_optimal_line_is_driven_in_mujoco_within_a_quarter_of_t_star():
    """Measured (README): tracking the line of the track narrowed by 0.25 m a side, at its full speed profile
    with a 0.2 s speed preview, the MuJoCo car laps in 24.6 s against that line's T* = 20.8 s."""
    from lyap_rl.envs.min_time import validate_in_simulator

    v = validate_in_simulator()
    assert v["lap_completed"]
    assert v["t_star"] < v["t_star_line"] < v["lap_time"] < 1.25 * v["t_star_line"]
    with pytest.raises(ValueError, match="margin"):
        validate_in_simulator(margin=2.0)
