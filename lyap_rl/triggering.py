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

**Certified, not sampled.** ``f(0) = 0`` and ``f'(0) = x'(-Q_V + lambda P) x < 0``. On each interval
``[s_j, s_j + h]`` of a grid, ``|f''(s)| <= C_j |x|^2`` with ``C_j`` from the exact matrices at ``s_j``
(``Lambda' = e^{As} A_cl``, ``Lambda'' = A e^{As} A_cl`` and ``|e^{Ar}| <= e^{|A| r}``; see
``_curvature_bounds``). So ``f <= 0`` on the first interval when ``f'(0) h + C_0 |x|^2 h^2 / 2 <= 0``
(Taylor; otherwise on ``[0, 2 |f'(0)| / (C_0 |x|^2)]``), and on a later interval wherever
``max(f(s_j), f(s_j + h)) + C_j |x|^2 h^2 / 8 <= 0`` (the error of linear interpolation). The certified hold is the end of the first stretch from 0 that these two rules cover, cut at
``d_max`` and quantised down to the duration grid ``dt``. ``tau(c x) = tau(x)`` because ``f`` is quadratic in
``x`` (it is computed on ``x / |x|``). :meth:`SelfTriggeredLQR.periodic_bound` applies the same rules to
``lambda_max(M(s))`` and gives the longest constant period with the same guarantee for every state.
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


@dataclass(frozen=True)
class HoldCertificate:
    """A certified hold: ``hold`` (quantised, in ``[d_min, d_max]``), the certified end ``certified_to``
    before quantisation, and whether the guarantee covers the returned hold (False only when even ``d_min``
    could not be certified and ``d_min`` is returned because the plant cannot hold shorter)."""

    hold: float
    certified_to: float
    certified: bool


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
        self._s = np.arange(int(round(self.d_max / self._h)) + 1) * self._h
        blocks = [_hold_blocks(self.A, self.B, s) for s in self._s]  # one matrix exponential a grid point
        lams = [eas - gamma @ self.K for eas, gamma in blocks]
        self._M = np.array([self._m_of(L, s) for L, s in zip(lams, self._s)])
        self.curvature = self._curvature_bounds([eas for eas, _ in blocks], lams)
        self._slope0 = self.Q_V - self.decay * self.P  # -f'(0) = x' (Q_V - lambda P) x > 0

    def _m_of(self, L: np.ndarray, s: float) -> np.ndarray:
        M = L.T @ self.P @ L - math.exp(-self.decay * s) * self.P
        return (M + M.T) / 2

    def _curvature_bounds(self, exps: list[np.ndarray], lams: list[np.ndarray]) -> np.ndarray:
        """``C_j >= sup |f''(s)|`` over ``s in [s_j, s_j + h]`` for every unit ``x``, from the grid point.

        With ``s = s_j + r``: ``Lambda' = e^{Ar} e^{A s_j} A_cl``, ``Lambda'' = e^{Ar} A e^{A s_j} A_cl`` and
        ``|e^{Ar}| <= e^{|A| h}``, ``|Lambda(s)| <= |Lambda(s_j)| + h sup |Lambda'|``; then
        ``|G''| <= |P| (2 |Lambda''| |Lambda| + 2 |Lambda'|^2)`` and the envelope adds ``lambda^2 e^{-lambda s_j} |P|``."""
        h, grow = self._h, math.exp(np.linalg.norm(self.A, 2) * self._h)
        npn = np.linalg.norm(self.P, 2)
        out = []
        for sj, E, L in zip(self._s[:-1], exps, lams):
            l1 = grow * np.linalg.norm(E @ self.A_cl, 2)
            l2 = grow * np.linalg.norm(self.A @ E @ self.A_cl, 2)
            l0 = np.linalg.norm(L, 2) + h * l1
            out.append(npn * (2 * l2 * l0 + 2 * l1**2) + self.decay**2 * math.exp(-self.decay * sj) * npn)
        return np.array(out)

    def M(self, s: float) -> np.ndarray:
        """``M(s) = Lambda(s)' P Lambda(s) - e^{-lambda s} P`` (the hold condition is ``x' M(s) x <= 0``)."""
        return self._m_of(hold_map(self.A, self.B, self.K, float(s)), float(s))

    def _certified_end(self, f: np.ndarray, slope0: float) -> float:
        """End of the certified stretch from 0 for the values ``f`` on the grid (a unit state) and the initial
        slope ``-f'(0) >= slope0``: the first interval by Taylor (``f(r) <= -slope0 r + C_0 r^2 / 2``), the
        later ones by linear interpolation (``f <= max(f_j, f_j+1) + C_j h^2 / 8``)."""
        h, C = self._h, self.curvature
        if slope0 <= 0:
            return 0.0
        if -slope0 * h + C[0] * h * h / 2 > 0:  # the grid is too coarse for Taylor's bound: certify its root
            return float(min(2 * slope0 / C[0], h))
        ok = np.maximum(f[1:-1], f[2:]) + C[1:] * h * h / 8 <= 0
        bad = np.flatnonzero(~ok)
        return float(self._s[bad[0] + 1] if len(bad) else self._s[-1])

    def quantise(self, s: float) -> float:
        """``s`` seconds rounded *down* to the duration grid ``dt`` (a shorter hold keeps the certificate)."""
        return math.floor(s / self.dt + 1e-9) * self.dt

    def certify(self, x) -> HoldCertificate:
        """The certified hold for state ``x`` (see :class:`HoldCertificate`)."""
        x = np.asarray(x, dtype=np.float64).reshape(-1)
        if x.shape != (self.A.shape[0],) or not np.all(np.isfinite(x)):
            raise ValueError(f"x must be a finite state of length {self.A.shape[0]}, got {x!r}")
        nx = float(np.linalg.norm(x))
        if nx == 0.0:  # at the equilibrium V stays 0: any hold keeps it
            return HoldCertificate(self.d_max, self.d_max, True)
        u = x / nx
        f = np.einsum("i,kij,j->k", u, self._M, u)
        end = self._certified_end(f, float(u @ self._slope0 @ u))
        q = self.quantise(end)
        if q < self.d_min - 1e-12:
            return HoldCertificate(self.d_min, end, False)
        return HoldCertificate(float(min(q, self.d_max)), end, True)

    def hold(self, x) -> float:
        """The certified hold ``tau(x)`` quantised down to ``dt`` (``d_min`` if even that is not certified)."""
        return self.certify(x).hold

    def control(self, x) -> np.ndarray:
        """``u = -K x``, clipped to ``u_max`` if set."""
        u = -self.K @ np.asarray(x, dtype=np.float64).reshape(-1)
        return u if self.u_max is None else np.clip(u, -self.u_max, self.u_max)

    def periodic_bound(self) -> float:
        """The longest constant period (before quantisation) with the same guarantee for every state:
        the certified stretch of ``lambda_max(M(s)) <= 0``, with the initial slope ``lambda_min(Q_V - lambda P)``."""
        lam = np.array([np.linalg.eigvalsh(M).max() for M in self._M])
        return self._certified_end(lam, float(np.linalg.eigvalsh(self._slope0).min()))

    def act(self, obs, deterministic: bool = True) -> np.ndarray:
        """Control and duration (seconds) for an observation whose first ``n`` entries are the state, in the
        action convention of the library's environments (``make_env``): ``[u..., D]``."""
        x = np.asarray(obs, dtype=np.float64).reshape(-1)[: self.A.shape[0]]
        return np.append(self.control(x), self.hold(x))
