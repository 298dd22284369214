"""The certified hold at its edges, each case built from an audit's numbers and checked against an exact first
crossing computed independently of the certificate by :func:`lyap_rl.verify.holds.exact_crossing`: ``P`` from
``scipy.linalg.solve_continuous_lyapunov``, the decay from scipy's generalised eigenvalues, the held trajectory from
``expm([[A, -BK], [0, 0]] s)`` applied to ``[x; x]`` (not the controller's hold map), the crossing of
``f(s) = x(s)' P x(s) - e^{-lambda s} x' P x`` bracketed on a dense grid and refined by ``brentq``; on Tabuada's
``x = [1, 0]`` it gives the audit's 0.516 s."""

from __future__ import annotations

import numpy as np
import pytest
from hypothesis import HealthCheck, assume, given, settings
from hypothesis import strategies as st
from scipy import linalg

from lyap_rl.triggering import SelfTriggeredLQR, UncertifiedHoldError
from lyap_rl.verify.holds import exact_crossing

A_T, B_T, K_T = [[0.0, 1.0], [-2.0, 3.0]], [[0.0], [1.0]], [[-1.0, 4.0]]  # Tabuada's example (u = -K x)
W, ZETA = 4.0, 0.02  # the lightly damped oscillator: natural frequency 4 rad/s, damping ratio 0.02
A_OSC = [[0.0, 1.0], [-W * W, -2 * ZETA * W]]


def directions(k: int) -> np.ndarray:
    th = np.linspace(0.0, np.pi, k, endpoint=False)
    return np.stack([np.cos(th), np.sin(th)], axis=1)


@pytest.fixture(scope="module")
def tabuada():
    return SelfTriggeredLQR(A_T, B_T, K=K_T, decay_fraction=0.5, d_min=0.01, d_max=2.0, dt=0.01)


@pytest.fixture(scope="module")
def oscillator():
    return SelfTriggeredLQR(A_OSC, [[0.0], [1.0]], decay_fraction=0.5, d_min=0.01, d_max=4.0, dt=0.01)


def test_tiny_and_huge_norms_give_the_unit_states_hold(tabuada):
    """norm() underflowed below 1e-162 and the x = 0 branch certified d_max; about 1e160 overflowed."""
    unit = tabuada.certify([1.0, 0.0])
    assert unit.certified and unit.hold == pytest.approx(0.51)
    true = exact_crossing(tabuada, np.array([1.0, 0.0]), 2.0).crossing
    assert unit.certified_to <= true == pytest.approx(0.516, abs=1e-3)
    for x in ([1e-170, 0.0], [1e160, 0.0], [5e-324, 0.0], [-1e300, 0.0]):
        assert tabuada.certify(x) == unit
    assert tabuada.certify([0.0, 0.0]).hold == tabuada.d_max  # the equilibrium stays at V = 0


@settings(max_examples=60, derandomize=True, suppress_health_check=[HealthCheck.function_scoped_fixture])
@given(angle=st.floats(0.0, 2 * np.pi), exponent=st.integers(-320, 300), sign=st.sampled_from([-1.0, 1.0]))
def test_the_hold_depends_on_the_direction_only(tabuada, angle, exponent, sign):
    x = np.array([np.cos(angle), np.sin(angle)])
    scaled = sign * x * 10.0**exponent
    assume(np.any(scaled != 0.0))  # 1e-320 of a tiny component is still a direction; 0 is not
    assert tabuada.certify(scaled).hold == tabuada.certify(x).hold


def test_an_uncertified_hold_is_never_silent():
    """d_min = 0.6 s on Tabuada's plant: the certificate of [1, 0] ends at 0.516 s."""
    c = SelfTriggeredLQR(A_T, B_T, K=K_T, decay_fraction=0.5, d_min=0.6, d_max=2.0, dt=0.01)
    cert = c.certify([1.0, 0.0])
    assert not cert.certified and cert.hold == 0.6 and cert.certified_to < 0.6
    assert cert.certified_to <= exact_crossing(c, np.array([1.0, 0.0]), 2.0).crossing < 0.6
    with pytest.raises(UncertifiedHoldError, match=r"^x: no hold in \[0.6, 2\] s is certified"):
        c.hold([1.0, 0.0])
    with pytest.raises(UncertifiedHoldError):
        c.act([1.0, 0.0])
    assert c.hold([1.0, 0.0], allow_uncertified=True) == 0.6
    assert c.act([1.0, 0.0], allow_uncertified=True)[-1] == 0.6


