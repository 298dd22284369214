"""CTCO: continuous-time continuous options (Karimi et al., IROS 2023), the paper's fourth method.

Each decision picks an **option** ``z`` (tanh-squashed Gaussian in [-1, 1]^z_dim, scaled by the
environment to the control bounds) and a **duration** ``D = D_min + (D_max - D_min) sigmoid(d)``,
``d ~ N(mu_D(s), sigma_D(s))``, independently given ``s``. The environment runs the option's
controller over the hold (:mod:`lyap_rl.options`). With ``y = 2 sigmoid(d) - 1`` the normalised
duration, the densities (normalised units, as the shared SAC uses) are

    log pi(z|s) = log N(u; mu_z, sigma_z) - sum log(1 - tanh(u)^2),     z = tanh(u)
    log pi(y|s) = log N(d; mu_D, sigma_D) - log(2 sigmoid(d) (1 - sigmoid(d)))

and in seconds ``log pi(D|s) = log pi(y|s) - log((D_max - D_min) / 2)``.

Reward of an option: :func:`lyap_rl.rewards.ctco_option_reward` of its substep rewards; discount
``exp(-rho D)``. Critic ``Q(s, z, y)`` (the library's twin critic; the original has one critic with
a TODO for a second: a documented deviation), target

    y_t = R + (1 - terminated) exp(-rho D) (min_j Q'_j(s', z', y') - alpha log pi(z'|s') - alpha_D log pi(y'|s'))

with ``(z', y')`` from a **target actor** (Polyak ``target_actor_tau``), as the original does.
Actor loss, each head reparameterised with the other variable at its buffer value:

    [alpha log pi(z|s) - min_j Q_j(s, z_new, y_buf)] + [alpha_D log pi(y|s) - min_j Q_j(s, z_buf, y_new)]

Two temperatures with targets ``-z_dim`` and ``target_entropy_duration`` (-1), updated by
``-log alpha (log pi + H)`` like the shared SAC (the original multiplies by alpha instead of
log alpha: same fixed point, a different step scale). Where the other methods see an action, CTCO
sees ``z``: its energy is counted in decisions (option starts), as the paper counts control steps.
"""

from __future__ import annotations

import copy
import math
from typing import Any, Mapping

import numpy as np
import torch
from torch import nn
from torch.nn import functional as F

from ..config import CTCOConfig
from ..nets import LOG_STD_MIN, LOG_STD_MAX, TwinCritic, float32_layer, gaussian_log_density, gaussian_regulariser, \
    mlp, relu, reparameterised_log_density
from ..options import OptionSpec
from ..rewards import ctco_option_reward
from .agent import Agent
from .sac_core import SoftActorCritic


def sigmoid_log_det(d: torch.Tensor) -> torch.Tensor:
    """``log(sigmoid(d) (1 - sigmoid(d)))`` computed stably (``= -softplus(-d) - softplus(d)``)."""
    return -F.softplus(-d) - F.softplus(d)


