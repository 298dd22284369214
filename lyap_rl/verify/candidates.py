"""The Lyapunov candidates of the paper's claim 2 on exact finite semi-MDPs, and the constructions that test them.

:func:`learning_run` is relaxed soft Q-iteration under the library's :class:`~lyap_rl.schedules.AlphaMSchedule`;
:func:`lyapunov` is the paper's candidate ``V = 1/2 alpha_m^2 + sum (Q - Q*)^2`` along it; :func:`funnel_smdp`
is the semi-MDP on which one state's error spreads to all (claim 3b), and :func:`funnel_at_cap` the step on
it that makes ``V`` grow at ``alpha_m = alpha_max`` (claim 2a's counterexample). The proofs
(``lyap_rl.proofs.claim2_paper_lyapunov``, ``claim3_contraction``) and lesson 3 call these same functions.
"""

from __future__ import annotations

import numpy as np

from ..schedules import AlphaMSchedule
from .smdp import FiniteSMDP, soft_bellman, soft_q_star, soft_value

TEMP, GAMMA, EPS = 0.2, 0.9, 0.2


def learning_run(seed: int, iterations: int, step: float = 0.5, psi: float = 0.1, alpha_max: float = 2.0,
                 window: int = 3) -> dict[str, np.ndarray]:
    """Soft Q-iteration under the MOSEAC schedule; returns the trajectory of alpha_m, Q and Q*."""
    rng = np.random.default_rng(seed)
    mdp = FiniteSMDP.random(6, 2, (1, 2, 3), seed=seed)
    sched = AlphaMSchedule(1.0, psi, alpha_max, window)
    g = mdp.discounts(GAMMA)
    q = np.zeros(mdp.shape)
    cache: dict[float, np.ndarray] = {}

    def qstar(a: float) -> np.ndarray:
        if a not in cache:
            cache[a] = soft_q_star(mdp, alpha_m=a, temperature=TEMP, gamma=GAMMA, eps_coef=EPS, tol=1e-11).q
        return cache[a]

    alphas, qs, qstars = [], [], []
    S, A, K = mdp.shape
    for _ in range(iterations):
        a = sched.alpha_m
        alphas.append(a)
        qs.append(q.copy())
        qstars.append(qstar(a))
        r = mdp.reward(a, EPS)
        q = q + step * (soft_bellman(q, r, mdp.P, g, TEMP) - q)
        # one simulated episode under the current soft policy feeds the trend test
        pi = np.exp((q - soft_value(q, TEMP)[:, None, None]) / TEMP).reshape(S, A * K)
        s, rewards = int(rng.integers(S)), []
        for _ in range(20):
            j = rng.choice(A * K, p=pi[s] / pi[s].sum())
            ai, di = divmod(j, K)
            rewards.append(r[s, ai, di])
            s = int(rng.choice(S, p=mdp.P[s, ai, di]))
        sched.observe_episode(float(np.mean(rewards)))
    return {"alpha": np.array(alphas), "q": np.array(qs), "qstar": np.array(qstars)}


def lyapunov(traj: dict[str, np.ndarray], fixed_qstar: bool) -> np.ndarray:
    """V along the run; with ``fixed_qstar`` Q* is frozen at alpha_m0 (the paper writes Q*(s, a, D))."""
    qstar = traj["qstar"][:1] if fixed_qstar else traj["qstar"]
    return 0.5 * traj["alpha"] ** 2 + ((traj["q"] - qstar) ** 2).sum(axis=(1, 2, 3))


def funnel_smdp(n_states: int, durations=(1, 2, 3), seed: int = 0) -> FiniteSMDP:
    """Every action of every state moves to state 0: one state's error spreads to all states."""
    rng = np.random.default_rng(seed)
    K = len(durations)
    P = np.zeros((n_states, 2, K, n_states))
    P[..., 0] = 1.0
    r = rng.uniform(0, 1, (n_states, 2))[:, :, None] * np.asarray(durations, float)[None, None, :]
    return FiniteSMDP(P, r, np.asarray(durations, float))


def funnel_at_cap(alpha_max: float, n_states: int = 6, step: float = 0.5, seed: int = 0) -> dict[str, float]:
    """One relaxed soft Q-iteration step at a fixed alpha_m = alpha_max on the funnel SMDP of claim 3b.

    From ``Q = Q*_alpha_max + 1`` on every (a, D) of state 0 (the state every action leads to), the
    step ``Q <- Q + step (T Q - Q)`` moves the error on state 0 to ``1 - step (1 - gamma)`` and spreads
    ``step gamma`` onto every other entry, so ``sum (Q - Q*)^2`` (and V, whose alpha_m term is fixed)
    grows whenever ``(n_states - 1) (step gamma)^2 + (1 - step (1 - gamma))^2 > 1``.
    """
    mdp = funnel_smdp(n_states, seed=seed)
    qs = soft_q_star(mdp, alpha_m=alpha_max, temperature=TEMP, gamma=GAMMA, eps_coef=EPS, tol=1e-12).q
    q = qs.copy()
    q[0] += 1.0
    q1 = q + step * (soft_bellman(q, mdp.reward(alpha_max, EPS), mdp.P, mdp.discounts(GAMMA), TEMP) - q)
    v0 = 0.5 * alpha_max**2 + float(((q - qs) ** 2).sum())
    v1 = 0.5 * alpha_max**2 + float(((q1 - qs) ** 2).sum())
    return {"construction": f"funnel SMDP ({n_states} states, every action leads to state 0), alpha_m fixed at "
                            f"alpha_max = {alpha_max}", "Q0 - Q*": "+1 on every (a, D) of state 0",
            "relaxed_step": step, "V_before": v0, "V_after": v1}
