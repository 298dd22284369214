"""CTCO: RBF features, option reward integral, duration density, targets, Polyak, options in the envs."""

import copy
import math

import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from scipy import integrate

from lyap_rl import CTCO, CTCOConfig
from lyap_rl.environments import make_env
from lyap_rl.options import rbf_features
from lyap_rl.options import OptionSpec
from lyap_rl.rewards import ctco_option_reward

D_MIN, D_MAX = 0.05, 0.25


# -- pure functions ----------------------------------------------------------------------------------

def test_rbf_features_hand_values():
    # n = 2: c = (-1/4, 5/4), h = 0.5 (1.5/2)^2 = 0.28125, so phi_0(0) = 1 / (1 + exp(-(25/16 - 1/16) / 0.5625))
    phi = rbf_features(np.array([0.0, 0.5, 1.0]), 2)
    p0 = 1.0 / (1.0 + math.exp(-1.5 / 0.5625))
    np.testing.assert_allclose(phi, [[p0, 1 - p0], [0.5, 0.5], [1 - p0, p0]], rtol=1e-12)
    assert p0 == pytest.approx(0.935031, abs=1e-6)
    np.testing.assert_array_equal(rbf_features(np.array([0.2, 0.9]), 1), [[1.0], [1.0]])
    # n = 3: c = (-1/6, 1/2, 7/6), h = 0.5 (4/9)^2; at tau = 1/2 by symmetry phi_0 = phi_2
    phi3 = rbf_features(np.array([0.5]), 3)[0]
    h = 0.5 * (4 / 9) ** 2
    w = np.exp(-np.array([(2 / 3) ** 2, 0.0, (2 / 3) ** 2]) / (2 * h))
    np.testing.assert_allclose(phi3, w / w.sum(), rtol=1e-12)


@settings(max_examples=60, deadline=None)
@given(st.lists(st.floats(-3, 3), min_size=1, max_size=30), st.integers(1, 12))
def test_rbf_rows_sum_to_one(tau, n):
    phi = rbf_features(np.array(tau), n)
    assert phi.shape == (len(tau), n) and np.all(phi >= 0)
    np.testing.assert_allclose(phi.sum(1), 1.0, rtol=1e-12)


@pytest.mark.parametrize("bad", [0, -1, 2.5, True])
def test_rbf_bad_n(bad):
    with pytest.raises(ValueError, match="n must"):
        rbf_features(np.array([0.1]), bad)


@settings(max_examples=40, deadline=None)
@given(st.lists(st.floats(-2, 2), min_size=1, max_size=8), st.lists(st.floats(0.01, 0.3), min_size=8, max_size=8),
       st.floats(0.05, 3.0), st.floats(0, 0.1))
def test_option_reward_matches_quad_of_the_piecewise_constant_rate(r, dts, rho, c):
    r = np.array(r)
    dt = np.array(dts[: len(r)])
    edges = np.concatenate([[0.0], np.cumsum(dt)])

    def rate(t):
        k = min(np.searchsorted(edges, t, side="right") - 1, len(r) - 1)
        return r[k] / dt[k] * math.exp(-rho * t)

    exact = sum(integrate.quad(rate, edges[k], edges[k + 1])[0] for k in range(len(r))) - c
    assert ctco_option_reward(r, dt, rho=rho, duration_penalty=c) == pytest.approx(exact, rel=1e-8, abs=1e-10)


def test_option_reward_limits_and_errors():
    r = np.array([0.1, 0.2, 0.3])
    # rho -> 0: the undiscounted sum; scalar dt = equal substeps
    assert ctco_option_reward(r, 0.05, rho=1e-9, duration_penalty=0.02) == pytest.approx(0.6 - 0.02, rel=1e-7)
    for kw, name in (({"rho": 0.0, "duration_penalty": 0.0}, "rho"), ({"rho": 1.0, "duration_penalty": -1.0},
                                                                       "duration_penalty")):
        with pytest.raises(ValueError, match=name):
            ctco_option_reward(r, 0.05, **kw)
    with pytest.raises(ValueError, match="dt"):
        ctco_option_reward(r, 0.0, rho=1.0, duration_penalty=0.0)


