"""Claim 2: the paper's Lyapunov candidate V = 1/2 alpha_m^2 + sum (Q - Q*)^2 certifies stability.

The paper itself says V grows while alpha_m grows, so a rise of V at an alpha_m increase refutes
nothing it claims. Its refutable statements are (i) "stable at alpha_max": once alpha_m has reached
alpha_max, V does not increase, and (ii) the derivative ``dV/dt = alpha_m k + sum 2 (Q - Q*) dQ/dt``,
which drops ``-sum 2 (Q - Q*) dQ*/dt`` when Q* moves with alpha_m. Each check says which reading
of Q* it uses: recomputed at the current alpha_m (the optimum of the reward being learned) or
frozen at alpha_m0 (the paper's notation Q*(s, a, D)).

Testbeds, all with exact Q*: relaxed soft Q-iteration ``Q <- Q + a (T_alpha Q - Q)`` on a finite
SMDP while alpha_m follows the library's AlphaMSchedule, fed with the mean MOSEAC reward of an
episode simulated under the current soft policy (2a-2c); fitted Q-iteration on the LQ testbed (2d);
and the **real learner**, the library's MOSEAC agent with sampled minibatch updates trained on the
finite-SMDP environment, observed by :class:`lyap_rl.verify.LyapunovMonitor` (2e). V sums over all
(s, a, D) (the counting measure; LQ: a probe-state grid)."""

from __future__ import annotations

import time

import numpy as np

from lyap_rl.schedules import AlphaMSchedule
from lyap_rl.verify import ElasticLQ, VerificationResult, zoh
from lyap_rl.verify.candidates import EPS, GAMMA, funnel_at_cap, learning_run, lyapunov
from lyap_rl.verify.margins import decrease_margin

PAPER = ("V = 1/2 alpha_m^2 + sum (Q - Q*)^2: V grows while alpha_m grows, dV/dt = alpha_m k + sum 2 (Q - Q*) dQ/dt; "
         "at alpha_max, dV/dt = sum 2 (Q - Q*) dQ/dt and a stable state results")


def lq_learning_run(seed: int, iterations: int, D: float = 0.1, step: float = 0.3, psi: float = 0.1,
                    alpha_max: float = 2.0, window: int = 3) -> dict[str, np.ndarray]:
    """Fitted Q-iteration on the held double integrator with a quadratic Q (the LQ testbed).

    Q_H(x, u) = z'Hz with z = (x, u); the exact Bellman operator for the alpha_m-scaled cost is
    T H = alpha blockdiag(Q, R) + gamma [A B]' P_H [A B] with P_H = H_xx - H_xu H_uu^-1 H_ux, so
    Q*_alpha = alpha Q*_1 (the cost scales). V sums over a probe-state grid x controls {-1, 0, 1}.
    """
    lq = ElasticLQ(gamma=0.95)
    A, B = zoh(D)
    AB = np.hstack([A, B])
    C = np.zeros((3, 3))
    C[:2, :2], C[2:, 2:] = lq.Q, lq.R
    P1, _ = lq.riccati(D)
    H1 = C + lq.gamma * AB.T @ P1 @ AB  # Q*_1 as a quadratic form
    probes = ElasticLQ.probe_states(7, 1.0)
    Z = np.array([np.r_[x, u] for x in probes for u in (-1.0, 0.0, 1.0)])
    rng = np.random.default_rng(seed)
    sched = AlphaMSchedule(1.0, psi, alpha_max, window)
    H = C.copy()
    alphas, vs_err = [], []
    for _ in range(iterations):
        a = sched.alpha_m
        alphas.append(a)
        vs_err.append(float(np.sum((np.einsum("ni,ij,nj->n", Z, H - a * H1, Z)) ** 2)))
        Hxx, Hxu, Huu = H[:2, :2], H[:2, 2:], H[2:, 2:]
        P_H = Hxx - Hxu @ np.linalg.solve(Huu, Hxu.T)
        H = H + step * (a * C + lq.gamma * AB.T @ P_H @ AB - H)
        # one noisy episode under the greedy policy; reward = -alpha_m * cost
        K = np.linalg.solve(H[2:, 2:], H[2:, :2])
        x, costs = rng.uniform(-1, 1, 2), []
        for _ in range(30):
            u = -(K @ x) + rng.normal(0, 0.3, 1)
            costs.append(a * float(x @ lq.Q @ x + u @ lq.R @ u))
            x = A @ x + (B @ u)
        sched.observe_episode(-float(np.mean(costs)))
    alphas = np.array(alphas)
    return {"alpha": alphas, "V": 0.5 * alphas**2 + np.array(vs_err)}