class CTCOActor(nn.Module):
    """Independent heads for the option ``z`` (tanh Gaussian) and the duration (sigmoid Gaussian).

    ``forward`` returns the normalised action ``[z, y]`` in [-1, 1]^(z_dim + 1) and the two
    log-densities (normalised units).
    """

    def __init__(self, obs_dim: int, z_dim: int, hidden: tuple[int, ...]) -> None:
        super().__init__()
        self.trunk = nn.Sequential(mlp([obs_dim, *hidden]), relu())
        self.z_head = nn.Linear(hidden[-1], 2 * z_dim)
        self.d_head = nn.Linear(hidden[-1], 2)
        self.z_dim = z_dim
        self.act_dim = z_dim + 1

    def _gaussians(self, obs: torch.Tensor):
        h = self.trunk(obs)
        mu_z, ls_z = float32_layer(self.z_head, h).chunk(2, dim=-1)
        mu_d, ls_d = float32_layer(self.d_head, h).chunk(2, dim=-1)
        return mu_z, ls_z.clamp(LOG_STD_MIN, LOG_STD_MAX), mu_d, ls_d.clamp(LOG_STD_MIN, LOG_STD_MAX)

    def forward(self, obs: torch.Tensor, deterministic: bool = False, generator: torch.Generator | None = None,
                return_gaussian: bool = False):
        """``([z, y], log p(z), log p(y))``; ``return_gaussian`` adds the pre-squash ``(mu, log_std)`` of both
        heads, concatenated (as :meth:`lyap_rl.nets.Actor.forward`)."""
        mu_z, ls_z, mu_d, ls_d = self._gaussians(obs)
        if deterministic:
            u, d = mu_z, mu_d
            noise = torch.zeros((*mu_z.shape[:-1], self.act_dim), dtype=mu_z.dtype, device=mu_z.device)
        else:
            noise = torch.randn((*mu_z.shape[:-1], self.act_dim), generator=generator, dtype=mu_z.dtype,
                                device=mu_z.device)
            u = mu_z + ls_z.exp() * noise[..., : self.z_dim]
            d = mu_d + ls_d.exp() * noise[..., self.z_dim:]
        logp_z = reparameterised_log_density(u, noise[..., : self.z_dim], ls_z)
        # (d - mu_d) / sigma_d is the duration's noise exactly (see reparameterised_log_density)
        gauss_d = gaussian_log_density(noise[..., self.z_dim:], ls_d)
        logp_y = (gauss_d - math.log(2.0) - sigmoid_log_det(d)).sum(-1)
        y = 2.0 * torch.sigmoid(d) - 1.0
        out = torch.cat([torch.tanh(u), y], dim=-1), logp_z, logp_y
        if return_gaussian:
            return (*out, (torch.cat([mu_z, mu_d], dim=-1), torch.cat([ls_z, ls_d], dim=-1)))
        return out

    def sample(self, obs: torch.Tensor, deterministic: bool = False, generator: torch.Generator | None = None):
        return self.forward(obs, deterministic, generator)[0]

    def log_prob_duration(self, obs: torch.Tensor, duration: torch.Tensor, d_min: float, d_max: float) -> torch.Tensor:
        """Exact log-density of the duration in seconds, ``D in (d_min, d_max)``."""
        _, _, mu_d, ls_d = self._gaussians(obs)
        p = ((duration - d_min) / (d_max - d_min)).clamp(1e-12, 1 - 1e-12).unsqueeze(-1)
        d = torch.log(p) - torch.log1p(-p)  # logit
        gauss = gaussian_log_density((d - mu_d) / ls_d.exp(), ls_d)
        return (gauss - sigmoid_log_det(d)).sum(-1) - math.log(d_max - d_min)


