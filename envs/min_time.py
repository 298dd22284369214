"""Minimum-time lap of the racing car on a track: the lap-time limit of the racing testbed (casadi + IPOPT).

Direct collocation along the track in curvilinear coordinates: at ``N + 1`` stations ``s_k`` of the
centreline, the lateral offset ``e`` (m, positive to the left), the heading relative to the
centreline ``xi`` and the speed ``v``; per interval the longitudinal acceleration ``a_x`` and the
curvature ``kappa_v`` of the car's own path. With the interval's midpoint values and the centreline
curvature ``kappa``, the car drives ``h = ds (1 - kappa e) / cos xi`` metres and

    e_{k+1} - e_k = ds (1 - kappa e) tan xi,       xi_{k+1} - xi_k = kappa_v h - kappa ds,
    v_{k+1}^2 - v_k^2 = 2 a_x h,                   dt_k = 2 h / (v_k + v_{k+1})

(constant acceleration over the interval, exact for it and valid from a standing start). The car
model takes its constants from :class:`~lyap_rl.envs.racing_model.CarParams`: tyre grip as a friction
circle ``a_x^2 + (v^2 kappa_v)^2 <= (mu g)^2``; rear-wheel drive whose torque falls linearly with
wheel speed, ``a_x <= 2 T_0 (1 - v / (r w_top)) / (r m)``; viscous brakes, ``a_x >= -4 b v / (r^2 m)``;
the steering limit ``|kappa_v| <= tan(delta_max) / L``; and the walls, ``|e| <= w/2 - half width``.
It is a point-mass model: load transfer, yaw dynamics and tyre slip are left out, so ``T*`` is the
limit of this model, an estimate of (not a bound on) what the simulated car can do. Minimise
``T = sum dt_k``. ``start="standing"``: from rest on the start line, as the environment starts a lap;
``"flying"``: the periodic lap (state at the end = state at the start).
"""

from __future__ import annotations

import time
from dataclasses import dataclass

import numpy as np

from .racing_model import CarParams
from .track import Track

G = 9.81


@dataclass
class MinTimeLap:
    """A minimum-time lap.

    Attributes
    ----------
    lap_time : float
        ``T*`` (s).
    s, offset, heading_error, speed : (N + 1,) arrays
        Stations along the centreline (m), lateral offset (m, left positive), heading relative to the
        centreline (rad) and speed (m/s) there.
    accel, path_curvature : (N,) arrays
        Longitudinal acceleration (m/s^2) and the car's path curvature (1/m) per interval.
    racing_line : (N + 1, 2) array
        The line in world coordinates.
    start : str
    solve_time : float
        Seconds IPOPT took.
    status : str
        IPOPT's return status.
    """

    lap_time: float
    s: np.ndarray
    offset: np.ndarray
    heading_error: np.ndarray
    speed: np.ndarray
    accel: np.ndarray
    path_curvature: np.ndarray
    racing_line: np.ndarray
    start: str
    solve_time: float
    status: str


def car_limits(car: CarParams) -> dict[str, float]:
    """The point-mass model's constants from the MuJoCo car's parameters."""
    mass = car.chassis_mass + 4 * car.wheel_mass
    r = car.wheel_radius
    return {"mass": mass, "mu_g": car.grip * G, "drive0": 2 * car.drive_torque / (r * mass),
            "v_top": r * car.top_wheel_speed, "brake_per_speed": 4 * car.brake_gain / (r * r * mass),
            "kappa_max": float(np.tan(car.max_steer) / (2 * car.wheelbase_half)),
            "half_width": car.track_half + r}


