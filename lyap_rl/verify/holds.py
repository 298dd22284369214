"""Check a self-triggered loop: ``V(x(t)) <= e^{-lambda t} V(x_0)`` along simulated sampled-data trajectories.

The plant is integrated independently of the controller's own hold map (``scipy.integrate.solve_ivp``,
rtol 1e-10, dense output), and each hold is checked at many instants inside it and at its end, against
the envelope from the hold's start, ``V(x(t_k + s)) <= e^{-lambda s} V(x_k)``; the envelopes chain to the
whole trajectory. The verdict follows the library's rules: *refuted* with the state, hold and instant of a
violation; *holds* when no violation is found **and** the controller's periodic bound is at least
``d_min``: then every direction's hold is certified by the controller's certificate (``tau(x) >= periodic bound``), so
the guarantee is analytic for every initial state and the simulation checks that the code does what the
bound says; *inconclusive* otherwise (some directions cannot be certified down to ``d_min``).
"""

from __future__ import annotations

import math
import time
from typing import Callable, NamedTuple

import numpy as np
from scipy.integrate import solve_ivp

from .result import VerificationResult


class ExactCrossing(NamedTuple):
    """:func:`exact_crossing`'s answer: the first crossing (s), and where on the scan before it ``f`` peaks."""

    crossing: float
    peak: float


def exact_crossing(ctrl, x, horizon: float, points: int = 2000) -> ExactCrossing:
    """The first ``s`` in ``(0, horizon]`` where ``V`` leaves its envelope along the held loop of ``ctrl`` from
    ``x`` (``horizon`` when it does not), computed apart from the controller's certificate: ``P`` from
    ``scipy.linalg.solve_continuous_lyapunov``, the decay from scipy's generalised eigenvalues, the held trajectory
    from ``expm([[A, -BK], [0, 0]] s)`` applied to ``[x; x]`` (not the controller's hold map), the crossing of
    ``f(s) = x(s)' P x(s) / x' P x - e^{-lambda s}`` bracketed on ``points`` grid points and refined by ``brentq``.
    Also the grid point before it where ``f`` is largest (where ``f`` touches 0 without crossing, near a
    tangency)."""
    from scipy import linalg
    from scipy.optimize import brentq

    A, B, K = ctrl.A, ctrl.B, ctrl.K
    x = np.asarray(x, dtype=np.float64)
    n = len(A)
    P = linalg.solve_continuous_lyapunov((A - B @ K).T, -ctrl.Q_V)
    lam = (ctrl.decay / ctrl.lambda_0) * min(linalg.eigvals(ctrl.Q_V, P).real)
    big = np.zeros((2 * n, 2 * n))
    big[:n, :n], big[:n, n:] = A, -B @ K
    z0, v0 = np.concatenate([x, x]), float(x @ P @ x)

    def f(s: float) -> float:
        xs = (linalg.expm(big * s) @ z0)[:n]
        return float(xs @ P @ xs) / v0 - math.exp(-lam * s)

    grid = np.linspace(0.0, horizon, points + 1)[1:]
    values = np.array([f(s) for s in grid])
    pos = np.flatnonzero(values > 0)
    if not len(pos):
        return ExactCrossing(float(horizon), float(grid[int(np.argmax(values))]))
    i = int(pos[0])
    peak = float(grid[int(np.argmax(values[:i]))]) if i else 0.0
    return ExactCrossing(float(brentq(f, grid[i - 1] if i else 1e-9, grid[i], xtol=1e-12)), peak)


def _hold_trajectory(A: np.ndarray, B: np.ndarray, x0: np.ndarray, u: np.ndarray, s: float, points: int):
    sol = solve_ivp(lambda t, x: A @ x + B @ u, (0.0, s), x0, rtol=1e-10, atol=1e-12, dense_output=True)
    ts = np.linspace(0.0, s, points + 1)[1:]
    return ts, sol.sol(ts).T


