"""Claim 1: alpha_m stays in [alpha_m0, alpha_max] (the paper's cap), with alpha_eps and |R| bounded.

Checked on the library's own AlphaMSchedule and reward functions.
"""

from __future__ import annotations

import time

import numpy as np

from lyap_rl.rewards import alpha_eps, moseac_reward
from lyap_rl.schedules import AlphaMSchedule
from lyap_rl.verify import VerificationResult
from lyap_rl.verify.margins import count_margin, interval_margin, monotone_margin

PAPER = {
    "1a": "alpha_m is increased by psi when the reward trend declines and never exceeds alpha_max",
    "1b": "alpha_eps = 0.2 (1 - sigmoid(alpha_m - 1)): a per-step penalty that shrinks as alpha_m grows",
    "1c": "(implicit) with alpha_m capped, the MOSEAC reward alpha_m R_t R_tau - alpha_eps stays bounded",
}
PARAMS = [(1.0, 1e-4, 10.0, 20), (1.0, 0.01, 10.0, 20), (1.0, 0.3, 2.0, 3), (0.5, 0.7, 3.0, 2)]


def _streams(rng: np.random.Generator, n: int) -> dict[str, np.ndarray]:
    return {
        "falling": -np.arange(n, dtype=float),  # adversarial: every full window has a negative slope
        "rising": np.arange(n, dtype=float),
        "noise": rng.normal(size=n),
        "oscillating": np.sin(np.arange(n) * 0.7) * 10,
    }