class CTCOLearner(SoftActorCritic):
    """Networks, optimisers and the update of CTCO (the ``agent.learner`` of a :class:`CTCO` agent): the shared soft
    actor-critic with CTCO's actor and target actor, two temperatures, its target and its two-head actor loss
    (module docstring); everything else (the order of the steps, optimisers, schedules, policy average,
    checkpoint) is :class:`~lyap_rl.algos.sac_core.SoftActorCritic`'s."""

    _STATE = ("actor", "actor_target", "critic", "critic_target", "actor_opt", "critic_opt")
    _TEMPERATURE_KEY = "log_alphas"

    def __init__(self, obs_dim: int, z_dim: int, cfg: CTCOConfig, seed: int) -> None:
        self.z_dim = z_dim
        super().__init__(obs_dim, z_dim, None, cfg, seed)

    def _build_networks(self, obs_dim: int, z_dim: int, duration_bounds: None) -> None:
        self.actor = CTCOActor(obs_dim, z_dim, self.cfg.hidden).to(self.device)
        self.actor_target = copy.deepcopy(self.actor).requires_grad_(False)
        self.critic = TwinCritic(obs_dim, z_dim + 1, self.cfg.hidden,
                                 layer_norm=self.cfg.critic_layer_norm).to(self.device)

    def _init_temperatures(self, t0: float) -> None:
        # (alpha, alpha_D): the option's and the duration's, targets -z_dim and target_entropy_duration
        self.log_temperature = torch.full((2,), math.log(t0), device=self.device, requires_grad=self.auto_temperature)
        z_target = float(-self.z_dim if self.cfg.target_entropy is None else self.cfg.target_entropy)
        self.target_entropies = torch.tensor([z_target, self.cfg.target_entropy_duration], device=self.device)

    def _extra_targets(self) -> list[tuple[list, list, float]]:
        return [(list(self.actor_target.parameters()), list(self.actor.parameters()), self.cfg.target_actor_tau)]

    @property
    def log_alphas(self) -> torch.Tensor:
        """``(log alpha, log alpha_D)`` (the shared learner's :attr:`log_temperature`)."""
        return self.log_temperature

    @property
    def temperature(self) -> float:
        """The option's temperature alpha (the duration's is ``temperatures[1]``)."""
        return float(self.log_temperature.detach()[0].exp())

    @property
    def temperatures(self) -> tuple[float, float]:
        a = self.log_temperature.detach().exp()
        return float(a[0]), float(a[1])

    def _soft_target(self, reward: torch.Tensor, discount: torch.Tensor, terminated: torch.Tensor,
                     next_obs: torch.Tensor) -> torch.Tensor:
        alphas = self.log_temperature.detach().exp()
        next_y, next_lz, next_ly = self.actor_target(next_obs, False, self.generator)
        q_next = self.critic_target(next_obs, next_y).min(0).values
        soft_v = q_next - alphas[0] * next_lz - alphas[1] * next_ly
        return reward + discount * (1.0 - terminated) * soft_v

    def _actor_losses(self, obs: torch.Tensor, action: torch.Tensor
                      ) -> tuple[torch.Tensor, torch.Tensor | None, torch.Tensor]:
        alphas = self.log_temperature.detach().exp()
        z_dim = self.z_dim
        with self.mixed():
            if self.cfg.policy_reg > 0:
                y_new, lz, ly, gaussian = self.actor(obs, False, self.generator, return_gaussian=True)
            else:
                y_new, lz, ly = self.actor(obs, False, self.generator)
            q_z = self.critic(obs, torch.cat([y_new[:, :z_dim], action[:, z_dim:]], dim=-1)).min(0).values
            q_d = self.critic(obs, torch.cat([action[:, :z_dim], y_new[:, z_dim:]], dim=-1)).min(0).values
        actor_loss = (alphas[0] * lz - q_z).mean() + (alphas[1] * ly - q_d).mean()
        if self.cfg.policy_reg > 0:
            actor_loss = actor_loss + gaussian_regulariser(*gaussian, self.cfg.policy_reg)
        logps = torch.stack([lz.detach(), ly.detach()], dim=-1)  # (batch, 2)
        temp_loss = (-(self.log_temperature * (logps + self.target_entropies)).mean(0).sum()
                     if self.auto_temperature else None)
        return actor_loss, temp_loss, -(logps.sum(-1)).mean()


class CTCO(Agent):
    """CTCO agent: options over elastic holds, integrated option reward, ``exp(-rho D)`` discount.

    ``ctrl_dim`` is the option's size ``z_dim`` (the environment is built with the option,
    :meth:`env_options`, so its action is ``z`` followed by ``D``).
    """

    config_cls = CTCOConfig
    elastic_only = True

    def _make_learner(self, obs_dim, ctrl_dim, duration_bounds, seed):
        return CTCOLearner(obs_dim, ctrl_dim, self.config, seed)

    @classmethod
    def env_options(cls, config: CTCOConfig) -> dict[str, Any]:
        return {"option": OptionSpec(config.option, config.n_basis, config.option_substep)}

    def decision_reward(self, r_task: float, duration: float, info: Mapping[str, Any] | None) -> float:
        if info is None or "substep_rewards" not in info:
            raise ValueError("info: CTCO scores an option from info['substep_rewards'] and info['substep_durations'] "
                             "(an environment built with an option)")
        return ctco_option_reward(info["substep_rewards"], info["substep_durations"], rho=self.config.rho,
                                  duration_penalty=self.config.duration_penalty)

    def discount(self, duration: np.ndarray) -> np.ndarray:
        """``exp(-rho D)``: CTCO's continuous-time discount of a decision lasting D seconds."""
        return np.exp(-self.config.rho * np.asarray(duration, dtype=np.float64))

    def updates_owed(self, duration: float) -> float:
        ups = self.config.updates_per_second
        return self.config.utd if ups is None else ups * duration

    def schedule_state(self) -> dict[str, float]:
        a, a_d = self.learner.temperatures
        return {"temperature_duration": a_d}
