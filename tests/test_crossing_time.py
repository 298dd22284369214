"""The lap time at the line: the crossing of the finish, interpolated between physics steps within a hold."""

from __future__ import annotations

import numpy as np
import pytest

from lyap_rl.envs import RacingConfig, make_racing
from lyap_rl.envs.driver import drive_lap
from lyap_rl.evaluate import run_episode


def _before_the_line(L: float = 1.0, v: float = 10.0, watch: bool = True):
    """A car placed ``L`` metres before the finish (the bisector of the last and first path points), driving
    straight at it at ``v`` m/s with no throttle, 15 path points before the lap completes."""
    env = make_racing(RacingConfig(start_noise=0.0, grace_time=100.0), seed=0)
    env.reset()
    task, ph = env._task, env._physics
    tr = task.track
    h = tr.headings[-1]
    u = np.array([np.cos(h), np.sin(h)])
    xy = (tr.points[-1] + tr.points[0]) / 2 - L * u
    ph.named.data.qpos["car_root"][:2] = xy
    ph.named.data.qpos["car_root"][3:] = [np.cos(h / 2), 0, 0, np.sin(h / 2)]
    ph.named.data.qvel["car_root"][:] = 0
    ph.named.data.qvel["car_root"][:2] = v * u
    ph.forward()
    task.idx = tr.n_points - 15
    if not watch:
        task.watch_physics_steps = lambda physics: False
    return env


COAST = np.array([-1.0, -1.0, 0.0, 0.2])  # gas 0, brake 0, straight, hold 0.2 s (60 physics steps)


def test_the_crossing_is_interpolated_between_the_physics_steps_of_the_hold():
    env = _before_the_line()
    env.step(COAST)
    assert env.info["lap_completed"] and env.info["sim_time"] == pytest.approx(0.2)
    # independently: the same start in another env, stepped one physics step at a time by hand, the line
    # function of the test's own, and the zero of its linear interpolant
    ref = _before_the_line()
    ph, tr, dt = ref._physics, ref._task.track, 1 / 300
    ref._task.before_step(COAST[:3], ph)
    f = lambda xy: np.sum((xy - tr.points[-1]) ** 2) - np.sum((xy - tr.points[0]) ** 2)  # noqa: E731
    fs = [f(ph.car_xy())]
    for _ in range(60):
        ph.step(1)
        fs.append(f(ph.car_xy()))
    k = next(i for i in range(1, 61) if fs[i - 1] < 0 <= fs[i])
    expected = (k - 1) * dt + dt * (-fs[k - 1]) / (fs[k] - fs[k - 1])
    assert env.info["lap_time"] == pytest.approx(expected, abs=1e-12)
    # mid-hold, near L / v (the car slows a little while its wheels spin up)
    assert 0.1 <= env.info["lap_time"] <= 0.11


def test_watching_the_physics_steps_does_not_change_the_run():
    a, b = _before_the_line(), _before_the_line(watch=False)
    a.step(COAST)
    b.step(COAST)
    np.testing.assert_array_equal(a._physics.data.qpos, b._physics.data.qpos)
    np.testing.assert_array_equal(a._physics.data.qvel, b._physics.data.qvel)
    assert a.info["lap_completed"] and b.info["lap_completed"]
    assert b.info["lap_time"] == b.info["sim_time"]  # unwatched: the hold's end, the fallback
    assert a.info["lap_time"] < a.info["sim_time"]


def test_the_reference_drivers_lap_is_timed_at_the_line():
    env = make_racing(RacingConfig(), seed=0)
    lap = drive_lap(env)
    assert lap.lap_completed and lap.lap_time == env.info["lap_time"]
    assert env.sim_time - env.info["duration"] < lap.lap_time <= env.sim_time


def test_an_evaluation_episode_records_the_success_time():
    from lyap_rl.envs.driver import ReferenceDriver
    from lyap_rl.envs.gym_adapter import make_racing_gym
    from lyap_rl.evaluate import EvalResult

    genv = make_racing_gym(duration_action="seconds")

    class Scripted:  # the reference driver as an agent of the Gymnasium env
        driver = None

        def act(self, obs, deterministic=True):
            if self.driver is None or self.driver.env is not genv.env:
                self.driver = ReferenceDriver(genv.env)
            return self.driver.act()

    stats = run_episode(Scripted(), genv, seed=0)
    assert stats.success and stats.success_time == genv.env.info["lap_time"] < stats.sim_time
    res = EvalResult([stats])
    assert res.summary()["time_per_success"] == stats.success_time
    genv.close()


def test_a_whole_lap_is_the_same_with_and_without_watching():
    from lyap_rl.envs.driver import ReferenceDriver

    laps = []
    for watch in (True, False):
        env = make_racing(RacingConfig(fixed_rate_hz=None), seed=3)
        if not watch:
            env._task.watch_physics_steps = lambda physics: False
        drive_lap(env, ReferenceDriver(env))
        laps.append((env.decisions, env.sim_time, env._physics.data.qpos.copy(), env.info["lap_time"]))
    (n1, t1, q1, lap1), (n2, t2, q2, lap2) = laps
    assert (n1, t1) == (n2, t2) and np.array_equal(q1, q2)
    # only the reported lap time moves, to the line; unwatched, it is the task's own clock at the hold's end, a
    # running sum of the holds (it enters the observation), against the env's n dt rounded once
    assert lap1 < lap2 and lap2 == pytest.approx(t2, rel=0, abs=1e-9)
