"""Verification machinery: exact testbeds against independent computations, verdict rules,
hypothesis-generated checks, and planted violations every checker must report."""

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st

from lyap_rl import schedules as S
from lyap_rl.verify import (ElasticLQ, FiniteSMDP, VerificationResult, check_robbins_monro, check_two_timescale,
                            closed_loop, falsify, soft_bellman, soft_policy_evaluation, soft_q_star, zoh)
from lyap_rl.verify import margins as M
from lyap_rl.verify.lq import riccati_by_iteration, zoh_control

smdp_args = st.tuples(st.integers(1, 5), st.integers(1, 3), st.integers(0, 10_000))


# -- exact testbeds vs independent computations ------------------------------------
@settings(max_examples=30, deadline=None)
@given(smdp_args, st.floats(0.05, 2.0), st.floats(0.3, 0.95), st.sampled_from(["per-decision", "per-second"]),
       st.floats(0.5, 4.0))
def test_soft_q_star_equals_exact_policy_evaluation(args, temp, gamma, mode, alpha_m):
    n_s, n_a, seed = args
    mdp = FiniteSMDP.random(n_s, n_a, (1, 2, 3), seed=seed)
    res = soft_q_star(mdp, alpha_m=alpha_m, temperature=temp, gamma=gamma, discount=mode, tol=1e-11)
    # the soft-optimal policy's soft Q by one linear solve must equal Q*
    q_pe = soft_policy_evaluation(mdp, res.policy(temp), mdp.reward(alpha_m), gamma, temp, mode)
    assert np.abs(q_pe - res.q).max() <= 1e-8 + 10 * res.error_bound / (1 - res.modulus)


def test_soft_q_star_tiny_case_by_hand():
    # one state, one action, one duration: Q = R + g Q  =>  Q = R / (1 - g) (log-sum-exp of one entry is itself)
    mdp = FiniteSMDP(np.ones((1, 1, 1, 1)), np.array([[[0.3]]]), np.array([2.0]))
    res = soft_q_star(mdp, alpha_m=2.0, temperature=0.5, gamma=0.9, discount="per-second", eps_coef=0.2)
    r = 2.0 * 0.3 * 1.0 - 0.2 * (1 - 1 / (1 + math.exp(-1.0)))
    assert res.q[0, 0, 0] == pytest.approx(r / (1 - 0.9**2), abs=1e-9)


def test_per_second_discount_uses_gamma_power_duration():
    mdp = FiniteSMDP.random(2, 1, (1, 3), seed=0)
    np.testing.assert_allclose(mdp.discounts(0.9, "per-second"), [0.9, 0.729])
    np.testing.assert_allclose(mdp.discounts(0.9, "per-decision"), [0.9, 0.9])


@pytest.mark.parametrize("D", [0.05, 0.1, 0.25])
def test_lq_zoh_and_riccati_against_independent_solvers(D):
    A, B = zoh(D)
    A2, B2 = zoh_control(D)
    np.testing.assert_allclose(A, A2, atol=1e-12)
    np.testing.assert_allclose(B, B2, atol=1e-12)
    lq = ElasticLQ(gamma=0.95)
    P, K = lq.riccati(D)
    np.testing.assert_allclose(P, riccati_by_iteration(A, B, lq.Q, lq.R, 0.95), rtol=1e-8)
    # Q*(x, u) minimised over u gives x'Px and the minimiser is -Kx
    x = np.array([[0.7, -0.3]])
    us = np.linspace(-10, 10, 20001)[:, None]
    q = lq.q_star(D, np.repeat(x, len(us), 0), us)
    assert q.min() == pytest.approx((x @ P @ x.T).item(), rel=1e-6)
    assert us[np.argmin(q), 0] == pytest.approx((-K @ x.T).item(), abs=2e-3)


# -- verdict rules -------------------------------------------------------------------
def test_refuted_requires_counterexample_and_status_is_validated():
    with pytest.raises(ValueError, match="counterexample"):
        VerificationResult("x", "s", "refuted", -1.0, "m", 1)
    with pytest.raises(ValueError, match="status"):
        VerificationResult("x", "s", "proven", 1.0, "m", 1)