def check_sampled_data_decay(ctrl, *, n_states: int = 50, horizon: float = 5.0, seed: int = 0,
                             hold: Callable[[np.ndarray], float] | None = None, points_per_hold: int = 40,
                             name: str = "self-triggered LQR", rtol: float = 1e-9) -> VerificationResult:
    """Simulate the loop of ``ctrl`` (a :class:`~lyap_rl.triggering.SelfTriggeredLQR`) from ``n_states`` random
    initial states for ``horizon`` seconds and check the decay at ``points_per_hold`` instants of every hold.

    ``hold``: a hold rule to check instead of ``ctrl.hold`` (e.g. a planted fault); ``rtol``: relative slack
    for the integration error.

    Examples
    --------
    >>> from lyap_rl.triggering import SelfTriggeredLQR
    >>> from lyap_rl.verify.holds import check_sampled_data_decay
    >>> tab = SelfTriggeredLQR([[0, 1], [-2, 3]], [[0], [1]], K=[[-1, 4]], d_min=0.01, d_max=2.0, dt=0.01)
    >>> check_sampled_data_decay(tab, n_states=5, horizon=2.0).status
    'holds'
    >>> longer = lambda x: min(tab.hold(x) + tab.dt, tab.d_max)  # a planted fault: one grid step too long
    >>> check_sampled_data_decay(tab, n_states=5, horizon=2.0, hold=longer).status
    'refuted'
    """
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    A, B, K, P, lam = ctrl.A, ctrl.B, ctrl.K, ctrl.P, ctrl.decay
    n_checked, uncertified, worst = 0, 0, math.inf
    found = None
    for i in range(n_states):
        x = rng.normal(size=A.shape[0])
        t = 0.0
        while t < horizon and found is None:
            if hold is None:
                cert = ctrl.certify(x)
                s, uncertified = cert.hold, uncertified + (not cert.certified)
            else:
                s = float(hold(x))
            u = -K @ x  # the guarantee is for the unsaturated law
            ts, xs = _hold_trajectory(A, B, x, u, s, points_per_hold)
            v0 = float(x @ P @ x)
            v = np.einsum("ki,ij,kj->k", xs, P, xs)
            env = np.exp(-lam * ts) * v0
            margin = (env - v) / max(v0, 1e-300)
            n_checked += len(ts)
            j = int(np.argmin(margin))
            worst = min(worst, float(margin[j]))
            if margin[j] < -rtol:
                found = {"initial_state_index": i, "state": x.tolist(), "hold": s, "instant": float(ts[j]),
                         "V": float(v[j]), "envelope": float(env[j]), "time": t}
            x, t = xs[-1], t + s
        if found is not None:
            break
    statement = (f"V(x(t)) <= exp(-lambda t) V(x_0) along the sampled-data loop ({name}, lambda = {lam:.4g}, "
                 f"holds in [{ctrl.d_min}, {ctrl.d_max}] s)")
    method = ("simulation of the loop by solve_ivp (independent of the controller's hold map), "
              f"{points_per_hold} instants per hold, {n_states} random initial states, {horizon} s each; "
              "holds certified by the controller's certificate (grid, per-state curvature, bisection)")
    runtime = time.perf_counter() - t0
    if found is not None:
        return VerificationResult(f"triggering:{name}", statement, "refuted", worst, method, n_checked, seed, found,
                                  runtime)
    bound = ctrl.periodic_bound()
    status = "holds" if hold is None and bound >= ctrl.d_min - 1e-12 else "inconclusive"
    return VerificationResult(f"triggering:{name}", statement, status, worst, method, n_checked, seed, None, runtime,
                              {"uncertified_holds": uncertified, "periodic_bound": bound,
                               "checked_rule": "controller" if hold is None else "given hold rule"})


# multiples of a direction whose naive norm underflows (below ~1e-154 its square is 0) or overflows (above ~1e154)
SCALES = (1e-300, 1e-170, 1e-100, 1e-3, 1.0, 1e3, 1e100, 1e160, 1e300)