def min_time_lap(track: Track | None = None, car: CarParams | None = None, *, start: str = "standing",
                 n: int | None = None, max_iter: int = 3000) -> MinTimeLap:
    """Solve the minimum-time lap (see the module docstring).

    Parameters
    ----------
    track, car
        Geometry and car constants; defaults give the racing task's.
    start
        ``"standing"`` (from rest on the start line) or ``"flying"`` (periodic).
    n
        Collocation intervals; default one per metre of track (at least 100).
    max_iter
        IPOPT iteration limit.
    """
    import casadi as ca

    if start not in ("standing", "flying"):
        raise ValueError(f"start must be 'standing' or 'flying', got {start!r}")
    track = track or Track()
    car = car or CarParams()
    lim = car_limits(car)
    n = n or max(100, int(round(track.length)))
    if isinstance(n, bool) or not isinstance(n, int) or n < 10:
        raise ValueError(f"n must be an integer >= 10, got {n!r}")
    e_max = track.width / 2 - lim["half_width"]
    if e_max <= 0:
        raise ValueError(f"track width {track.width} leaves no room for a car {2 * lim['half_width']:.2f} m wide")
    L = track.length
    ds = L / n
    s = np.arange(n + 1) * ds
    # centreline curvature at the interval midpoints (periodic)
    kappa = np.interp((s[:-1] + ds / 2) % L, track.arclength, track.curvature, period=L)

    opti = ca.Opti()
    e, xi, v = opti.variable(n + 1), opti.variable(n + 1), opti.variable(n + 1)
    ax, kv = opti.variable(n), opti.variable(n)
    em, xim = (e[:-1] + e[1:]) / 2, (xi[:-1] + xi[1:]) / 2
    shrink = 1 - kappa * em
    h = ds * shrink / ca.cos(xim)
    opti.subject_to(e[1:] - e[:-1] == ds * shrink * ca.tan(xim))
    opti.subject_to(xi[1:] - xi[:-1] == kv * h - kappa * ds)
    opti.subject_to(v[1:] ** 2 - v[:-1] ** 2 == 2 * ax * h)
    vm = (v[:-1] + v[1:]) / 2
    v2m = (v[:-1] ** 2 + v[1:] ** 2) / 2
    opti.subject_to(ax ** 2 + (v2m * kv) ** 2 <= lim["mu_g"] ** 2)
    opti.subject_to(ax <= lim["drive0"] * (1 - vm / lim["v_top"]))
    opti.subject_to(ax >= -lim["brake_per_speed"] * vm)
    opti.subject_to(opti.bounded(-lim["kappa_max"], kv, lim["kappa_max"]))
    opti.subject_to(opti.bounded(-e_max, e, e_max))
    opti.subject_to(opti.bounded(-1.0, xi, 1.0))
    opti.subject_to(v >= 0)
    opti.subject_to(v[1:] + v[:-1] >= 1e-3)
    dt = 2 * h / (v[:-1] + v[1:])
    opti.minimize(ca.sum1(dt))
    if start == "standing":
        opti.subject_to(v[0] == 0)
        opti.subject_to(e[0] == 0)
        opti.subject_to(xi[0] == 0)
    else:
        opti.subject_to(e[-1] == e[0])
        opti.subject_to(xi[-1] == xi[0])
        opti.subject_to(v[-1] == v[0])
    # initial guess: the centreline at a curvature-limited, smoothed speed
    k_nodes = np.interp(s % L, track.arclength, track.curvature, period=L)
    v_guess = np.minimum(np.sqrt(0.8 * lim["mu_g"] / np.maximum(np.abs(k_nodes), 1e-3)), 0.8 * lim["v_top"])
    v_guess = np.convolve(np.pad(v_guess, 25, mode="wrap"), np.ones(51) / 51, mode="valid")
    if start == "standing":
        v_guess = np.minimum(v_guess, np.sqrt(2 * 0.5 * lim["drive0"] * s + 0.25))
    opti.set_initial(v, v_guess)
    opti.set_initial(e, 0.0)
    opti.set_initial(xi, 0.0)
    opti.set_initial(kv, kappa)
    opti.set_initial(ax, 0.0)
    opti.solver("ipopt", {"print_time": False}, {"print_level": 0, "max_iter": max_iter, "tol": 1e-8})
    t0 = time.perf_counter()
    try:
        sol = opti.solve()
        status = "Solve_Succeeded"
        get = sol.value
    except RuntimeError as exc:  # keep the last iterate, with its status, rather than nothing
        status = f"failed: {exc}"
        get = opti.debug.value
    solve_time = time.perf_counter() - t0
    E, XI, V = (np.asarray(get(x)).ravel() for x in (e, xi, v))
    idx = np.interp(s % L, track.arclength, np.arange(track.n_points), period=L)
    pts = np.stack([np.interp(idx, np.arange(track.n_points), track.points[:, j], period=track.n_points)
                    for j in range(2)], axis=1)
    nrm = np.stack([np.interp(idx, np.arange(track.n_points), track.normals()[:, j], period=track.n_points)
                    for j in range(2)], axis=1)
    line = pts + E[:, None] * nrm / np.linalg.norm(nrm, axis=1, keepdims=True)
    return MinTimeLap(float(np.sum(np.asarray(get(dt)))), s, E, XI, V, np.asarray(get(ax)).ravel(),
                      np.asarray(get(kv)).ravel(), line, start, solve_time, status)


def validate_in_simulator(margin: float = 0.25, speed_lead: float = 0.2, rate_hz: float = 30.0, seed: int = 1,
                          speed_scale: float = 1.0) -> dict[str, float]:
    """Drive the minimum-time line in MuJoCo and compare the lap time with ``T*``.

    The line is solved on the track narrowed by ``margin`` metres on each side (room for the tracking
    errors of a real controller), and driven by :class:`~lyap_rl.envs.driver.ReferenceDriver` with that
    line's references, its speed profile times ``speed_scale`` and a ``speed_lead`` speed preview, at
    ``rate_hz``, from the environment's standing start.

    Returns
    -------
    dict
        ``t_star`` (full width), ``t_star_line`` (the narrowed track's, the line driven), ``lap_time``
        (MuJoCo, simulated seconds), ``lap_completed`` and ``ratio = lap_time / t_star_line``.
    """
    from .driver import ReferenceDriver, drive_lap
    from .racing import RacingConfig, make_racing

    if not 0 <= margin < Track().width / 2:
        raise ValueError(f"margin must be in [0, {Track().width / 2}) metres, got {margin}")
    full = min_time_lap(start="standing")
    line = min_time_lap(Track(width=Track().width - 2 * margin), start="standing")
    env = make_racing(RacingConfig(fixed_rate_hz=rate_hz), seed=seed)
    try:
        res = drive_lap(env, ReferenceDriver(env, line=line, speed_scale=speed_scale, speed_lead=speed_lead))
    finally:
        env.close()
    return {"t_star": full.lap_time, "t_star_line": line.lap_time, "lap_time": res.lap_time,
            "lap_completed": bool(res.lap_completed), "ratio": res.lap_time / line.lap_time,
            "decisions": res.decisions}