def test_sampling_alone_never_holds():
    from lyap_rl.verify import verdict_from_margins

    assert verdict_from_margins(np.array([1.0, 2.0]), exhaustive=False) == "inconclusive"
    assert verdict_from_margins(np.array([1.0, 2.0]), exhaustive=True) == "holds"
    assert verdict_from_margins(np.array([1.0, -2.0]), exhaustive=False) == "refuted"


# -- margins: >= 0 exactly when the condition holds ------------------------------------
@given(st.lists(st.floats(-10, 10), min_size=1, max_size=20), st.floats(-5, 0), st.floats(0, 5))
def test_interval_margin_sign(vals, lo, hi):
    inside = all(lo <= v <= hi for v in vals)
    assert (M.interval_margin(np.array(vals), lo, hi) >= 0) == inside


@given(st.lists(st.floats(-10, 10), min_size=2, max_size=20))
def test_monotone_margin_sign(vals):
    assert (M.monotone_margin(np.array(vals)) >= 0) == all(b >= a for a, b in zip(vals, vals[1:]))


@given(st.lists(st.floats(-3, 3), min_size=4, max_size=4))
def test_psd_margin_sign(entries):
    m = np.array(entries).reshape(2, 2)
    m = m @ m.T - 0.5 * np.eye(2)
    assert (M.psd_margin(m) >= 0) == bool(np.all(np.linalg.eigvalsh(m) >= 0))


# -- hypothesis-generated checks whose verdicts the mathematics implies -----------------
@settings(max_examples=40, deadline=None)
@given(smdp_args, st.floats(0.01, 2.0), st.floats(0.3, 0.99), st.sampled_from(["per-decision", "per-second"]),
       st.integers(0, 2**31 - 1))
def test_soft_bellman_is_a_sup_norm_contraction(args, temp, gamma, mode, seed):
    n_s, n_a, s = args
    mdp = FiniteSMDP.random(n_s, n_a, (1, 2, 4), seed=s)
    rng = np.random.default_rng(seed)
    g = mdp.discounts(gamma, mode)
    r = mdp.reward(1.5)
    q1, q2 = rng.normal(0, 3, mdp.shape), rng.normal(0, 3, mdp.shape)
    d_out = np.abs(soft_bellman(q1, r, mdp.P, g, temp) - soft_bellman(q2, r, mdp.P, g, temp)).max()
    assert M.contraction_margin(np.abs(q1 - q2).max(), d_out, g.max()) >= -1e-9


@settings(max_examples=60, deadline=None)
@given(st.integers(2, 12), st.floats(0.5, 0.99), st.floats(0.01, 1.0))
def test_hypothesis_finds_sum_of_squares_increase_on_funnels(n, gamma, temp):
    # error on the funnel state spreads to all n states: sum of squares grows when gamma^2 * n > 1
    from lyap_rl.proofs.claim3_contraction import funnel_smdp

    mdp = funnel_smdp(n)
    qs = soft_q_star(mdp, alpha_m=1.0, temperature=temp, gamma=gamma, tol=1e-12).q
    q = qs.copy()
    q[0] += 1.0
    q1 = soft_bellman(q, mdp.reward(1.0), mdp.P, mdp.discounts(gamma), temp)
    e0, e1 = ((q - qs) ** 2).sum(), ((q1 - qs) ** 2).sum()
    grows = gamma**2 * n > 1 + 1e-6
    assert (M.decrease_margin(e0, e1) < 0) == grows or abs(gamma**2 * n - 1) < 1e-3


@given(st.floats(1e-6, 10), st.floats(0.0, 2.0), st.floats(0.1, 100))
def test_power_decay_verdict_matches_p_series(c, p, k0):
    r = check_robbins_monro(S.PowerDecay(c, p, k0))
    assert r.status == ("holds" if 0.5 < p <= 1 else "refuted")


@given(st.floats(1e-6, 1.0), st.floats(0.01, 0.999))
def test_exponential_refutation_certificate_is_its_sum(a0, r):
    res = check_robbins_monro(S.Exponential(a0, r))
    assert res.status == "refuted"
    partial = sum(a0 * r**k for k in range(20000))
    assert partial <= res.counterexample["sum_a_equals"] * (1 + 1e-9)


