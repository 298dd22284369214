"""Self-triggered LQR: the hold map, the Lyapunov data, the certified hold against closed forms and an
independent simulation, its invariants, and bad input."""

from __future__ import annotations

import math

import numpy as np
import pytest
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate, linalg
from scipy.optimize import brentq

from lyap_rl.triggering import SelfTriggeredLQR, hold_map
from lyap_rl.verify.holds import check_sampled_data_decay

# Tabuada's example (gain [1, -4] in his convention u = K x, so K = [-1, 4] in u = -K x)
A_T, B_T, K_T = np.array([[0.0, 1.0], [-2.0, 3.0]]), np.array([[0.0], [1.0]]), np.array([[-1.0, 4.0]])


@pytest.fixture(scope="module")
def tabuada():
    return SelfTriggeredLQR(A_T, B_T, K=K_T, decay_fraction=0.5, d_min=0.01, d_max=2.0, dt=0.01)


def test_hold_map_against_quadrature():
    for s in (0.0, 0.3, 1.1):
        gamma = integrate.quad_vec(lambda r: linalg.expm(A_T * r) @ B_T, 0.0, s, epsabs=1e-13)[0]
        np.testing.assert_allclose(hold_map(A_T, B_T, K_T, s), linalg.expm(A_T * s) - gamma @ K_T, atol=1e-11)


def test_lyapunov_data_against_scipy(tabuada):
    acl = A_T - B_T @ K_T
    P = linalg.solve_continuous_lyapunov(acl.T, -np.eye(2))
    np.testing.assert_allclose(tabuada.P, P, rtol=1e-10, atol=1e-12)
    # lambda_0 = lambda_min(P^{-1/2} Q_V P^{-1/2})
    w, V = np.linalg.eigh(P)
    ph = V @ np.diag(w ** -0.5) @ V.T
    assert tabuada.lambda_0 == pytest.approx(np.linalg.eigvalsh(ph @ np.eye(2) @ ph).min(), rel=1e-10)
    assert tabuada.decay == pytest.approx(0.5 * tabuada.lambda_0)


def test_scalar_plant_hold_in_closed_form():
    # xdot = a x + b u, u = -k x held: Lambda(s) = e^{as} - (e^{as} - 1) b k / a; P = q / (2 (b k - a)),
    # lambda_0 = q / P; the hold ends where Lambda(s)^2 = e^{-lambda s}
    a, b, k, q = 0.5, 1.0, 2.0, 1.0
    c = SelfTriggeredLQR([[a]], [[b]], K=[[k]], Q_V=[[q]], decay_fraction=0.5, d_min=0.001, d_max=1.0, dt=0.001)
    p = q / (2 * (b * k - a))
    assert c.P[0, 0] == pytest.approx(p) and c.lambda_0 == pytest.approx(q / p)
    lam = 0.5 * q / p
    lam_s = lambda s: math.exp(a * s) - (math.exp(a * s) - 1) * b * k / a  # noqa: E731
    tau = brentq(lambda s: lam_s(s) ** 2 - math.exp(-lam * s), 1e-3, 1.0)
    cert = c.certify([1.0])
    assert cert.certified and cert.certified_to <= tau and cert.certified_to > tau - 0.002
    assert cert.hold == pytest.approx(math.floor(cert.certified_to / 0.001 + 1e-9) * 0.001)
    assert c.hold([-3.7]) == cert.hold  # homogeneous


def test_the_loop_stays_under_the_envelope_by_an_independent_simulation(tabuada):
    # 200 random initial states, the plant integrated by solve_ivp, V checked at 40 instants of every hold
    res = check_sampled_data_decay(tabuada, n_states=200, horizon=2.0, seed=1)
    assert res.status == "holds" and res.margin >= 0 and res.evidence["periodic_bound"] >= tabuada.d_min


def test_a_hold_one_step_longer_than_certified_is_refuted(tabuada):
    res = check_sampled_data_decay(tabuada, n_states=20, horizon=2.0,
                                   hold=lambda x: min(tabuada.hold(x) + tabuada.dt, tabuada.d_max))
    assert res.status == "refuted" and res.counterexample["V"] > res.counterexample["envelope"]


