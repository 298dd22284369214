"""The elastic racing task: a dm_control Task + Physics on a walled circuit.

Reward per decision (TMRL's rule): path points passed since the previous
decision divided by 100, plus 100 when the lap completes; a completed lap thus
sums to ``N / 100 + 100`` with ``N = track length / 0.1 m``. Lap completion
terminates the episode; so does a failure to pass a new path point for
``no_progress_time`` simulated seconds (after a grace period). The time limit,
in simulated seconds, truncates.
"""

from __future__ import annotations

from collections import deque
from dataclasses import dataclass

import numpy as np
from dm_control import mujoco as dm_mujoco
from dm_env import specs

from lyap_rl.configbase import ConfigBase, check_range
from lyap_rl.durations import DurationSpec

from .elastic import ElasticEnvironment, ElasticTask, disable_sensors
from .racing_model import LIDAR_RANGE, N_BEAMS, CarParams, build_mjcf
from .track import Track

# Observation scales: the dm_env observation is already normalised to O(1)
SPEED_SCALE = 10.0  # m/s
LATERAL_SCALE = 3.0  # m/s
YAW_RATE_SCALE = 3.0  # rad/s
LIDAR_HISTORY = 4


@dataclass(frozen=True)
class RacingConfig(ConfigBase):
    """Configuration of the racing task.

    Parameters
    ----------
    d_min, d_max : float
        Duration bounds (s); default 1/30 and 1/5 (5-30 Hz, as in the paper).
    physics_dt : float
        Simulator step (s); both bounds must be whole multiples of it.
    fixed_rate_hz : float or None
        Fixed control rate (duration not in the action), e.g. 20.0.
    time_limit : float
        Truncation after this many simulated seconds.
    no_progress_time, grace_time : float
        Terminate (failure) after ``no_progress_time`` s without a new path point,
        but never in the first ``grace_time`` s.
    track_width : float
        Distance between the walls (m).
    start_noise : float
        Std of the initial lateral offset (m) and, divided by 10, of the yaw (rad).
    pixels : bool
        Add a 64x64 grayscale 4-frame stack from ``camera`` (needs MUJOCO_GL).
    camera : str
        ``"chase"`` or ``"top"``.
    """

    d_min: float = 1 / 30
    d_max: float = 1 / 5
    physics_dt: float = 1 / 300
    fixed_rate_hz: float | None = None
    time_limit: float = 45.0
    no_progress_time: float = 1.0
    grace_time: float = 3.5
    track_width: float = 3.5
    start_noise: float = 0.3
    pixels: bool = False
    camera: str = "chase"

    def __post_init__(self) -> None:
        self._coerce_fields()
        for name in ("time_limit", "no_progress_time", "track_width"):
            check_range(name, getattr(self, name), gt=0)
        check_range("grace_time", self.grace_time, ge=0)
        check_range("start_noise", self.start_noise, ge=0)
        if self.fixed_rate_hz is not None:
            check_range("fixed_rate_hz", self.fixed_rate_hz, gt=0)
        if self.camera not in ("chase", "top"):
            raise ValueError(f"camera must be 'chase' or 'top', got {self.camera!r}")
        self.durations  # validates bounds vs physics_dt  # noqa: B018

    @property
    def durations(self) -> DurationSpec:
        fixed = None if self.fixed_rate_hz is None else 1.0 / self.fixed_rate_hz
        return DurationSpec(self.d_min, self.d_max, self.physics_dt, fixed)



class RacingPhysics(dm_mujoco.Physics):
    """Physics with car-centric read-outs."""

    def forward_speed(self) -> float:
        return float(self.named.data.sensordata["velocity"][0])

    def lateral_speed(self) -> float:
        return float(self.named.data.sensordata["velocity"][1])

    def yaw_rate(self) -> float:
        return float(self.named.data.sensordata["gyro"][2])

    def lidar(self) -> np.ndarray:
        """19 beam distances (m) from right (-90 deg) to left (+90 deg); no hit -> range."""
        d = np.array(self.data.sensordata[6 : 6 + N_BEAMS], dtype=np.float64)
        return np.where(d < 0, LIDAR_RANGE, np.minimum(d, LIDAR_RANGE))

    def car_xy(self) -> np.ndarray:
        return np.array(self.named.data.xpos["car"][:2])

    def car_yaw(self) -> float:
        xmat = self.named.data.xmat["car"].reshape(3, 3)
        return float(np.arctan2(xmat[1, 0], xmat[0, 0]))