def check_scale_invariance(ctrl, *, n_states: int = 50, seed: int = 0, scales=SCALES,
                           certify: Callable[[np.ndarray], object] | None = None,
                           name: str = "self-triggered LQR") -> VerificationResult:
    """Check that the hold is a function of the direction of ``x`` alone: ``tau(c x) = tau(x)`` for every
    ``c != 0``, certificate flag included.

    The decay condition ``x' M(s) x <= 0`` is homogeneous of degree 2 in ``x``, so the certified hold is
    homogeneous of degree 0. For ``n_states`` random directions ``x`` and every ``c`` in ``scales`` and its
    negative, the certificate of ``c x`` must equal that of ``x``; the refutation names the direction, the
    multiple and both certificates. ``certify``: a rule to check instead of ``ctrl.certify`` (e.g. a planted
    fault); it returns an object with ``hold`` and ``certified``.

    Examples
    --------
    >>> from lyap_rl.triggering import SelfTriggeredLQR
    >>> from lyap_rl.verify.holds import check_scale_invariance
    >>> tab = SelfTriggeredLQR([[0, 1], [-2, 3]], [[0], [1]], K=[[-1, 4]], d_min=0.01, d_max=2.0, dt=0.01)
    >>> r = check_scale_invariance(tab, n_states=3)
    >>> r.status, r.n_checked
    ('holds', 54)
    """
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    rule = ctrl.certify if certify is None else certify
    n_checked, found, worst = 0, None, 0.0
    for i in range(n_states):
        x = rng.normal(size=ctrl.A.shape[0])
        ref = rule(x)
        for c in (*scales, *(-c for c in scales)):
            cert = rule(c * x)
            n_checked += 1
            gap = abs(cert.hold - ref.hold)
            worst = max(worst, gap)
            if gap > 1e-12 or cert.certified != ref.certified:
                found = {"initial_state_index": i, "direction": x.tolist(), "multiple": c,
                         "hold": cert.hold, "certified": bool(cert.certified),
                         "hold_of_direction": ref.hold, "certified_of_direction": bool(ref.certified)}
                break
        if found is not None:
            break
    statement = (f"the hold depends on the direction of x only: tau(c x) = tau(x), certified alike, for multiples "
                 f"c = +-{min(scales):.0e} ... +-{max(scales):.0e} ({name})")
    method = (f"{n_states} random directions x {2 * len(scales)} multiples each, certificates compared exactly "
              "(holds within 1e-12 s, the flag equal)")
    status = "refuted" if found is not None else "holds"
    return VerificationResult(f"triggering-scale:{name}", statement, status, -worst, method, n_checked, seed, found,
                              time.perf_counter() - t0)


def _disturbed_hold(A, B, E, x0, u, s, points, disturbance, max_step):
    sol = solve_ivp(lambda t, x: A @ x + B @ u + E @ disturbance(t, x), (0.0, s), x0, rtol=1e-10, atol=1e-12,
                    dense_output=True, max_step=max_step)
    ts = np.linspace(0.0, s, points + 1)[1:]
    return ts, sol.sol(ts).T