def _at_cap_check(claim_id: str, statement: str, V: np.ndarray, alpha: np.ndarray, alpha_max: float, method: str,
                  seed: int, t0: float, evidence: dict) -> VerificationResult:
    """"Stable at alpha_max": V does not increase between consecutive points where alpha_m = alpha_max."""
    capped = np.flatnonzero((alpha[:-1] >= alpha_max) & (alpha[1:] >= alpha_max))
    margins = np.array([decrease_margin(V[k], V[k + 1]) for k in capped])
    if not len(capped):
        return VerificationResult(claim_id, statement, "inconclusive", float("nan"), method + " (alpha_m never "
                                  "reached alpha_max)", 0, seed, None, time.perf_counter() - t0, evidence)
    j = int(np.argmin(margins))
    k = int(capped[j])
    status = "refuted" if margins[j] < 0 else "inconclusive"  # one run without a rise proves nothing
    return VerificationResult(
        claim_id, statement, status, float(margins[j]), method, len(capped), seed,
        {"step": k, "V_k": float(V[k]), "V_k+1": float(V[k + 1]), "alpha_m": float(alpha[k]),
         "rises_at_cap": int(np.sum(margins < 0)), "steps_at_cap": int(len(capped))} if status == "refuted" else None,
        time.perf_counter() - t0,
        {**evidence, "rises_at_cap": int(np.sum(margins < 0)), "steps_at_cap": int(len(capped))})


def real_learner_run(seed: int, decisions: int, every: int = 25):
    """The library's MOSEAC agent trained on the finite-SMDP env with a :class:`LyapunovMonitor`."""
    import tempfile

    from lyap_rl import MOSEACConfig, TrainConfig, Trainer
    from lyap_rl.environments import make_env
    from lyap_rl.verify import LyapunovMonitor

    settings = {"n_states": 4, "n_actions": 2, "n_durations": 3, "mdp_seed": seed, "episode_decisions": 30}
    cfg = MOSEACConfig(hidden=(32, 32), batch_size=64, k_init=200, temperature=0.01, gamma=GAMMA, psi=0.05,
                       alpha_max=1.3, window=3, eps_coef=EPS)
    monitor = LyapunovMonitor(make_env("finite_smdp", **settings), every=every)
    with tempfile.TemporaryDirectory() as tmp:
        Trainer("moseac", "finite_smdp", tmp, cfg, TrainConfig(steps=decisions, seed=seed, eval_every=0,
                                                              eval_episodes=1, progress=False), settings
                ).run(callbacks=[monitor])
    return monitor, cfg