@pytest.mark.parametrize("plant, k, fraction", [("tabuada", 90, 0.95), ("oscillator", 60, 0.90)])
def test_the_certificate_is_never_longer_and_nearly_exact(plant, k, fraction, request):
    """The norm-based curvature bound certified none of 732 oscillator directions (true holds 0.21-3.0 s)."""
    c = request.getfixturevalue(plant)
    for x in directions(k):
        true = exact_crossing(c, x, c.d_max).crossing
        end = c.certify(x).certified_to
        assert end <= true + 1e-9
        assert end >= fraction * true, (x, end, true)


def test_near_the_tangency_and_on_a_coarse_grid(tabuada):
    """Near 150.8 degrees f nearly touches 0 at 1.29 s before its crossing at 1.93 s (the old bound: 1.27 s
    against 1.93 s); the touching direction is 150.79632 degrees (bisected on the exact crossing); within about
    1e-6 degrees of it the touch's margin is below the rounding tolerance and the certificate honestly stops
    there. With one grid point per dt (substeps = 1) the old bound certified none of 730 directions."""
    for angle in (150.7962, 150.7960, 150.79):
        x = np.array([np.cos(np.radians(angle)), np.sin(np.radians(angle))])
        true = exact_crossing(tabuada, x, 2.0, points=20000).crossing
        assert true == pytest.approx(1.93, abs=0.01)
        assert 0.95 * true <= tabuada.certify(x).certified_to <= true + 1e-9
    coarse = SelfTriggeredLQR(A_T, B_T, K=K_T, decay_fraction=0.5, d_min=0.01, d_max=2.0, dt=0.01, substeps=1)
    for x in directions(45):
        cert = coarse.certify(x)
        assert cert.certified and 0.95 * exact_crossing(coarse, x, 2.0).crossing <= cert.certified_to


def test_the_periodic_bound_is_the_true_one_not_the_cap():
    """Point mass (d_max = 0.25 s): the bound is 0.475 s, found past d_max; periodic_hold is the cap."""
    c = SelfTriggeredLQR([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], Q=np.eye(2), R=[[0.1]], decay_fraction=0.5,
                         d_min=0.05, d_max=0.25, dt=0.05)
    P = linalg.solve_continuous_lyapunov((c.A - c.B @ c.K).T, -c.Q_V)
    lam = 0.5 * min(linalg.eigvals(c.Q_V, P).real)
    big = np.block([[c.A, -c.B @ c.K], [np.zeros((2, 4))]])

    def worst(s):  # lambda_max of Lambda' P Lambda - e^{-lambda s} P, with Lambda from the [x; x] exponential
        L = linalg.expm(big * s)[:2, :2] + linalg.expm(big * s)[:2, 2:]
        return np.linalg.eigvalsh(L.T @ P @ L - np.exp(-lam * s) * P).max()

    ss = np.arange(1, 1001) * 0.001
    first_bad = next(s for s in ss if worst(s) > 0)
    assert first_bad == pytest.approx(0.475, abs=0.002)
    assert first_bad - 0.005 < c.periodic_bound() <= first_bad
    assert c.periodic_hold() == 0.25


@st.composite
def plants(draw):
    n = draw(st.integers(2, 3))
    entries = st.floats(-3.0, 3.0, allow_nan=False, allow_infinity=False)
    A = np.array(draw(st.lists(entries, min_size=n * n, max_size=n * n))).reshape(n, n)
    B = np.array(draw(st.lists(entries, min_size=n, max_size=n))).reshape(n, 1)
    angle = draw(st.lists(st.floats(-1.0, 1.0), min_size=n, max_size=n))
    return A, B, np.array(angle)