@settings(max_examples=40, deadline=None)
@given(st.floats(-np.pi, np.pi), st.floats(1e-3, 1e3), st.sampled_from([-1.0, 1.0]))
def test_hold_is_homogeneous_and_at_least_the_periodic_bound(tabuada_angle, scale, sign):
    c = _TAB
    x = np.array([math.cos(tabuada_angle), math.sin(tabuada_angle)])
    assert c.hold(sign * scale * x) == c.hold(x)
    assert c.certify(x).certified_to >= c.periodic_bound() - 1e-12


_TAB = SelfTriggeredLQR(A_T, B_T, K=K_T, decay_fraction=0.5, d_min=0.01, d_max=2.0, dt=0.01)


def test_holds_shrink_as_the_decay_approaches_lambda_0():
    rng = np.random.default_rng(0)
    xs = rng.normal(size=(10, 2))
    holds = [[SelfTriggeredLQR(A_T, B_T, K=K_T, decay_fraction=f, d_min=0.01, d_max=2.0, dt=0.01).hold(x)
              for x in xs] for f in (0.2, 0.5, 0.9)]
    assert all(h1 >= h2 >= h3 for h1, h2, h3 in zip(*holds)) and sum(holds[0]) > sum(holds[2])


def test_lqr_gain_and_act_on_the_double_integrator():
    from lyap_rl.verify import zoh  # noqa: F401  (the testbed's plant is the held double integrator)

    c = SelfTriggeredLQR([[0, 1], [0, 0]], [[0], [1]], Q=np.eye(2), R=[[0.1]], decay_fraction=0.5, d_min=0.05,
                         d_max=0.25, dt=0.05, u_max=1.0)
    import control

    K, _, _ = control.lqr([[0, 1], [0, 0]], [[0], [1]], np.eye(2), [[0.1]])
    np.testing.assert_allclose(c.K, K)
    a = c.act(np.array([0.8, -0.2, 0.1]))  # (x, v, t / time_limit): the state is the first two entries
    assert a.shape == (2,) and -1 <= a[0] <= 1 and 0.05 <= a[1] <= 0.25
    assert a[1] == pytest.approx(round(a[1] / 0.05) * 0.05)


def test_periodic_bound_by_the_eigenvalue_definition(tabuada):
    # the largest grid time up to which lambda_max(M(s)) <= 0 at every grid point bounds it from above
    ss = np.arange(1, 2001) * 0.001
    first_bad = next(s for s in ss if np.linalg.eigvalsh(tabuada.M(s)).max() > 0)
    assert tabuada.periodic_bound() <= first_bad and tabuada.periodic_bound() > first_bad - 0.005


@pytest.mark.parametrize("kw, name", [
    (dict(A=[[1.0, 0.0], [0.0, 1.0]], B=[[1.0], [0.0]]), "stabilisable"),
    (dict(Q=[[-1.0, 0.0], [0.0, 1.0]]), "Q must be"),
    (dict(R=[[0.0]]), "R must be"),
    (dict(decay_fraction=1.0), "decay_fraction"),
    (dict(decay_fraction=0.0), "decay_fraction"),
    (dict(d_min=0.3, d_max=0.2), "d_min must be below"),
    (dict(dt=0.03), "dt must"),
    (dict(K=[[1.0, -1.0]]), "K must stabilise"),
    (dict(B=[[0.0, 1.0]]), "B must have shape"),
])
def test_bad_input_is_one_line_naming_the_parameter(kw, name):
    base = dict(A=[[0.0, 1.0], [0.0, 0.0]], B=[[0.0], [1.0]], d_min=0.05, d_max=0.25, dt=0.05)
    base.update(kw)
    A, B = base.pop("A"), base.pop("B")
    with pytest.raises(ValueError, match=name) as err:
        SelfTriggeredLQR(A, B, **base)
    assert "\n" not in str(err.value)


# --- the racing car's speed-scheduled self-triggered driver -------------------------------------------------

@pytest.fixture(scope="module")
def st_driver():
    from lyap_rl.envs import make_racing
    from lyap_rl.envs.driver import SelfTriggeredDriver

    env = make_racing(seed=0)
    return env, SelfTriggeredDriver(env, decay_fraction=0.5)


def _lateral(v: float, wheelbase: float = 0.6):
    return np.array([[0.0, v], [0.0, 0.0]]), np.array([[0.0], [v / wheelbase]])