def run(quick: bool = False, seed: int = 0) -> list[VerificationResult]:
    t0 = time.perf_counter()
    iters = 60 if quick else 300
    traj = learning_run(seed, iters)
    alpha_max = 2.0  # learning_run's
    results = []
    inc = np.flatnonzero(np.diff(traj["alpha"]) > 0)
    for fixed in (False, True):
        V = lyapunov(traj, fixed)
        rises = np.diff(V) > 0
        res = _at_cap_check(
            "2a" if not fixed else "2b",
            "stable at alpha_max: once alpha_m = alpha_max, V does not increase"
            + (" [Q* frozen at alpha_m0]" if fixed else " [Q* recomputed at the current alpha_m]"),
            V, traj["alpha"], alpha_max,
            "exact: V along relaxed soft Q-iteration with exact Q* (value iteration to 1e-11), at the steps "
            "where alpha_m = alpha_max before and after", seed, t0,
            {"alpha_m_increases": int(len(inc)), "V_rises_at_alpha_m_increases": int(np.sum(rises[inc])),
             "V_rises_elsewhere": int(np.sum(rises)) - int(np.sum(rises[inc])),
             "V_first": float(V[0]), "V_last": float(V[-1]),
             "note": "the paper itself says V grows while alpha_m grows, so rises at increases refute nothing; "
                     "with Q* frozen, Q converges to Q*_alpha_max and V to a positive constant, not its minimum"})
        if not fixed and res.status != "refuted":
            # one run from Q = 0 that happens not to rise proves nothing; claim 3b's funnel construction
            # applies at any fixed alpha_m, alpha_max included, and is a counterexample to the claim as stated
            t1 = time.perf_counter()
            cx = funnel_at_cap(alpha_max, seed=seed)
            margin = decrease_margin(cx["V_before"], cx["V_after"])
            if margin < 0:
                res = VerificationResult(
                    res.claim_id, res.statement, "refuted", float(margin),
                    res.method + "; and the exact funnel construction of 3b at alpha_m = alpha_max (one relaxed "
                    "step of exact soft Q-iteration from a chosen Q)", res.n_checked + 1, seed, cx,
                    res.runtime + time.perf_counter() - t1,
                    {**res.evidence, "learning_run_status": res.status})
        results.append(res)

    # the paper's derivative vs the exact finite-difference identity
    t0 = time.perf_counter()
    a, q, qs = traj["alpha"], traj["q"], traj["qstar"]
    dV = lyapunov(traj, False)[1:] - lyapunov(traj, False)[:-1]
    da, dq, dqs = np.diff(a), np.diff(q, axis=0), np.diff(qs, axis=0)
    err = q[:-1] - qs[:-1]
    paper = a[:-1] * da + 2 * (err * dq).sum(axis=(1, 2, 3))
    dropped = -2 * (err * dqs).sum(axis=(1, 2, 3))
    second = 0.5 * da**2 + ((dq - dqs) ** 2).sum(axis=(1, 2, 3))
    identity_residual = float(np.abs(dV - (paper + dropped + second)).max())
    inc = np.flatnonzero(da > 0)
    # the paper's expression misses the dQ*/dt term: at alpha_m increases it is first order in psi
    gap = np.abs(dV - paper) - second  # what is left beyond second-order terms
    k = int(inc[np.argmax(gap[inc])]) if len(inc) else int(np.argmax(gap))
    status = "refuted" if len(inc) and gap[k] > 1e3 * identity_residual + 1e-9 else "inconclusive"
    results.append(VerificationResult(
        "2c", "dV/dt = alpha_m k + sum 2 (Q - Q*) dQ/dt (the paper's derivative) along the run [Q* recomputed at "
              "the current alpha_m, so dQ*/dt != 0 at increases]",
        status, float(-gap[k]),
        "exact identity dV = alpha da + da^2/2 + sum 2 e (dQ - dQ*) + sum (dQ - dQ*)^2 (residual "
        f"{identity_residual:.2e}); the paper's expression omits -sum 2 e dQ*",
        len(dV), seed,
        {"iteration": k, "dV_exact": float(dV[k]), "dV_paper": float(paper[k]), "dropped_dQstar_term": float(dropped[k]),
         "second_order": float(second[k])} if status == "refuted" else None,
        time.perf_counter() - t0, {"identity_residual": identity_residual}))

    t0 = time.perf_counter()
    lq = lq_learning_run(seed, 60 if quick else 300)
    results.append(_at_cap_check(
        "2d", "stable at alpha_max on the LQ testbed [Q* = alpha_m Q*_1 at the current alpha_m]",
        lq["V"], lq["alpha"], 2.0,
        "exact: fitted Q-iteration with a quadratic Q, Riccati Q* (python-control dare), V summed over a 7x7 probe "
        "grid x u in {-1, 0, 1}", seed, t0, {"alpha_m_increases": int(np.sum(np.diff(lq["alpha"]) > 0))}))

    # the real learner: the library's MOSEAC agent (sampled minibatch updates) on the finite-SMDP env
    t0 = time.perf_counter()
    monitor, cfg = real_learner_run(seed, 3000 if quick else 4000)
    rec = monitor.records
    V, alpha = np.array([r.V_moving for r in rec]), np.array([r.alpha_m for r in rec])
    res = _at_cap_check(
        "2e", "stable at alpha_max along real MOSEAC training [Q* recomputed at the current alpha_m; not the "
              "learner's fixed point: its buffer keeps rewards scored at collection time (relabel=False) under "
              "alpha_m from alpha_m0 up, and its continuous actor's differential entropy is not the SMDP's]",
        V, alpha, cfg.alpha_max,
        "LyapunovMonitor: the library's MOSEAC agent trained on a 4-state, 2-action, 3-duration SMDP env (one-hot "
        "observations), critic evaluated on every (s, a bin centre, D) every 25 updates, exact soft Q*",
        seed, t0, {"records": len(rec), "V_first": float(V[0]), "V_last": float(V[-1]),
                   "sup_error_first": rec[0].sup_error, "sup_error_last": rec[-1].sup_error,
                   "V_rises_by_cause": {c: sum(v.cause == c for v in monitor.increases()) for c in ("alpha_m", "learning")},
                   "note": "V falls on average at alpha_max, but sampled gradient steps raise it; a decrease in "
                           "expectation, not a Lyapunov decrease"})
    if res.counterexample is not None:
        k = res.counterexample["step"]
        res.counterexample.update({"updates": rec[k + 1].updates, "decision": rec[k + 1].decision})
    results.append(res)
    return results
