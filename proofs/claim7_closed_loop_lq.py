"""Claim 7: a closed-loop Lyapunov decrease with elastic durations on the LQ system.

System: the held double integrator (the point-mass testbed), x' = A_D x + B_D u.
V(x) = x'Px with (P, K) from python-control's dlqr at the nominal hold D0.
Statement: for all D in [D_min, D_max], V(x_next) <= (1 - kappa) V(x) for every x,
i.e. M(D) = (1 - kappa) P - A_cl(D)' P A_cl(D) is positive semidefinite, with
A_cl(D) = A_D - B_D K.

Exact argument over the interval: lambda_min(M(D)) is checked on a grid of
spacing h; by Weyl's inequality |lambda_min(M(D)) - lambda_min(M(D'))| <=
||M(D) - M(D')||_2 <= L |D - D'| with L = 2 ||P||_2 sup ||A_cl||_F sup ||dA_cl/dD||_F
bounded from the polynomial entries of A_cl(D). If min_grid lambda_min > L h / 2
the statement holds on the whole interval.

The same V is then falsified (sampling) against a MOSEAC policy trained by
this library on the point mass, which picks both u and D.
"""

from __future__ import annotations

import time

import control
import numpy as np

from lyap_rl.envs.point_mass import PointMassConfig, PointMassEnv
from lyap_rl.verify import VerificationResult, closed_loop, zoh
from lyap_rl.verify.margins import decrease_margin, psd_margin

PAPER = "(implicit) elastic durations keep the closed loop stable; the paper offers V as the certificate"
D_MIN, D_MAX = PointMassConfig().d_min, PointMassConfig().d_max  # the point-mass testbed's bounds
D0 = 0.1
Q, R = np.eye(2), np.array([[0.1]])


def lqr_at(D: float) -> tuple[np.ndarray, np.ndarray]:
    A, B = zoh(D)
    K, P, _ = control.dlqr(A, B, Q, R)
    return np.asarray(P), np.asarray(K)


def decay_rate(P: np.ndarray, Acl: np.ndarray) -> float:
    """Largest kappa with Acl' P Acl <= (1 - kappa) P: 1 - lambda_max(P^-1/2 Acl' P Acl P^-1/2)."""
    L = np.linalg.cholesky(P)
    Li = np.linalg.inv(L)
    return float(1 - np.linalg.eigvalsh(Li @ Acl.T @ P @ Acl @ Li.T).max())


def interval_certificate(P: np.ndarray, K: np.ndarray, kappa: float, n_grid: int) -> dict:
    grid = np.linspace(D_MIN, D_MAX, n_grid)
    h = grid[1] - grid[0]
    lam = np.array([psd_margin((1 - kappa) * P - closed_loop(D, K).T @ P @ closed_loop(D, K)) for D in grid])
    k1, k2 = float(K[0, 0]), float(K[0, 1])
    Dm = D_MAX
    # A_cl(D) = [[1 - k1 D^2/2, D - k2 D^2/2], [-k1 D, 1 - k2 D]]; bound entries and derivatives on [0, D_MAX]
    a_sup = np.array([[1 + abs(k1) * Dm**2 / 2, Dm + abs(k2) * Dm**2 / 2], [abs(k1) * Dm, 1 + abs(k2) * Dm]])
    da_sup = np.array([[abs(k1) * Dm, 1 + abs(k2) * Dm], [abs(k1), abs(k2)]])
    lip = 2 * np.linalg.norm(P, 2) * np.linalg.norm(a_sup) * np.linalg.norm(da_sup)
    i = int(np.argmin(lam))
    return {"grid_min": float(lam[i]), "at_D": float(grid[i]), "h": float(h), "lipschitz": float(lip),
            "certified_min": float(lam[i] - lip * h / 2), "lam": lam, "grid": grid}


