"""Reward shaping of the elastic-time-step algorithms.

All functions take numpy arrays (or scalars) and return arrays of the same
shape; the trainer and the verification code call these same functions, so a
verified formula is the executed formula.
"""

from __future__ import annotations

import math

import numpy as np
from numpy.typing import ArrayLike
from scipy.special import expit

# the paper's c of alpha_eps = c (1 - sigmoid(alpha_m - 1)); the one home of that number (defaults below, the
# MOSEAC config's, the finite semi-MDP's)
PAPER_EPS_COEF = 0.2


def r_tau(duration: ArrayLike, d_min: float) -> np.ndarray:
    """Time term ``R_tau = D_min / D`` in (0, 1] (short holds score 1).

    Parameters
    ----------
    duration
        Executed hold durations ``D >= d_min`` (s).
    d_min
        Shortest admissible duration (s), > 0.
    """
    if not d_min > 0:
        raise ValueError(f"d_min must be > 0, got {d_min}")
    d = np.asarray(duration, dtype=np.float64)
    if np.any(d <= 0):
        raise ValueError("duration must be > 0")
    return d_min / d


def alpha_eps(alpha_m: ArrayLike, coef: float = PAPER_EPS_COEF) -> np.ndarray:
    """Per-decision penalty ``alpha_eps = c (1 - sigmoid(alpha_m - 1))``.

    With the paper's ``c = 0.2`` it is 0.1 at ``alpha_m = 1`` and decreases
    towards 0 as ``alpha_m`` grows; ``c = 0.02`` reproduces the Trackmania code.
    """
    if not coef >= 0:
        raise ValueError(f"coef must be >= 0, got {coef}")
    return coef * (1.0 - expit(np.asarray(alpha_m, dtype=np.float64) - 1.0))


def moseac_reward(
    r_task: ArrayLike, duration: ArrayLike, *, alpha_m: ArrayLike, d_min: float, eps_coef: float = PAPER_EPS_COEF
) -> np.ndarray:
    """MOSEAC reward ``R = alpha_m R_t (D_min / D) - alpha_eps(alpha_m)``.

    Parameters
    ----------
    r_task
        Task rewards ``R_t`` of the decisions.
    duration
        Executed durations ``D`` (s).
    alpha_m
        Task-reward multiplier (scalar or broadcastable array).
    d_min
        Shortest admissible duration (s).
    eps_coef
        Coefficient ``c`` of :func:`alpha_eps`.
    """
    rt = np.asarray(r_task, dtype=np.float64)
    r_tau(duration, d_min)  # validates d_min and the durations
    out = moseac_formula(rt, np.asarray(duration, dtype=np.float64), np.asarray(alpha_m, dtype=np.float64), d_min,
                         alpha_eps(alpha_m, eps_coef))
    return np.broadcast_to(out, np.broadcast_shapes(rt.shape, np.shape(duration))).copy()


def moseac_formula(r_task, duration, alpha_m, d_min, penalty):
    """``alpha_m r_task (d_min / duration) - penalty``: the arithmetic of :func:`moseac_reward`, without
    validation, so it also evaluates on symbolic types (casadi) for the proofs."""
    return alpha_m * r_task * (d_min / duration) - penalty


def seac_reward(r_task: ArrayLike, duration: ArrayLike, *, w_task: float, w_energy: float, w_time: float) -> np.ndarray:
    """SEAC's linear reward ``R = w_task R_t - w_energy - w_time D``."""
    rt = np.asarray(r_task, dtype=np.float64)
    d = np.asarray(duration, dtype=np.float64)
    return w_task * rt - w_energy - w_time * d


DISCOUNT_MODES = ("per-decision", "per-second")


def decision_discount(duration: ArrayLike, *, gamma: float, mode: str, dt_ref: float = 1.0) -> np.ndarray:
    """Discount of one decision that lasted ``duration``.

    ``"per-decision"``: ``gamma`` whatever D (the paper and its code); ``"per-second"``:
    ``gamma ** (D / dt_ref)``, the semi-MDP discount, so a hold of ``k dt_ref`` seconds is
    discounted like ``k`` decisions of ``dt_ref``.

    Parameters
    ----------
    duration
        Executed durations ``D`` (in the units of ``dt_ref``).
    gamma
        Discount in (0, 1) per decision, or per ``dt_ref``.
    mode
        One of ``DISCOUNT_MODES``.
    dt_ref
        Reference duration of one factor ``gamma`` (per-second mode).
    """
    if not 0 < gamma < 1:
        raise ValueError(f"gamma must be in (0, 1), got {gamma}")
    d = np.asarray(duration, dtype=np.float64)
    if mode == "per-decision":
        return np.full_like(d, gamma)
    if mode == "per-second":
        if not dt_ref > 0:
            raise ValueError(f"dt_ref must be > 0, got {dt_ref}")
        return gamma ** (d / dt_ref)
    raise ValueError(f"discount must be one of {DISCOUNT_MODES}, got {mode!r}")


def ctco_option_reward(substep_rewards: ArrayLike, dt: ArrayLike, *, rho: float,
                       duration_penalty: float) -> float:
    """CTCO's reward of one option, integrated in continuous time over its substeps.

    Substep ``i`` lasts ``dt_i`` and starts at ``t_i = dt_0 + ... + dt_{i-1}`` after the option
    began; its reward ``r_i`` is collected at the constant rate ``r_i / dt_i``, so

        R = sum_i (r_i / dt_i) / rho (exp(-rho t_i) - exp(-rho (t_i + dt_i))) - c_D,

    the integral of ``rate(t) exp(-rho t)`` over the hold minus a per-decision penalty ``c_D``
    (Karimi et al. 2023; their dm_control rewards are already rates, ours are the amounts a
    substep collects, hence the division by ``dt_i``). As ``rho -> 0`` it tends to
    ``sum_i r_i - c_D``.

    Parameters
    ----------
    substep_rewards
        ``r_i``, 1-D (``info["substep_rewards"]``).
    dt
        Substep lengths in seconds: a scalar (all equal) or a 1-D array like ``substep_rewards``
        (``info["substep_durations"]``).
    rho
        Continuous-time discount rate (1/s), > 0; the option's discount is ``exp(-rho D)``.
    duration_penalty
        ``c_D >= 0``.
    """
    r = np.asarray(substep_rewards, dtype=np.float64)
    if r.ndim != 1 or len(r) == 0:
        raise ValueError(f"substep_rewards must be a non-empty 1-D array, got shape {r.shape}")
    d = np.broadcast_to(np.asarray(dt, dtype=np.float64), r.shape)
    if not np.all(np.isfinite(d)) or np.any(d <= 0):
        raise ValueError("dt must be > 0 (seconds)")
    if not (isinstance(rho, (int, float)) and math.isfinite(rho) and rho > 0):
        raise ValueError(f"rho must be > 0, got {rho!r}")
    if not (isinstance(duration_penalty, (int, float)) and math.isfinite(duration_penalty) and duration_penalty >= 0):
        raise ValueError(f"duration_penalty must be >= 0, got {duration_penalty!r}")
    t = np.concatenate([[0.0], np.cumsum(d)[:-1]])
    # exp(-rho t) - exp(-rho (t + dt)) = exp(-rho t) (-expm1(-rho dt)): no cancellation for small rho dt
    weights = np.exp(-rho * t) * (-np.expm1(-rho * d)) / rho
    return float(np.sum(r / d * weights) - duration_penalty)
