"""A linear-quadratic elastic system: the double integrator with held controls.

Continuous dynamics ``xdot = A x + B u`` with ``A = [[0, 1], [0, 0]]``,
``B = [[0], [1]]`` (the point-mass testbed's). Holding ``u`` for ``D`` seconds is
the exact zero-order-hold map ``x' = A_D x + B_D u`` with
``A_D = [[1, D], [0, 1]]`` and ``B_D = [[D^2/2], [D]]`` (python-control's
``c2d(..., "zoh")`` gives the same). For a fixed D, the discounted LQ problem
``min sum gamma^k (x'Qx + u'Ru)`` has ``Q*(x, u) = x'Qx + u'Ru + gamma x_+' P x_+``
with ``P`` from the discounted Riccati equation (``control.dare`` on
``sqrt(gamma) A_D, sqrt(gamma) B_D``). A fixed probe-state set is the measure
for sums over states.
"""

from __future__ import annotations

from dataclasses import dataclass

import control
import numpy as np

A_C = np.array([[0.0, 1.0], [0.0, 0.0]])
B_C = np.array([[0.0], [1.0]])


def zoh(D: float) -> tuple[np.ndarray, np.ndarray]:
    """Exact zero-order-hold matrices ``(A_D, B_D)`` of the double integrator."""
    if not D > 0:
        raise ValueError(f"D must be > 0, got {D}")
    return np.array([[1.0, D], [0.0, 1.0]]), np.array([[0.5 * D * D], [D]])


def zoh_control(D: float) -> tuple[np.ndarray, np.ndarray]:
    """Same matrices from python-control's c2d (an independent computation)."""
    sysd = control.c2d(control.ss(A_C, B_C, np.eye(2), np.zeros((2, 1))), D, method="zoh")
    return np.asarray(sysd.A), np.asarray(sysd.B)


@dataclass
class ElasticLQ:
    """Discounted LQ problem on the held double integrator.

    Parameters
    ----------
    Q, R
        Stage cost weights (per decision).
    gamma
        Discount per decision.
    """

    Q: np.ndarray = None  # type: ignore[assignment]
    R: np.ndarray = None  # type: ignore[assignment]
    gamma: float = 0.99

    def __post_init__(self) -> None:
        self.Q = np.eye(2) if self.Q is None else np.asarray(self.Q, dtype=np.float64)
        self.R = np.array([[0.1]]) if self.R is None else np.asarray(self.R, dtype=np.float64)
        if not 0 < self.gamma <= 1:
            raise ValueError(f"gamma must be in (0, 1], got {self.gamma}")

    def riccati(self, D: float) -> tuple[np.ndarray, np.ndarray]:
        """``(P, K)`` of the discounted problem at hold ``D`` (python-control ``dare``); ``u = -K x``."""
        A, B = zoh(D)
        s = np.sqrt(self.gamma)
        P, _, K = control.dare(s * A, s * B, self.Q, self.R)
        # dare's gain is for the scaled system; the discounted optimal gain is the same expression
        K = np.linalg.solve(self.R + self.gamma * B.T @ P @ B, self.gamma * B.T @ P @ A)
        return np.asarray(P), np.asarray(K)

    def q_star(self, D: float, x: np.ndarray, u: np.ndarray) -> np.ndarray:
        """``Q*(x, u)`` (cost-to-go) at hold ``D`` for states ``x`` (N, 2) and controls ``u`` (N, 1)."""
        P, _ = self.riccati(D)
        A, B = zoh(D)
        x = np.atleast_2d(x)
        u = np.atleast_2d(u)
        xn = x @ A.T + u @ B.T
        return (np.einsum("ni,ij,nj->n", x, self.Q, x) + np.einsum("ni,ij,nj->n", u, self.R, u)
                + self.gamma * np.einsum("ni,ij,nj->n", xn, P, xn))

    @staticmethod
    def probe_states(n: int = 9, radius: float = 1.5) -> np.ndarray:
        """A fixed ``n x n`` grid of states in ``[-radius, radius]^2`` (the measure for sums over states)."""
        g = np.linspace(-radius, radius, n)
        return np.stack(np.meshgrid(g, g), -1).reshape(-1, 2)


def closed_loop(D: float, K: np.ndarray) -> np.ndarray:
    """``A_D - B_D K``: the state map of gain ``K`` held for ``D`` seconds."""
    A, B = zoh(D)
    return A - B @ K


def riccati_by_iteration(A: np.ndarray, B: np.ndarray, Q: np.ndarray, R: np.ndarray, gamma: float,
                         tol: float = 1e-12, max_iter: int = 1_000_000) -> np.ndarray:
    """Discounted Riccati recursion iterated to convergence (independent of ``control.dare``)."""
    P = np.zeros_like(Q)
    for _ in range(max_iter):
        G = R + gamma * B.T @ P @ B
        P_new = Q + gamma * A.T @ P @ A - gamma**2 * A.T @ P @ B @ np.linalg.solve(G, B.T @ P @ A)
        if np.abs(P_new - P).max() < tol:
            return P_new
        P = P_new
    raise RuntimeError("Riccati iteration did not converge")
