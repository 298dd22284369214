import math

import gymnasium as gym
import numpy as np
import pytest
import torch
from gymnasium.utils.env_checker import check_env

from lyap_rl.environments import gym_ids
from lyap_rl.envs import DurationSpec, RacingConfig, Track, elastic_suite, make_racing
from lyap_rl.envs.driver import ReferenceDriver, drive_lap
from lyap_rl.envs.track import DEFAULT_SEGMENTS, close_chain


@pytest.fixture(scope="module")
def racing():
    return make_racing(seed=0)


def test_duration_quantisation_and_time_accounting(racing):
    spec = racing.durations
    assert (spec.n_min, spec.n_max) == (10, 60)
    assert spec.quantise(0.05) == (15, pytest.approx(0.05))
    assert spec.quantise(0.0512)[0] == 15  # rounds to the nearest physics step
    assert spec.quantise(1.0)[0] == 60  # clipped to D_max
    assert spec.quantise(0.0)[0] == 10  # clipped to D_min
    racing.reset()
    t0 = racing.physics.data.time
    # requested D -> physics steps of 1/300 s, by hand: round(D * 300) clipped to [10, 60]
    cases = [(0.05, 15), (0.2, 60), (1 / 30, 10), (0.1234, 37), (0.5, 60)]
    for d, n in cases:
        racing.step(np.array([0.0, -1.0, 0.0, d]))
        assert racing.info["physics_steps"] == n
        assert racing.info["duration"] == pytest.approx(n / 300)
        assert racing.info["requested_duration"] == d  # what was asked, before clipping
    total = sum(n for _, n in cases) / 300
    assert racing.sim_time == pytest.approx(total)
    assert racing.physics.data.time - t0 == pytest.approx(total, abs=1e-9)


def test_reference_driver_completes_a_lap_and_lap_reward_sums_to_rule():
    env = make_racing(RacingConfig(fixed_rate_hz=20.0), seed=1)
    res = drive_lap(env)
    assert res.lap_completed
    n_points = env.track.n_points
    assert n_points == round(env.track.length / 0.1)
    assert res.total_reward == pytest.approx(n_points / 100 + 100, abs=0.011)
    assert res.decisions == pytest.approx(env.sim_time * 20, abs=1e-6)
    assert env.sim_time - 0.05 < res.lap_time <= env.sim_time  # at the line, within the last hold


def test_elastic_reference_driver_uses_fewer_decisions():
    fixed = drive_lap(make_racing(RacingConfig(fixed_rate_hz=20.0), seed=1))
    env = make_racing(seed=1)
    elastic = drive_lap(env, ReferenceDriver(env, elastic=True))
    assert elastic.lap_completed and elastic.decisions < fixed.decisions


def test_full_throttle_fails_somewhere():
    # a driver that never brakes must not complete the lap (speed must be managed)
    env = make_racing(RacingConfig(fixed_rate_hz=20.0), seed=1)
    drv = ReferenceDriver(env)
    drv.v_ref[:] = 100.0
    assert not drive_lap(env, drv).lap_completed


def test_same_seed_same_episode():
    def rollout(seed):
        env = make_racing(seed=seed)
        ts = env.reset()
        rng = np.random.default_rng(5)
        obs = [ts.observation["lidar"].copy()]
        for _ in range(30):
            a = np.append(rng.uniform(-1, 1, 3), rng.uniform(1 / 30, 0.2))
            obs.append(env.step(a).observation["lidar"].copy())
        return np.array(obs)

    np.testing.assert_array_equal(rollout(3), rollout(3))
    assert not np.array_equal(rollout(3), rollout(4))


def test_no_progress_terminates_after_grace_in_seconds():
    cfg = RacingConfig(no_progress_time=1.0, grace_time=3.5)
    env = make_racing(cfg, seed=0)
    env.reset()
    ts = None
    while ts is None or not ts.last():
        ts = env.step(np.array([-1.0, 1.0, 0.0, 0.2]))  # brake, never move
    assert env.info["no_progress"] and env.info["terminated"] and not env.info["truncated"]
    assert ts.discount == 0.0
    assert env.sim_time == pytest.approx(3.6)  # first whole hold past the grace period


def test_time_limit_truncates_in_seconds():
    env = make_racing(RacingConfig(time_limit=2.0, grace_time=10.0), seed=0)
    env.reset()
    ts = env.step(np.array([-1.0, 1.0, 0.0, 0.2]))
    steps = 1
    while not ts.last():
        ts = env.step(np.array([-1.0, 1.0, 0.0, 0.2]))
        steps += 1
    assert steps == 10 and env.info["truncated"] and ts.discount == 1.0


def test_nan_action_raises_and_out_of_range_is_clipped(racing):
    racing.reset()
    with pytest.raises(ValueError, match="finite"):
        racing.step(np.array([np.nan, 0, 0, 0.05]))
    racing.step(np.array([5.0, -5.0, 0.0, 9.0]))
    assert racing.info["duration"] == pytest.approx(0.2)
    with pytest.raises(ValueError, match="shape"):
        racing.step(np.zeros(3))