@settings(max_examples=25, derandomize=True)
@given(plants())
def test_every_certified_hold_against_the_exact_crossing(plant):
    """Random stabilisable plants (LQR gain): a certified hold is never past the exact crossing and reaches
    at least 90% of it (or of d_max)."""
    A, B, direction = plant
    assume(np.linalg.norm(direction) > 1e-3)
    ctrb = np.hstack([np.linalg.matrix_power(A, k) @ B for k in range(len(A))])
    assume(np.linalg.svd(ctrb, compute_uv=False).min() > 1e-2)  # well controllable: the LQR is well posed
    c = SelfTriggeredLQR(A, B, decay_fraction=0.5, d_min=0.01, d_max=1.0, dt=0.01)
    x = direction / np.linalg.norm(direction)
    true = exact_crossing(c, x, 1.0).crossing
    cert = c.certify(x)
    assert cert.certified_to <= true + 1e-9
    assert cert.certified_to >= 0.9 * true
    if cert.certified:
        assert cert.hold <= cert.certified_to + 1e-12


def test_claim8d_holds_and_a_rule_that_misreads_tiny_norms_is_refuted():
    """Claim 8d: the certificate of c x is that of x for c from 1e-300 to 1e300; the pre-fix rule (a naive norm
    that underflows, read as x = 0 and certified at d_max) is refuted with the multiple that exposes it."""
    from lyap_rl.proofs import claim8_self_triggered as c8
    from lyap_rl.triggering import HoldCertificate
    from lyap_rl.verify.holds import check_scale_invariance

    d = next(r for r in c8.run(quick=True) if r.claim_id == "8d")
    assert d.status == "holds" and d.n_checked == 5 * 18
    ctrl = c8.tabuada()

    def naive(x):
        return HoldCertificate(ctrl.d_max, ctrl.d_max, True) if np.linalg.norm(x) == 0 else ctrl.certify(x)

    r = check_scale_invariance(ctrl, n_states=3, certify=naive)
    assert r.status == "refuted" and r.counterexample["multiple"] in (1e-300, 1e-170)
    assert r.counterexample["hold"] == 2.0 and r.counterexample["hold_of_direction"] < 2.0


def test_the_periodic_driver_holds_the_speed_scaled_periodic_bound():
    """SelfTriggeredDriver(periodic=True): at a grid speed the hold is the controller's own periodic bound there
    (tau_per(v) = tau_per(1) / v, checked against the bound computed at that speed), whatever the error state."""
    from lyap_rl.envs import make_racing
    from lyap_rl.envs.driver import SelfTriggeredDriver

    env = make_racing(seed=0)
    drv = SelfTriggeredDriver(env, periodic=True, speed_grid=[2.0, 4.0, 8.0])
    for j, v in enumerate(drv.speed_grid):
        direct = drv.triggers[j].periodic_bound()
        assert drv.periodic_bounds[j] == pytest.approx(direct, rel=1e-4) and drv.periodic_bounds[j] <= direct + 1e-4
        holds = {drv._duration(np.array(e), v, None) for e in ([0.3, 0.0], [0.0, 0.05], [-1.0, 0.2])}
        assert holds == {drv.triggers[j].quantise(min(drv.periodic_bounds[j], env.durations.d_max))}
    # above the grid's top speed the bound scales down with the speed
    assert drv._duration(np.array([0.3, 0.0]), 16.0, None) <= drv._duration(np.array([0.3, 0.0]), 8.0, None)


def test_a_covered_interval_is_not_cut_short_by_rounding():
    """A bisected interval's covered right half used to end at m + w/2, a rounding error short of its grid
    point, and the certificate stopped there (0.0025 s on this plant, against an exact crossing of 0.733 s)."""
    c = SelfTriggeredLQR([[0.0, 1.0, 0.0], [0.0, 0.0, 1.0], [0.0, 0.0, 0.5]], [[0.0], [2.0], [0.5]],
                         decay_fraction=0.5, d_min=0.01, d_max=1.0, dt=0.01)
    x = np.array([0.0, 1.0, 0.0])
    true = exact_crossing(c, x, 1.0).crossing
    cert = c.certify(x)
    assert cert.certified and 0.95 * true <= cert.certified_to <= true


