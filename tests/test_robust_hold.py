"""The ISS self-triggered hold: the disturbance gain against an independent integral, the rule's properties,
the robust envelope checked by simulation (worst-case and random disturbances), planted faults refuted."""

import math

import numpy as np
import pytest
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st
from scipy import integrate, linalg

from lyap_rl.robust_hold import RobustHold, disturbance_gain
from lyap_rl.triggering import SelfTriggeredLQR
from lyap_rl.verify.holds import check_robust_envelope


def tabuada() -> SelfTriggeredLQR:
    return SelfTriggeredLQR([[0.0, 1.0], [-2.0, 3.0]], [[0.0], [1.0]], K=[[-1.0, 4.0]], decay_fraction=0.5,
                            d_min=0.01, d_max=2.0, dt=0.01)


def exact_beta(A, P, E, tau):
    """int_0^tau |L' e^{A r} E|_2 dr by adaptive quadrature (scipy quad + expm), independent of the grid bound."""
    L = linalg.cholesky(P, lower=True)
    return integrate.quad(lambda r: np.linalg.norm(L.T @ linalg.expm(A * r) @ E, 2), 0.0, tau, limit=200,
                          epsabs=1e-12, epsrel=1e-10)[0]


def test_disturbance_gain_hand_values():
    # A = 0, P = I, E = e_1: the integrand is 1, beta(tau) = tau exactly (the growth term vanishes)
    g = disturbance_gain(np.zeros((2, 2)), np.eye(2), [[1.0], [0.0]], 1.0, 0.01)
    np.testing.assert_allclose(g.betas, g.taus, rtol=1e-12)
    # the double integrator, E = e_2: |e^{A r} E| = sqrt(1 + r^2), integral (r sqrt(1 + r^2) + asinh r) / 2
    g = disturbance_gain([[0.0, 1.0], [0.0, 0.0]], np.eye(2), [[0.0], [1.0]], 2.0, 1e-3)
    hand = (2 * math.sqrt(5) + math.asinh(2)) / 2
    assert hand <= g(2.0) <= hand * (1 + 2e-3)
    assert g(0.0) == 0.0 and g(0.5) <= g(0.5005) and np.all(np.diff(g.betas) > 0)