def test_diverging_simulation_ends_episode_with_flag():
    env = make_racing(seed=0)
    env.reset()
    env.physics.data.qvel[:] = 1e30  # blow the state up
    ts = env.step(np.array([0.0, 0.0, 0.0, 0.05]))
    assert ts.last() and env.info["diverged"] and env.info["truncated"]


def test_invalid_configuration_names_parameter():
    with pytest.raises(ValueError, match="d_min"):
        RacingConfig(d_min=0.2, d_max=0.1)
    with pytest.raises(ValueError, match="d_max"):
        RacingConfig(d_max=0.2011)
    with pytest.raises(ValueError, match="name"):
        elastic_suite("nonexistent_task")
    with pytest.raises(ValueError, match="fixed"):
        DurationSpec(0.1, 0.2, 0.01, fixed_duration=0.5)


def test_track_geometry():
    t = Track()
    assert t.length > 100
    radii = sorted({round(seg[1], 3) for seg in t.segments if seg[0] == "arc"})
    assert len(radii) >= 6
    np.testing.assert_allclose(np.linalg.norm(np.diff(t.points, axis=0), axis=1), t.length / t.n_points, rtol=0.02)
    with pytest.raises(ValueError, match="segments"):
        Track(segments=DEFAULT_SEGMENTS[:-1])
    assert close_chain(DEFAULT_SEGMENTS, (2, 14))[2][1] > 0


@pytest.mark.parametrize("name", ["cartpole_swingup", "reacher_easy", "cheetah_run"])
def test_elastic_suite_sums_substep_rewards(name):
    env = elastic_suite(name, seed=0)
    env.reset()
    spec = env.action_spec()
    a = np.zeros(spec.shape)
    a[-1] = 3 * env.durations.d_min
    ts = env.step(a)
    assert env.info["physics_steps"] == round(3 * env.durations.d_min / env.durations.physics_dt)
    assert env.info["reward_per_second"] == pytest.approx(ts.reward / env.info["duration"])
    # reward summed over substeps: replay the same hold one physics step at a time
    ref = elastic_suite(name, seed=0)
    ref.reset()
    total = 0.0
    for _ in range(env.info["physics_steps"]):
        ref.task.before_step(a[:-1], ref.physics)
        ref.physics.step()
        total += ref.task.get_reward(ref.physics)
    assert ts.reward == pytest.approx(total)


def test_a_suite_episode_ends_at_its_time_limit_mid_hold():
    # cartpole: 0.01 s steps; holds of 0.1 s in a 0.25 s episode: 0.1, 0.1, then 0.05 (cut), truncated at 0.25
    env = elastic_suite("cartpole", "swingup", time_limit=0.25, seed=3)
    env.reset()
    a = np.zeros(env.action_spec().shape)
    a[0], a[-1] = 0.4, 0.1
    steps = [env.step(a) for _ in range(3)]
    assert [env.info["physics_steps"]] == [5] and env.info["duration"] == pytest.approx(0.05)
    assert env.sim_time == pytest.approx(0.25) and steps[-1].last() and env.info["truncated"]
    # independently: the same start held for 0.1, 0.1 and the 0.05 s that was left, one physics step at a time
    ref = elastic_suite("cartpole", "swingup", time_limit=10.0, seed=3)
    ref.reset()
    total = 0.0
    for _ in range(25):
        ref.task.before_step(a[:-1], ref.physics)
        ref.physics.step()
        total += ref.task.get_reward(ref.physics)
    assert sum(ts.reward for ts in steps) == pytest.approx(total)
    np.testing.assert_allclose(steps[-1].observation["position"], ref.task.get_observation(ref.physics)["position"])
    # an option's segments are cut at the limit too: 3 + 4 steps requested after 0.2 s, 3 + 2 held
    env.reset()
    env.step(a)
    env.step(a)
    ts = env.step_segments(np.array([[0.4], [-0.4]]), 0.07, np.array([3, 4]))
    assert env.info["substep_durations"] == pytest.approx([0.03, 0.02]) and ts.last()
    assert env.info["duration"] == pytest.approx(0.05) and env.sim_time == pytest.approx(0.25)


def test_the_racing_task_keeps_its_last_hold_whole(racing):
    # its results were measured with the hold that crosses the limit run to its end
    assert racing.cut_at_limit is False


@pytest.mark.parametrize("env_id", sorted(gym_ids()))
def test_gymnasium_check_env_and_info(env_id):
    env = gym.make(env_id)
    check_env(env.unwrapped, skip_render_check=True)
    obs, info = env.reset(seed=7)
    obs2, _ = env.reset(seed=7)
    np.testing.assert_array_equal(obs, obs2)
    _, _, _, _, info = env.step(env.action_space.sample())
    assert {"duration", "sim_time", "success"} <= set(info)
    if "Racing" in env_id:
        assert {"progress", "lap_completed"} <= set(info)
        if "Fixed" in env_id:
            assert info["duration"] == pytest.approx(0.05)
    assert math.isfinite(info["duration"])


