"""Algorithm base: what differs between MOSEAC, SEAC and SAC is only the reward,
the discount, the duration handling and the schedules; the update is shared."""

from __future__ import annotations

from typing import Any, Mapping

import numpy as np
import torch

from .. import durations
from ..rewards import decision_discount
from ..buffer import ReplayBuffer
from ..config import LearnerConfig, SACConfig
from .sac_core import SoftActorCritic


class TrainedActor:
    """An agent acting with its trained actor's deterministic action instead of the deployed policy
    average (:attr:`~lyap_rl.config.LearnerConfig.policy_average_rate`), for :func:`lyap_rl.evaluate.evaluate`:
    the paired evaluation of ``TrainConfig.eval_actor``."""

    def __init__(self, agent: "Agent") -> None:
        self.agent = agent

    def act(self, obs: np.ndarray, deterministic: bool = True) -> np.ndarray:
        return self.agent.normalised_to_env(self.agent.learner.act(obs, deterministic, self.agent.learner.actor))


class Agent:
    """Soft actor-critic agent over (control, duration).

    Parameters
    ----------
    obs_dim, ctrl_dim
        Observation and control sizes.
    duration_bounds
        ``(d_min, d_max)`` (s) for an elastic agent; None for a fixed rate.
    config
        Algorithm configuration.
    seed
        Seeds network init, policy noise and batch sampling.
    fixed_duration
        Duration (s) of each decision in fixed-rate mode (for the per-second discount).
    """

    config_cls: type[LearnerConfig] = SACConfig
    elastic_only: bool | None = None  # True: needs duration bounds; False: fixed rate only; None: either

    def __init__(self, obs_dim: int, ctrl_dim: int, duration_bounds: tuple[float, float] | None,
                 config: LearnerConfig | None = None, seed: int = 0, fixed_duration: float | None = None) -> None:
        self.config = config if config is not None else self.config_cls()
        if not isinstance(self.config, self.config_cls):
            raise TypeError(f"config must be a {self.config_cls.__name__}, got {type(self.config).__name__}")
        if self.elastic_only and duration_bounds is None:
            raise ValueError(f"duration_bounds: {type(self).__name__} needs (d_min, d_max); use SAC for a fixed rate")
        if self.elastic_only is False and duration_bounds is not None:
            raise ValueError(f"duration_bounds: {type(self).__name__} runs at a fixed rate; pass None "
                             "(use MOSEAC/SEAC for elastic durations)")
        if duration_bounds is not None and not 0 < duration_bounds[0] < duration_bounds[1]:
            raise ValueError(f"duration_bounds must satisfy 0 < d_min < d_max, got {duration_bounds}")
        self.duration_bounds = duration_bounds
        self.fixed_duration = fixed_duration
        self.obs_dim, self.ctrl_dim = obs_dim, ctrl_dim
        self.learner = self._make_learner(obs_dim, ctrl_dim, duration_bounds, seed)
        self.act_dim = self.learner.actor.act_dim
        self.rng = np.random.default_rng(seed + 2)
        self.buffer = ReplayBuffer(self.config.buffer_size, obs_dim, self.act_dim)

    def _make_learner(self, obs_dim: int, ctrl_dim: int, duration_bounds, seed: int):
        """The networks and their update (the shared soft actor-critic; CTCO has its own)."""
        return SoftActorCritic(obs_dim, ctrl_dim, duration_bounds, self.config, seed)

    @classmethod
    def env_options(cls, config: LearnerConfig) -> dict[str, Any]:
        """Keyword arguments of :func:`lyap_rl.environments.make_env` this algorithm needs
        (a fixed rate, options); none by default."""
        return {}

    # -- acting ------------------------------------------------------------------
    @property
    def elastic(self) -> bool:
        return self.duration_bounds is not None

    def normalised_to_env(self, y: np.ndarray) -> np.ndarray:
        """Normalised action (duration last, in [-1, 1]) -> env action (duration in s)."""
        out = np.array(y, dtype=np.float64)
        if self.elastic:
            out[-1] = durations.to_seconds(out[-1], *self.duration_bounds)
        return out

    def duration_to_normalised(self, duration: float) -> float:
        return float(np.clip(durations.to_normalised(duration, *self.duration_bounds), -1.0, 1.0))

    def act(self, obs: np.ndarray, deterministic: bool = False) -> np.ndarray:
        """Env action for ``obs``: control in [-1, 1] (+ duration in seconds)."""
        return self.normalised_to_env(self.learner.act(obs, deterministic))

    def random_action(self) -> np.ndarray:
        """Uniform warm-up action (normalised), drawn from the agent's generator."""
        return self.rng.uniform(-1.0, 1.0, self.act_dim)

    # -- algorithm-specific hooks ------------------------------------------------
    def score(self, r_task: np.ndarray, duration: np.ndarray) -> np.ndarray:
        """Reward the algorithm optimises, from raw ingredients, under the current schedules."""
        return np.asarray(r_task, dtype=np.float64)

    def batch_reward(self, batch: dict[str, np.ndarray]) -> np.ndarray:
        return batch["reward"]

    def discount(self, duration: np.ndarray) -> np.ndarray:
        """Per-transition discount: ``gamma`` (per decision) or ``gamma ** (D / dt_ref)`` (per second)."""
        c = self.config
        return decision_discount(duration, gamma=c.gamma, mode=c.discount, dt_ref=c.dt_ref)

    def decision_reward(self, r_task: float, duration: float, info: Mapping[str, Any] | None) -> float:
        """Reward of one decision as scored at collection time (default: :meth:`score` of ``r_task``)."""
        return float(self.score(np.array([r_task]), np.array([duration]))[0])

    def updates_owed(self, duration: float) -> float:
        """Gradient updates owed for one decision of ``duration`` seconds: the update-to-data ratio."""
        return self.config.utd

    def on_episode_end(self, rewards: np.ndarray) -> dict[str, float]:
        """Hook at each episode end (``rewards``: the episode's scored rewards)."""
        return {}

    # -- learning ----------------------------------------------------------------
    def store(self, obs, action_normalised, duration, r_task, terminated, truncated, next_obs,
              info: Mapping[str, Any] | None = None) -> float:
        """Store one transition; returns its reward as scored now (``info``: the env's, for rewards that
        need more than ``r_task``)."""
        a = np.array(action_normalised, dtype=np.float64)
        if self.elastic:  # the executed duration, not the requested one
            a[-1] = self.duration_to_normalised(duration)
        reward = self.decision_reward(r_task, duration, info)
        self.buffer.add(obs=obs, action=a, duration=duration, r_task=r_task, reward=reward,
                        terminated=terminated, truncated=truncated, next_obs=next_obs)
        return reward

    def update(self) -> torch.Tensor:
        """Sample a batch and apply the shared soft actor-critic update."""
        b = self.buffer.sample(self.config.batch_size, self.rng)
        dev = self.learner.device
        t = lambda x: torch.as_tensor(x, dtype=torch.float32, device=dev)  # noqa: E731
        return self.learner.update(t(b["obs"]), t(b["action"]), t(self.batch_reward(b)), t(self.discount(b["duration"])),
                               t(b["terminated"]), t(b["next_obs"]))

    def schedule_state(self) -> dict[str, float]:
        """Current schedule values to log (alpha_m, alpha_eps, ...)."""
        return {}

    @property
    def sac(self):
        """Deprecated name of :attr:`learner` (the networks, optimisers and update: SAC's for MOSEAC, SEAC and SAC,
        CTCO's own for CTCO)."""
        import warnings

        warnings.warn("agent.sac is renamed agent.learner (it holds CTCO's learner too)", DeprecationWarning,
                      stacklevel=2)
        return self.learner

    def state_dict(self) -> dict[str, Any]:
        # "sac" is the checkpoint format's key for the learner's state (kept: existing checkpoints load)
        return {"sac": self.learner.state_dict(), "rng": self.rng.bit_generator.state, "buffer": self.buffer.state_dict()}

    def load_state_dict(self, state: dict[str, Any]) -> None:
        self.learner.load_state_dict(state["sac"])
        self.rng.bit_generator.state = state["rng"]
        self.buffer.load_state_dict(state["buffer"])