@given(st.floats(0.51, 1.0), st.floats(0.0, 1.0))
def test_two_timescale_verdict(p_actor, p_critic):
    r = check_two_timescale(S.PowerDecay(1e-3, p_actor), S.PowerDecay(3e-3, p_critic))
    assert r.status == ("holds" if p_actor > p_critic else "refuted")


@settings(max_examples=30, deadline=None)
@given(st.floats(0.05, 0.25))
def test_lqr_decrease_inside_interval_matches_eigenvalues(D):
    from lyap_rl.proofs.claim7_closed_loop_lq import D0, lqr_at

    P, K = lqr_at(D0)
    Acl = closed_loop(D, K)
    # claim 7a certifies P - Acl' P Acl >= 0 on the whole interval; check it here by direct eigenvalues
    lam = np.linalg.eigvalsh(P - Acl.T @ P @ Acl).min()
    assert lam >= 0
    assert M.psd_margin(P - Acl.T @ P @ Acl) == pytest.approx(lam, abs=1e-12)
    rng = np.random.default_rng(0)
    for x in rng.normal(size=(20, 2)):
        xn = Acl @ x
        assert x @ P @ x - xn @ P @ xn >= lam * (x @ x) - 1e-9  # Rayleigh: the decrease is at least lam |x|^2
        assert M.decrease_margin(x @ P @ x, xn @ P @ xn) == pytest.approx(x @ P @ x - xn @ P @ xn)


# -- planted violations: no checker may pass vacuously --------------------------------
def test_planted_unbounded_alpha_m_is_reported(monkeypatch):
    from lyap_rl.proofs import claim1_alpha_m_bounded as c1

    def broken(self, mean_reward):  # forgets the cap
        self._rewards.append(mean_reward)
        if len(self._rewards) == self.window and S.trend_slope(np.array(self._rewards)) < 0:
            self.alpha_m += self.psi
            self.increases += 1
            self._rewards.clear()
        return self.alpha_m

    monkeypatch.setattr(S.AlphaMSchedule, "observe_episode", broken)
    monkeypatch.setattr(c1, "AlphaMSchedule", S.AlphaMSchedule)
    res = c1.run(quick=True)[0]
    assert res.status == "refuted" and res.margin < 0


def test_planted_non_contraction_is_reported(monkeypatch):
    from lyap_rl.proofs import claim3_contraction as c3

    monkeypatch.setattr(c3, "soft_bellman", lambda q, r, P, g, t: r + 1.5 * q)  # expands
    assert c3.run(quick=True)[0].status == "refuted"


def test_planted_scaling_violation_is_reported(monkeypatch):
    from lyap_rl.proofs import claim4_qstar_alpha as c4

    orig = c4.soft_q_star

    def wrong(mdp, **kw):
        out = orig(mdp, **kw)
        out.q = out.q * (1.0 + 0.01 * kw["alpha_m"])  # a Q* that does not scale as it must
        return out

    monkeypatch.setattr(c4, "soft_q_star", wrong)
    a, b = c4.run(quick=True)
    assert a.status == "refuted"


def test_planted_unstable_gain_is_reported(monkeypatch):
    from lyap_rl.proofs import claim7_closed_loop_lq as c7

    P, K = c7.lqr_at(c7.D0)
    monkeypatch.setattr(c7, "lqr_at", lambda D: (P, -K))  # positive feedback
    res = c7.run(quick=True, policy_steps=600)[0]
    assert res.status == "refuted" and res.counterexample["V_next"] > res.counterexample["V_x"]


def test_planted_falsifier_target():
    # margin negative only in a small corner: the falsifier must find it
    res = falsify(lambda x: (x[0] - 0.9) ** 2 + (x[1] + 0.9) ** 2 - 0.001, [-1, -1], [1, 1], n_samples=200, seed=1)
    assert res.found and np.allclose(res.argmin, [0.9, -0.9], atol=0.05)


def test_gradient_check_reports_constant_factor_vs_duration_factor():
    from lyap_rl.proofs import claim5_gradient_direction as c5

    varying, constant = c5.run(quick=True)
    assert varying.status == "refuted" and varying.counterexample["cosine"] < 0.99
    assert constant.status == "holds"


def test_black_box_step_sizes_are_never_more_than_inconclusive():
    r = check_robbins_monro(lambda k: 1.0 / (k + 1) ** 0.75, name="bb")
    assert r.status == "inconclusive"
    assert r.evidence["fitted_exponent"] == pytest.approx(0.75, abs=0.01)
    assert check_robbins_monro(S.Constant(3e-4)).status == "refuted"