def test_pixel_observations_stack_four_grayscale_frames():
    env = make_racing(RacingConfig(pixels=True), seed=0)
    ts = env.reset()
    px = ts.observation["pixels"]
    assert px.shape == (4, 64, 64) and px.dtype == np.uint8
    for _ in range(3):
        ts = env.step(np.array([1.0, -1.0, 0.0, 0.2]))
    before = px
    for _ in range(2):
        before = ts.observation["pixels"]
        ts = env.step(np.array([1.0, -1.0, 0.0, 0.2]))
    new = ts.observation["pixels"]
    assert not np.array_equal(new[-1], px[-1])  # the car moved: the newest frame changed
    np.testing.assert_array_equal(new[:-1], before[1:])  # the stack shifts by one frame per decision
    # the newest frame is the camera's view in ITU-R 601 luma, as PIL computes it (PIL rounds, we truncate)
    from PIL import Image

    rgb = env.physics.render(64, 64, camera_id="chase")
    luma = np.asarray(Image.fromarray(rgb).convert("L"), dtype=np.int16)
    assert np.abs(new[-1].astype(np.int16) - luma).max() <= 1
    env.close()


def test_third_party_sb3_sac_trains_on_the_gymnasium_env():
    sb3 = pytest.importorskip("stable_baselines3")

    class Recorder(gym.Wrapper):  # what the env itself saw, independent of SB3's bookkeeping
        def __init__(self, env):
            super().__init__(env)
            self.steps, self.durations = 0, []

        def step(self, action):
            out = self.env.step(action)
            self.steps += 1
            self.durations.append(out[4]["duration"])
            return out

    env = Recorder(gym.make("lyap_rl/Racing-v0"))
    model = sb3.SAC("MlpPolicy", env, learning_starts=50, batch_size=32, policy_kwargs={"net_arch": [16, 16]},
                    device="cpu", seed=0, verbose=0)
    before = [p.detach().clone() for p in model.actor.parameters()]
    model.learn(total_timesteps=150)
    assert env.steps == 150
    assert all(1 / 30 - 1e-9 <= d <= 1 / 5 + 1e-9 for d in env.durations)
    assert len(set(np.round(env.durations, 6))) > 1  # the agent's duration entry reaches the env
    assert any(not torch.equal(a, b) for a, b in zip(before, model.actor.parameters()))  # it learned
    action, _ = model.predict(env.reset(seed=0)[0], deterministic=True)
    assert env.action_space.contains(action.astype(np.float32))


def test_committed_mjcf_asset_matches_the_generator():
    from pathlib import Path

    import mujoco

    from lyap_rl.envs.racing_model import build_mjcf

    asset = Path(__file__).resolve().parents[1] / "envs" / "assets" / "elastic_racing.xml"
    assert asset.read_text() == build_mjcf(Track()), "regenerate: python -m lyap_rl.envs.racing_model > envs/assets/elastic_racing.xml"
    model = mujoco.MjModel.from_xml_path(str(asset))
    assert model.nu == 8 and model.nsensor == 21


def test_elastic_task_hooks_are_declared_and_called_in_order():
    """An ElasticTask states its hooks; ElasticEnvironment calls them per segment in the documented order,
    with the hold's durations as arguments."""
    from lyap_rl.envs import ElasticTask
    from lyap_rl.envs.racing import RacingTask

    class Incomplete(ElasticTask):
        def advance(self, physics, seconds):
            return 0.0

    with pytest.raises(TypeError, match="end_hold"):
        Incomplete()
    env = make_racing(RacingConfig(), seed=0)
    task = env.task
    assert isinstance(task, RacingTask) and isinstance(task, ElasticTask)
    with pytest.raises(TypeError, match="end_hold"):
        task.after_step(env.physics)
    calls = []
    for name in ("before_step", "advance", "end_hold"):
        original = getattr(task, name)

        def record(*args, _name=name, _original=original):
            calls.append((_name, *[a for a in args if isinstance(a, float)]))
            return _original(*args)

        setattr(task, name, record)
    env.reset()
    dt = env.durations.physics_dt
    n, _ = env.durations.quantise(0.1)
    seg = np.array([n // 3, n // 3, n - 2 * (n // 3)])
    env.step_segments(np.zeros((3, 3)), 0.1, seg)
    # (racing's end_hold accounts its last segment with its own advance: the seventh call)
    assert [c[0] for c in calls] == ["before_step", "advance", "before_step", "advance", "before_step", "end_hold",
                                     "advance"]
    assert calls[1][1] == pytest.approx(seg[0] * dt) and calls[3][1] == pytest.approx(seg[1] * dt)
    assert calls[5][1:] == pytest.approx((n * dt, seg[2] * dt))