def check_robust_envelope(robust, *, n_states: int = 20, horizon: float = 5.0, seed: int = 0,
                          disturbance: str = "worst", points_per_hold: int = 40, scale: float = 1.0,
                          name: str = "robust self-triggered LQR", rtol: float = 1e-7) -> VerificationResult:
    """Simulate the disturbed loop of ``robust`` (a :class:`~lyap_rl.robust_hold.RobustHold`) and check the
    robust envelope ``N(x(t_k + tau)) <= e^{-lambda tau / 2} N(x_k) + w_bar beta(tau)`` at ``points_per_hold``
    instants of every hold, the ISS recursion ``N(x_k) <= r + e^{-lambda t_k / 2} max(N(x_0) - r, 0)`` at every
    sample (``r`` = :attr:`~lyap_rl.robust_hold.RobustHold.ball_any`), and that once a sample is inside the
    rule's ball (:attr:`~lyap_rl.robust_hold.RobustHold.ball`) every later sample is too and ``N`` stays within
    :attr:`~lyap_rl.robust_hold.RobustHold.ultimate_bound`.

    ``disturbance``: ``"worst"``, the greedy worst case ``w = w_bar E' P x / |E' P x|`` (it raises ``V`` as fast
    as the bound allows), or ``"random"``, piecewise constant in the ball (a new draw every ``dt / 4``).
    ``scale``: the initial states' size, in units of the ultimate bound (1: starting at its edge; larger
    starts show the decay into it). The plant is integrated by ``solve_ivp`` with the disturbance as a
    function of time and state, independently of the bound.

    Examples
    --------
    >>> from lyap_rl.robust_hold import RobustHold
    >>> from lyap_rl.triggering import SelfTriggeredLQR
    >>> from lyap_rl.verify.holds import check_robust_envelope
    >>> tab = SelfTriggeredLQR([[0, 1], [-2, 3]], [[0], [1]], K=[[-1, 4]], d_min=0.01, d_max=2.0, dt=0.01)
    >>> check_robust_envelope(RobustHold(tab, tab.B, 0.1), n_states=2, horizon=1.0, disturbance="random").status
    'holds'
    """
    if disturbance not in ("worst", "random"):
        raise ValueError(f"disturbance must be 'worst' or 'random', got {disturbance!r}")
    t0 = time.perf_counter()
    rng = np.random.default_rng(seed)
    ctrl = robust.ctrl
    A, B, E, K, P, lam, w_bar = ctrl.A, ctrl.B, robust.E, ctrl.K, ctrl.P, ctrl.decay, robust.w_bar
    r, ball, q = robust.ball_any, robust.ball, E.shape[1]
    n_checked, worst, found, contracting, holds = 0, math.inf, None, 0, 0

    for i in range(n_states):
        x = rng.normal(size=A.shape[0])
        x *= scale * max(robust.ultimate_bound, 1e-12) / robust.norm(x)
        n_start, t, inside = robust.norm(x), 0.0, False
        switch = ctrl.dt / 4
        draws = rng.normal(size=(int(horizon / switch) + 8, q))  # the random disturbance: a draw every dt / 4
        draws *= (w_bar * rng.uniform(size=(len(draws), 1)) ** (1 / q)) / np.linalg.norm(draws, axis=1, keepdims=True)

        def worst_case(_tau, y):
            g = E.T @ (P @ y)
            ng = float(np.linalg.norm(g))
            return w_bar * g / ng if ng > 0 else np.zeros(q)

        while t < horizon and found is None:
            cert = robust.certify(x)
            s = cert.hold
            holds += 1
            contracting += cert.contracting

            def random_case(tau, _y, offset=t):
                return draws[min(int((offset + tau) / switch), len(draws) - 1)]

            w = worst_case if disturbance == "worst" else random_case
            u = -K @ x  # the guarantee is for the unsaturated law
            ts, xs = _disturbed_hold(A, B, E, x, u, s, points_per_hold, w, s / 200)
            n0 = robust.norm(x)
            ns = np.sqrt(np.maximum(np.einsum("ki,ij,kj->k", xs, P, xs), 0.0))
            env = np.array([robust.envelope(n0, tau) for tau in ts])
            margin = (env - ns) / np.maximum(env, 1e-300)  # relative to the envelope
            n_checked += len(ts)
            j = int(np.argmin(margin))
            worst = min(worst, float(margin[j]))
            t += s
            iss = r + math.exp(-lam * t / 2) * max(n_start - r, 0.0)
            left = inside and (ns[-1] > ball * (1 + rtol) or ns.max() > robust.ultimate_bound * (1 + rtol))
            if margin[j] < -rtol or ns[-1] > iss * (1 + rtol) + 1e-300 or left:
                found = {"initial_state_index": i, "state": x.tolist(), "hold": s, "instant": float(ts[j]),
                         "N": float(ns[j]), "envelope": float(env[j]), "time": t - s,
                         "N_end": float(ns[-1]), "iss_bound": iss, "left_the_ball": bool(left),
                         "disturbance": disturbance}
            inside = inside or ns[-1] <= ball
            x = xs[-1]
        if found is not None:
            break
    statement = (f"N(x(t_k + tau)) <= exp(-lambda tau/2) N(x_k) + w_bar beta(tau) in every hold and N(x_k) <= r + "
                 f"exp(-lambda t_k/2) (N(x_0) - r)+ under a {disturbance} disturbance |w| <= {w_bar:g} ({name}, "
                 f"r = {r:.4g}, ultimate bound {robust.ultimate_bound:.4g})")
    method = (f"solve_ivp of xdot = A x + B u + E w (independent of the bound), {points_per_hold} instants per hold, "
              f"{n_states} random initial states at {scale:g} x the ultimate bound, {horizon} s each")
    status = "refuted" if found is not None else "holds"
    return VerificationResult(f"robust-triggering:{name}", statement, status, worst, method, n_checked, seed, found,
                              time.perf_counter() - t0, None if found is not None else
                              {"holds": holds, "contracting_holds": contracting, "ball": ball, "ball_any": r,
                               "ultimate_bound": robust.ultimate_bound})
