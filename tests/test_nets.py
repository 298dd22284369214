import math

import numpy as np
import pytest
import torch
from scipy import integrate

from lyap_rl.nets import Actor, TwinCritic, tanh_log_det

D_MIN, D_MAX = 1 / 30, 1 / 5


@pytest.fixture
def actor():
    torch.manual_seed(0)
    return Actor(obs_dim=5, ctrl_dim=2, hidden=(16,), duration_bounds=(D_MIN, D_MAX))


def test_tanh_log_det_matches_direct_formula():
    u = torch.linspace(-5, 5, 101, dtype=torch.float64)
    np.testing.assert_allclose(tanh_log_det(u).numpy(), np.log(1 - np.tanh(u.numpy()) ** 2), rtol=1e-10, atol=1e-12)


def _duration_density(actor, obs, d_values):
    """Marginal density of D in seconds: integrate out the controls exactly by fixing them at the mode."""
    obs_b = obs.expand(len(d_values), -1)
    mu, log_std = actor._gaussian(obs_b)
    # the coordinates are independent; evaluate the full joint and subtract the control part
    ctrl = torch.tanh(mu[:, :2])
    joint = actor.log_prob_physical(obs_b, ctrl, torch.as_tensor(d_values, dtype=torch.float32))
    u = torch.atanh(ctrl)
    ctrl_logp = (-0.5 * ((u - mu[:, :2]) / log_std[:, :2].exp()) ** 2 - log_std[:, :2] - 0.5 * math.log(2 * math.pi)
                 - tanh_log_det(u)).sum(-1)
    return (joint - ctrl_logp).exp().detach().double().numpy()


def test_duration_density_integrates_to_one(actor):
    obs = torch.randn(1, 5)
    grid = np.linspace(D_MIN + 1e-7, D_MAX - 1e-7, 20001)
    p = _duration_density(actor, obs, grid)
    assert integrate.simpson(p, x=grid) == pytest.approx(1.0, abs=2e-3)


def test_duration_density_matches_sampling(actor):
    obs = torch.randn(1, 5)
    gen = torch.Generator().manual_seed(3)
    y, _ = actor(obs.expand(200_000, -1), generator=gen)
    d = actor.to_seconds(y[:, -1]).detach().numpy()
    assert d.min() >= D_MIN and d.max() <= D_MAX
    edges = np.linspace(D_MIN, D_MAX, 21)
    hist, _ = np.histogram(d, bins=edges, density=True)
    # bin-averaged analytic density
    fine = np.linspace(D_MIN + 1e-7, D_MAX - 1e-7, 20 * 200)
    pf = _duration_density(actor, obs, fine).reshape(20, 200).mean(1)
    np.testing.assert_allclose(hist, pf, rtol=0.06, atol=0.05 * pf.max())
    # the sample mean against the mean of the analytic density, by Simpson's rule (SE of the mean ~1e-4 s)
    grid = np.linspace(D_MIN + 1e-7, D_MAX - 1e-7, 20001)
    mean_exact = integrate.simpson(grid * _duration_density(actor, obs, grid), x=grid)
    assert d.mean() == pytest.approx(mean_exact, abs=6e-4)


def test_normalised_log_prob_is_physical_plus_constant(actor):
    obs = torch.randn(7, 5)
    y, logp = actor(obs, generator=torch.Generator().manual_seed(1))
    phys = actor.log_prob_physical(obs, y[:, :2], actor.to_seconds(y[:, -1]))
    np.testing.assert_allclose((logp - phys).detach().numpy(), math.log((D_MAX - D_MIN) / 2), rtol=1e-4)


def test_action_log_prob_matches_torch_distributions():
    torch.manual_seed(0)
    a = Actor(4, 3, (8,), None)
    obs = torch.randn(11, 4)
    y, logp = a(obs, generator=torch.Generator().manual_seed(2))
    mu, log_std = a._gaussian(obs)
    dist = torch.distributions.TransformedDistribution(
        torch.distributions.Normal(mu, log_std.exp()), [torch.distributions.TanhTransform(cache_size=1)])
    ref = dist.log_prob(y.clamp(-1 + 1e-6, 1 - 1e-6)).sum(-1)
    np.testing.assert_allclose(logp.detach().numpy(), ref.detach().numpy(), rtol=1e-3, atol=1e-3)


def test_twin_critic_members_are_independent_linear_stacks():
    torch.manual_seed(0)
    c = TwinCritic(3, 2, (5,))
    obs, act = torch.randn(4, 3), torch.randn(4, 2)
    q = c(obs, act)
    assert q.shape == (2, 4)
    x = torch.cat([obs, act], -1)
    for j in range(2):
        h = torch.relu(x @ c.layers[0].weight[j] + c.layers[0].bias[j])
        ref = (h @ c.layers[1].weight[j] + c.layers[1].bias[j]).squeeze(-1)
        np.testing.assert_allclose(q[j].detach().numpy(), ref.detach().numpy(), rtol=1e-6)


def test_layer_norm_critic_matches_a_hand_written_forward():
    torch.manual_seed(1)
    c = TwinCritic(3, 2, (5, 4), layer_norm=True)
    with torch.no_grad():  # a non-trivial affine per critic
        for n in c.norms:
            n.weight.uniform_(0.5, 2.0)
            n.bias.uniform_(-1.0, 1.0)
    obs, act = torch.randn(6, 3), torch.randn(6, 2)
    q = c(obs, act).detach().numpy()
    x0 = torch.cat([obs, act], -1).double().numpy()
    for j in range(2):
        x = x0
        for i, layer in enumerate(c.layers):
            x = x @ layer.weight[j].double().detach().numpy() + layer.bias[j].double().detach().numpy()
            if i < len(c.layers) - 1:
                mu, var = x.mean(-1, keepdims=True), x.var(-1, keepdims=True)  # biased variance, as LayerNorm
                x = (x - mu) / np.sqrt(var + 1e-5) * c.norms[i].weight[j].double().detach().numpy() \
                    + c.norms[i].bias[j].double().detach().numpy()
                x = np.maximum(x, 0.0)
        np.testing.assert_allclose(q[j], x[:, 0], rtol=1e-5, atol=1e-6)


