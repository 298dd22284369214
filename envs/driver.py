"""Classical reference driver: LQR lateral control plus a curvature speed profile.

Lateral model (kinematic bicycle, linearised about the centreline at speed v)::

    d/dt [e_y, e_psi] = [[0, v], [0, 0]] [e_y, e_psi] + [0, v / L] delta - [0, v kappa]

with lateral offset ``e_y``, heading error ``e_psi``, wheelbase ``L`` and
steering angle ``delta``. It is discretised by zero-order hold at the hold
duration ``D`` and ``python-control``'s ``dlqr`` gives ``delta = L kappa - K(v) e``
(gain-scheduled over a speed grid). The speed profile is the largest speed with
lateral acceleration ``v^2 |kappa| <= a_lat``, smoothed by backward (braking)
and forward (traction) passes along the closed track.

The driver reads the car's true pose (privileged information); its job is to
prove the track drivable and give reference lap figures, not to be an agent.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import control
import numpy as np

from .racing import RacingEnvironment


@dataclass(frozen=True)
class DriverParams:
    a_lat: float = 5.0  # m/s^2 lateral budget (below mu g to leave margin)
    a_brake: float = 4.0  # m/s^2
    a_accel: float = 2.5  # m/s^2
    v_max: float = 10.0  # m/s
    wheelbase: float = 0.6  # m
    preview: float = 0.25  # s of look-ahead for the curvature feed-forward
    speed_gain: float = 1.5  # (throttle units) per m/s of speed error
    elastic_d_straight: float = 0.2  # s held where the track is straight
    elastic_d_corner: float = 1 / 20  # s held in corners


def speed_profile(curvature: np.ndarray, spacing: float, p: DriverParams) -> np.ndarray:
    """Maximum feasible speed at each path point of a closed track (m/s)."""
    k = np.abs(curvature)
    v = np.minimum(p.v_max, np.sqrt(p.a_lat / np.maximum(k, 1e-9)))
    n = len(v)
    for _ in range(2):  # two sweeps around the loop settle the wrap-around
        for i in range(2 * n - 1, -1, -1):  # braking: v_i^2 <= v_{i+1}^2 + 2 a ds
            j, jn = i % n, (i + 1) % n
            v[j] = min(v[j], np.sqrt(v[jn] ** 2 + 2 * p.a_brake * spacing))
        for i in range(1, 2 * n):  # traction
            j, jp = i % n, (i - 1) % n
            v[j] = min(v[j], np.sqrt(v[jp] ** 2 + 2 * p.a_accel * spacing))
    return v


def lateral_gains(dt: float, wheelbase: float, speeds: np.ndarray) -> np.ndarray:
    """dlqr gains ``K(v)`` (shape ``(len(speeds), 2)``) for the ZOH lateral model."""
    gains = []
    for v in speeds:
        a = np.array([[0.0, v], [0.0, 0.0]])
        b = np.array([[0.0], [v / wheelbase]])
        sysd = control.c2d(control.ss(a, b, np.eye(2), np.zeros((2, 1))), dt, method="zoh")
        k, _, _ = control.dlqr(sysd.A, sysd.B, np.diag([1.0, 2.0]), np.array([[4.0]]))
        gains.append(np.asarray(k).reshape(-1))
    return np.array(gains)


class ReferenceDriver:
    """LQR + speed-profile controller for :class:`RacingEnvironment`.

    Parameters
    ----------
    env
        The racing environment to drive.
    elastic : bool
        If True (and the env is elastic), hold long on straights and short in
        corners: ``D = d_straight`` when the previewed curvature is ~0, else ``d_corner``.
    line : MinTimeLap, optional
        Track this racing line (a :func:`lyap_rl.envs.min_time.min_time_lap` result) instead of the
        centreline: its lateral offset, heading and path curvature become the references, and its speed
        profile times ``speed_scale`` the target speed.
    speed_scale : float
        Factor on the line's speed profile (<= 1 leaves the tracking controller a margin).
    speed_lead : float or None
        Speed target over the next ``speed_lead`` seconds of track (the minimum of the reference there).
        None (default): the conservative preview, the minimum over three lateral previews, which the
        centreline profile needs; a line's speed profile already brakes for its corners, and 0.2 s
        is enough to follow it (:func:`lyap_rl.envs.min_time.validate_in_simulator`).
    """

    def __init__(self, env: RacingEnvironment, params: DriverParams = DriverParams(), elastic: bool = False,
                 line=None, speed_scale: float = 1.0, speed_lead: float | None = None) -> None:
        if speed_lead is not None and not speed_lead >= 0:
            raise ValueError(f"speed_lead must be >= 0 seconds or None, got {speed_lead}")
        self.speed_lead = speed_lead
        self.env = env
        self.p = params
        self.elastic = elastic and env.durations.fixed_duration is None
        track = env.track
        self.track = track
        self.v_ref = speed_profile(track.curvature, track.spacing, params)
        n = track.n_points
        self.e_ref, self.psi_ref, self.k_ref = np.zeros(n), np.zeros(n), track.curvature
        if line is not None:  # references at every path point, from the line's stations
            # periodic interpolation over the stations of one lap (the last station is the start line again)
            at = lambda x: np.interp(track.arclength, line.s[:-1], x[:-1], period=track.length)  # noqa: E731
            mid = (line.s[:-1] + line.s[1:]) / 2
            self.e_ref, self.psi_ref = at(line.offset), at(line.heading_error)
            self.k_ref = np.interp(track.arclength, mid, line.path_curvature, period=track.length)
            self.v_ref = np.maximum(speed_scale * at(line.speed), 1.0)
        dt = env.durations.fixed_duration or 1 / 20
        self.speed_grid = np.linspace(1.0, params.v_max, 10)
        self.gains = lateral_gains(dt, params.wheelbase, self.speed_grid)
        self.max_steer = float(env.physics.model.actuator_ctrlrange[0, 1])
        self.saturated_steering = 0  # decisions whose steering command was clipped

    def act(self) -> np.ndarray:
        phys = self.env.physics
        tr = self.track
        xy, yaw, v = phys.car_xy(), phys.car_yaw(), max(phys.forward_speed(), 0.5)
        i = tr.nearest_ahead(xy, max(self.env.task.idx - 5, 0), 80) % tr.n_points
        ahead = int(round(max(v, 2.0) * self.p.preview / tr.spacing))
        e_y = tr.lateral_error(xy, i) - self.e_ref[i]
        e_psi = (yaw - tr.headings[i] - self.psi_ref[i] + np.pi) % (2 * np.pi) - np.pi
        k_gain = self._lateral_gain(v)
        kappa = float(np.mean(self.k_ref[(np.arange(i, i + ahead + 1)) % tr.n_points]))
        delta = self.p.wheelbase * kappa - float(k_gain @ np.array([e_y, e_psi]))
        steer = np.clip(delta / self.max_steer, -1.0, 1.0)
        self.saturated_steering += abs(delta) > self.max_steer  # outside the lateral model's guarantee
        window = (np.arange(i, i + 3 * ahead + 10)) % tr.n_points
        if self.speed_lead is None:
            v_target = float(self.v_ref[window].min())
        else:
            lead = int(round(max(v, 2.0) * self.speed_lead / tr.spacing))
            v_target = float(self.v_ref[(np.arange(i, i + lead + 1)) % tr.n_points].min())
        err = v_target - v
        gas = np.clip(self.p.speed_gain * err, 0.0, 1.0) * 2 - 1
        brake = np.clip(-self.p.speed_gain * err, 0.0, 1.0) * 2 - 1
        action = [gas, brake, steer]
        if self.env.durations.fixed_duration is None:
            action.append(self._duration(np.array([e_y, e_psi]), v, window))
        return np.asarray(action, dtype=np.float64)

    def _lateral_gain(self, v: float) -> np.ndarray:
        return np.array([np.interp(v, self.speed_grid, self.gains[:, c]) for c in range(2)])

    def _duration(self, e: np.ndarray, v: float, window: np.ndarray) -> float:
        """The hold (s) requested at lateral error ``e = [e_y, e_psi]`` and speed ``v``: the hand rule."""
        if not self.elastic:
            return 1 / 20
        tr = self.track
        straight = np.all(np.abs(tr.curvature[window]) < 1e-6) and abs(e[0]) < 0.5 and abs(e[1]) < 0.1
        return self.p.elastic_d_straight if straight else self.p.elastic_d_corner


class SelfTriggeredDriver(ReferenceDriver):
    """The reference driver with a continuous-time lateral LQR whose hold is self-triggered.

    The lateral error model at speed ``v`` (module docstring) is ``A(v) = v A_1``, ``B(v) = v B_1`` once the
    curvature feed-forward ``L kappa`` is taken out of the steering. Its continuous LQR gain (weights
    ``Q = diag(1, 2)``, ``R = 4``, the reference driver's) is then the same at every speed: with ``P = P_1 / v``
    the Riccati equation at ``v`` is the one at 1 divided by ``v``. So are the Lyapunov matrix and decay
    (``P(v) = P_1 / v``, ``lambda(v) = v lambda_1``), and the hold condition of
    :class:`~lyap_rl.triggering.SelfTriggeredLQR` satisfies ``M(s; v) = M_1(v s) / v``: the certified hold at
    speed ``v`` is ``tau_1(e) / v`` before clipping and quantisation. The hold is read from controllers built on a
    grid of speeds, at the grid speed at or above the car's (a shorter hold, so still certified; above the grid's
    top speed the top controller's certified end is scaled by ``v_top / v``).

    What the guarantee covers: ``V_1 = e' P_1 e`` decays by ``exp(-lambda_1 d)`` over every ``d`` metres
    travelled (``lambda_1 = decay_fraction lambda_0(1)``) for the linearised lateral-error model with the speed
    and the track's curvature frozen over each hold and the steering unsaturated; because ``P_1`` does not depend
    on the speed, the per-hold envelopes chain across speed changes between holds. What it does not cover: the
    speed changing within a hold, the curvature changing within a hold (the feed-forward is held, so a change
    acts as a disturbance), the tyres' slip and the nonlinear kinematics, steering saturation, and the speed loop
    (gas and brake are held as well).

    Parameters
    ----------
    env
        An elastic racing environment (``fixed_rate_hz=None``).
    decay_fraction
        ``lambda = decay_fraction lambda_0`` of :class:`~lyap_rl.triggering.SelfTriggeredLQR`, in (0, 1).
    speed_grid
        Speeds (m/s) at which the controllers are built, increasing and > 0 (default 1, 1.5, ..., 12).
    robust
        Hold for the input-to-state-stable rule (:class:`lyap_rl.robust_hold.RobustHold`) instead: the nominal
        hold shortened where the curvature mismatch would dominate it. In the heading channel the held
        feed-forward leaves ``d e_psi / dt = v / L (-K e) + v (kappa_ff - kappa)``: a disturbance
        ``E w`` with ``E = [0, v]'`` and ``w = kappa_ff - kappa`` (1/m), bounded over any hold by
        ``disturbance_bound``. The robust envelope it certifies is distance-invariant like the nominal one.
    disturbance_bound
        Bound on ``|kappa_ff - kappa|`` over a hold (1/m); default :meth:`curvature_disturbance_bound`.
    sigma
        The robust rule's share of each hold's decrease the disturbance may take, in (0, 1).
    periodic
        Hold for the speed-scheduled *periodic* bound instead (the longest constant hold certified for every
        error state at that speed, :meth:`~lyap_rl.triggering.SelfTriggeredLQR.periodic_bound`, scaled like the
        state-dependent hold): the same guarantee with no dependence on the error state, the baseline that shows
        what state-dependent triggering buys.
    params, line, speed_scale, speed_lead
        As for :class:`ReferenceDriver`.

    Attributes
    ----------
    uncertified_holds : int
        Holds of ``d_min`` the certificate did not cover (not even ``d_min`` certified for that error state),
        counted since construction: the driver still acts (the plant cannot hold shorter), and says so here.
    """

    def __init__(self, env: RacingEnvironment, params: DriverParams = DriverParams(), decay_fraction: float = 0.5,
                 speed_grid=None, line=None, speed_scale: float = 1.0, speed_lead: float | None = None,
                 periodic: bool = False, robust: bool = False, disturbance_bound: float | None = None,
                 sigma: float = 0.5) -> None:
        from lyap_rl.triggering import SelfTriggeredLQR

        spec = env.durations
        if spec.fixed_duration is not None:
            raise ValueError("env must be elastic (fixed_rate_hz=None) for a self-triggered hold")
        super().__init__(env, params, elastic=True, line=line, speed_scale=speed_scale, speed_lead=speed_lead)
        grid = np.arange(1.0, 12.0 + 1e-9, 0.5) if speed_grid is None else np.asarray(speed_grid, dtype=float)
        if grid.ndim != 1 or len(grid) < 1 or not np.all(np.isfinite(grid)) or grid[0] <= 0 \
                or np.any(np.diff(grid) <= 0):
            raise ValueError(f"speed_grid must be increasing speeds > 0 (m/s), got {speed_grid!r}")
        self.speed_grid = grid
        L = params.wheelbase
        self.triggers = [SelfTriggeredLQR([[0.0, v], [0.0, 0.0]], [[0.0], [v / L]], Q=np.diag([1.0, 2.0]),
                                          R=[[4.0]], decay_fraction=decay_fraction, d_min=spec.d_min,
                                          d_max=spec.d_max, dt=spec.physics_dt) for v in grid]
        self.gains = np.array([t.K.reshape(-1) for t in self.triggers])  # equal at every speed (above)
        self.uncertified_holds = 0
        self.periodic = bool(periodic)
        if periodic and robust:
            raise ValueError("periodic and robust: choose one hold rule")
        self.disturbance_bound = self.curvature_disturbance_bound() if disturbance_bound is None \
            else float(disturbance_bound)
        self.robust = None
        if robust:
            from lyap_rl.robust_hold import RobustHold

            self.robust = [RobustHold(t, [[0.0], [v]], self.disturbance_bound, sigma) for t, v in zip(self.triggers, grid)]
        # tau_per(v) = tau_per(1) / v: one bound, at the grid's first speed, scaled to each grid speed
        self.periodic_bounds = (self.triggers[0].periodic_bound() * grid[0] / grid) if self.periodic else None

    def curvature_disturbance_bound(self) -> float:
        """``max |kappa_ff - kappa|`` (1/m) over the track and every hold this driver can take: the previewed
        mean curvature held as feed-forward at a decision against the track's curvature over the next
        ``v d_max`` metres, for every speed of the grid (the preview window grows with the speed)."""
        tr, k = self.track, np.asarray(self.k_ref, dtype=float)
        n, worst = len(k), 0.0
        csum = np.concatenate([[0.0], np.cumsum(np.concatenate([k, k, k]))])
        for v in self.speed_grid:
            ahead = int(round(max(v, 2.0) * self.p.preview / tr.spacing))
            ff = (csum[np.arange(n) + ahead + 1] - csum[np.arange(n)]) / (ahead + 1)  # mean of k[i .. i + ahead]
            reach = int(math.ceil(v * self.env.durations.d_max / tr.spacing))
            idx = (np.arange(n)[:, None] + np.arange(reach + 1)[None, :]) % n
            worst = max(worst, float(np.max(np.abs(ff[:, None] - k[idx]))))
        return worst

    def _duration(self, e: np.ndarray, v: float, window: np.ndarray) -> float:
        j = int(np.searchsorted(self.speed_grid, v, side="left"))
        if self.robust is not None:
            if j < len(self.robust):
                cert = self.robust[j].certify(e)
                self.uncertified_holds += not cert.certified
                return cert.hold
            # above the grid: the top speed's robust hold at the same distance
            top = self.triggers[-1]
            cert = self.robust[-1].certify(e)
            self.uncertified_holds += not cert.certified
            end = top.quantise(cert.hold * self.speed_grid[-1] / v)
            return float(min(max(end, top.d_min), top.d_max))
        if self.periodic:
            t = self.triggers[min(j, len(self.triggers) - 1)]
            bound = self.periodic_bounds[j] if j < len(self.triggers) else self.periodic_bounds[-1] * \
                self.speed_grid[-1] / v
            end = t.quantise(bound)
            self.uncertified_holds += end < t.d_min - 1e-12
            return float(min(max(end, t.d_min), t.d_max))
        if j < len(self.triggers):
            cert = self.triggers[j].certify(e)
            self.uncertified_holds += not cert.certified
            return cert.hold
        top = self.triggers[-1]
        end = top.quantise(top.certify(e).certified_to * self.speed_grid[-1] / v)
        self.uncertified_holds += end < top.d_min - 1e-12
        return float(min(max(end, top.d_min), top.d_max))


@dataclass(frozen=True)
class LapResult:
    """Outcome of one driven episode."""

    lap_completed: bool
    lap_time: float  # simulated seconds: at the line for a completed lap, else the episode's end
    decisions: int
    total_reward: float
    progress: float


def drive_lap(env: RacingEnvironment, driver: ReferenceDriver | None = None, frames: list | None = None,
              render_kwargs: dict | None = None, durations: list | None = None) -> LapResult:
    """Run one episode with the reference driver.

    Optionally collects a rendered frame after every decision in ``frames`` and
    the executed hold durations in ``durations``.
    """
    driver = driver or ReferenceDriver(env)
    ts = env.reset()
    total = 0.0
    while not ts.last():
        ts = env.step(driver.act())
        total += ts.reward
        if durations is not None:
            durations.append(env.info["duration"])
        if frames is not None:
            frames.append(env.physics.render(**(render_kwargs or {"height": 240, "width": 320, "camera_id": "top"})))
    done = bool(env.info["lap_completed"])
    # a completed lap is timed where the car crossed the line (within the hold), an unfinished one at its end
    return LapResult(done, float(env.info["lap_time"]) if done else env.sim_time, env.decisions, total,
                     float(env.info["progress"]))