def test_lateral_gain_is_python_controls_lqr_at_every_speed(st_driver):
    import control

    _, drv = st_driver
    for v in (0.7, 3.0, 9.5, 13.0):  # on and off the driver's grid
        K, _, _ = control.lqr(*_lateral(v), np.diag([1.0, 2.0]), np.array([[4.0]]))
        np.testing.assert_allclose(drv._lateral_gain(v), np.asarray(K).reshape(-1), rtol=1e-8)


@settings(max_examples=25)
@given(st.floats(0.3, 14.0), st.floats(0.0, 2 * math.pi), st.floats(1e-3, 2.0))
def test_driver_hold_is_certified_at_the_cars_own_speed(st_driver, v, angle, scale):
    # the hold read from the speed grid satisfies x' M(s; v) x <= 0 at the actual speed v, checked on a dense
    # grid of s with scipy's expm and an independently solved Lyapunov equation
    _, drv = st_driver
    e = scale * np.array([math.cos(angle), math.sin(angle)])
    hold = drv._duration(e, v, np.arange(3))
    spec = drv.env.durations
    assert spec.d_min - 1e-12 <= hold <= spec.d_max + 1e-12
    assert abs(hold * 300 - round(hold * 300)) < 1e-6  # whole physics steps
    A, B = _lateral(v)
    K = drv._lateral_gain(v).reshape(1, 2)
    Acl = A - B @ K
    P = linalg.solve_continuous_lyapunov(Acl.T, -np.diag([1.0, 2.0]))
    lam = 0.5 * linalg.eigh(np.diag([1.0, 2.0]), P, eigvals_only=True).min()
    V0 = e @ P @ e
    for s in np.linspace(0.0, hold, 241)[1:]:
        aug = linalg.expm(np.block([[A, B], [np.zeros((1, 3))]]) * s)
        x = (aug[:2, :2] - aug[:2, 2:] @ K) @ e
        assert x @ P @ x <= math.exp(-lam * s) * V0 * (1 + 1e-9)


def test_driver_holds_shorten_with_speed(st_driver):
    # M(s; v) = M_1(v s) / v: above the speeds where d_max binds, a faster car holds shorter
    _, drv = st_driver
    e = np.array([0.3, -0.1])
    holds = [drv._duration(e, v, np.arange(3)) for v in (6.0, 9.0, 12.0, 16.0)]
    assert holds == sorted(holds, reverse=True) and holds[0] > holds[-1]


def test_self_triggered_driver_laps_with_fewer_decisions_than_the_hand_rule(st_driver):
    from lyap_rl.envs import make_racing
    from lyap_rl.envs.driver import ReferenceDriver, drive_lap

    env, drv = st_driver
    lap = drive_lap(env, drv)
    env_h = make_racing(seed=0)
    hand = drive_lap(env_h, ReferenceDriver(env_h, elastic=True))
    assert lap.lap_completed and hand.lap_completed
    assert lap.decisions < hand.decisions


def test_self_triggered_driver_bad_input():
    from lyap_rl.envs import RacingConfig, make_racing
    from lyap_rl.envs.driver import SelfTriggeredDriver

    with pytest.raises(ValueError, match="env must be elastic"):
        SelfTriggeredDriver(make_racing(RacingConfig(fixed_rate_hz=20.0), seed=0))
    for grid in ([0.0, 1.0], [2.0, 1.0], []):
        with pytest.raises(ValueError, match="speed_grid"):
            SelfTriggeredDriver(make_racing(seed=0), speed_grid=grid)
    with pytest.raises(ValueError, match="decay_fraction"):
        SelfTriggeredDriver(make_racing(seed=0), decay_fraction=1.0)


def test_quantise_rounds_down_to_the_grid(tabuada):
    dt = tabuada.dt
    # by hand: 2.999 steps -> 2 steps, exactly 3 steps stays 3 (within float noise), 0 stays 0
    assert tabuada.quantise(2.999 * dt) == pytest.approx(2 * dt)
    assert tabuada.quantise(3 * dt) == pytest.approx(3 * dt)
    assert tabuada.quantise(3 * dt * (1 - 1e-12)) == pytest.approx(3 * dt)  # float noise is not a step lost
    assert tabuada.quantise(0.0) == 0.0