def test_bfloat16_autocast_runs_hidden_layers_in_bfloat16_and_outputs_in_float32():
    """Under the library's bfloat16 context the critic's hidden layer is a bfloat16 product and its output
    layer a float32 one: equal bit for bit to that computation written out by hand, float32 in type,
    and within bfloat16 rounding of the float64 forward."""
    from lyap_rl.algos.sac_core import mixed_precision

    torch.manual_seed(0)
    c = TwinCritic(6, 2, (32,))
    obs, act = torch.randn(8, 6), torch.randn(8, 2)
    with mixed_precision(torch.device("cpu"), "bfloat16"):
        q = c(obs, act)
    assert q.dtype == torch.float32
    x = torch.cat([obs, act], -1).unsqueeze(0).expand(2, -1, -1)
    w0, b0, w1, b1 = (p.detach() for p in (c.layers[0].weight, c.layers[0].bias, c.layers[1].weight,
                                           c.layers[1].bias))
    h = torch.relu(torch.baddbmm(b0.bfloat16(), x.bfloat16(), w0.bfloat16()))
    by_hand = torch.baddbmm(b1, h.float(), w1).squeeze(-1)
    assert torch.equal(q.detach(), by_hand)
    exact = (torch.relu(x.double() @ w0.double() + b0.double()) @ w1.double() + b1.double()).squeeze(-1)
    torch.testing.assert_close(q.double().detach(), exact, rtol=0.02, atol=0.02)
    assert not torch.equal(q.detach(), c(obs, act).detach())  # the float32 forward differs: autocast acted
    with mixed_precision(torch.device("cpu"), "float32"):
        assert torch.equal(c(obs, act), c(obs, act))


def test_bfloat16_actor_heads_are_float32(actor):
    from lyap_rl.algos.sac_core import mixed_precision

    with mixed_precision(torch.device("cpu"), "bfloat16"):
        mu, log_std = actor._gaussian(torch.randn(4, 5))
        a, logp = actor(torch.randn(4, 5))
    assert mu.dtype == log_std.dtype == a.dtype == logp.dtype == torch.float32


def test_reparameterised_density_has_the_generic_formulas_value_and_gradient():
    """``forward``'s log-density (noise in the Gaussian term) against :func:`squashed_log_density` on the same
    sample ``u = mu + sigma * noise``, in float64: equal values and equal parameter gradients."""
    from lyap_rl.nets import squashed_log_density

    torch.manual_seed(0)
    a = Actor(4, 2, (8,), (D_MIN, D_MAX)).double()
    obs = torch.randn(9, 4, dtype=torch.float64)
    _, logp = a(obs, generator=torch.Generator().manual_seed(3))
    mu, log_std = a._gaussian(obs)
    noise = torch.randn(mu.shape, generator=torch.Generator().manual_seed(3), dtype=torch.float64)
    ref = squashed_log_density(mu + log_std.exp() * noise, mu, log_std)
    torch.testing.assert_close(logp, ref, rtol=1e-12, atol=1e-12)
    g1 = torch.autograd.grad(logp.sum(), list(a.parameters()))
    g2 = torch.autograd.grad(ref.sum(), list(a.parameters()))
    for x, y in zip(g1, g2):
        torch.testing.assert_close(x, y, rtol=1e-10, atol=1e-12)


@pytest.mark.parametrize("layer_norm", [False, True])
def test_in_place_relu_gives_the_out_of_place_values_and_gradients_bit_for_bit(layer_norm):
    """The networks' ReLUs overwrite their inputs (to save memory traffic). Against the same networks with
    out-of-place ReLUs: equal Q-values, actions, log-densities and parameter gradients, bit for bit (and
    autograd raises if an overwritten tensor were needed by a backward)."""
    import copy

    torch.manual_seed(0)
    actor = Actor(5, 2, (16, 16), (D_MIN, D_MAX))
    critic = TwinCritic(5, actor.act_dim, (16, 16), layer_norm=layer_norm)
    ref_actor, ref_critic = copy.deepcopy(actor), copy.deepcopy(critic)
    for m in ref_actor.modules():
        if isinstance(m, torch.nn.ReLU):
            m.inplace = False
    assert any(isinstance(m, torch.nn.ReLU) and m.inplace for m in actor.modules())

    def out_of_place_critic(obs, act):  # TwinCritic.forward with F.relu(x), the textbook form
        x = torch.cat([obs, act], dim=-1).unsqueeze(0).expand(ref_critic.n, -1, -1)
        for i, layer in enumerate(ref_critic.layers[:-1]):
            x = layer(x)
            if ref_critic.norms is not None:
                x = ref_critic.norms[i](x)
            x = torch.relu(x)
        return ref_critic.layers[-1](x).squeeze(-1)

    obs = torch.randn(7, 5)
    results = []
    for a_net, q_net, params in ((actor, critic, [*actor.parameters(), *critic.parameters()]),
                                 (ref_actor, out_of_place_critic, [*ref_actor.parameters(), *ref_critic.parameters()])):
        a, logp = a_net(obs, generator=torch.Generator().manual_seed(1))
        q = q_net(obs, a)
        loss = (0.1 * logp - q.min(0).values).mean() + (q**2).mean()
        results.append([a, logp, q, *torch.autograd.grad(loss, params)])
    for x, y in zip(*results):
        assert torch.equal(x, y)
