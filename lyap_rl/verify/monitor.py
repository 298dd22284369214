"""The paper's Lyapunov candidate along **real** MOSEAC training: a :class:`~lyap_rl.train.Trainer` callback.

On the finite-SMDP environment (:mod:`lyap_rl.verify.smdp_env`, env name ``"finite_smdp"``) the exact
soft Q* is known. After every ``every`` gradient updates the monitor evaluates the agent's critic
``Q_theta(s, a, k) = min_j Q_j(onehot(s), (u_a, D_k))`` on every state, every action's bin centre
``u_a`` and every duration ``k`` (the counting measure), and records

* ``V_moving = 1/2 alpha_m^2 + sum (Q_theta - Q*_{alpha_m})^2``: Q* recomputed at the current alpha_m
  (the optimum of the reward actually being learned);
* ``V_frozen = 1/2 alpha_m^2 + sum (Q_theta - Q*_{alpha_m0})^2``: Q* frozen at the initial alpha_m,
  as the paper's notation ``Q*(s, a, D)`` reads;
* ``sup_error = ||Q_theta - Q*_{alpha_m}||_inf``.

Each increase of ``V_moving`` between records is labelled with its cause: ``"alpha_m"`` when alpha_m
increased in between (the paper: V grows while alpha_m grows), else ``"learning"`` (a sampled
gradient step moved Q_theta away from Q*), and flagged ``at_cap`` when alpha_m was at alpha_max at
both records (where the paper says the system is stable).

Q* is the soft optimum of the discrete SMDP at temperature ``temperature`` (default: the agent's
temperature at the time of the record, its fixed one or the current automatic one). A continuous SAC maximises a differential entropy, not the discrete
one, so ``Q_theta`` approaches Q* only up to a term of order ``T |H| / (1 - gamma)``; use a small
fixed temperature for a close reference. The reward and discount are the agent's own
(:func:`~lyap_rl.rewards.moseac_reward` through :meth:`FiniteSMDP.reward`, and the agent's
discount mode; per-second needs ``dt_ref`` equal to the env's ``unit``).
"""

from __future__ import annotations

import math
from dataclasses import asdict, dataclass

import numpy as np
import torch

from ..train import Callback
from .smdp import soft_q_star
from .smdp_env import SMDPEnv, action_centres


@dataclass(frozen=True)
class LyapunovRecord:
    """One evaluation of the candidate."""

    updates: int
    decision: int
    alpha_m: float
    V_moving: float
    V_frozen: float
    sup_error: float
    sq_error: float


@dataclass(frozen=True)
class VIncrease:
    """A rise of ``V_moving`` between two consecutive records, with its cause."""

    updates: int  # at the later record
    V_before: float
    V_after: float
    alpha_m_before: float
    alpha_m_after: float
    cause: str  # "alpha_m" or "learning"
    at_cap: bool