def test_verify_runner_writes_reports_and_exit_codes(tmp_path, monkeypatch):
    import json

    from lyap_rl.cli import main
    from lyap_rl.proofs import claim6_robbins_monro as c6

    assert main(["verify", "--quick", "--out", str(tmp_path / "r"), "--only", "claim3", "claim6"]) == 0
    rep = json.loads((tmp_path / "r/report.json").read_text())
    ids = {r["claim_id"]: r["status"] for r in rep["results"]}
    assert ids["3b"] == "refuted" and ids["6-default-critic"] == "refuted"  # refutations are results, exit 0
    md = (tmp_path / "r/report.md").read_text()
    assert "| check | verdict | margin | checked statement |" in md
    # nothing truncated: 3b's counterexample in the document is report.json's, whole; its margin is real
    section = md.split("### check 3b", 1)[1].split("### check", 1)[0]
    block = section.split("- **Counterexample:**", 1)[1].split("```json\n", 1)[1].split("\n```", 1)[0]
    r3b = next(r for r in rep["results"] if r["claim_id"] == "3b")
    assert json.loads(block) == r3b["counterexample"]
    ce = r3b["counterexample"]
    assert r3b["margin"] == pytest.approx(ce["sum_sq_before"] - ce["sum_sq_after"]) and r3b["margin"] < -1
    assert "||T Q1 - T Q2||_inf" in md  # |x| is kept, not turned into /x/

    def boom(**kw):
        raise RuntimeError("planted")

    monkeypatch.setattr(c6, "run", boom)
    assert main(["verify", "--quick", "--out", str(tmp_path / "e"), "--only", "claim6"]) == 1
    assert "planted" in (tmp_path / "e/report.md").read_text()


def test_planted_growing_lyapunov_trajectory_is_reported():
    from lyap_rl.proofs.claim2_paper_lyapunov import lyapunov
    from lyap_rl.verify.margins import decrease_margin

    q = np.zeros((3, 2, 2, 3))  # three iterations of a 2-state, 2-action, 3-duration SMDP
    traj = {"alpha": np.array([1.0, 1.0, 1.5]), "q": q, "qstar": q.copy()}  # Q = Q*, alpha_m jumps
    V = lyapunov(traj, fixed_qstar=False)
    np.testing.assert_allclose(V, [0.5, 0.5, 1.125])
    assert decrease_margin(V[1], V[2]) < 0 <= decrease_margin(V[0], V[1])


def test_claim2_refutes_on_a_real_run():
    from lyap_rl.proofs import claim2_paper_lyapunov as c2

    a, b, c, d, e = c2.run(quick=True)
    # exact iteration, Q* at the current alpha_m: no rise at the cap on this run, but the funnel
    # construction at alpha_m = alpha_max refutes the claim (hand value: 2 + 6 * 0.95^2 + 30 * 0.45^2)
    assert a.evidence["learning_run_status"] == "inconclusive" and a.evidence["rises_at_cap"] == 0
    assert a.status == "refuted" and a.counterexample["V_before"] == pytest.approx(8.0)
    assert a.counterexample["V_after"] == pytest.approx(13.49, abs=1e-9)
    assert a.evidence["V_rises_at_alpha_m_increases"] > 0  # reported as evidence, not as a refutation
    # Q* frozen at alpha_m0: V rises after the cap, converging to a positive constant
    assert b.status == "refuted" and b.counterexample["V_k+1"] > b.counterexample["V_k"]
    assert b.counterexample["alpha_m"] == 2.0
    assert c.status == "refuted" and abs(c.counterexample["dropped_dQstar_term"]) > c.counterexample["second_order"]
    assert d.status == "inconclusive"  # the LQ testbed contracts at the cap
    # the real learner: sampled updates raise V at alpha_max
    assert e.status == "refuted" and e.counterexample["V_k+1"] > e.counterexample["V_k"]
    assert e.counterexample["alpha_m"] == 1.3 and e.evidence["V_rises_by_cause"]["learning"] >= 1


