import numpy as np
import pytest
import torch
from hypothesis import given, settings
from hypothesis import strategies as st
from torch.nn import functional as F

from lyap_rl import MOSEAC, SAC, SEAC, FixedSACConfig, MOSEACConfig, SEACConfig
from lyap_rl.algos.sac_core import soft_target


def test_soft_target_hand_values():
    r = torch.tensor([1.0, 1.0])
    g = torch.tensor([0.9, 0.9])
    term = torch.tensor([1.0, 0.0])
    q = torch.tensor([5.0, 5.0])
    logp = torch.tensor([-2.0, -2.0])
    y = soft_target(r, g, term, q, logp, 0.5)
    # terminated: r only; otherwise r + 0.9 * (5 + 0.5 * 2) = 1 + 5.4
    np.testing.assert_allclose(y.numpy(), [1.0, 6.4])


def test_discount_modes_by_hand():
    durations = np.array([1 / 30, 0.05, 0.2])
    per_dec = MOSEAC(3, 1, (1 / 30, 0.2), MOSEACConfig(gamma=0.9, discount="per-decision"))
    np.testing.assert_allclose(per_dec.discount(durations), [0.9, 0.9, 0.9])
    per_sec = MOSEAC(3, 1, (1 / 30, 0.2), MOSEACConfig(gamma=0.9, discount="per-second", dt_ref=0.05))
    np.testing.assert_allclose(per_sec.discount(durations), [0.9 ** (2 / 3), 0.9, 0.9**4])
    # a hold of 4 reference steps discounts like 4 reference decisions: semi-MDP consistency
    assert per_sec.discount(np.array([0.2]))[0] == pytest.approx(per_sec.discount(np.array([0.05]))[0] ** 4)


def _agent_with_one_transition(terminated: bool, truncated: bool, next_obs):
    ag = SAC(2, 1, None, FixedSACConfig(batch_size=4, buffer_size=4, gamma=0.5, temperature=0.1), seed=0)
    for _ in range(4):
        ag.store(np.zeros(2), np.zeros(1), 0.05, 1.0, terminated, truncated, next_obs)
    return ag


def _critic_loss(ag):
    return float(ag.update()[0])


def test_terminated_stops_bootstrapping_truncated_does_not():
    # With identical networks and batches, the critic loss depends on next_obs
    # only through the bootstrap term.
    term_a = _critic_loss(_agent_with_one_transition(True, False, np.array([5.0, -5.0])))
    term_b = _critic_loss(_agent_with_one_transition(True, False, np.array([-3.0, 7.0])))
    assert term_a == pytest.approx(term_b, rel=1e-6)
    trunc_a = _critic_loss(_agent_with_one_transition(False, True, np.array([5.0, -5.0])))
    trunc_b = _critic_loss(_agent_with_one_transition(False, True, np.array([-3.0, 7.0])))
    assert trunc_a != pytest.approx(trunc_b, rel=1e-3)


def test_stored_duration_is_the_executed_one():
    ag = MOSEAC(2, 1, (0.05, 0.25), MOSEACConfig(batch_size=1, buffer_size=2))
    ag.store(np.zeros(2), np.array([0.0, 1.0]), 0.1, 0.0, False, False, np.zeros(2))  # requested D_max, executed 0.1
    assert ag.buffer.data["duration"][0] == pytest.approx(0.1)
    assert ag.buffer.data["action"][0, -1] == pytest.approx((0.1 - 0.05) / 0.2 * 2 - 1)


def test_moseac_relabel_uses_current_alpha_m():
    cfg = dict(batch_size=1, buffer_size=2, alpha_m0=1.0, psi=0.5, alpha_max=5.0, window=2, eps_coef=0.0)
    for relabel, expected in [(False, 1.0 * 0.5), (True, 1.5 * 0.5)]:
        ag = MOSEAC(2, 1, (0.05, 0.25), MOSEACConfig(relabel=relabel, **cfg))
        ag.store(np.zeros(2), np.zeros(2), 0.1, 1.0, False, False, np.zeros(2))  # R = alpha_m * 1 * 0.05/0.1
        ag.on_episode_end(np.array([2.0]))
        ag.on_episode_end(np.array([1.0]))  # falling trend -> alpha_m = 1.5
        assert ag.alpha_m.alpha_m == 1.5
        batch = ag.buffer.sample(1, ag.rng)
        assert ag.batch_reward(batch)[0] == pytest.approx(expected)


