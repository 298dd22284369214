"""Networks: squashed-Gaussian actor with action and duration heads; fused twin critic.

Squashing. The action head samples ``u ~ N(mu, sigma)`` and returns
``a = tanh(u)`` in [-1, 1]. The duration head samples ``v ~ N(mu_d, sigma_d)``
and returns ``D = d_lo + (d_hi - d_lo) (tanh(v) + 1) / 2`` in [D_min, D_max].
The exact change of variables gives

    log p(a) = log N(u) - sum log(1 - tanh(u)^2)
    log p(D) = log N(v) - log(1 - tanh(v)^2) - log((d_hi - d_lo) / 2)

with ``log(1 - tanh(u)^2) = 2 (log 2 - u - softplus(-2 u))`` (stable).
SAC's entropy term uses the density of the duration normalised to [-1, 1]
(``log p(D) + log((d_hi - d_lo) / 2)``), so the entropy target ``-dim`` is
unit-free; :meth:`Actor.log_prob_physical` gives the density in seconds.
"""

from __future__ import annotations

import math
from collections.abc import Callable

import torch
from torch import nn
from torch.nn import functional as F

from . import durations

LOG_STD_MIN, LOG_STD_MAX = -5.0, 2.0


def relu() -> nn.Module:
    """An in-place ReLU. Each hidden layer's output is fresh and its backward does not need it, so
    overwriting it is exact and saves one activation-sized buffer per layer (timed in docs/benchmarks.md)."""
    return nn.ReLU(inplace=True)


def mlp(sizes: list[int], activation: Callable[[], nn.Module] = relu) -> nn.Sequential:
    layers: list[nn.Module] = []
    for i in range(len(sizes) - 1):
        layers.append(nn.Linear(sizes[i], sizes[i + 1]))
        if i < len(sizes) - 2:
            layers.append(activation())
    return nn.Sequential(*layers)


def float32_layer(layer: nn.Module, x: torch.Tensor) -> torch.Tensor:
    """``layer(x)`` in float32, also inside a bfloat16 ``torch.autocast`` region.

    Output layers (Q-values, Gaussian means and log-deviations) run in float32: bfloat16 keeps 8
    significant bits (relative step 2^-8 = 0.4%), coarser than the 1% a discount of 0.99 puts
    between a Q-value and its target, so a bfloat16 output would drown the TD error in rounding.
    Hidden layers under autocast keep the speed (their inputs are cast back here).
    """
    if torch.is_autocast_enabled(x.device.type):
        with torch.autocast(x.device.type, enabled=False):
            return layer(x.float())
    return layer(x)


def tanh_log_det(u: torch.Tensor) -> torch.Tensor:
    """``log(1 - tanh(u)^2)`` computed stably."""
    return 2.0 * (math.log(2.0) - u - F.softplus(-2.0 * u))


def gaussian_log_density(z: torch.Tensor, log_std: torch.Tensor) -> torch.Tensor:
    """``log N(x; mu, sigma) = -z^2 / 2 - log sigma - log(2 pi) / 2`` per element, from the standardised
    value ``z = (x - mu) / sigma``."""
    return -0.5 * z**2 - log_std - 0.5 * math.log(2 * math.pi)


def squashed_log_density(u: torch.Tensor, mu: torch.Tensor, log_std: torch.Tensor) -> torch.Tensor:
    """``log N(u; mu, sigma) - log(1 - tanh(u)^2)`` summed over the last axis: the density of tanh(u)."""
    return reparameterised_log_density(u, (u - mu) / log_std.exp(), log_std)


def reparameterised_log_density(u: torch.Tensor, noise: torch.Tensor, log_std: torch.Tensor) -> torch.Tensor:
    """:func:`squashed_log_density` of a reparameterised sample ``u = mu + sigma * noise``.

    ``(u - mu) / sigma`` is ``noise`` exactly, so the Gaussian term is ``-noise^2 / 2 - log sigma - log(2 pi) / 2``:
    the same density and gradient, three fewer operations, and no cancellation in ``u - mu`` when
    ``|mu| >> sigma``.
    """
    return (gaussian_log_density(noise, log_std) - tanh_log_det(u)).sum(-1)


def gaussian_regulariser(mu: torch.Tensor, log_std: torch.Tensor, coef: float) -> torch.Tensor:
    """``coef / 2 (mean(mu^2) + mean(log_std^2))`` over batch and action coordinates: the penalty on the
    pre-squash Gaussian's parameters of the original SAC code (``reg = 1e-3`` there), added to the actor
    loss by ``SACConfig.policy_reg``.

    Its gradient ``coef mu / n`` does not vanish where ``tanh`` saturates, while the critic's,
    ``dQ/da (1 - tanh(mu)^2)``, does: it is what pulls a mean back from deep saturation."""
    return 0.5 * coef * (mu.pow(2).mean() + log_std.pow(2).mean())


