"""The one soft actor-critic update every algorithm here uses.

Critic target for a sampled transition (s, a, r, gamma_i, terminated, s')::

    y = r + gamma_i (1 - terminated) (min_j Q'_j(s', a') - alpha log pi(a'|s')),  a' ~ pi(.|s')

``gamma_i`` is chosen by the algorithm (per decision, or ``gamma ** (D/dt_ref)``);
only ``terminated`` stops bootstrapping: a time-limit truncation bootstraps.
Losses: critic ``sum_j mean (Q_j(s,a) - y)^2`` (or twice the Huber loss, which
equals it for |TD error| <= delta, 1 by default); actor
``mean(alpha log pi(a|s) - min_j Q_j(s, a))``; temperature (automatic)
``-mean(log alpha (log pi + H_target))``. Targets follow by Polyak averaging
``theta' <- (1 - tau) theta' + tau theta``.
"""

from __future__ import annotations

import contextlib
import copy
import math

import numpy as np
import torch
from torch.nn import functional as F

from ..config import LearnerConfig
from ..nets import Actor, TwinCritic, gaussian_regulariser


class NonFiniteLossError(RuntimeError):
    """Raised when a loss becomes NaN or infinite; training must stop."""


def soft_target(reward: torch.Tensor, gamma: torch.Tensor, terminated: torch.Tensor, q_next_min: torch.Tensor,
                next_logp: torch.Tensor, temperature: torch.Tensor | float) -> torch.Tensor:
    """Soft Bellman target ``r + gamma (1 - terminated) (min_j Q'_j(s', a') - alpha log pi(a'|s'))``."""
    return reward + gamma * (1.0 - terminated) * (q_next_min - temperature * next_logp)


def critic_loss_fn(q: torch.Tensor, y: torch.Tensor, kind: str = "mse", delta: float = 1.0) -> torch.Tensor:
    """``sum_j mean_i l(Q_j(s_i, a_i) - y_i)`` with ``l(e) = e^2`` (mse) or twice the Huber loss of threshold
    ``delta``: ``e^2`` for ``|e| <= delta`` and ``2 delta |e| - delta^2`` beyond (continuous with a continuous
    slope; the gradient is bounded by ``2 delta``, so a TD error beyond ``delta`` moves the critic at a bounded rate)."""
    err = q - y.unsqueeze(0)
    if kind == "huber":
        # 2 delta smooth_l1_beta=delta(e) = e^2 inside, 2 delta |e| - delta^2 outside
        return (2.0 * delta * F.smooth_l1_loss(err, torch.zeros_like(err), reduction="none", beta=delta)).mean(1).sum()
    return (err**2).mean(1).sum()


LOSS_NAMES = ("critic_loss", "actor_loss", "temperature_loss", "entropy", "q_mean", "td_abs")