@pytest.mark.parametrize("kw, name", [({"rho": 0.0}, "rho"), ({"option": "spline"}, "option"), ({"n_basis": 0}, "n_basis"),
                                      ({"duration_penalty": -0.1}, "duration_penalty"),
                                      ({"option_substep": 0}, "option_substep"), ({"target_actor_tau": 2.0},
                                                                                   "target_actor_tau"),
                                      ({"n_basis": True}, "n_basis")])
def test_config_validation(kw, name):
    with pytest.raises(ValueError, match=name):
        CTCOConfig(**kw)


def test_option_controls_by_hand():
    spec = OptionSpec("rbf", n_basis=2, substep=5)
    seg = spec.segments(12)
    np.testing.assert_array_equal(seg, [5, 5, 2])
    # one control in [-1, 3]: z = (-1, 1) -> W = (-1, 3); phases 0, 5/12, 10/12
    c = spec.controls(np.array([-1.0, 1.0]), np.array([-1.0]), np.array([3.0]), seg)
    phi = rbf_features(np.array([0.0, 5 / 12, 10 / 12]), 2)
    np.testing.assert_allclose(c[:, 0], phi @ np.array([-1.0, 3.0]))
    assert np.all(c >= -1) and np.all(c <= 3)
    hold = OptionSpec("hold", substep=4)
    np.testing.assert_allclose(hold.controls(np.array([0.5, -1.0]), -np.ones(2), np.ones(2), hold.segments(9)),
                               [[0.5, -1.0]] * 3)


# -- the learner ------------------------------------------------------------------------------------

def _agent(**kw):
    cfg = CTCOConfig(**{"hidden": (8,), "batch_size": 4, "buffer_size": 8, "critic_loss": "mse", **kw})
    return CTCO(3, 2, (D_MIN, D_MAX), cfg, seed=0)


def test_duration_density_integrates_to_one_and_matches_sampling():
    ag = _agent()
    actor = ag.learner.actor
    obs = torch.randn(1, 3)
    grid = np.linspace(D_MIN + 1e-7, D_MAX - 1e-7, 20001)
    with torch.no_grad():
        p = actor.log_prob_duration(obs.expand(len(grid), -1), torch.as_tensor(grid, dtype=torch.float32),
                                    D_MIN, D_MAX).exp().double().numpy()
    assert integrate.simpson(p, x=grid) == pytest.approx(1.0, abs=2e-3)
    with torch.no_grad():
        y, _, _ = actor(obs.expand(200_000, -1), generator=torch.Generator().manual_seed(1))
    d = D_MIN + (D_MAX - D_MIN) * (y[:, -1].double().numpy() + 1) / 2
    hist, edges = np.histogram(d, bins=20, range=(D_MIN, D_MAX), density=True)
    fine = np.linspace(D_MIN + 1e-7, D_MAX - 1e-7, 20 * 200)
    with torch.no_grad():
        pf = actor.log_prob_duration(obs.expand(len(fine), -1), torch.as_tensor(fine, dtype=torch.float32),
                                     D_MIN, D_MAX).exp().double().numpy().reshape(20, 200).mean(1)
    np.testing.assert_allclose(hist, pf, rtol=0.06, atol=0.05 * pf.max())
    # the normalised-units log-density the entropy term uses = physical + log((D_max - D_min) / 2)
    with torch.no_grad():
        yy, lz, ly = actor(obs, generator=torch.Generator().manual_seed(2))
        D = D_MIN + (D_MAX - D_MIN) * (yy[0, -1] + 1) / 2
        phys = actor.log_prob_duration(obs, D.reshape(1), D_MIN, D_MAX)
    assert float(ly) == pytest.approx(float(phys) + math.log((D_MAX - D_MIN) / 2), abs=1e-4)


def test_discount_is_exp_minus_rho_d():
    ag = _agent(rho=0.7)
    np.testing.assert_allclose(ag.discount(np.array([0.05, 0.2])), [math.exp(-0.035), math.exp(-0.14)])


