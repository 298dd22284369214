"""Margin functions: each is >= 0 exactly when its condition holds.

They are shared by the samplers, the casadi/IPOPT falsifier, the proofs and
the tests, so what is tested is what is checked.
"""

from __future__ import annotations

import numpy as np


def interval_margin(values: np.ndarray, lo: float, hi: float) -> float:
    """``min_i min(v_i - lo, hi - v_i)``: >= 0 iff every value lies in [lo, hi]."""
    v = np.asarray(values, dtype=np.float64)
    return float(np.min(np.minimum(v - lo, hi - v)))


def monotone_margin(values: np.ndarray) -> float:
    """``min_i (v_{i+1} - v_i)``: >= 0 iff the sequence is non-decreasing (+inf for < 2 values)."""
    v = np.asarray(values, dtype=np.float64)
    return float(np.min(np.diff(v))) if len(v) > 1 else float("inf")


def count_margin(count: int, bound: int) -> float:
    """``bound - count``: >= 0 iff the count respects its bound."""
    return float(bound - count)


def contraction_margin(d_in: float, d_out: float, modulus: float) -> float:
    """``modulus * d_in - d_out``: >= 0 iff ``d_out <= modulus * d_in`` (a contraction step)."""
    return float(modulus * d_in - d_out)


def decrease_margin(v_now: float, v_next: float, kappa: float = 0.0) -> float:
    """``(1 - kappa) v_now - v_next``: >= 0 iff ``V`` decreased by at least the factor ``1 - kappa``."""
    return float((1.0 - kappa) * v_now - v_next)


def psd_margin(m: np.ndarray) -> float:
    """Smallest eigenvalue of the symmetric part of ``m``: >= 0 iff ``m`` is positive semidefinite."""
    m = np.asarray(m, dtype=np.float64)
    return float(np.linalg.eigvalsh(0.5 * (m + m.T)).min())


def bound_margin(value: float, bound: float) -> float:
    """``bound - value``: >= 0 iff ``value <= bound``."""
    return float(bound - value)


def cosine_margin(g1: np.ndarray, g2: np.ndarray, tol: float = 1e-9) -> float:
    """``cos(g1, g2) - (1 - tol)``: >= 0 iff the two gradients point the same way."""
    g1, g2 = np.asarray(g1, dtype=np.float64), np.asarray(g2, dtype=np.float64)
    n = np.linalg.norm(g1) * np.linalg.norm(g2)
    if n == 0:
        return 0.0
    return float(np.dot(g1, g2) / n - (1.0 - tol))
