"""Claim 4: Q* depends on alpha_m (the dQ*/dt term the paper drops).

(a) Scaling law, exact for eps_coef = 0: Q*(alpha, T) = alpha Q*(1, T / alpha).
(b) Bound: ||Q*_a1 - Q*_a2||_inf <= ||R_a1 - R_a2||_inf / (1 - g_max) with
    ||R_a1 - R_a2||_inf <= |a1 - a2| max|r_task D_min/D| + |alpha_eps(a1) - alpha_eps(a2)|.
"""

from __future__ import annotations

import time

import numpy as np

from lyap_rl.rewards import alpha_eps
from lyap_rl.verify import FiniteSMDP, VerificationResult, soft_q_star
from lyap_rl.verify.margins import bound_margin

PAPER = "V uses Q*(s, a, D) with no dependence on alpha_m; dV/dt omits dQ*/dt"


def run(quick: bool = False, seed: int = 0) -> list[VerificationResult]:
    rng = np.random.default_rng(seed)
    n = 20 if quick else 200
    tol = 1e-10
    t0 = time.perf_counter()
    worst_scale, worst_bound, sizes = np.inf, np.inf, []
    for _ in range(n):
        mdp = FiniteSMDP.random(int(rng.integers(2, 6)), int(rng.integers(1, 3)), (1, 2, 3), seed=int(rng.integers(2**31)))
        gamma = float(rng.uniform(0.5, 0.95))
        mode = ("per-decision", "per-second")[int(rng.integers(2))]
        temp, a = float(rng.uniform(0.05, 1.0)), float(rng.uniform(1.0, 5.0))
        q_a = soft_q_star(mdp, alpha_m=a, temperature=temp, gamma=gamma, discount=mode, eps_coef=0.0, tol=tol)
        q_1 = soft_q_star(mdp, alpha_m=1.0, temperature=temp / a, gamma=gamma, discount=mode, eps_coef=0.0, tol=tol)
        err = float(np.abs(q_a.q - a * q_1.q).max())
        worst_scale = min(worst_scale, bound_margin(err, q_a.error_bound + a * q_1.error_bound + 1e-12))
        a2 = a + float(rng.uniform(0.01, 1.0))
        q_b = soft_q_star(mdp, alpha_m=a2, temperature=temp, gamma=gamma, discount=mode, tol=tol)
        q_c = soft_q_star(mdp, alpha_m=a, temperature=temp, gamma=gamma, discount=mode, tol=tol)
        g_max = float(mdp.discounts(gamma, mode).max())
        scaled_task = np.abs(mdp.r_task * (mdp.d_min / mdp.durations)[None, None, :]).max()
        bound = ((a2 - a) * scaled_task + abs(float(alpha_eps(a2) - alpha_eps(a)))) / (1 - g_max)
        dist = float(np.abs(q_b.q - q_c.q).max())
        worst_bound = min(worst_bound, bound_margin(dist, bound + q_b.error_bound + q_c.error_bound))
        sizes.append(dist / (a2 - a))
    runtime = time.perf_counter() - t0
    scale = VerificationResult(
        "4a", "Q*(alpha_m, T) = alpha_m Q*(1, T / alpha_m) when alpha_eps = 0 (Q* scales with alpha_m)",
        "holds" if worst_scale >= 0 else "refuted", float(worst_scale),
        "analytic (soft Bellman operator is positively homogeneous in (R, T)) + exact solves to certified 1e-10", n,
        seed, None if worst_scale >= 0 else {"worst_margin": worst_scale}, runtime / 2)
    bound = VerificationResult(
        "4b", "||Q*_a1 - Q*_a2||_inf <= (|a1 - a2| max|r_task D_min/D| + |alpha_eps(a1) - alpha_eps(a2)|) / (1 - g_max)",
        "holds" if worst_bound >= 0 else "refuted", float(worst_bound),
        "analytic (contraction: ||Q*_1 - Q*_2|| <= ||R_1 - R_2|| / (1 - g)) + exact solves", n, seed,
        None if worst_bound >= 0 else {"worst_margin": worst_bound}, runtime / 2,
        {"dQstar_per_unit_alpha_m_sup_norm": {"min": float(np.min(sizes)), "median": float(np.median(sizes)),
                                              "max": float(np.max(sizes))},
         "meaning": "Q* moves by this much per unit of alpha_m: the dQ*/dt term dropped from the paper's dV/dt is "
                    "first order in psi at every increase"})
    return [scale, bound]