def test_planted_penalty_and_reward_bound_violations_are_reported(monkeypatch):
    """1b and 1c must refute a penalty that grows with alpha_m and a reward that exceeds its bound."""
    from lyap_rl.proofs import claim1_alpha_m_bounded as c1
    from lyap_rl.rewards import moseac_reward

    monkeypatch.setattr(c1, "alpha_eps", lambda a, c: c / (1.0 + np.exp(-(np.asarray(a) - 1.0))))  # increasing
    b = next(r for r in c1.run(quick=True) if r.claim_id == "1b")
    assert b.status == "refuted" and b.margin < 0
    monkeypatch.undo()
    monkeypatch.setattr(c1, "moseac_reward", lambda *a, **k: 3.0 * moseac_reward(*a, **k))  # over the bound
    c = next(r for r in c1.run(quick=True) if r.claim_id == "1c")
    assert c.status == "refuted" and c.margin < 0


def test_planted_qstar_bound_violation_is_reported(monkeypatch):
    """4b must refute a Q* that moves with alpha_m faster than its sup-norm bound allows."""
    from lyap_rl.proofs import claim4_qstar_alpha as c4

    orig = c4.soft_q_star

    def drifting(mdp, **kw):
        out = orig(mdp, **kw)
        out.q = out.q + 100.0 * kw["alpha_m"]
        return out

    monkeypatch.setattr(c4, "soft_q_star", drifting)
    b = c4.run(quick=True)[1]
    assert b.claim_id == "4b" and b.status == "refuted" and b.margin < 0


def test_planted_constant_factor_violation_is_reported(monkeypatch):
    """5b must refute when the scaled objective's gradient is not parallel (a sign flip of the factor)."""
    from lyap_rl.proofs import claim5_gradient_direction as c5

    orig = c5._cosine
    monkeypatch.setattr(c5, "_cosine", lambda th, fn: -orig(th, fn))
    b = c5.run(quick=True)[1]
    assert b.claim_id == "5b" and b.status == "refuted" and b.counterexample is not None


def test_interval_certificate_is_not_fooled_by_a_failure_between_grid_points():
    """A gain and P whose decrease condition fails only on a band of D narrower than the grid spacing:
    the grid alone would say "holds", the Lipschitz certificate must not."""
    from lyap_rl.proofs import claim7_closed_loop_lq as c7

    # found by a random search: lambda_min(P - A_cl(D)' P A_cl(D)) has an interior minimum at D ~ 0.133
    P = np.array([[2.98755177, 0.03542515], [0.03542515, 0.06145982]])
    K = np.array([[5.67885294, 3.57118852]])

    def lam(D, kappa):  # independent of the certificate's code: direct eigenvalues
        A = np.array([[1 - K[0, 0] * D * D / 2, D - K[0, 1] * D * D / 2], [-K[0, 0] * D, 1 - K[0, 1] * D]])
        return np.linalg.eigvalsh((1 - kappa) * P - A.T @ P @ A).min()

    dense = np.linspace(c7.D_MIN, c7.D_MAX, 20001)
    lo, hi = -1.0, 0.0  # bisect kappa so that the worst D just fails
    for _ in range(60):
        mid = (lo + hi) / 2
        lo, hi = (mid, hi) if min(lam(D, mid) for D in dense[::20]) > 0 else (lo, mid)
    kappa = hi + 1e-4
    vals = np.array([lam(D, kappa) for D in dense])
    bad = dense[vals < 0]
    assert len(bad) and bad.min() > c7.D_MIN + 0.01 and bad.max() < c7.D_MAX - 0.01  # an interior band
    d_star = float(bad.mean())
    # a grid whose points straddle the band: D* midway between two grid points
    h = (c7.D_MAX - c7.D_MIN) / round((c7.D_MAX - c7.D_MIN) / (4 * (bad.max() - bad.min()) + 1e-3))
    n = int(round((c7.D_MAX - c7.D_MIN) / h)) + 1
    cert = c7.interval_certificate(P, K, kappa, n)
    grid = cert["grid"]
    if np.min(np.abs(grid - d_star)) < (bad.max() - bad.min()):  # shift so the band falls between points
        n += 1
        cert = c7.interval_certificate(P, K, kappa, n)
    assert cert["grid_min"] > 0, "the grid itself saw the band; the test needs a coarser grid"
    assert cert["certified_min"] < 0  # not certified: the band between the grid points is covered