def test_seac_scores_its_linear_reward():
    ag = SEAC(2, 1, (0.05, 0.25), SEACConfig(w_task=2.0, w_energy=0.1, w_time=1.0, batch_size=1, buffer_size=2))
    r = ag.store(np.zeros(2), np.zeros(2), 0.2, 0.5, False, False, np.zeros(2))
    assert r == pytest.approx(2 * 0.5 - 0.1 - 0.2)


@pytest.mark.parametrize("cls, bounds", [(MOSEAC, None), (SEAC, None), (SAC, (0.1, 0.2))])
def test_duration_head_mismatch_is_rejected(cls, bounds):
    with pytest.raises(ValueError, match="duration_bounds"):
        cls(2, 1, bounds)


def test_critic_losses_by_hand():
    from lyap_rl.algos.sac_core import critic_loss_fn

    q = torch.tensor([[0.5, 3.0], [0.0, -2.0]])  # two critics, batch of two
    y = torch.tensor([0.0, 0.0])
    # mse: critic 1 mean(0.25, 9) + critic 2 mean(0, 4)
    assert float(critic_loss_fn(q, y, "mse")) == pytest.approx((0.25 + 9) / 2 + 4 / 2)
    # huber: e^2 inside |e| <= 1, 2|e| - 1 outside
    assert float(critic_loss_fn(q, y, "huber")) == pytest.approx((0.25 + 5) / 2 + (0 + 3) / 2)
    # threshold 2: 3 -> 2 * 2 * 3 - 4 = 8; |-2| <= 2 stays squared
    assert float(critic_loss_fn(q, y, "huber", delta=2.0)) == pytest.approx((0.25 + 8) / 2 + (0 + 4) / 2)


@settings(max_examples=60, deadline=None)
@given(delta=st.floats(0.01, 100.0), scale=st.floats(0.01, 100.0))
def test_huber_critic_loss_is_twice_torchs_huber_loss(delta, scale):
    """Against ``torch.nn.functional.huber_loss`` (an independent formula: ``0.5 e^2`` inside, ``delta (|e| -
    delta / 2)`` outside), over thresholds and error scales on both sides of the threshold."""
    from lyap_rl.algos.sac_core import critic_loss_fn

    q = torch.linspace(-3.0, 3.0, 14, dtype=torch.float64).reshape(2, 7) * scale
    y = torch.linspace(-1.0, 0.5, 7, dtype=torch.float64)
    ref = sum(2.0 * F.huber_loss(q[j], y, delta=delta) for j in range(2))
    torch.testing.assert_close(critic_loss_fn(q, y, "huber", delta), ref, rtol=1e-12, atol=1e-12)


def _clip_by_hand(params, max_norm):
    """Global-norm clipping written out: g <- g min(1, c / ||g||_2)."""
    if max_norm is None:
        return
    norm = float(np.sqrt(sum(float((p.grad.double() ** 2).sum()) for p in params if p.grad is not None)))
    for p in params:
        if p.grad is not None:
            p.grad.mul_(min(1.0, max_norm / (norm + 1e-6)))