@settings(max_examples=25, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(st.integers(2, 3), st.integers(0, 10_000), st.floats(0.05, 1.5))
def test_disturbance_gain_bounds_the_exact_integral(n, seed, tau):
    rng = np.random.default_rng(seed)
    A = rng.normal(size=(n, n))
    R = rng.normal(size=(n, n))
    P = R @ R.T + 0.1 * np.eye(n)
    E = rng.normal(size=(n, 1))
    g = disturbance_gain(A, P, E, 1.5, 1e-3)
    exact = exact_beta(A, P, E, tau)
    assert exact <= g(tau) * (1 + 1e-9)  # never below the integral
    assert g(tau) <= exact * 1.05 + 0.02 * g(1.5)  # and not loose by more than the grid's step allows


def test_with_no_disturbance_the_robust_hold_is_the_nominal_one():
    ctrl = tabuada()
    robust = RobustHold(ctrl, ctrl.B, 0.0)
    assert robust.ball == robust.ball_any == robust.ultimate_bound == 0.0
    for a in np.linspace(0, math.pi, 13, endpoint=False):
        x = np.array([math.cos(a), math.sin(a)])
        cert = robust.certify(x)
        assert cert.hold == ctrl.hold(x) and cert.certified and cert.contracting


def test_the_robust_hold_shortens_with_the_state_and_never_passes_the_nominal():
    """The contraction condition w beta(s) <= sigma (1 - e^{-lambda s/2}) N(x) admits more holds as N grows, so
    the robust hold of c x is non-decreasing in |c|, equals the nominal far out and d_min inside the ball."""
    ctrl = tabuada()
    robust = RobustHold(ctrl, ctrl.B, 0.1)
    x = np.array([0.3, -0.8])
    holds = [robust.certify(c * x).hold for c in np.geomspace(1e-3, 1e4, 40)]
    assert all(a <= b + 1e-12 for a, b in zip(holds, holds[1:]))
    assert holds[-1] == ctrl.hold(x) and holds[0] == ctrl.d_min
    inside = robust.certify(x * 0.5 * robust.ball / robust.norm(x))
    assert inside.hold == ctrl.d_min and not inside.contracting
    # the ISS balls, from an independent evaluation of the gain at every admissible hold
    S = np.arange(1, 201) * 0.01
    ratio = [0.1 * robust.beta(s) / (1 - math.exp(-ctrl.decay * s / 2)) for s in S]
    assert robust.ball_any == pytest.approx(max(ratio), rel=1e-12)
    assert robust.ball == pytest.approx(min(max(ratio), ratio[0] / 0.5), rel=1e-12)
    assert robust.ball <= robust.ultimate_bound


@pytest.mark.parametrize("kind", ["worst", "random"])
@pytest.mark.parametrize("scale", [1.0, 20.0])
def test_the_robust_envelope_holds_under_bounded_disturbances(kind, scale):
    ctrl = tabuada()
    r = check_robust_envelope(RobustHold(ctrl, ctrl.B, 0.1), n_states=3, horizon=2.0, disturbance=kind,
                              scale=scale)
    assert r.status == "holds", r.counterexample
    assert r.evidence["holds"] > 0


def test_a_hold_past_the_nominal_certificate_is_refuted():
    from lyap_rl.robust_hold import RobustCertificate

    ctrl = tabuada()
    robust = RobustHold(ctrl, ctrl.B, 0.1)
    certify = robust.certify
    robust.certify = lambda x: RobustCertificate(min(ctrl.d_max, 1.2 * certify(x).hold), True, True)
    r = check_robust_envelope(robust, n_states=3, horizon=2.0, disturbance="worst", scale=20.0)
    assert r.status == "refuted" and r.counterexample["N"] > r.counterexample["envelope"]


def test_an_envelope_that_ignores_the_disturbance_is_refuted():
    """The envelope assumes |w| <= w_bar: judged by the nominal envelope (w_bar = 0), the disturbed loop near the
    origin, where the disturbance dominates the state, leaves it."""
    ctrl = tabuada()
    honest = RobustHold(ctrl, ctrl.B, 0.3)
    r = check_robust_envelope(honest, n_states=3, horizon=2.0, disturbance="worst", scale=0.01)
    assert r.status == "holds"
    honest.envelope = RobustHold(ctrl, ctrl.B, 0.0).envelope
    r = check_robust_envelope(honest, n_states=3, horizon=2.0, disturbance="worst", scale=0.01)
    assert r.status == "refuted" and r.counterexample["N"] > r.counterexample["envelope"]


@pytest.mark.parametrize("kwargs, match", [({"w_bar": -1.0}, "w_bar"), ({"w_bar": math.inf}, "w_bar"),
                                           ({"sigma": 1.0}, "sigma"), ({"sigma": 0}, "sigma"),
                                           ({"substeps": 0}, "substeps"), ({"E": [[1.0, 0.0, 2.0]]}, "E")])
def test_bad_arguments_are_one_line_naming_them(kwargs, match):
    ctrl = tabuada()
    args = {"E": ctrl.B, "w_bar": 0.1, **kwargs}
    with pytest.raises(ValueError, match=match):
        RobustHold(ctrl, **args)
    with pytest.raises(TypeError, match="ctrl"):
        RobustHold("ctrl", ctrl.B, 0.1)
    with pytest.raises(ValueError, match="tau"):
        RobustHold(ctrl, ctrl.B, 0.1).beta(3.0)


def test_claims_8e_and_8f_hold():
    from lyap_rl.proofs import claim8_self_triggered as c8

    res = {r.claim_id: r for r in c8.run(quick=True)}
    assert res["8e"].status == "holds" and res["8f"].status == "holds"


def test_the_car_drivers_disturbance_bound_and_robust_holds():
    from lyap_rl.envs import make_racing
    from lyap_rl.envs.driver import SelfTriggeredDriver

    env = make_racing(seed=0)
    grid = [2.0, 6.0]
    nominal = SelfTriggeredDriver(env, speed_grid=grid)
    robust = SelfTriggeredDriver(env, speed_grid=grid, robust=True)
    # brute force over the track at speed 6 m/s: the held preview mean against the curvature ahead
    k, tr = np.asarray(robust.k_ref), robust.track
    ahead = int(round(6.0 * robust.p.preview / tr.spacing))
    reach = int(math.ceil(6.0 * env.durations.d_max / tr.spacing))
    n = len(k)
    brute = max(abs(np.mean(k[np.arange(i, i + ahead + 1) % n]) - k[j % n]) for i in range(0, n, 7)
                for j in range(i, i + reach + 1))
    assert brute <= robust.disturbance_bound + 1e-12
    for e in ([0.5, 0.1], [0.05, 0.0], [1e-4, 1e-4]):
        e = np.array(e)
        assert robust._duration(e, 5.0, None) <= nominal._duration(e, 5.0, None) + 1e-12
    with pytest.raises(ValueError, match="periodic and robust"):
        SelfTriggeredDriver(env, speed_grid=grid, robust=True, periodic=True)