def _diagnostics(q: torch.Tensor, y: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
    """The batch's value scale ``mean_i min_j Q_j(s_i, a_i)`` and mean absolute TD error ``mean |Q_1 - y|``
    (instrumentation: a drifting Q scale or growing TD error precedes the collapses seen in training)."""
    with torch.no_grad():
        return q.min(0).values.mean(), (q[0] - y).abs().mean()


def _adam(params, lr: float) -> torch.optim.Adam:
    return torch.optim.Adam(params, lr=lr, fused=True)


def _constant(k: int) -> float:
    return 1.0


def clip_gradients(params: list[torch.nn.Parameter], max_norm: float | None) -> None:
    """Scale the gradients of ``params`` so that their global 2-norm is at most ``max_norm`` (None: no-op)."""
    if max_norm is not None:
        torch.nn.utils.clip_grad_norm_(params, max_norm)


def step_actor(opt: torch.optim.Optimizer, actor_loss: torch.Tensor, temperature_loss: torch.Tensor | None,
               frozen: list[torch.nn.Parameter], max_grad_norm: float | None = None) -> None:
    """One backward and one step of the actor's optimiser for the actor loss plus the temperature loss
    (its second parameter group; None for a fixed temperature), then unfreeze the critic parameters.

    ``max_grad_norm`` clips the gradient norm of the first group (the actor's networks) only."""
    total = actor_loss if temperature_loss is None else actor_loss + temperature_loss
    opt.zero_grad(set_to_none=True)
    total.backward()
    clip_gradients(opt.param_groups[0]["params"], max_grad_norm)
    opt.step()
    for p in frozen:
        p.requires_grad_(True)


class PolicyAverage:
    """The deployed policy: a running average of an actor's parameters (``cfg.policy_average_rate``).

    After every actor step ``theta_bar <- (1 - beta) theta_bar + beta theta``, an exponential moving average
    with weight ``beta (1 - beta)^j`` on the parameters of ``j`` steps ago (time constant ``1 / beta``
    steps). With ``beta = 0`` there is no average: :attr:`module` is the actor itself.

    Parameters
    ----------
    actor
        The trained actor (``theta``); the average starts as its copy.
    rate
        ``beta`` in [0, 1].
    """

    def __init__(self, actor: torch.nn.Module, rate: float) -> None:
        self.rate = float(rate)
        self.module = copy.deepcopy(actor).requires_grad_(False) if self.rate > 0 else actor
        self._pairs = (list(self.module.parameters()), list(actor.parameters())) if self.rate > 0 else None

    @property
    def averaging(self) -> bool:
        return self._pairs is not None

    @torch.no_grad()
    def step(self) -> None:
        """One averaging step (after the actor's optimiser step); a no-op without averaging."""
        if self._pairs is not None:
            torch._foreach_lerp_(self._pairs[0], self._pairs[1], self.rate)

    def state_dict(self) -> dict:
        """``{"policy_average": theta_bar}``, or ``{}`` without averaging (theta is the actor's)."""
        return {"policy_average": self.module.state_dict()} if self.averaging else {}

    def load_state_dict(self, state: dict) -> None:
        if self.averaging:
            if "policy_average" not in state:
                raise KeyError("policy_average")  # a checkpoint of a run without averaging
            self.module.load_state_dict(state["policy_average"])


def step_schedulers(schedulers: list, decaying: bool) -> None:
    """Advance the LambdaLR schedulers; at constant rates only their step count (saved in checkpoints)."""
    for sched in schedulers:
        if decaying:
            sched.step()
        else:
            sched.last_epoch += 1


def resolve_device(device: str) -> torch.device:
    """``"cpu"``, ``"cuda"`` (an error without a GPU) or ``"auto"`` (CUDA when available)."""
    if device == "auto":
        return torch.device("cuda" if torch.cuda.is_available() else "cpu")
    if device == "cuda" and not torch.cuda.is_available():
        raise ValueError("device='cuda' but torch finds no CUDA GPU; use 'cpu' or 'auto'")
    return torch.device(device)


def mixed_precision(device: torch.device, precision: str) -> contextlib.AbstractContextManager:
    """The forward passes' context: ``torch.autocast`` to bfloat16 for ``precision="bfloat16"``, else none.

    Backward passes run outside it (autocast's rule; they follow the forward's dtypes)."""
    if precision == "bfloat16":
        return torch.autocast(device.type, dtype=torch.bfloat16)
    return contextlib.nullcontext()


class SoftActorCritic:
    """Networks, optimisers and the update of soft actor-critic.

    A variant (CTCO's learner, :class:`lyap_rl.algos.ctco.CTCOLearner`) overrides only what differs: its
    networks (:meth:`_build_networks`), temperatures and entropy targets (:meth:`_init_temperatures`), extra
    Polyak targets (:meth:`_extra_targets`), the soft Bellman target (:meth:`_soft_target`) and the actor and
    temperature losses (:meth:`_actor_losses`); the update's order of steps, the optimisers, the schedules,
    the policy average and the checkpoint are this class's.

    Parameters
    ----------
    obs_dim, ctrl_dim
        Observation and control sizes.
    duration_bounds
        ``(d_min, d_max)`` for an elastic agent (adds a duration head), or None.
    cfg
        Hyper-parameters.
    seed
        Seeds network initialisation and the policy's sampling noise.
    """

    #: the modules and optimisers a checkpoint holds, in its order
    _STATE: tuple[str, ...] = ("actor", "critic", "critic_target", "actor_opt", "critic_opt")
    #: the checkpoint's key of :attr:`log_temperature`
    _TEMPERATURE_KEY = "log_temperature"

    def __init__(self, obs_dim: int, ctrl_dim: int, duration_bounds: tuple[float, float] | None,
                 cfg: LearnerConfig, seed: int) -> None:
        self.cfg = cfg
        self.device = resolve_device(cfg.device)
        torch.manual_seed(seed)  # network initialisation draws from the global stream, in construction order
        self._build_networks(obs_dim, ctrl_dim, duration_bounds)
        self.critic_target = copy.deepcopy(self.critic).requires_grad_(False)
        self.auto_temperature = cfg.temperature == "auto"
        t0 = cfg.init_temperature if self.auto_temperature else float(cfg.temperature)
        self._init_temperatures(t0)
        # The temperature is a second parameter group of the actor's Adam: its loss uses log pi detached and
        # the actor loss uses the temperature detached, so one backward and one step give exactly the two
        # separate updates, at the cost of one optimiser call.
        groups = [{"params": list(self.actor.parameters()), "lr": cfg.actor_lr}]
        if self.auto_temperature:
            groups.append({"params": [self.log_temperature], "lr": cfg.temperature_lr})
        self.actor_opt = _adam(groups, cfg.actor_lr)
        self.critic_opt = _adam(self.critic.parameters(), cfg.critic_lr)
        self.generator = torch.Generator(device=self.device).manual_seed(seed + 1)
        from ..schedules import trainer_step_sizes

        steps = trainer_step_sizes(cfg)
        actor_factor = steps["actor"].factor(cfg.actor_lr)
        self.lr_schedulers = [
            torch.optim.lr_scheduler.LambdaLR(self.actor_opt, [actor_factor] + [_constant] * (len(groups) - 1)),
            torch.optim.lr_scheduler.LambdaLR(self.critic_opt, steps["critic"].factor(cfg.critic_lr)),
        ]
        # constant rates (the default): stepping LambdaLR would only rewrite the same lr every update
        self._decaying = cfg.lr_decay_power_actor > 0 or cfg.lr_decay_power_critic > 0
        self._critic_params = list(self.critic.parameters())
        # (target parameters, source parameters, Polyak rate) of every target network
        self._targets = [(list(self.critic_target.parameters()), self._critic_params, cfg.tau),
                         *self._extra_targets()]
        self.policy_average = PolicyAverage(self.actor, cfg.policy_average_rate)

    # -- what a variant overrides ----------------------------------------------------------------------------

    def _build_networks(self, obs_dim: int, ctrl_dim: int, duration_bounds: tuple[float, float] | None) -> None:
        """Set :attr:`actor` and :attr:`critic` (the critic's target is copied from it afterwards)."""
        self.actor = Actor(obs_dim, ctrl_dim, self.cfg.hidden, duration_bounds).to(self.device)
        self.critic = TwinCritic(obs_dim, self.actor.act_dim, self.cfg.hidden,
                                 layer_norm=self.cfg.critic_layer_norm).to(self.device)

    def _init_temperatures(self, t0: float) -> None:
        """Set :attr:`log_temperature` (learned if ``cfg.temperature == "auto"``) and the entropy target,
        ``-act_dim`` unless ``cfg.target_entropy`` is given."""
        self.log_temperature = torch.tensor(math.log(t0), device=self.device, requires_grad=self.auto_temperature)
        act_dim = self.actor.act_dim
        self.target_entropy = float(-act_dim if self.cfg.target_entropy is None else self.cfg.target_entropy)

    def _extra_targets(self) -> list[tuple[list, list, float]]:
        """Polyak targets besides the critic's: ``(target params, source params, rate)`` each (none here)."""
        return []

    def _soft_target(self, reward: torch.Tensor, gamma: torch.Tensor, terminated: torch.Tensor,
                     next_obs: torch.Tensor) -> torch.Tensor:
        """The critic's target ``r + gamma (1 - terminated) (min_j Q'_j(s', a') - T log pi(a'|s'))``,
        ``a' ~ pi(.|s')`` (:func:`soft_target`); called without gradients, inside :meth:`mixed`."""
        temp = self.log_temperature.detach().exp()
        next_a, next_logp = self.actor(next_obs, False, self.generator)
        q_next = self.critic_target(next_obs, next_a).min(0).values
        return soft_target(reward, gamma, terminated, q_next, next_logp, temp)

    def _actor_losses(self, obs: torch.Tensor, action: torch.Tensor
                      ) -> tuple[torch.Tensor, torch.Tensor | None, torch.Tensor]:
        """``(actor loss, temperature loss or None, entropy estimate)`` on a batch, the critic frozen:
        ``E[T log pi(a|s) - min_j Q_j(s, a)]`` with ``a`` reparameterised, ``-log T (log pi + H)``."""
        temp = self.log_temperature.detach().exp()
        with self.mixed():
            if self.cfg.policy_reg > 0:
                a, logp, gaussian = self.actor(obs, False, self.generator, return_gaussian=True)
            else:
                a, logp = self.actor(obs, False, self.generator)
            q_pi = self.critic(obs, a).min(0).values
        actor_loss = (temp * logp - q_pi).mean()
        if self.cfg.policy_reg > 0:
            actor_loss = actor_loss + gaussian_regulariser(*gaussian, self.cfg.policy_reg)
        logp_d = logp.detach()
        temp_loss = -(self.log_temperature * (logp_d + self.target_entropy)).mean() if self.auto_temperature else None
        return actor_loss, temp_loss, -logp_d.mean()

    # -- shared ------------------------------------------------------------------------------------------------

    @property
    def policy(self) -> torch.nn.Module:
        """The deployed (deterministic) policy's network: the parameter average, or the actor itself."""
        return self.policy_average.module

    @property
    def temperature(self) -> float:
        return float(self.log_temperature.detach().exp())

    def mixed(self) -> contextlib.AbstractContextManager:
        """Context of every forward pass: :func:`mixed_precision` for ``cfg.precision``."""
        return mixed_precision(self.device, self.cfg.precision)

    @torch.inference_mode()
    def q_value(self, obs: np.ndarray, action: np.ndarray) -> float:
        """``min_j Q_j(s, a)`` for one observation and normalised action (float32)."""
        t = lambda x: torch.as_tensor(x, dtype=torch.float32, device=self.device).unsqueeze(0)  # noqa: E731
        return float(self.critic(t(obs), t(action)).min(0).values[0])

    @torch.inference_mode()
    def act(self, obs: np.ndarray, deterministic: bool = False, network: torch.nn.Module | None = None) -> np.ndarray:
        """Normalised action in [-1, 1]^act_dim for one observation: sampled from the actor, or the
        deterministic action of :attr:`policy` (the deployed one); ``network`` acts instead of either
        (e.g. the actor's own deterministic action under a policy average).

        Always float32, whatever ``cfg.precision``: the policy is its float32 weights, bfloat16 only
        speeds up the batched training passes (for one row it is slower; docs/benchmarks.md)."""
        net = network if network is not None else self.policy if deterministic else self.actor
        a = net.sample(torch.as_tensor(obs, dtype=torch.float32, device=self.device).unsqueeze(0),
                       deterministic, self.generator)
        return a[0].cpu().numpy().astype(np.float64)

    def update(self, obs: torch.Tensor, action: torch.Tensor, reward: torch.Tensor, gamma: torch.Tensor,
               terminated: torch.Tensor, next_obs: torch.Tensor) -> torch.Tensor:
        """One gradient step of critic, actor and temperature, then the targets and the schedules.

        Returns
        -------
        torch.Tensor
            ``[critic_loss, actor_loss, temperature_loss, entropy_estimate, q_mean, td_abs]`` (detached):
            see :data:`LOSS_NAMES`.
        """
        with self.mixed():
            with torch.no_grad():
                y = self._soft_target(reward, gamma, terminated, next_obs)
            q = self.critic(obs, action)
        critic_loss = critic_loss_fn(q, y, self.cfg.critic_loss, self.cfg.huber_delta)
        diag = _diagnostics(q, y)
        self.critic_opt.zero_grad(set_to_none=True)
        critic_loss.backward()
        clip_gradients(self._critic_params, self.cfg.max_grad_norm)
        self.critic_opt.step()

        for p in self._critic_params:
            p.requires_grad_(False)
        actor_loss, temp_loss, entropy = self._actor_losses(obs, action)
        step_actor(self.actor_opt, actor_loss, temp_loss, self._critic_params, self.cfg.max_grad_norm)
        self.policy_average.step()
        with torch.no_grad():
            for targets, sources, tau in self._targets:
                torch._foreach_lerp_(targets, sources, tau)
        step_schedulers(self.lr_schedulers, self._decaying)
        if temp_loss is None:
            temp_loss = torch.zeros((), device=self.device)
        return torch.stack([critic_loss.detach(), actor_loss.detach(), temp_loss.detach(), entropy, *diag]).cpu()

    def state_dict(self) -> dict:
        state = {name: getattr(self, name).state_dict() for name in self._STATE}
        state[self._TEMPERATURE_KEY] = self.log_temperature.detach().clone()
        state["generator"] = self.generator.get_state()
        state["lr_schedulers"] = [s.state_dict() for s in self.lr_schedulers]
        return {**state, **self.policy_average.state_dict()}

    def load_state_dict(self, state: dict) -> None:
        for name in self._STATE:
            getattr(self, name).load_state_dict(state[name])
        self.policy_average.load_state_dict(state)
        with torch.no_grad():
            self.log_temperature.copy_(state[self._TEMPERATURE_KEY])
        self.generator.set_state(state["generator"])
        for sched, st in zip(self.lr_schedulers, state["lr_schedulers"]):
            sched.load_state_dict(st)