@pytest.mark.parametrize("max_grad_norm, policy_reg", [(None, 0.0), (0.05, 0.0), (None, 0.3)])
def test_one_update_equals_the_textbook_sequence_with_separate_optimisers(max_grad_norm, policy_reg):
    """The shared update (temperature as a second Adam group, lean acting) against SAC written out
    step by step with three plain (non-fused) Adam optimisers, from the same weights and noise;
    with ``max_grad_norm``, both gradients are clipped by hand before their steps; with ``policy_reg``
    the actor loss gains ``reg / 2 (mean mu^2 + mean log_std^2)``, written out from the actor's Gaussian."""
    import copy

    from lyap_rl.algos.sac_core import SoftActorCritic, critic_loss_fn

    cfg = FixedSACConfig(hidden=(8, 8), batch_size=16, critic_loss="mse", init_temperature=0.2,
                         max_grad_norm=max_grad_norm, policy_reg=policy_reg)
    sac = SoftActorCritic(4, 2, None, cfg, seed=3)
    actor, critic, target = copy.deepcopy(sac.actor), copy.deepcopy(sac.critic), copy.deepcopy(sac.critic_target)
    log_t = sac.log_temperature.detach().clone().requires_grad_(True)
    gen = torch.Generator().manual_seed(4)  # seed + 1, as the library's generator
    opt_a = torch.optim.Adam(actor.parameters(), lr=cfg.actor_lr)
    opt_c = torch.optim.Adam(critic.parameters(), lr=cfg.critic_lr)
    opt_t = torch.optim.Adam([log_t], lr=cfg.temperature_lr)
    g = torch.Generator().manual_seed(0)
    obs, act = torch.randn(16, 4, generator=g), torch.rand(16, 2, generator=g) * 2 - 1
    rew, gam = torch.randn(16, generator=g), torch.full((16,), 0.9)
    term, nxt = (torch.rand(16, generator=g) < 0.2).float(), torch.randn(16, 4, generator=g)
    for _ in range(3):
        sac.update(obs, act, rew, gam, term, nxt)
        alpha = log_t.detach().exp()
        with torch.no_grad():
            na, nl = actor(nxt, False, gen)
            y = rew + gam * (1 - term) * (target(nxt, na).min(0).values - alpha * nl)
        opt_c.zero_grad()
        critic_loss_fn(critic(obs, act), y, "mse").backward()
        _clip_by_hand(list(critic.parameters()), max_grad_norm)
        opt_c.step()
        a, lp = actor(obs, False, gen)
        opt_a.zero_grad()
        critic.requires_grad_(False)
        mu, log_std = actor._gaussian(obs)
        reg = 0.5 * policy_reg * ((mu**2).sum() / mu.numel() + (log_std**2).sum() / log_std.numel())
        ((alpha * lp - critic(obs, a).min(0).values).mean() + reg).backward()
        critic.requires_grad_(True)
        _clip_by_hand(list(actor.parameters()), max_grad_norm)
        opt_a.step()
        opt_t.zero_grad()
        (-(log_t * (lp.detach() - 2.0))).mean().backward()  # target entropy -act_dim = -2
        opt_t.step()
        with torch.no_grad():
            for pt, p in zip(target.parameters(), critic.parameters()):
                pt.mul_(1 - cfg.tau).add_(cfg.tau * p)
    for mine, ref in ((sac.actor, actor), (sac.critic, critic), (sac.critic_target, target)):
        for p, q in zip(mine.parameters(), ref.parameters()):
            torch.testing.assert_close(p, q, rtol=1e-5, atol=1e-6)
    assert float(sac.log_temperature.detach()) == pytest.approx(float(log_t.detach()), abs=1e-6)


def test_device_option():
    from lyap_rl.algos.sac_core import resolve_device

    assert resolve_device("cpu").type == "cpu"
    assert resolve_device("auto").type == ("cuda" if torch.cuda.is_available() else "cpu")
    with pytest.raises(ValueError, match="device"):
        FixedSACConfig(device="tpu")


@pytest.mark.skipif(not torch.cuda.is_available(), reason="needs a CUDA GPU")
def test_cuda_update_matches_cpu():
    cfg = dict(hidden=(8, 8), batch_size=4, buffer_size=8, k_init=0)
    agents = [SAC(3, 1, None, FixedSACConfig(device=d, **cfg), seed=0) for d in ("cpu", "cuda")]
    for ag in agents:
        for i in range(8):
            ag.store(np.full(3, i / 8), np.zeros(1), 0.05, 0.1 * i, False, False, np.full(3, (i + 1) / 8))
        ag.update()
    for p, q in zip(agents[0].learner.critic.parameters(), agents[1].learner.critic.parameters()):
        torch.testing.assert_close(p, q.cpu(), rtol=1e-4, atol=1e-5)


def test_clipping_binds_on_the_racing_scale_of_gradients():
    """With a tiny max_grad_norm the clipped run must differ from the unclipped one (the option is wired)."""
    from lyap_rl.algos.sac_core import SoftActorCritic

    g = torch.Generator().manual_seed(0)
    batch = (torch.randn(16, 4, generator=g), torch.rand(16, 2, generator=g) * 2 - 1, 10 * torch.randn(16, generator=g),
             torch.full((16,), 0.9), torch.zeros(16), torch.randn(16, 4, generator=g))
    out = []
    for c in (None, 1e-3):
        sac = SoftActorCritic(4, 2, None, FixedSACConfig(hidden=(8, 8), batch_size=16, max_grad_norm=c), seed=3)
        for _ in range(5):
            sac.update(*batch)
        out.append(torch.cat([p.detach().flatten() for p in sac.critic.parameters()]))
    assert not torch.allclose(out[0], out[1])