def test_a_direction_with_small_energy_on_an_ill_conditioned_plant_is_certified():
    """P spans 0.14 to 4.3e5 here (LQR gain about 2,400): along x = e_3, f'(0) = -0.6 while a rounding tolerance
    scaled by |P| alone (4.3e-7) asked the first interval to be longer than the bisection reaches, and nothing was
    certified (0.0 s against an exact crossing of 0.434 s). The tolerance now follows the rounding scale of M,
    |P| max(1, |Lambda|)^2 at about 45 machine epsilons (found by the random-plant property test)."""
    A = [[-1.5, 0.984375, 0.0], [0.0, 0.0, 0.0], [2.0, -0.5, 2.5]]
    c = SelfTriggeredLQR(A, [[0.0], [1.0], [0.0]], decay_fraction=0.5, d_min=0.01, d_max=1.0, dt=0.01)
    assert np.linalg.cond(c.P) > 1e6
    x = np.array([0.0, 0.0, 1.0])
    true = exact_crossing(c, x, 1.0).crossing
    assert true == pytest.approx(0.4345, abs=1e-3)
    cert = c.certify(x)
    assert cert.certified and 0.95 * true <= cert.certified_to <= true


@pytest.mark.parametrize("plant", ["tabuada", "stiff"])
def test_the_certificates_derivatives_and_their_bounds_against_an_independent_computation(plant):
    """M'', M''' at grid points and the bounds D3 >= |M'''|, D4 >= |M''''| on grid intervals, against the
    derivatives computed another way: Lambda^(k)(s) = [I 0] Z^k e^{Zs} [I; I] with Z = [[A, -BK], [0, 0]] (the
    held loop's own exponential, not the library's e^{As} A_cl), combined by Leibniz's rule, at points sampled
    inside each interval. The stiff plant (LQR gain about 3,000) is the one whose certificate needed the exact
    third derivative: with the norm bound D3 alone, f'' <= f''(0) + w D3 never went negative there."""
    from math import comb

    if plant == "tabuada":
        c = SelfTriggeredLQR(A_T, B_T, K=K_T, decay_fraction=0.5, d_min=0.01, d_max=2.0, dt=0.01)
    else:
        A = [[0.0, 0.0, 2.625], [-2.1484375, 1.5, 2.703125], [0.0, 2.96875, 1.625]]
        c = SelfTriggeredLQR(A, [[1.5], [1.0], [0.0]], decay_fraction=0.5, d_min=0.01, d_max=1.0, dt=0.01)
    n = len(c.A)
    Z = np.block([[c.A, -c.B @ c.K], [np.zeros((n, 2 * n))]])
    left, right = np.hstack([np.eye(n), np.zeros((n, n))]), np.vstack([np.eye(n), np.eye(n)])

    def derivative(k, s):  # d^k/ds^k of Lambda' P Lambda - e^{-lambda s} P
        lam = [left @ np.linalg.matrix_power(Z, i) @ linalg.expm(Z * s) @ right for i in range(k + 1)]
        out = sum(comb(k, i) * lam[i].T @ c.P @ lam[k - i] for i in range(k + 1))
        return out - (-c.decay) ** k * np.exp(-c.decay * s) * c.P

    g = c._grid
    for j in (0, 1, 7, len(g.s) // 2, len(g.s) - 2):
        for k, stored in ((2, g.M2), (3, g.M3)):
            exact = derivative(k, g.s[j])
            assert np.linalg.norm(stored[j] - exact, 2) <= 1e-9 * max(np.linalg.norm(exact, 2), 1.0)
        for r in np.linspace(0.0, g.h, 5):
            assert np.linalg.norm(derivative(3, g.s[j] + r), 2) <= g.D3[j]
            assert np.linalg.norm(derivative(4, g.s[j] + r), 2) <= g.D4[j]


def test_a_stiff_closed_loop_is_certified_to_its_crossing():
    """The stiff plant above, along x = e_3 (random-plant stress run, 400 examples): certified to 0.2155 s against
    an exact crossing of 0.2155 s, where the third-derivative norm bound alone certified nothing."""
    A = [[0.0, 0.0, 2.625], [-2.1484375, 1.5, 2.703125], [0.0, 2.96875, 1.625]]
    c = SelfTriggeredLQR(A, [[1.5], [1.0], [0.0]], decay_fraction=0.5, d_min=0.01, d_max=1.0, dt=0.01)
    assert np.abs(c.K).max() > 1000
    x = np.array([0.0, 0.0, 1.0])
    true = exact_crossing(c, x, 1.0).crossing
    cert = c.certify(x)
    assert cert.certified and 0.99 * true <= cert.certified_to <= true