def _one_step_branches(a0: float, psi: float, amax: float, window: int) -> float:
    """Exhaust the one-step map's branches from boundary and interior states; return the worst margin.

    A reachable state has made n increases and alpha_m = min(a0 + n psi, alpha_max); n runs over
    0, an interior count, and the last two counts before the cap.
    """
    worst = np.inf
    n_max = AlphaMSchedule(a0, psi, amax, window).max_increases
    for n in sorted({0, n_max // 2, max(n_max - 1, 0), n_max}):
        alpha = min(a0 + n * psi, amax) if n < n_max else amax
        for trend in (-1.0, 1.0):  # falling window -> increase branch; rising -> hold branch
            s = AlphaMSchedule(a0, psi, amax, window)
            s.load_state_dict({"alpha_m": alpha, "increases": n, "rewards": list(trend * np.arange(window - 1))})
            new = s.observe_episode(trend * (window - 1))
            worst = min(worst, interval_margin([new], a0, amax), new - alpha, psi - (new - alpha) + 1e-12,
                        count_margin(s.increases, n_max))
    return float(worst)


def run(quick: bool = False, seed: int = 0) -> list[VerificationResult]:
    rng = np.random.default_rng(seed)
    n = 20_000 if quick else 50_000  # >= 20 * 900: the falling stream reaches the cap for psi = 0.01
    t0 = time.perf_counter()
    worst, checked, tight = np.inf, 0, []
    for a0, psi, amax, w in PARAMS:
        worst = min(worst, _one_step_branches(a0, psi, amax, w))
        for name, stream in _streams(rng, n).items():
            s = AlphaMSchedule(a0, psi, amax, w)
            traj = np.array([s.observe_episode(r) for r in stream])
            m = min(interval_margin(traj, a0, amax), monotone_margin(np.concatenate([[a0], traj])),
                    count_margin(s.increases, s.max_increases))
            worst = min(worst, m)
            checked += 1
            if name == "falling":
                tight.append({"params": [a0, psi, amax, w], "increases": s.increases, "bound": s.max_increases,
                              "stream_length": n})
    bounded = VerificationResult(
        "1a", "AlphaMSchedule keeps alpha_m in [alpha_m0, alpha_max], non-decreasing, with at most "
        "ceil((alpha_max - alpha_m0)/psi) increases", "holds" if worst >= 0 else "refuted", worst,
        "analytic: induction on the one-step map alpha -> alpha (hold) or min(alpha_m0 + (n + 1) psi, alpha_max) "
        "(increase), as AlphaMSchedule computes it; both branches executed on the schedule object at the increase "
        f"counts n = 0, n_max/2, n_max - 1, n_max of each of the {len(PARAMS)} parameter sets "
        f"({2 * 4 * len(PARAMS)} one-step cases; these cases, not all states, were run), plus {checked} full "
        "reward streams (falling, rising, noise, oscillating) incl. a falling stream long enough to reach the cap",
        checked, seed, None if worst >= 0 else {"worst_margin": worst}, time.perf_counter() - t0,
        {"falling_stream_increases_vs_bound": tight})

    t0 = time.perf_counter()
    c = 0.2
    alphas = np.linspace(0.0, 40.0, 40_001)
    eps = alpha_eps(alphas, c)
    positive_until = float(alphas[np.argmax(eps <= 0)]) if np.any(eps <= 0) else float("inf")
    reach = alphas <= 10.0
    a_r, e_r = alphas[reach], eps[reach]
    in_range = np.minimum(e_r, c - e_r)
    steps = -np.diff(e_r)
    m_range, m_mono = float(in_range.min()), float(steps.min())
    if min(m_range, m_mono) >= 0:
        eps_cex = None
    elif m_range <= m_mono:  # the worst violation: out of (0, c) ...
        i = int(np.argmin(in_range))
        eps_cex = {"property": "alpha_eps in (0, c)", "alpha_m": float(a_r[i]), "alpha_eps": float(e_r[i]), "c": c}
    else:  # ... or an increase between neighbouring grid points
        i = int(np.argmin(steps))
        eps_cex = {"property": "alpha_eps decreasing", "alpha_m": [float(a_r[i]), float(a_r[i + 1])],
                   "alpha_eps": [float(e_r[i]), float(e_r[i + 1])]}
    eps_res = VerificationResult(
        "1b", "alpha_eps(alpha_m) = c(1 - sigmoid(alpha_m - 1)) lies in (0, c) and decreases in alpha_m",
        "holds" if eps_cex is None else "refuted", min(m_range, m_mono),
        "analytic (sigmoid is strictly increasing with range (0, 1)) + exact float64 evaluation on a 1e-3 grid of "
        "the reachable range [0, 10]", int(reach.sum()), None, eps_cex, time.perf_counter() - t0,
        {"float64_alpha_eps_is_zero_from_alpha_m": positive_until,
         "note": "in floating point alpha_eps underflows to exactly 0 for alpha_m >= about 38; keep alpha_max below"})

    t0 = time.perf_counter()
    a0, amax, d_min, d_max, r_max = 1.0, 10.0, 1 / 30, 0.2, 1.2
    bound = amax * r_max + float(alpha_eps(a0, c))
    k = 10_000 if quick else 200_000
    r_t = rng.uniform(-r_max, r_max, k)
    d = rng.uniform(d_min, d_max, k)
    al = rng.uniform(a0, amax, k)
    R = moseac_reward(r_t, d, alpha_m=al, d_min=d_min, eps_coef=c)
    margin = float(bound - np.abs(R).max())
    j = int(np.argmax(np.abs(R)))
    r_cex = None if margin >= 0 else {"R_t": float(r_t[j]), "D": float(d[j]), "alpha_m": float(al[j]),
                                      "abs_R": float(abs(R[j])), "bound": bound}
    # near-tight corner: R_t = -r_max, D = D_min, alpha_m = alpha_max
    corner = float(abs(moseac_reward(-r_max, d_min, alpha_m=amax, d_min=d_min, eps_coef=c)))
    r_res = VerificationResult(
        "1c", "|R| <= alpha_max * max|R_t| + alpha_eps(alpha_m0) for the MOSEAC reward",
        "holds" if margin >= 0 else "refuted", margin,
        "analytic (R_tau = D_min/D in (0, 1], alpha_eps decreasing so <= alpha_eps(alpha_m0)) + sampled check",
        k, seed, r_cex, time.perf_counter() - t0,
        {"bound": bound, "max_sampled_abs_R": float(np.abs(R).max()), "corner_value": corner,
         "setting": {"alpha_m0": a0, "alpha_max": amax, "max_abs_R_t": r_max, "c": c}})
    return [bounded, eps_res, r_res]