class Actor(nn.Module):
    """Policy over (control, duration).

    Parameters
    ----------
    obs_dim, ctrl_dim
        Observation and control sizes.
    hidden
        Hidden layer widths of the shared trunk.
    duration_bounds
        ``(d_min, d_max)`` in seconds for the duration head, or None (fixed rate).
    """

    def __init__(self, obs_dim: int, ctrl_dim: int, hidden: tuple[int, ...],
                 duration_bounds: tuple[float, float] | None = None) -> None:
        super().__init__()
        self.trunk = nn.Sequential(mlp([obs_dim, *hidden]), relu())
        self.action_head = nn.Linear(hidden[-1], 2 * ctrl_dim)
        self.duration_head = nn.Linear(hidden[-1], 2) if duration_bounds is not None else None
        self.ctrl_dim = ctrl_dim
        self.duration_bounds = duration_bounds
        self.act_dim = ctrl_dim + (1 if duration_bounds is not None else 0)

    def _gaussian(self, obs: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        h = self.trunk(obs)
        mu, log_std = float32_layer(self.action_head, h).chunk(2, dim=-1)
        if self.duration_head is not None:
            d = float32_layer(self.duration_head, h)
            mu = torch.cat([mu, d[..., :1]], dim=-1)
            log_std = torch.cat([log_std, d[..., 1:]], dim=-1)
        return mu, log_std.clamp(LOG_STD_MIN, LOG_STD_MAX)

    def forward(self, obs: torch.Tensor, deterministic: bool = False, generator: torch.Generator | None = None,
                return_gaussian: bool = False):
        """Sample a normalised action in [-1, 1]^act_dim and its log-density (normalised units);
        ``return_gaussian`` adds the pre-squash Gaussian's ``(mu, log_std)`` (for :func:`gaussian_regulariser`).

        The last coordinate is the duration (when there is a duration head),
        mapped to seconds by :meth:`to_seconds`.
        """
        mu, log_std = self._gaussian(obs)
        if deterministic:
            u, noise = mu, torch.zeros_like(mu)
        else:
            noise = torch.randn(mu.shape, generator=generator, dtype=mu.dtype, device=mu.device)
            u = mu + log_std.exp() * noise
        out = torch.tanh(u), reparameterised_log_density(u, noise, log_std)
        return (*out, (mu, log_std)) if return_gaussian else out

    def sample(self, obs: torch.Tensor, deterministic: bool = False,
               generator: torch.Generator | None = None) -> torch.Tensor:
        """The action of :meth:`forward` without its log-density (acting needs none), same noise stream."""
        mu, log_std = self._gaussian(obs)
        if deterministic:
            return torch.tanh(mu)
        noise = torch.randn(mu.shape, generator=generator, dtype=mu.dtype, device=mu.device)
        return torch.tanh(mu + log_std.exp() * noise)

    def to_seconds(self, y: torch.Tensor) -> torch.Tensor:
        """Map the normalised duration coordinate ``y`` in [-1, 1] to seconds."""
        return durations.to_seconds(y, *self.duration_bounds)

    def log_prob_physical(self, obs: torch.Tensor, ctrl: torch.Tensor, duration: torch.Tensor) -> torch.Tensor:
        """Exact log-density of (control in (-1,1), duration in seconds) under the policy."""
        mu, log_std = self._gaussian(obs)
        parts = [ctrl]
        if self.duration_bounds is not None:
            lo, hi = self.duration_bounds
            parts.append(durations.to_normalised(duration, lo, hi).unsqueeze(-1))
        y = torch.cat(parts, dim=-1).clamp(-1 + 1e-12, 1 - 1e-12)
        logp = squashed_log_density(torch.atanh(y), mu, log_std)
        if self.duration_bounds is not None:
            logp = logp - math.log((hi - lo) / 2.0)
        return logp


class EnsembleLinear(nn.Module):
    """``E`` independent linear layers evaluated in one batched matmul."""

    def __init__(self, n: int, d_in: int, d_out: int) -> None:
        super().__init__()
        self.weight = nn.Parameter(torch.empty(n, d_in, d_out))
        self.bias = nn.Parameter(torch.empty(n, 1, d_out))
        bound = 1.0 / math.sqrt(d_in)  # torch.nn.Linear's default init
        nn.init.uniform_(self.weight, -bound, bound)
        nn.init.uniform_(self.bias, -bound, bound)

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.baddbmm(self.bias, x, self.weight)


class EnsembleLayerNorm(nn.Module):
    """LayerNorm over the features with a separate affine ``(gamma, beta)`` per ensemble member:
    ``gamma_i (x - mean(x)) / sqrt(var(x) + eps) + beta_i``."""

    def __init__(self, n: int, d: int, eps: float = 1e-5) -> None:
        super().__init__()
        self.weight = nn.Parameter(torch.ones(n, 1, d))
        self.bias = nn.Parameter(torch.zeros(n, 1, d))
        self.eps = eps

    def forward(self, x: torch.Tensor) -> torch.Tensor:
        return torch.addcmul(self.bias, F.layer_norm(x, x.shape[-1:], eps=self.eps), self.weight)


class TwinCritic(nn.Module):
    """Two Q-networks ``Q_i(s, a)`` fused into one ensemble (one kernel per layer).

    ``layer_norm``: an :class:`EnsembleLayerNorm` after every hidden linear layer, before the ReLU.
    """

    def __init__(self, obs_dim: int, act_dim: int, hidden: tuple[int, ...], n: int = 2,
                 layer_norm: bool = False) -> None:
        super().__init__()
        sizes = [obs_dim + act_dim, *hidden, 1]
        self.layers = nn.ModuleList(EnsembleLinear(n, sizes[i], sizes[i + 1]) for i in range(len(sizes) - 1))
        self.norms = nn.ModuleList(EnsembleLayerNorm(n, h) for h in hidden) if layer_norm else None
        self.n = n

    def forward(self, obs: torch.Tensor, act: torch.Tensor) -> torch.Tensor:
        """Return Q-values of shape ``(n, batch)``."""
        x = torch.cat([obs, act], dim=-1).unsqueeze(0).expand(self.n, -1, -1)
        for i, layer in enumerate(self.layers[:-1]):
            x = layer(x)
            if self.norms is not None:
                x = self.norms[i](x)
            x = F.relu(x, inplace=True)  # x is a fresh layer output (see relu())
        return float32_layer(self.layers[-1], x).squeeze(-1)