class RacingTask(ElasticTask):
    """TMRL-style lap task with LIDAR observations and progress reward (scored once per hold)."""

    def __init__(self, track: Track, config: RacingConfig, random=None) -> None:
        super().__init__(random=random)
        self.track = track
        self.config = config
        self._window = int(np.ceil(4 * 12.0 * config.d_max / track.spacing))  # 4x top-speed travel

    # -- episode -----------------------------------------------------------------
    def initialize_episode(self, physics: RacingPhysics) -> None:
        disable_sensors(physics, False)
        p0, h0 = self.track.points[0], self.track.headings[0]
        offset = float(np.clip(self.random.normal(0, self.config.start_noise), -0.8, 0.8))
        yaw = h0 + float(np.clip(self.random.normal(0, self.config.start_noise / 10), -0.2, 0.2))
        xy = p0 + offset * self.track.normals()[0]
        physics.named.data.qpos["car_root"][:3] = [xy[0], xy[1], physics.named.data.qpos["car_root"][2]]
        physics.named.data.qpos["car_root"][3:] = [np.cos(yaw / 2), 0, 0, np.sin(yaw / 2)]
        physics.data.qvel[:] = 0
        physics.data.ctrl[:] = 0
        self.idx = 0
        self._last_reward = 0.0
        self.last_progress_time = 0.0
        self.sim_time = 0.0
        self.lap_completed = False
        self.no_progress = False
        self.crossing_time: float | None = None  # when the car crossed the finish line, within its hold
        self._watch: tuple[float, float] | None = None  # (time, line function) at the last watched physics step
        self._prev_ctrl = deque([np.zeros(3), np.zeros(3)], maxlen=2)
        self._prev_d = deque([0.0, 0.0], maxlen=2)
        physics.forward()
        scan = physics.lidar() / LIDAR_RANGE
        self._lidar = deque([scan] * LIDAR_HISTORY, maxlen=LIDAR_HISTORY)
        self._frames = None

    def action_spec(self, physics: RacingPhysics) -> specs.BoundedArray:
        return specs.BoundedArray((3,), np.float64, -np.ones(3), np.ones(3), name="gas_brake_steer")

    def before_step(self, action: np.ndarray, physics: RacingPhysics) -> None:
        gas, brake, steer = (np.asarray(action, dtype=np.float64) + [1.0, 1.0, 0.0]) * [0.5, 0.5, 1.0]
        max_steer = physics.model.actuator_ctrlrange[0, 1]
        physics.data.ctrl[:] = [steer * max_steer, steer * max_steer, gas, gas, brake, brake, brake, brake]
        self._pending_ctrl = np.asarray(action, dtype=np.float64).copy()
        disable_sensors(physics, True)  # sensors are read once at the end of the hold

    def _line(self, xy: np.ndarray) -> float:
        """``|xy - p_(n-1)|^2 - |xy - p_0|^2``: positive once the car is nearer the finish (path point n = 0,
        wrapped) than the last path point, the lap criterion of :meth:`advance` at the line."""
        p_last, p_finish = self.track.points[-1], self.track.points[0]
        return float(np.sum((xy - p_last) ** 2) - np.sum((xy - p_finish) ** 2))

    def watch_physics_steps(self, physics: RacingPhysics) -> bool:
        """Follow the coming segment step by step when the finish line is within reach (and not yet crossed).

        ``self._window`` path points cover four times the distance the car can travel in a hold of ``d_max``."""
        if self.lap_completed or self.crossing_time is not None or self.idx + self._window < self.track.n_points:
            self._watch = None
            return False
        if self._watch is None:  # the segment's start: the time and line function of the position now
            self._watch = (self.sim_time, self._line(physics.car_xy()))  # advance() has counted earlier segments
        return True

    def physics_step_done(self, physics: RacingPhysics, dt: float) -> None:
        """After one physics step of a watched segment: the crossing time, linear between the two steps."""
        t0, f0 = self._watch
        xy = physics.car_xy()
        t1, f1 = t0 + dt, self._line(xy)
        if self.crossing_time is None and self.track.nearest_ahead(xy, self.idx, self._window) >= self.track.n_points:
            # f changes sign between the steps (f0 < 0 <= f1); interpolate its zero, or take the step's end
            self.crossing_time = t0 + dt * (-f0 / (f1 - f0)) if f0 < 0 <= f1 else t1
        self._watch = (t1, f1)

    def advance(self, physics: RacingPhysics, dt: float) -> float:
        """Account ``dt`` seconds of driving: path progress and lap completion.

        Returns the reward collected since the previous call: path points newly passed / 100,
        plus 100 at the moment the lap completes (once). A hold calls it once at its end
        (:meth:`after_step`); an option's hold also after each of its control segments.
        """
        physics.forward()  # positions after the last physics step
        self.sim_time += dt
        self._watch = None  # the next segment starts its own watch
        prev = self.idx
        new = self.track.nearest_ahead(physics.car_xy(), self.idx, self._window)
        if new > self.idx:
            self.idx = min(new, self.track.n_points)
            self.last_progress_time = self.sim_time
        lapped = self.idx >= self.track.n_points and not self.lap_completed
        self.lap_completed = self.lap_completed or lapped
        self._last_reward = (self.idx - prev) / 100.0 + (100.0 if lapped else 0.0)
        return self._last_reward

    def end_hold(self, physics: RacingPhysics, hold: float, last: float) -> None:
        """End of a hold of ``hold`` seconds: the last segment's ``last`` seconds, then observe."""
        disable_sensors(physics, False)
        self.advance(physics, last)
        stalled = self.sim_time - self.last_progress_time >= self.config.no_progress_time - 1e-9
        self.no_progress = (not self.lap_completed) and stalled and self.sim_time >= self.config.grace_time - 1e-9
        self._prev_ctrl.append(self._pending_ctrl)
        self._prev_d.append(hold)
        self._lidar.append(physics.lidar() / LIDAR_RANGE)
        if self.config.pixels:
            self._push_frame(physics)

    def get_reward(self, physics: RacingPhysics) -> float:
        """Reward of the last :meth:`advance`: the hold's, or its final segment's for an option."""
        return self._last_reward

    def get_termination(self, physics: RacingPhysics):
        if self.lap_completed or self.no_progress:
            return 0.0
        return None

    def episode_info(self) -> dict:
        lap = {} if not self.lap_completed else {
            # the moment the car crossed the line, interpolated between physics steps; the episode itself
            # ends with the hold in which it crossed (sim_time), up to d_max later
            "lap_time": self.crossing_time if self.crossing_time is not None else self.sim_time}
        return {**lap,
            "progress": self.idx / self.track.n_points,
            "path_index": self.idx,
            "lap_completed": self.lap_completed,
            "success": self.lap_completed,  # the contract's name (lyap_rl.durations)
            "no_progress": self.no_progress,
        }

    # -- observations ------------------------------------------------------------
    def _push_frame(self, physics: RacingPhysics) -> None:
        rgb = physics.render(64, 64, camera_id=self.config.camera)
        gray = (rgb @ np.array([0.299, 0.587, 0.114])).astype(np.uint8)
        if self._frames is None:
            self._frames = deque([gray] * 4, maxlen=4)
        else:
            self._frames.append(gray)

    def get_observation(self, physics: RacingPhysics) -> dict:
        """Speed, lateral/yaw rates, LIDAR history (normalised by its 20 m range), last actions and
        durations, elapsed time / time limit, and lap progress in [0, 1].

        ``progress`` is not in TMRL's LIDAR observation; without it the +100 lap bonus is
        unpredictable from LIDAR alone and the critics' targets jump by 100 at an
        unobservable point of the track (the evidence: docs/racing.md).
        """
        obs = {
            "speed": np.array([physics.forward_speed() / SPEED_SCALE]),
            "rates": np.array([physics.lateral_speed() / LATERAL_SCALE, physics.yaw_rate() / YAW_RATE_SCALE]),
            "lidar": np.stack(self._lidar),
            "last_actions": np.stack(self._prev_ctrl),
            "last_durations": np.array(self._prev_d),
            "time": np.array([self.sim_time / self.config.time_limit]),
            "progress": np.array([self.idx / self.track.n_points]),
        }
        if self.config.pixels:
            if self._frames is None:
                self._push_frame(physics)
            obs["pixels"] = np.stack(self._frames)
        return obs

    def observation_spec(self, physics: RacingPhysics) -> dict:
        spec = {
            "speed": specs.Array((1,), np.float64, "speed"),
            "rates": specs.Array((2,), np.float64, "rates"),
            "lidar": specs.Array((LIDAR_HISTORY, N_BEAMS), np.float64, "lidar"),
            "last_actions": specs.Array((2, 3), np.float64, "last_actions"),
            "last_durations": specs.Array((2,), np.float64, "last_durations"),
            "time": specs.Array((1,), np.float64, "time"),
            "progress": specs.Array((1,), np.float64, "progress"),
        }
        if self.config.pixels:
            spec["pixels"] = specs.Array((4, 64, 64), np.uint8, "pixels")
        return spec


class RacingEnvironment(ElasticEnvironment):
    """The racing task as an elastic dm_env environment (see :func:`make_racing`)."""

    @property
    def track(self) -> Track:
        return self._task.track


def make_racing(
    config: RacingConfig | None = None,
    *,
    seed: int | None = None,
    track: Track | None = None,
    car: CarParams | None = None,
) -> RacingEnvironment:
    """Build the racing environment.

    Parameters
    ----------
    config
        Task configuration (durations, limits, observations); default ``RacingConfig()``.
    seed
        Seeds the start-state noise; the same seed gives the same episodes.
    track, car
        Geometry and car constants; defaults give the standard circuit.
    """
    config = config or RacingConfig()
    track = track or Track(width=config.track_width)
    physics = RacingPhysics.from_xml_string(build_mjcf(track, car or CarParams(), config.physics_dt))
    task = RacingTask(track, config, random=np.random.RandomState(seed))
    return RacingEnvironment(physics, task, config.durations, config.time_limit)
