"""Claim 3 (corrected statement): with alpha_m frozen, exact soft Bellman iteration contracts in the
sup norm with modulus gamma (per decision) or gamma ** D_min (per second); the unweighted sum of
squares the paper's V uses is not monotone along it.
"""

from __future__ import annotations

import time

import numpy as np

from lyap_rl.verify import FiniteSMDP, VerificationResult, soft_bellman, soft_q_star
from lyap_rl.verify.candidates import funnel_smdp  # noqa: F401  (the proof's construction, in the library)
from lyap_rl.verify.margins import contraction_margin, decrease_margin

PAPER = "the learning dynamics settle (implicitly: the sum of squared Q errors decreases)"


def run(quick: bool = False, seed: int = 0) -> list[VerificationResult]:
    rng = np.random.default_rng(seed)
    n = 200 if quick else 2000
    t0 = time.perf_counter()
    worst, worst_case = np.inf, None
    for i in range(n):
        mdp = FiniteSMDP.random(int(rng.integers(2, 7)), int(rng.integers(1, 4)), (1, 2, 4), seed=int(rng.integers(2**31)),
                                concentration=float(rng.uniform(0.1, 2)))
        mode = ("per-decision", "per-second")[i % 2]
        gamma, temp = float(rng.uniform(0.5, 0.99)), float(rng.uniform(0.01, 2))
        g = mdp.discounts(gamma, mode)
        r = mdp.reward(float(rng.uniform(1, 3)))
        q1, q2 = rng.normal(0, 5, mdp.shape), rng.normal(0, 5, mdp.shape)
        d_in = np.abs(q1 - q2).max()
        d_out = np.abs(soft_bellman(q1, r, mdp.P, g, temp) - soft_bellman(q2, r, mdp.P, g, temp)).max()
        m = contraction_margin(d_in, d_out, float(g.max()))
        if m < worst:
            worst, worst_case = m, {"mode": mode, "gamma": gamma, "temperature": temp}
    contraction = VerificationResult(
        "3a", "||T Q1 - T Q2||_inf <= g_max ||Q1 - Q2||_inf, g_max = gamma (per decision) or gamma^D_min (per second)",
        "holds" if worst >= -1e-9 else "refuted", float(worst),
        "analytic (log-sum-exp is 1-Lipschitz in the sup norm and P is stochastic) + numerical check on random "
        "SMDPs in both discount modes", n, seed, None if worst >= -1e-9 else worst_case, time.perf_counter() - t0)

    # sum of squares along exact value iteration, from the funnel construction and random SMDPs
    t0 = time.perf_counter()
    found = None
    tries = 0
    candidates = [funnel_smdp(8, seed=seed)] + [
        FiniteSMDP.random(6, 2, (1, 2, 3), seed=seed + j, concentration=0.05) for j in range(20 if quick else 200)]
    for mdp in candidates:
        tries += 1
        gamma, temp = 0.9, 0.1
        g = mdp.discounts(gamma)
        r = mdp.reward(1.0)
        qs = soft_q_star(mdp, alpha_m=1.0, temperature=temp, gamma=gamma, tol=1e-12).q
        q = qs.copy()
        q[0] += 1.0  # error concentrated on the funnel state
        e0 = float(((q - qs) ** 2).sum())
        q1 = soft_bellman(q, r, mdp.P, g, temp)
        e1 = float(((q1 - qs) ** 2).sum())
        if decrease_margin(e0, e1) < 0:
            found = {"n_states": mdp.shape[0], "construction": "funnel" if tries == 1 else "random sparse",
                     "Q0 - Q*": "+1 on every action of state 0", "sum_sq_before": e0, "sum_sq_after": e1,
                     "sup_before": float(np.abs(q - qs).max()), "sup_after": float(np.abs(q1 - qs).max())}
            break
    sumsq = VerificationResult(
        "3b", "sum_(s,a,D) (Q_k - Q*)^2 is non-increasing along exact soft value iteration",
        "refuted" if found else "inconclusive",
        decrease_margin(found["sum_sq_before"], found["sum_sq_after"]) if found else float("nan"),
        "exact one-step evaluation (the sup norm still contracts by gamma in the counterexample)", tries, seed, found,
        time.perf_counter() - t0,
        {"why": "an error e on one state maps to gamma * (P e) on every state that leads there; "
                "||gamma P e||_2 = gamma sqrt(#predecessors) ||e||_2 > ||e||_2 when gamma^2 #predecessors > 1"})
    return [contraction, sumsq]