def test_huber_delta_reaches_the_critic_loss():
    """One update under MSE and under Huber with a threshold beyond every TD error report the same critic
    loss; a threshold below them a smaller one (the option is wired into the shared update)."""
    from lyap_rl.algos.sac_core import SoftActorCritic

    g = torch.Generator().manual_seed(0)
    batch = (torch.randn(16, 4, generator=g), torch.rand(16, 2, generator=g) * 2 - 1, 10 * torch.randn(16, generator=g),
             torch.full((16,), 0.9), torch.zeros(16), torch.randn(16, 4, generator=g))
    losses = []
    for kw in ({"critic_loss": "mse"}, {"critic_loss": "huber", "huber_delta": 1e6},
               {"critic_loss": "huber", "huber_delta": 0.01}):
        sac = SoftActorCritic(4, 2, None, FixedSACConfig(hidden=(8, 8), batch_size=16, **kw), seed=3)
        losses.append(float(sac.update(*batch)[0]))
    assert losses[1] == pytest.approx(losses[0], rel=1e-6)
    assert losses[2] < 0.1 * losses[0]


def _batch(n=64, obs_dim=4, act_dim=2, seed=0):
    g = torch.Generator().manual_seed(seed)
    return (torch.randn(n, obs_dim, generator=g), torch.rand(n, act_dim, generator=g) * 2 - 1,
            torch.randn(n, generator=g), torch.full((n,), 0.9), (torch.rand(n, generator=g) < 0.1).float(),
            torch.randn(n, obs_dim, generator=g))


def test_bfloat16_critic_gradient_points_where_the_float32_one_does():
    """The critic gradient of one bfloat16 update against the same update in float32, from the same
    weights, batch and noise: cosine > 0.99 for every parameter tensor (bfloat16 keeps 8 bits)."""
    from lyap_rl.algos.sac_core import SoftActorCritic

    batch = _batch()
    grads = {}
    for prec in ("float32", "bfloat16"):
        sac = SoftActorCritic(4, 2, None, FixedSACConfig(hidden=(64, 64), batch_size=64, precision=prec), seed=5)
        captured = []
        sac.critic_opt.step = lambda: captured.append([p.grad.clone() for p in sac._critic_params])
        sac.actor_opt.step = lambda: None
        sac.update(*batch)
        grads[prec] = captured[0]
    cosines = [float(torch.nn.functional.cosine_similarity(g.flatten(), ref.flatten(), dim=0))
               for g, ref in zip(grads["bfloat16"], grads["float32"])]
    assert min(cosines) > 0.99, cosines
    assert not all(torch.equal(g, ref) for g, ref in zip(grads["bfloat16"], grads["float32"]))


def test_bfloat16_updates_are_deterministic_and_finite():
    for cls, cfg in ((SAC, FixedSACConfig(hidden=(16, 16), batch_size=16, buffer_size=32, k_init=0,
                                          precision="bfloat16")),
                     (MOSEAC, MOSEACConfig(hidden=(16, 16), batch_size=16, buffer_size=32, k_init=0,
                                           precision="bfloat16"))):
        runs = []
        for _ in range(2):
            bounds = None if cls is SAC else (0.05, 0.25)
            ag = cls(3, 1, bounds, cfg, seed=1)
            for i in range(32):
                act = np.zeros(ag.act_dim)
                ag.store(np.full(3, i / 32), act, 0.05, 0.1 * i, False, False, np.full(3, (i + 1) / 32))
            losses = torch.stack([ag.update() for _ in range(4)])
            assert torch.isfinite(losses).all()
            runs.append(torch.cat([p.detach().flatten() for p in ag.learner.critic.parameters()]))
        assert torch.equal(runs[0], runs[1])


def test_precision_option_is_validated():
    with pytest.raises(ValueError, match="precision must be one of"):
        FixedSACConfig(precision="float16")


def test_gaussian_regulariser_by_hand_and_its_range():
    from lyap_rl.nets import gaussian_regulariser

    mu, log_std = torch.tensor([[1.0, -3.0], [0.0, 2.0]]), torch.tensor([[-1.0, 0.0], [-2.0, 1.0]])
    # 0.1 / 2 * ((1 + 9 + 0 + 4) / 4 + (1 + 0 + 4 + 1) / 4) = 0.05 * (3.5 + 1.5)
    assert float(gaussian_regulariser(mu, log_std, 0.1)) == pytest.approx(0.25)
    with pytest.raises(ValueError, match=r"policy_reg must be a finite number >= 0"):
        FixedSACConfig(policy_reg=-1e-3)