@pytest.mark.parametrize("terminated", [True, False])
def test_critic_target_by_hand(terminated):
    ag = _agent(rho=0.7, temperature=0.3)
    rng = np.random.default_rng(0)
    obs, nxt = rng.normal(size=3), rng.normal(size=3)
    y = np.array([0.2, -0.4, 0.1])
    info = {"substep_rewards": np.array([0.3, 0.1]), "substep_durations": np.array([0.05, 0.05])}
    for _ in range(8):  # one transition, stored 8 times: every batch is that transition
        ag.store(obs, y, 0.1, 0.4, terminated, not terminated, nxt, info)
    sac = ag.learner
    gen = torch.Generator().manual_seed(0)
    gen.set_state(sac.generator.get_state())
    actor_t, critic_t, critic = (copy.deepcopy(m) for m in (sac.actor_target, sac.critic_target, sac.critic))
    b = {k: torch.as_tensor(v[:4], dtype=torch.float32) for k, v in ag.buffer.data.items()}
    with torch.no_grad():
        ny, lz, ly = actor_t(b["next_obs"], False, gen)
        v = critic_t(b["next_obs"], ny).min(0).values - 0.3 * lz - 0.3 * ly
        R = 0.3 / 0.05 / 0.7 * (1 - math.exp(-0.035)) + 0.1 / 0.05 / 0.7 * (math.exp(-0.035) - math.exp(-0.07)) - 0.02
        target = R + (0.0 if terminated else math.exp(-0.07)) * v
        q = critic(b["obs"], b["action"])
        expected = float(((q - target) ** 2).mean(1).sum())
    assert float(ag.buffer.data["reward"][0]) == pytest.approx(R, rel=1e-6)
    assert float(ag.update()[0]) == pytest.approx(expected, rel=1e-5)


def test_target_actor_follows_by_polyak():
    ag = _agent(target_actor_tau=0.1)
    info = {"substep_rewards": np.array([0.1]), "substep_durations": np.array([0.1])}
    for i in range(8):
        ag.store(np.full(3, i / 8), np.zeros(3), 0.1, 0.1, False, False, np.full(3, (i + 1) / 8), info)
    before = [p.detach().clone() for p in ag.learner.actor_target.parameters()]
    ag.update()
    for old, new, online in zip(before, ag.learner.actor_target.parameters(), ag.learner.actor.parameters()):
        torch.testing.assert_close(new, 0.9 * old + 0.1 * online.detach(), rtol=1e-6, atol=1e-7)
    assert any(not torch.equal(o, n) for o, n in zip(before, ag.learner.actor_target.parameters()))


def test_missing_substep_rewards_is_a_clear_error():
    ag = _agent()
    with pytest.raises(ValueError, match="substep_rewards"):
        ag.store(np.zeros(3), np.zeros(3), 0.1, 0.1, False, False, np.zeros(3), {})


# -- options in the environments ----------------------------------------------------------------------------

def test_racing_option_substep_rewards_add_up_to_the_hold_reward():
    env = make_env("racing", option=OptionSpec("rbf", 3, 5))
    env.reset(seed=0)
    assert env.action_space.shape == (3 * 3 + 1,)
    rng = np.random.default_rng(0)
    total = 0.0
    for _ in range(60):
        z = rng.uniform(-1, 1, 9)
        z[:3] = 1.0  # full gas
        _, r, term, trunc, info = env.step(np.append(z, rng.uniform(1 / 30, 0.2)))
        assert info["substep_rewards"].sum() == pytest.approx(r, abs=1e-12)
        assert info["substep_durations"].sum() == pytest.approx(info["duration"], abs=1e-12)
        total += r
        if term or trunc:
            break
    assert total > 0.5  # it drove: rewards are path progress
    env.close()


def test_racing_hold_option_equals_the_constant_hold():
    """A "hold" option over segments drives exactly as one constant hold (same controls, same physics)."""
    plain, opt = make_env("racing"), make_env("racing", option=OptionSpec("hold", substep=7))
    plain.reset(seed=3)
    opt.reset(seed=3)
    for a in ([1.0, -1.0, 0.2, 0.2], [0.5, -1.0, -0.3, 0.1], [1.0, -1.0, 0.0, 1 / 30]):
        o1, r1, *_ = plain.step(np.array(a))
        o2, r2, _, _, info = opt.step(np.array(a))
        np.testing.assert_allclose(o2, o1, rtol=1e-9, atol=1e-9)
        assert r2 == pytest.approx(r1, abs=1e-12)
        assert len(info["substep_rewards"]) == math.ceil(round(a[-1] * 300) / 7)
    plain.close()
    opt.close()


