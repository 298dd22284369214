"""The input-to-state-stable self-triggered hold: a certified hold under a bounded disturbance.

Plant ``xdot = A x + B u + E w`` with ``u = -K x_k`` held on ``[t_k, t_k + s)`` and an unknown disturbance
bounded by ``|w(t)|_2 <= w_bar``. Write ``N(x) = sqrt(x' P x) = |L' x|_2`` (``P = L L'``, the nominal
controller's Lyapunov matrix) and split the state in the hold into the nominal prediction and the
disturbance's part,

    x(t_k + tau) = Lambda(tau) x_k + delta(tau),     delta(tau) = int_0^tau e^{A (tau - r)} E w(r) dr.

If the nominal certificate covers ``[0, s]`` (:meth:`lyap_rl.triggering.SelfTriggeredLQR.certify`:
``N(Lambda(tau) x_k) <= e^{-lambda tau / 2} N(x_k)``) then, by the triangle inequality, for every such
disturbance and every ``tau`` in ``[0, s]``

    N(x(t_k + tau)) <= e^{-lambda tau / 2} N(x_k) + w_bar beta(tau),
    beta(tau) >= int_0^tau |L' e^{A r} E|_2 dr                                      (the robust envelope)

(:func:`disturbance_gain` computes ``beta`` as a certified upper bound). The envelopes chain over holds into
an ISS bound (as in Mazo, Anta and Tabuada, "An ISS self-triggered implementation of linear controllers",
Automatica 46(8), 2010): with every hold ``s_k`` in the admissible set ``S`` (multiples of ``dt`` in
``[d_min, d_max]``) and

    r = w_bar max_{s in S} beta(s) / (1 - e^{-lambda s / 2}),

``N(x_{k+1}) - r <= e^{-lambda s_k / 2} (N(x_k) - r)`` whenever ``N(x_k) >= r``, and ``N(x_{k+1}) <= r`` once
``N(x_k) <= r``: the state enters the ball ``N <= r`` exponentially (:attr:`RobustHold.ball_any`). This holds
for the nominal hold itself. :class:`RobustHold` also shortens the nominal hold where the disturbance would
dominate it: the longest admissible ``s`` up to the nominal one with

    w_bar beta(s) <= sigma (1 - e^{-lambda s / 2}) N(x_k),

which makes each such hold contract, ``N(x_{k+1}) <= (1 - (1 - sigma)(1 - e^{-lambda s / 2})) N(x_k)``; where no
``s`` satisfies it, ``N(x_k) < r_sigma = w_bar beta(d_min) / (sigma (1 - e^{-lambda d_min / 2}))`` and ``d_min``
is held (``contracting=False``), after which ``N(x_{k+1}) < r_sigma`` still. So under this rule the ball
``N <= min(r, r_sigma)`` (:attr:`RobustHold.ball`) is entered at a geometric rate per hold and never left at a
sample, and between samples ``N`` stays within :attr:`RobustHold.ultimate_bound`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy import linalg

from .triggering import SelfTriggeredLQR, UncertifiedHoldError, _matrix, _unit


@dataclass(frozen=True)
class DisturbanceGain:
    """A certified upper bound ``beta(tau) >= int_0^tau |L' e^{A r} E|_2 dr`` on ``[0, taus[-1]]``.

    Attributes
    ----------
    taus
        Grid ``0 = tau_0 < tau_1 < ...`` (s).
    betas
        ``beta`` at the grid points, non-decreasing, ``betas[0] = 0``.
    """

    taus: np.ndarray
    betas: np.ndarray

    def __call__(self, tau: float) -> float:
        """``beta`` at the first grid point at or after ``tau`` (an upper bound, since the integral grows)."""
        if not 0 <= tau <= self.taus[-1] * (1 + 1e-12):
            raise ValueError(f"tau must be in [0, {self.taus[-1]:g}] s, got {tau!r}")
        return float(self.betas[min(int(np.searchsorted(self.taus, tau - 1e-12)), len(self.taus) - 1)])


def disturbance_gain(A, P, E, horizon: float, step: float) -> DisturbanceGain:
    """:class:`DisturbanceGain` of ``xdot = A x + E w`` in the norm ``N(x) = sqrt(x' P x)``.

    On each grid interval ``[r_i, r_i + h]``, ``e^{A r} = e^{A r_i} (I + (e^{A (r - r_i)} - I))`` and
    ``|e^{A rho} - I| <= e^{|A| rho} - 1``, so ``|L' e^{A r} E| <= |L' e^{A r_i} E| + |L' e^{A r_i}| (e^{|A| h} - 1) |E|``,
    and ``beta(r_{i+1}) = beta(r_i) + h`` times that bound.

    Parameters
    ----------
    A, P, E
        Plant matrix ``(n, n)``, positive definite ``P`` ``(n, n)``, disturbance input ``(n, q)``.
    horizon, step
        Length (s) of the grid and its step (s), ``0 < step <= horizon``.
    """
    A = _matrix("A", A, (None, None))
    n = A.shape[0]
    P = _matrix("P", P, (n, n))
    E = _matrix("E", E, (n, None))
    for name, v in (("horizon", horizon), ("step", step)):
        if isinstance(v, bool) or not isinstance(v, (int, float)) or not (math.isfinite(v) and v > 0):
            raise ValueError(f"{name} must be a finite number > 0, got {v!r}")
    if step > horizon:
        raise ValueError(f"step must be at most horizon = {horizon}, got {step}")
    L = linalg.cholesky((P + P.T) / 2, lower=True)  # raises for a P that is not positive definite
    k = int(math.ceil(horizon / step - 1e-9))
    h = horizon / k
    grow = math.expm1(float(np.linalg.norm(A, 2)) * h) * float(np.linalg.norm(E, 2))
    taus = np.linspace(0.0, horizon, k + 1)
    step_exp = linalg.expm(A * h)
    Ei = np.eye(n)  # e^{A r_i}, advanced by one exact step at a time
    betas = np.zeros(k + 1)
    for i in range(k):
        LE = L.T @ Ei
        betas[i + 1] = betas[i] + h * (float(np.linalg.norm(LE @ E, 2)) + float(np.linalg.norm(LE, 2)) * grow)
        Ei = Ei @ step_exp
    return DisturbanceGain(taus, betas)


@dataclass(frozen=True)
class RobustCertificate:
    """A robust hold: ``hold`` (quantised, in ``[d_min, d_max]``); ``certified``: the nominal certificate
    covers it (so the robust envelope holds over it); ``contracting``: it meets the contraction condition
    (False near the ultimate ball, where ``d_min`` is held)."""

    hold: float
    certified: bool
    contracting: bool


class RobustHold:
    """The ISS version of a :class:`~lyap_rl.triggering.SelfTriggeredLQR`'s hold (module docstring).

    Parameters
    ----------
    ctrl
        The nominal controller: its ``K``, ``P``, decay ``lambda`` and duration grid.
    E
        Disturbance input ``(n, q)``: ``xdot = A x + B u + E w``.
    w_bar
        Bound on ``|w(t)|_2``, >= 0 (0 gives the nominal hold).
    sigma
        Share of each hold's nominal decrease the disturbance may take, in (0, 1).
    substeps
        Grid points of :func:`disturbance_gain` per ``dt``.

    Examples
    --------
    >>> from lyap_rl.robust_hold import RobustHold
    >>> from lyap_rl.triggering import SelfTriggeredLQR
    >>> tab = SelfTriggeredLQR([[0, 1], [-2, 3]], [[0], [1]], K=[[-1, 4]], d_min=0.01, d_max=2.0, dt=0.01)
    >>> robust = RobustHold(tab, E=tab.B, w_bar=0.1)  # |w| <= 0.1 on the input channel
    >>> round(robust.ball, 3)
    1.475
    >>> robust.certify([50.0, 0.0])  # far from the ball: the nominal hold, and it contracts
    RobustCertificate(hold=0.51, certified=True, contracting=True)
    >>> robust.certify([0.1, 0.0])  # inside the ball: d_min
    RobustCertificate(hold=0.01, certified=True, contracting=False)
    """

    def __init__(self, ctrl: SelfTriggeredLQR, E, w_bar: float, sigma: float = 0.5, substeps: int = 64) -> None:
        if not isinstance(ctrl, SelfTriggeredLQR):
            raise TypeError(f"ctrl must be a SelfTriggeredLQR, got {type(ctrl).__name__}")
        if isinstance(w_bar, bool) or not isinstance(w_bar, (int, float)) or not (math.isfinite(w_bar) and w_bar >= 0):
            raise ValueError(f"w_bar must be a finite number >= 0, got {w_bar!r}")
        if isinstance(sigma, bool) or not isinstance(sigma, (int, float)) or not 0 < sigma < 1:
            raise ValueError(f"sigma must be a number in (0, 1), got {sigma!r}")
        if isinstance(substeps, bool) or not isinstance(substeps, int) or substeps < 1:
            raise ValueError(f"substeps must be an integer >= 1, got {substeps!r}")
        self.ctrl, self.w_bar, self.sigma = ctrl, float(w_bar), float(sigma)
        self.E = _matrix("E", E, (ctrl.A.shape[0], None))
        self.beta = disturbance_gain(ctrl.A, ctrl.P, self.E, ctrl.d_max, ctrl.dt / substeps)
        lam, dt = ctrl.decay, ctrl.dt
        self.holds = np.arange(round(ctrl.d_min / dt), round(ctrl.d_max / dt) + 1) * dt  # the admissible set S
        self._beta_s = np.array([self.beta(s) for s in self.holds])
        self._shrink = -np.expm1(-lam * self.holds / 2)  # 1 - e^{-lambda s / 2}
        # r = w_bar max_S beta(s) / (1 - e^{-lambda s / 2}): the ISS ball of any certified admissible holds
        self.ball_any = self.w_bar * float(np.max(self._beta_s / self._shrink))
        # r_sigma = w_bar beta(d_min) / (sigma (1 - e^{-lambda d_min / 2})): outside it d_min already contracts,
        # so this rule's holds contract there, and inside it N(x_{k+1}) < r_sigma either way
        self.ball = float(min(self.ball_any, self.w_bar * float(self._beta_s[0]) / (self.sigma * self._shrink[0])))
        t, b = self.beta.taus, self.beta.betas
        between = np.exp(-lam * t[:-1] / 2) * self.ball + self.w_bar * b[1:]  # each interval's upper bound
        self.ultimate_bound = float(max(self.ball, between.max()))

    def norm(self, x) -> float:
        """``N(x) = sqrt(x' P x)``, without underflow or overflow."""
        x = np.asarray(x, dtype=np.float64).reshape(-1)
        top = float(np.max(np.abs(x))) if x.size else 0.0
        if top == 0.0:
            return 0.0
        y = x / top
        return top * math.sqrt(max(float(y @ self.ctrl.P @ y), 0.0))

    def envelope(self, n0: float, tau: float) -> float:
        """The robust envelope ``e^{-lambda tau / 2} n0 + w_bar beta(tau)`` of ``N`` at ``tau`` into a hold."""
        return math.exp(-self.ctrl.decay * tau / 2) * n0 + self.w_bar * self.beta(tau)

    def certify(self, x) -> RobustCertificate:
        """The robust hold of state ``x``: the nominal certified hold, shortened to the longest admissible hold
        that meets the contraction condition (``d_min`` where none does)."""
        nominal = self.ctrl.certify(x)
        if not nominal.certified:
            return RobustCertificate(self.ctrl.d_min, False, False)
        if _unit(np.asarray(x, dtype=np.float64).reshape(-1)) is None:
            return RobustCertificate(self.ctrl.d_min, True, False) if self.w_bar > 0 else \
                RobustCertificate(nominal.hold, True, True)
        n0 = self.norm(x)
        ok = (self.holds <= nominal.hold + 1e-12) & (self.w_bar * self._beta_s <= self.sigma * self._shrink * n0)
        if not ok.any():
            return RobustCertificate(self.ctrl.d_min, True, False)
        return RobustCertificate(float(self.holds[np.flatnonzero(ok)[-1]]), True, True)

    def hold(self, x, allow_uncertified: bool = False) -> float:
        """:meth:`certify`'s hold; raises :class:`~lyap_rl.triggering.UncertifiedHoldError` where the nominal
        certificate does not cover ``d_min`` unless ``allow_uncertified``."""
        cert = self.certify(x)
        if not cert.certified and not allow_uncertified:
            raise UncertifiedHoldError(f"x: no hold in [{self.ctrl.d_min:g}, {self.ctrl.d_max:g}] s is certified "
                                       "for this state; pass allow_uncertified=True to hold d_min anyway")
        return cert.hold

    def act(self, obs, deterministic: bool = True, allow_uncertified: bool = False) -> np.ndarray:
        """``[u..., D]`` for an observation whose first ``n`` entries are the state (as
        :meth:`~lyap_rl.triggering.SelfTriggeredLQR.act`), with the robust hold."""
        x = np.asarray(obs, dtype=np.float64).reshape(-1)[: self.ctrl.A.shape[0]]
        return np.append(self.ctrl.control(x), self.hold(x, allow_uncertified))
