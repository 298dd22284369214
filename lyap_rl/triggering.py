"""Self-triggered control: a certified, Lyapunov-derived hold duration for a linear plant.

Plant ``xdot = A x + B u`` with state feedback ``u = -K x_k`` held on ``[t_k, t_k + s)`` (python-control's sign
convention). Then ``x(t_k + s) = Lambda(s) x_k`` with

    Lambda(s) = e^{A s} - Gamma(s) K,    Gamma(s) = int_0^s e^{A r} dr B,

both read off one matrix exponential, ``expm([[A, B], [0, 0]] s) = [[e^{As}, Gamma(s)], [0, I]]``. With
``A_cl = A - B K`` Hurwitz, ``P`` solving ``A_cl' P + P A_cl = -Q_V`` and a decay rate
``0 < lambda < lambda_0 = lambda_min(P^{-1/2} Q_V P^{-1/2})``, the next hold is

    tau(x_k) = max { tau in [d_min, d_max] : f(s) = x_k' M(s) x_k <= 0 for all s in [0, tau] },
    M(s) = Lambda(s)' P Lambda(s) - e^{-lambda s} P,

and then ``V(x(t)) = x(t)' P x(t) <= e^{-lambda t} V(x_0)`` along the whole sampled-data loop (each hold keeps
``V`` under the exponential envelope from its start, and the envelopes chain). This is the self-triggered
rule of Mazo, Anta and Tabuada ("An ISS self-triggered implementation of linear controllers", Automatica
46(8), 2010) and Anta and Tabuada (IEEE TAC 55(9), 2010); see the tutorial of Heemels, Johansson and Tabuada
(CDC 2012).

**Certified, not sampled.** ``f(0) = 0`` and ``f'(0) = x'(-Q_V + lambda P) x < 0``. On a grid of step ``h``
the exact ``M(s_j)``, ``M''(s_j)`` and ``M'''(s_j)`` are stored, and between grid points the third and fourth
derivatives are bounded by matrix norms: ``|M'''(s)| <= D3_j`` and ``|M''''(s)| <= D4_j`` on ``[s_j, s_j + h]``
(``_derivative_bounds``). On an interval ``[a, a + w]`` inside it, with ``c_2 = x' M''(a) x`` and
``c_3 = x' M'''(a) x`` for a unit ``x``, ``f''`` lies within both ``c_2 +- w D3_j`` and
``c_2 + [min(0, c_3 w), max(0, c_3 w)] +- D4_j w^2 / 2`` (Taylor's theorem), and the tighter of the two is used:
the curvature is the state's own, the cancellations in ``A_cl' P + P A_cl`` kept, and the norm bounds enter only
at order ``w`` or ``w^2`` (the second is what certifies a stiff closed loop, a high-gain ``K``, whose ``D3`` is
orders of magnitude above its state's curvature). Then

* the first interval is covered by Taylor, ``f(r) <= f'(0) r + max(0, sup f'') r^2 / 2 <= 0``;
* a later one where the linear interpolation's error bound keeps ``f`` below 0,
  ``max(f(a), f(a + w)) + max(0, -inf f'') w^2 / 8 <= 0``;
* an interval that neither rule covers is bisected (exact ``M`` and ``M''`` at its midpoint), up to
  :data:`MAX_DEPTH` times: a coarse grid or a near-tangency costs a few more matrix exponentials, not the
  certificate.

The certified hold is the end of the first stretch from 0 that these rules cover, cut at ``d_max`` and
quantised down to the duration grid ``dt``. ``tau(c x) = tau(x)`` for every ``c != 0`` because ``f`` is
quadratic in ``x``: it is computed on ``x / |x|``, normalised without underflow or overflow.
:meth:`SelfTriggeredLQR.periodic_bound` applies the same rules to ``lambda_max(M(s))`` (with the extreme
eigenvalues of ``M''`` for the curvature) on a horizon of its own: the longest constant period with the same
guarantee for every state, beyond ``d_max`` where it lies there.

**Uncertified holds are never silent.** Where even ``d_min`` cannot be certified (the plant cannot hold
shorter), :meth:`~SelfTriggeredLQR.certify` says so (``certified=False``), and :meth:`~SelfTriggeredLQR.hold` and
:meth:`~SelfTriggeredLQR.act` raise :class:`UncertifiedHoldError` unless the caller passes
``allow_uncertified=True``.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import linalg


def _matrix(name: str, value, shape: tuple[int | None, int | None]) -> np.ndarray:
    try:
        m = np.atleast_2d(np.asarray(value, dtype=np.float64))
    except (TypeError, ValueError):
        raise ValueError(f"{name} must be a numeric matrix, got {value!r}") from None
    if m.ndim != 2 or any(want is not None and got != want for got, want in zip(m.shape, shape)):
        raise ValueError(f"{name} must have shape {tuple('n' if s is None else s for s in shape)}, got {m.shape}")
    if not np.all(np.isfinite(m)):
        raise ValueError(f"{name} must be finite")
    return m


def _hold_blocks(A: np.ndarray, B: np.ndarray, s: float) -> tuple[np.ndarray, np.ndarray]:
    """``(e^{As}, Gamma(s) = int_0^s e^{Ar} dr B)``, the blocks of one matrix exponential."""
    n, m = B.shape
    aug = np.zeros((n + m, n + m))
    aug[:n, :n], aug[:n, n:] = A, B
    E = linalg.expm(aug * s)
    return E[:n, :n], E[:n, n:]


def hold_map(A: np.ndarray, B: np.ndarray, K: np.ndarray, s: float) -> np.ndarray:
    """``Lambda(s) = e^{As} - (int_0^s e^{Ar} dr) B K``: the state after holding ``u = -K x`` for ``s`` seconds."""
    eas, gamma = _hold_blocks(A, B, s)
    return eas - gamma @ K


MAX_DEPTH = 12  # bisections of one grid interval before its stretch is given up (h / 4096)
# A bound counts as <= 0 only below -REL_TOL |P| max(1, sup |Lambda|)^2 on its grid interval: the rounding scale
# of the computed M = Lambda' P Lambda - e^{-lambda s} P (about 45 machine epsilons of it). Scaled by |P| alone it
# would either miss the rounding where |Lambda| grows or, for directions with x' P x far below |P|, swamp the
# slope x' (Q_V - lambda P) x near s = 0 and certify nothing.
REL_TOL = 1e-14
PERIODIC_HORIZON = 1000.0  # the periodic bound's search stops at this many d_max (reported as a lower bound)


class UncertifiedHoldError(ValueError):
    """No hold in ``[d_min, d_max]`` is certified for this state: even ``d_min`` may leave the envelope."""


@dataclass(frozen=True)
class HoldCertificate:
    """A certified hold: ``hold`` (quantised, in ``[d_min, d_max]``), the certified end ``certified_to``
    before quantisation (at most ``d_max``), and whether the guarantee covers the returned hold (False only
    when even ``d_min`` could not be certified and ``d_min`` is returned because the plant cannot hold
    shorter)."""

    hold: float
    certified_to: float
    certified: bool


def _unit(x: np.ndarray) -> np.ndarray | None:
    """``x / |x|`` without underflow or overflow (scaled by its largest entry first); None for ``x = 0``."""
    top = float(np.max(np.abs(x)))
    if top == 0.0:
        return None
    y = x / top
    return y / np.linalg.norm(y)


class _Grid:
    """``M``, ``M''``, ``M'''`` at ``s_j = j h``, and the bounds ``D3_j >= sup |M'''|``, ``D4_j >= sup |M''''|``
    on ``[s_j, s_j + h]`` for one controller; ``at(s)`` gives ``(M, M'', M''')`` at any ``s`` (one matrix
    exponential)."""

    def __init__(self, ctrl: "SelfTriggeredLQR", h: float, end: float) -> None:
        self.ctrl, self.h = ctrl, h
        self.s = np.arange(int(round(end / h)) + 1) * h
        self.exps = [_hold_blocks(ctrl.A, ctrl.B, s) for s in self.s]
        triples = [self._derivatives(E, G, s) for (E, G), s in zip(self.exps, self.s)]
        self.M, self.M2, self.M3 = (np.array([t[k] for t in triples]) for k in range(3))
        self.D3, self.D4, lam = ctrl._derivative_bounds(self.s[:-1], self.exps[:-1], h)
        self.tol = REL_TOL * float(np.linalg.norm(ctrl.P, 2)) * np.maximum(1.0, lam) ** 2

    def _derivatives(self, E: np.ndarray, G: np.ndarray, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        c = self.ctrl
        L = E - G @ c.K  # Lambda(s)
        L1 = E @ c.A_cl  # Lambda'(s) = e^{As} A_cl
        L2 = c.A @ L1  # Lambda''(s) = A e^{As} A_cl
        L3 = c.A @ L2  # Lambda'''(s) = A^2 e^{As} A_cl
        env = math.exp(-c.decay * s)
        # Leibniz's terms come in transposed pairs (P is symmetric): L_i' P L_k + L_k' P L_i = X + X'
        PL, PL1 = c.P @ L, c.P @ L1
        X20, X30, X21 = L2.T @ PL, L3.T @ PL, L2.T @ PL1
        M = L.T @ PL - env * c.P
        M2 = X20 + X20.T + 2 * L1.T @ PL1 - c.decay**2 * env * c.P
        M3 = X30 + X30.T + 3 * (X21 + X21.T) + c.decay**3 * env * c.P
        return (M + M.T) / 2, (M2 + M2.T) / 2, (M3 + M3.T) / 2

    def at(self, s: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        E, G = _hold_blocks(self.ctrl.A, self.ctrl.B, s)
        return self._derivatives(E, G, s)


def _certified_end(grid: _Grid, f: np.ndarray, c: np.ndarray, slope0: float, value, curvature) -> float:
    """End of the certified stretch from 0 of a function with ``f(0) = 0``, ``f'(0) <= -slope0`` and values ``f``
    at ``grid``'s points. ``c[j]`` is what bounds its curvature from ``s_j``: ``curvature(c[j], w, j)`` gives
    ``(lo, up)`` with ``lo <= f'' <= up`` on ``[s_j, s_j + w]`` (arrays of rows and ``j`` a slice alike);
    ``value(M, M2, M3)`` maps the exact matrices at a bisection point to ``(f, c)`` there (module docstring)."""
    h, tol = grid.h, grid.tol
    if slope0 <= tol[0]:
        return 0.0

    def covered(a: float, w: float, fa: float, fb: float, ca: np.ndarray, j: int) -> bool:
        lo, up = curvature(ca, w, j)
        if a == 0.0:  # Taylor from f(0) = 0: f(r) <= -slope0 r + max(0, sup f'') r^2 / 2, convex in r
            return -slope0 * w + max(0.0, float(up)) * w * w / 2 <= -tol[j]
        # the error of linear interpolation: f <= max(f(a), f(a + w)) + max(0, -inf f'') w^2 / 8
        return max(fa, fb) + max(0.0, -float(lo)) * w * w / 8 <= -tol[j]

    def refine(a: float, b: float, fa: float, fb: float, ca: np.ndarray, j: int, depth: int) -> float:
        """The certified end within ``[a, b]`` (``b`` itself when all of it is: the endpoints are passed, not
        recomputed, so a covered interval never ends a rounding error short of its grid point)."""
        if covered(a, b - a, fa, fb, ca, j):
            return b
        if depth >= MAX_DEPTH or (a > 0.0 and fa > -tol[j]):
            return a
        m = (a + b) / 2
        fm, cm = value(*grid.at(m))
        left = refine(a, m, fa, fm, ca, j, depth + 1)
        return left if left < m else refine(m, b, fm, fb, cm, j, depth + 1)

    ok = np.empty(len(f) - 1, dtype=bool)
    ok[0] = covered(0.0, h, 0.0, float(f[1]), c[0], 0)
    lo = curvature(c[1:-1], h, slice(1, None))[0]
    ok[1:] = np.maximum(f[1:-1], f[2:]) + np.maximum(0.0, -lo) * h * h / 8 <= -tol[1:]
    j = 0
    while True:
        bad = np.flatnonzero(~ok[j:])
        if not len(bad):
            return float(grid.s[-1])
        j += int(bad[0])
        b = float(grid.s[j + 1])
        end = refine(float(grid.s[j]), b, float(f[j]), float(f[j + 1]), c[j], j, 0)
        if end < b:
            return end
        j += 1


class SelfTriggeredLQR:
    """State feedback ``u = -K x`` with a certified self-triggered hold (module docstring).

    Parameters
    ----------
    A, B
        Continuous-time plant ``xdot = A x + B u``, shapes ``(n, n)`` and ``(n, m)``.
    Q, R
        LQR weights for ``K = lqr(A, B, Q, R)`` (python-control) when ``K`` is not given (default identities).
    K
        A given gain ``(m, n)`` (``u = -K x``); ``A - B K`` must be Hurwitz.
    decay_fraction
        ``lambda = decay_fraction * lambda_0``, in (0, 1): the closer to 1, the faster the guaranteed decay
        and the shorter the holds.
    d_min, d_max
        Duration bounds (s) of the plant, ``0 < d_min < d_max``.
    dt
        Duration grid (s): holds are whole multiples of it (default ``d_min``).
    Q_V
        Weight of the Lyapunov equation ``A_cl' P + P A_cl = -Q_V`` (default ``Q``).
    u_max
        Control bound: :meth:`act` clips the control to ``[-u_max, u_max]`` (the guarantee covers the states
        where it does not saturate).
    substeps
        Certification grid points per ``dt``.

    Examples
    --------
    Tabuada's example (an unstable plant, a given gain) and the point mass (an LQR gain):

    >>> from lyap_rl.triggering import SelfTriggeredLQR
    >>> tab = SelfTriggeredLQR([[0, 1], [-2, 3]], [[0], [1]], K=[[-1, 4]], d_min=0.01, d_max=2.0, dt=0.01)
    >>> tab.hold([1.0, 0.0])
    0.51
    >>> tab.certify([1e-200, 0.0]) == tab.certify([1.0, 0.0])  # a function of the direction only
    True
    >>> pm = SelfTriggeredLQR([[0, 1], [0, 0]], [[0], [1]], Q=[[1, 0], [0, 1]], R=[[0.1]], d_min=0.05, d_max=0.25,
    ...                       dt=0.05)
    >>> pm.hold([1.0, 0.0]), round(pm.periodic_bound(), 3)
    (0.25, 0.475)
    """

    def __init__(self, A, B, *, Q=None, R=None, K=None, decay_fraction: float = 0.5, d_min: float, d_max: float,
                 dt: float | None = None, Q_V=None, u_max: float | None = None, substeps: int = 16) -> None:
        import control

        self.A = _matrix("A", A, (None, None))
        n = self.A.shape[0]
        if self.A.shape != (n, n):
            raise ValueError(f"A must be square, got {self.A.shape}")
        self.B = _matrix("B", B, (n, None))
        m = self.B.shape[1]
        if not (isinstance(decay_fraction, (int, float)) and not isinstance(decay_fraction, bool)
                and 0 < decay_fraction < 1):
            raise ValueError(f"decay_fraction must be a number in (0, 1), got {decay_fraction!r}")
        for name, v in (("d_min", d_min), ("d_max", d_max)):
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
                raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
        if not d_min < d_max:
            raise ValueError(f"d_min must be below d_max = {d_max}, got {d_min}")
        dt = float(d_min if dt is None else dt)
        if not (math.isfinite(dt) and dt > 0) or abs(d_min / dt - round(d_min / dt)) > 1e-9 \
                or abs(d_max / dt - round(d_max / dt)) > 1e-9:
            raise ValueError(f"dt must be > 0 and divide d_min and d_max, got {dt}")
        if K is None:
            Qm = np.eye(n) if Q is None else _matrix("Q", Q, (n, n))
            Rm = np.eye(m) if R is None else _matrix("R", R, (m, m))
            if not np.allclose(Qm, Qm.T) or np.linalg.eigvalsh(Qm).min() < -1e-12:
                raise ValueError("Q must be symmetric positive semi-definite")
            if not np.allclose(Rm, Rm.T) or np.linalg.eigvalsh(Rm).min() <= 0:
                raise ValueError("R must be symmetric positive definite")
            # an uncontrollable unstable mode (PBH test) cannot be stabilised; lqr would fail less clearly
            unstab = [ev for ev in np.linalg.eigvals(self.A) if ev.real >= 0
                      and np.linalg.matrix_rank(np.hstack([self.A - ev * np.eye(n), self.B])) < n]
            if unstab:
                raise ValueError(f"(A, B) must be stabilisable; uncontrollable modes {unstab}")
            K, _, _ = control.lqr(self.A, self.B, Qm, Rm)
            q_default = Qm
        else:
            q_default = np.eye(n)
        self.K = _matrix("K", K, (m, n))
        self.A_cl = self.A - self.B @ self.K
        if np.linalg.eigvals(self.A_cl).real.max() >= 0:
            raise ValueError("K must stabilise the plant: A - B K has an eigenvalue with real part >= 0")
        self.Q_V = q_default if Q_V is None else _matrix("Q_V", Q_V, (n, n))
        if not np.allclose(self.Q_V, self.Q_V.T) or np.linalg.eigvalsh(self.Q_V).min() <= 0:
            raise ValueError("Q_V must be symmetric positive definite")
        # A_cl' P + P A_cl + Q_V = 0 (control.lyap(A, Q) solves A X + X A' + Q = 0)
        self.P = np.asarray(control.lyap(self.A_cl.T, self.Q_V))
        self.P = (self.P + self.P.T) / 2
        self.lambda_0 = float(linalg.eigh(self.Q_V, self.P, eigvals_only=True).min())
        self.decay = float(decay_fraction) * self.lambda_0
        self.d_min, self.d_max, self.dt = float(d_min), float(d_max), dt
        self.u_max = None if u_max is None else float(u_max)
        self._h = dt / int(substeps)
        self._slope0 = self.Q_V - self.decay * self.P  # -f'(0) = x' (Q_V - lambda P) x > 0
        self._grid = _Grid(self, self._h, self.d_max)

    def _derivative_bounds(self, starts: np.ndarray, exps: list[tuple[np.ndarray, np.ndarray]],
                           h: float) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
        """``D3_j >= sup |M'''(s)|`` and ``D4_j >= sup |M''''(s)|`` (spectral norms) over ``s in [s_j, s_j + h]``,
        from the exact blocks ``(e^{A s_j}, Gamma(s_j))``, and ``L_j >= sup |Lambda(s)|`` there (the scale of
        the rounding).

        With ``s = s_j + r``, ``Lambda^{(k)}(s) = e^{Ar} A^{k-1} e^{A s_j} A_cl`` for ``k >= 1`` (``A`` commutes with
        ``e^{Ar}``) and ``|e^{Ar}| <= e^{|A| h}``; ``|Lambda(s)| <= |Lambda(s_j)| + h sup |Lambda'|``. By Leibniz's
        rule for ``G = Lambda' P Lambda``, ``|G'''| <= |P| (2 |Lambda'''| |Lambda| + 6 |Lambda''| |Lambda'|)`` and
        ``|G''''| <= |P| (2 |Lambda''''| |Lambda| + 8 |Lambda'''| |Lambda'| + 6 |Lambda''|^2)``; the envelope adds
        ``lambda^k e^{-lambda s_j} |P|``."""
        grow, npn = math.exp(np.linalg.norm(self.A, 2) * h), float(np.linalg.norm(self.P, 2))
        d3, d4, lam = [], [], []
        for sj, (E, G) in zip(starts, exps):
            EA = E @ self.A_cl  # Lambda'(s_j); A^(k-1) of it is Lambda^(k)(s_j)
            EA2 = self.A @ EA
            EA3 = self.A @ EA2
            l1 = grow * np.linalg.norm(EA, 2)
            l2 = grow * np.linalg.norm(EA2, 2)
            l3 = grow * np.linalg.norm(EA3, 2)
            l4 = grow * np.linalg.norm(self.A @ EA3, 2)
            l0 = np.linalg.norm(E - G @ self.K, 2) + h * l1
            env = math.exp(-self.decay * sj) * npn
            d3.append(npn * (2 * l3 * l0 + 6 * l2 * l1) + self.decay**3 * env)
            d4.append(npn * (2 * l4 * l0 + 8 * l3 * l1 + 6 * l2 * l2) + self.decay**4 * env)
            lam.append(l0)
        return np.array(d3), np.array(d4), np.array(lam)

    def M(self, s: float) -> np.ndarray:
        """``M(s) = Lambda(s)' P Lambda(s) - e^{-lambda s} P`` (the hold condition is ``x' M(s) x <= 0``)."""
        return self._grid.at(float(s))[0]

    def quantise(self, s: float) -> float:
        """``s`` seconds rounded *down* to the duration grid ``dt`` (a shorter hold keeps the certificate)."""
        return math.floor(s / self.dt + 1e-9) * self.dt

    def certify(self, x) -> HoldCertificate:
        """The certified hold for state ``x`` (see :class:`HoldCertificate`); the same for every nonzero
        multiple of ``x``."""
        x = np.asarray(x, dtype=np.float64).reshape(-1)
        if x.shape != (self.A.shape[0],) or not np.all(np.isfinite(x)):
            raise ValueError(f"x must be a finite state of length {self.A.shape[0]}, got {x!r}")
        u = _unit(x)
        if u is None:  # at the equilibrium V stays 0: any hold keeps it
            return HoldCertificate(self.d_max, self.d_max, True)
        g = self._grid
        f = np.einsum("i,kij,j->k", u, g.M, u)
        c = np.stack([np.einsum("i,kij,j->k", u, g.M2, u), np.einsum("i,kij,j->k", u, g.M3, u)], axis=1)

        def value(M: np.ndarray, M2: np.ndarray, M3: np.ndarray) -> tuple[float, np.ndarray]:
            return float(u @ M @ u), np.array([u @ M2 @ u, u @ M3 @ u])

        def curvature(ca: np.ndarray, w: float, j) -> tuple[np.ndarray, np.ndarray]:
            # f''(a + r) = f''(a) + f'''(a) r + f''''(xi) r^2 / 2 with |f''''| <= D4, or f''(a) +- D3 r: the tighter
            f2, f3 = ca[..., 0], ca[..., 1]
            lo = np.maximum(f2 - w * g.D3[j], f2 + np.minimum(0.0, f3 * w) - g.D4[j] * w * w / 2)
            up = np.minimum(f2 + w * g.D3[j], f2 + np.maximum(0.0, f3 * w) + g.D4[j] * w * w / 2)
            return lo, up

        end = _certified_end(g, f, c, float(u @ self._slope0 @ u), value, curvature)
        q = self.quantise(end)
        if q < self.d_min - 1e-12:
            return HoldCertificate(self.d_min, end, False)
        return HoldCertificate(float(min(q, self.d_max)), end, True)

    def hold(self, x, allow_uncertified: bool = False) -> float:
        """The certified hold ``tau(x)`` quantised down to ``dt``.

        Raises
        ------
        UncertifiedHoldError
            Not even ``d_min`` is certified for ``x``; with ``allow_uncertified=True`` ``d_min`` is returned
            instead (:meth:`certify` carries the flag).
        """
        cert = self.certify(x)
        if not cert.certified and not allow_uncertified:
            raise UncertifiedHoldError(f"x: no hold in [{self.d_min:g}, {self.d_max:g}] s is certified for this state "
                                       f"(the certificate ends at {cert.certified_to:.4g} s); pass "
                                       "allow_uncertified=True to hold d_min anyway")
        return cert.hold

    def control(self, x) -> np.ndarray:
        """``u = -K x``, clipped to ``u_max`` if set."""
        u = -self.K @ np.asarray(x, dtype=np.float64).reshape(-1)
        return u if self.u_max is None else np.clip(u, -self.u_max, self.u_max)

    def periodic_bound(self) -> float:
        """The longest constant period (s, before quantisation and not cut at ``d_max``) with the same guarantee
        for every state: the certified stretch of ``lambda_max(M(s)) <= 0``, with the initial slope
        ``lambda_min(Q_V - lambda P)`` and the curvature of ``M''``'s extreme eigenvalues. The search doubles
        its horizon from ``d_max`` up to :data:`PERIODIC_HORIZON` ``d_max`` (a bound found there is a lower
        bound). :meth:`periodic_hold` is the admissible period it gives."""
        slope0 = float(np.linalg.eigvalsh(self._slope0).min())

        def value(M: np.ndarray, M2: np.ndarray, M3: np.ndarray) -> tuple[float, np.ndarray]:
            e2 = np.linalg.eigvalsh(M2)
            return float(np.linalg.eigvalsh(M).max()), np.array([e2[0], e2[-1]])

        horizon, grid = self.d_max, self._grid
        while True:
            f = np.linalg.eigvalsh(grid.M)[:, -1]
            e2 = np.linalg.eigvalsh(grid.M2)

            def curvature(ca: np.ndarray, w: float, j, grid=grid) -> tuple[np.ndarray, np.ndarray]:
                return ca[..., 0] - w * grid.D3[j], ca[..., 1] + w * grid.D3[j]

            end = _certified_end(grid, f, e2[:, [0, -1]], slope0, value, curvature)
            if end < horizon or horizon >= PERIODIC_HORIZON * self.d_max:
                return end
            horizon *= 2
            grid = _Grid(self, self._h * horizon / self.d_max, horizon)  # as many points, a coarser step

    def periodic_hold(self) -> float:
        """The longest admissible constant period with the guarantee: :meth:`periodic_bound` cut at ``d_max``
        and quantised down to ``dt`` (below ``d_min``: no admissible period has it, and ``d_min`` is returned)."""
        return float(max(min(self.quantise(self.periodic_bound()), self.d_max), self.d_min))

    def act(self, obs, deterministic: bool = True, allow_uncertified: bool = False) -> np.ndarray:
        """Control and duration (seconds) for an observation whose first ``n`` entries are the state, in the
        action convention of the library's environments (``make_env``): ``[u..., D]``. An uncertified hold
        raises :class:`UncertifiedHoldError` unless ``allow_uncertified`` (see :meth:`hold`)."""
        x = np.asarray(obs, dtype=np.float64).reshape(-1)[: self.A.shape[0]]
        return np.append(self.control(x), self.hold(x, allow_uncertified))