def test_suite_and_point_mass_options():
    env = make_env("cartpole_swingup", option=OptionSpec("rbf", 2, 3))
    env.reset(seed=0)
    _, r, _, _, info = env.step(np.array([0.3, -0.2, 0.2]))
    assert info["substep_rewards"].sum() == pytest.approx(r) and len(info["substep_rewards"]) > 1
    env.close()
    pm = make_env("point_mass", option=OptionSpec("hold", substep=1))
    pm.reset(seed=0)
    pm.set_state(1.0, 0.0)
    _, r, _, _, info = pm.step(np.array([-1.0, 0.15]))  # constant u = -1 for 3 quanta: x = 1 - 0.15^2 / 2
    assert pm.state[0] == pytest.approx(1 - 0.15**2 / 2) and r == pytest.approx(0.15**2 / 2)
    np.testing.assert_allclose(info["substep_durations"], [0.05] * 3)


def test_bfloat16_update_is_deterministic_close_to_float32_and_acts_in_float32():
    """CTCO with ``precision="bfloat16"``: two runs of one seed agree bit for bit, the first critic loss is
    within bfloat16 rounding (2%) of the float32 one from the same weights and batch, and acting is float32."""
    info = {"substep_rewards": np.array([0.1]), "substep_durations": np.array([0.1])}
    losses, params = [], []
    for prec in ("bfloat16", "bfloat16", "float32"):
        ag = _agent(precision=prec)
        for i in range(8):
            ag.store(np.full(3, i / 8), np.zeros(3), 0.1, 0.1 * i, False, False, np.full(3, (i + 1) / 8), info)
        losses.append(float(ag.update()[0]))
        params.append(torch.cat([p.detach().flatten() for p in ag.learner.critic.parameters()]))
        obs = np.array([0.3, -1.2, 0.5])
        with torch.no_grad():  # the float32 forward outside any autocast region
            expected = ag.learner.actor(torch.as_tensor(obs, dtype=torch.float32).unsqueeze(0), True)[0][0].numpy()
        np.testing.assert_array_equal(ag.learner.act(obs, deterministic=True), expected.astype(np.float64))
    assert torch.equal(params[0], params[1])
    assert losses[0] == pytest.approx(losses[2], rel=0.02) and losses[0] != losses[2]


def test_huber_delta_reaches_the_critic_loss():
    """The same first update under MSE and under Huber with a threshold beyond every TD error reports the
    same critic loss; a threshold below them reports a smaller one (the option is wired into CTCO)."""
    info = {"substep_rewards": np.array([3.0]), "substep_durations": np.array([0.1])}
    losses = []
    for kw in ({"critic_loss": "mse"}, {"critic_loss": "huber", "huber_delta": 1e6},
               {"critic_loss": "huber", "huber_delta": 0.01}):
        ag = _agent(**kw)
        for i in range(8):
            ag.store(np.full(3, i / 8), np.zeros(3), 0.1, 0.1, False, False, np.full(3, (i + 1) / 8), info)
        losses.append(float(ag.update()[0]))
    assert losses[1] == pytest.approx(losses[0], rel=1e-6)
    assert losses[2] < 0.1 * losses[0]


def test_policy_reg_adds_the_gaussian_penalty_of_both_heads_to_the_actor_loss():
    """With one observation in the buffer every batch is known: the actor loss with ``policy_reg`` exceeds the
    plain one (same weights, batch and noise) by ``reg / 2 (mean mu^2 + mean log_std^2)`` over z and D heads."""
    reg, obs = 0.7, np.array([0.2, -0.4, 0.9])
    info = {"substep_rewards": np.array([0.1]), "substep_durations": np.array([0.1])}
    losses = {}
    for r in (0.0, reg):
        ag = _agent(policy_reg=r)
        for _ in range(8):
            ag.store(obs, np.zeros(3), 0.1, 0.1, False, False, obs, info)
        with torch.no_grad():
            mu_z, ls_z, mu_d, ls_d = ag.learner.actor._gaussians(torch.as_tensor(obs, dtype=torch.float32)[None])
        losses[r] = float(ag.update()[1])
    mus, lss = np.r_[mu_z[0].numpy(), mu_d[0].numpy()], np.r_[ls_z[0].numpy(), ls_d[0].numpy()]
    assert losses[reg] - losses[0.0] == pytest.approx(0.5 * reg * (np.mean(mus**2) + np.mean(lss**2)), rel=1e-4)