class LyapunovMonitor(Callback):
    """Record V along training on the finite-SMDP env; pass it to ``Trainer.run(callbacks=[monitor])``.

    Parameters
    ----------
    env
        The environment the agent trains on (an :class:`SMDPEnv`; a fresh one from
        ``lyap_rl.environments.make_env("finite_smdp", **settings)`` with the run's settings).
    every
        Record after every ``every`` gradient updates.
    temperature
        Temperature of the reference soft Q*; None: the agent's temperature at each record.
    """

    def __init__(self, env: SMDPEnv, every: int = 50, temperature: float | None = None) -> None:
        env = getattr(env, "unwrapped", env)
        if not isinstance(env, SMDPEnv):
            raise ValueError(f"env must be the finite-SMDP environment (SMDPEnv), got {type(env).__name__}")
        if isinstance(every, bool) or not isinstance(every, int) or every < 1:
            raise ValueError(f"every must be an int >= 1, got {every!r}")
        self.env, self.every, self.temperature = env, every, temperature
        self.records: list[LyapunovRecord] = []
        self.alpha_max = math.inf  # the agent's, read at the first record
        self._qstar: dict[tuple[float, float], np.ndarray] = {}
        self._inputs: tuple[torch.Tensor, torch.Tensor] | None = None

    # -- the reference --------------------------------------------------------------------------------
    def q_star(self, agent, alpha_m: float) -> np.ndarray:
        """Exact soft Q* of the SMDP for the agent's reward at ``alpha_m`` (cached per alpha_m and temperature)."""
        c = agent.config
        temp = float(self.temperature if self.temperature is not None else agent.learner.temperature)
        key = (alpha_m, temp)
        if key not in self._qstar:
            if c.discount == "per-second" and not math.isclose(c.dt_ref, self.env.config.unit):
                raise ValueError(f"dt_ref={c.dt_ref} must equal the env's unit={self.env.config.unit} for the "
                                 "per-second discount to be the SMDP's gamma^k")
            self._qstar[key] = soft_q_star(self.env.mdp, alpha_m=alpha_m, temperature=temp, gamma=c.gamma,
                                           discount=c.discount, eps_coef=c.eps_coef, tol=1e-10).q
        return self._qstar[key]

    def q_theta(self, agent) -> np.ndarray:
        """The agent's critic on the grid, shape ``(S, A, K)`` (min over its twin critics)."""
        S, A, K = self.env.mdp.shape
        if self._inputs is None:
            obs = np.repeat(np.eye(S, dtype=np.float32), A * K, axis=0)
            d = self.env.durations
            y_d = [agent.duration_to_normalised(k * d.physics_dt) for k in range(1, K + 1)]
            act = np.array([[u, yd] for _ in range(S) for u in action_centres(A) for yd in y_d], np.float32)
            dev = agent.learner.device
            self._inputs = (torch.as_tensor(obs, device=dev), torch.as_tensor(act, device=dev))
        with torch.inference_mode():
            q = agent.learner.critic(*self._inputs).min(0).values
        return q.cpu().numpy().astype(np.float64).reshape(S, A, K)

    def measure(self, agent, updates: int = 0, decision: int = 0) -> LyapunovRecord:
        self.alpha_max = float(agent.alpha_m.alpha_max)
        a = float(agent.alpha_m.alpha_m)
        q = self.q_theta(agent)
        e = q - self.q_star(agent, a)
        e0 = q - self.q_star(agent, float(agent.alpha_m.alpha_m0))
        sq = float((e ** 2).sum())
        return LyapunovRecord(updates, decision, a, 0.5 * a * a + sq, 0.5 * a * a + float((e0 ** 2).sum()),
                              float(np.abs(e).max()), sq)

    # -- the callback ---------------------------------------------------------------------------------
    def on_update(self, agent, updates: int, decision: int) -> None:
        if not hasattr(agent, "alpha_m"):
            raise ValueError("LyapunovMonitor needs a MOSEAC agent (the candidate contains alpha_m)")
        if updates % self.every == 0:
            self.records.append(self.measure(agent, updates, decision))

    # -- summaries ------------------------------------------------------------------------------------
    def increases(self) -> list[VIncrease]:
        """Every rise of ``V_moving`` between consecutive records, labelled with its cause."""
        out = []
        for r0, r1 in zip(self.records, self.records[1:]):
            if r1.V_moving > r0.V_moving:
                out.append(VIncrease(r1.updates, r0.V_moving, r1.V_moving, r0.alpha_m, r1.alpha_m,
                                     "alpha_m" if r1.alpha_m > r0.alpha_m else "learning",
                                     min(r0.alpha_m, r1.alpha_m) >= self.alpha_max))
        return out

    def at_cap(self) -> list[VIncrease]:
        """Rises of V with alpha_m at alpha_max at both records: what "stable at alpha_max" excludes."""
        return [v for v in self.increases() if v.at_cap]

    def to_dict(self) -> dict:
        return {"records": [asdict(r) for r in self.records], "increases": [asdict(v) for v in self.increases()]}