def run(quick: bool = False, seed: int = 0, policy_steps: int | None = None) -> list[VerificationResult]:
    t0 = time.perf_counter()
    P, K = lqr_at(D0)
    rates = np.array([decay_rate(P, closed_loop(D, K)) for D in np.linspace(D_MIN, D_MAX, 201)])
    kappa = 0.5 * float(rates.min()) if rates.min() > 0 else 0.0
    cert = interval_certificate(P, K, kappa, 2001 if quick else 20001)
    ok = cert["certified_min"] >= 0
    grid_bad = cert["grid_min"] < 0
    if grid_bad:
        D = cert["at_D"]
        M = (1 - kappa) * P - closed_loop(D, K).T @ P @ closed_loop(D, K)
        w, v = np.linalg.eigh(M)
        x = v[:, 0]
        xn = closed_loop(D, K) @ x
        ce = {"D": D, "x": x.tolist(), "V_x": float(x @ P @ x), "V_next": float(xn @ P @ xn)}
    status = "holds" if ok else ("refuted" if grid_bad else "inconclusive")
    lqr_res = VerificationResult(
        "7a", f"V(x_next) <= (1 - kappa) V(x) for all x and all D in [{D_MIN}, {D_MAX}] under the LQR gain "
        f"designed at D0 = {D0} (kappa = {kappa:.4g})", status, cert["certified_min"],
        "exact: eigenvalues of M(D) on a grid + Weyl/Lipschitz interval bound", len(cert["grid"]), None,
        ce if grid_bad else None, time.perf_counter() - t0,
        {"kappa": kappa, "decay_rate_min_over_D": float(rates.min()), "decay_rate_max_over_D": float(rates.max()),
         "grid_min_eig": cert["grid_min"], "lipschitz": cert["lipschitz"], "h": cert["h"], "P": P.tolist(),
         "K": K.tolist()})

    # a trained MOSEAC policy on the same system (the point-mass testbed)
    t0 = time.perf_counter()
    from lyap_rl import MOSEACConfig, Trainer, TrainConfig

    steps = policy_steps or (1500 if quick else 4000)
    import tempfile

    with tempfile.TemporaryDirectory() as tmp:
        tr = Trainer("moseac", "point_mass", tmp, MOSEACConfig(k_init=500, eps_coef=0.02),
                     TrainConfig(steps=steps, seed=seed, eval_every=0, eval_episodes=1, progress=False))
        tr.run()
        agent = tr.agent
    rng = np.random.default_rng(seed)
    n = 2000 if quick else 20000
    # the sublevel set {V <= c} on which the LQR control stays within |u| <= 1 (the env's bound), so that
    # the decrease is achievable there: c = 1 / (K P^-1 K')
    c_sat = float(1.0 / (K @ np.linalg.solve(P, K.T))[0, 0])
    cand = rng.uniform(-1.5, 1.5, (50 * n, 2))
    xs = cand[np.einsum("ni,ij,nj->n", cand, P, cand) <= c_sat][:n]
    n = len(xs)
    worst, worst_case = np.inf, None
    env = PointMassEnv()  # the testbed itself: its observation, quantisation and exact ZOH step
    for x in xs:
        obs = env.set_state(x[0], x[1])
        act = agent.act(obs, deterministic=True)
        _, _, _, _, info = env.step(act)
        u, D = float(np.clip(act[0], -1, 1)), float(info["duration"])
        xn = env.state.copy()
        m = decrease_margin(float(x @ P @ x), float(xn @ P @ xn), kappa)
        if m < worst:
            worst, worst_case = m, {"x": x.tolist(), "u": u, "D": D, "V_x": float(x @ P @ x), "V_next": float(xn @ P @ xn)}
    pol = VerificationResult(
        "7b", f"V(x_next) <= (1 - kappa) V(x) under a MOSEAC policy trained here on the point mass ({steps} decisions)",
        "refuted" if worst < 0 else "inconclusive", float(worst),
        f"falsification: {n} seeded states in {{V <= {c_sat:.3g}}} (where the LQR is unsaturated), the policy's own "
        "(u, D), exact ZOH step", n, seed, worst_case if worst < 0 else None, time.perf_counter() - t0,
        {"sublevel_c": c_sat,
         "note": "the policy optimises the point-mass reward, not the LQ cost; V is the LQR certificate"})
    return [lqr_res, pol]
