"""Claim 5: "scaling by alpha_m * R_tau does not change the direction of the policy gradient".

Setting: a one-step decision with policy parameters theta = (a, u); the duration is the
library's duration head, D = to_seconds(tanh(u)) on the racing task's [D_min, D_max]
(:func:`lyap_rl.durations.to_seconds`), and the task reward
R_t(a, D) = D (1 - (a - 1)^2) + 0.5 D^2 (progress grows with the hold). The
unscaled objective is J = R_t; MOSEAC's is the library's reward
J_m = alpha_m R_t D_min / D - alpha_eps(alpha_m) (:func:`lyap_rl.rewards.moseac_formula`,
the arithmetic of :func:`~lyap_rl.rewards.moseac_reward`, evaluated on casadi symbols).
Gradients are symbolic (casadi); IPOPT minimises the cosine between them.
"""

from __future__ import annotations

import time

import casadi as ca
import numpy as np

from lyap_rl.config import ENV_PRESETS
from lyap_rl.durations import to_seconds
from lyap_rl.envs.racing import RacingConfig
from lyap_rl.rewards import alpha_eps, moseac_formula
from lyap_rl.verify import VerificationResult, falsify

PAPER = "scaling the reward by alpha_m * R_tau does not change the direction of the policy gradient"
D_MIN, D_MAX = RacingConfig().d_min, RacingConfig().d_max
ALPHA_M = 1.7
PENALTY = float(alpha_eps(ALPHA_M, ENV_PRESETS["racing"]["moseac"]["eps_coef"]))


def _duration(u):
    return to_seconds(ca.tanh(u) if isinstance(u, (ca.SX, ca.MX, ca.DM)) else np.tanh(u), D_MIN, D_MAX)


def _objectives(theta):
    a, u = theta[0], theta[1]
    D = _duration(u)
    r_t = D * (1 - (a - 1) ** 2) + 0.5 * D**2
    return r_t, moseac_formula(r_t, D, ALPHA_M, D_MIN, PENALTY)


def _cosine(theta, scaled_fn):
    j, _ = _objectives(theta)
    g1 = ca.gradient(j, theta)
    g2 = ca.gradient(scaled_fn(theta), theta)
    return ca.dot(g1, g2) / (ca.norm_2(g1) * ca.norm_2(g2) + 1e-30)


def run(quick: bool = False, seed: int = 0) -> list[VerificationResult]:
    lb, ub = np.array([-2.0, -4.0]), np.array([3.0, 4.0])
    n = 500 if quick else 5000
    t0 = time.perf_counter()
    res = falsify(lambda th: _cosine(th, lambda t: _objectives(t)[1]) - (1 - 1e-9), lb, ub, n_samples=n,
                  n_starts=4 if quick else 16, seed=seed)
    theta = ca.DM(res.argmin)
    x = ca.SX.sym("x", 2)
    cos_f = ca.Function("c", [x], [_cosine(x, lambda t: _objectives(t)[1])])
    g1 = ca.Function("g", [x], [ca.gradient(_objectives(x)[0], x)])(theta)
    g2 = ca.Function("g", [x], [ca.gradient(_objectives(x)[1], x)])(theta)
    varying = VerificationResult(
        "5a", "grad(alpha_m R_t D_min/D) is parallel to grad(R_t) (R_tau varies with D)",
        "refuted" if res.found else "inconclusive", res.min_margin,
        "casadi symbolic gradients; seeded sampling + IPOPT multi-start minimisation of the cosine", res.n_evaluated,
        seed,
        {"theta": res.argmin.tolist(), "duration": float(_duration(float(res.argmin[1]))),
         "cosine": float(cos_f(theta)), "grad_unscaled": np.asarray(g1).ravel().tolist(),
         "grad_moseac": np.asarray(g2).ravel().tolist()} if res.found else None,
        time.perf_counter() - t0,
        {"why": "d/dD (R_t D_min / D) = D_min (dR_t/dD D - R_t) / D^2 != c dR_t/dD: the factor depends on the "
                "parameters that move D"})

    t0 = time.perf_counter()
    const = falsify(lambda th: _cosine(th, lambda t: 2.3 * _objectives(t)[0]) - (1 - 1e-9), lb, ub,
                    n_samples=n // 5, n_starts=4, seed=seed)
    constant = VerificationResult(
        "5b", "for a constant factor c > 0, grad(c J) is parallel to grad(J)",
        "holds" if not const.found else "refuted", const.min_margin,
        "analytic (grad(c J) = c grad J, c > 0) + falsification found no violation", const.n_evaluated, seed,
        None if not const.found else {"theta": const.argmin.tolist()}, time.perf_counter() - t0)
    return [varying, constant]
