"""Finite semi-MDPs with exact soft Q* under the MOSEAC reward.

An action is a pair (control a, duration D) with D from a finite set of whole
multiples of a time unit. Transitions ``P[s, a, d, s']``, task rewards
``r_task[s, a, d]``. Under MOSEAC the decision reward is
``R = alpha_m r_task (D_min / D) - alpha_eps(alpha_m)`` (the library's own
:func:`lyap_rl.rewards.moseac_reward`). The soft Bellman operator with
temperature ``T`` and per-action discount ``g[d]`` is

    (T Q)(s, a, d) = R(s, a, d) + g[d] sum_s' P(s' | s, a, d) V(s'),
    V(s) = T log sum_{a, d} exp(Q(s, a, d) / T),

with ``g[d] = gamma`` (per decision, the paper) or ``gamma ** D`` (per second,
D in time units). T is a sup-norm contraction with modulus ``max_d g[d]``
because the log-sum-exp is 1-Lipschitz in the sup norm; value iteration from
Q_0 therefore satisfies ``||Q_k - Q*|| <= g/(1-g) ||Q_k - Q_{k-1}||``.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
from scipy.special import logsumexp

from ..rewards import PAPER_EPS_COEF, decision_discount, moseac_reward

@dataclass
class FiniteSMDP:
    """A finite semi-MDP.

    Attributes
    ----------
    P : (S, A, K, S) array
        Transition probabilities (rows sum to 1).
    r_task : (S, A, K) array
        Task rewards.
    durations : (K,) array
        Durations in time units (> 0).
    """

    P: np.ndarray
    r_task: np.ndarray
    durations: np.ndarray

    def __post_init__(self) -> None:
        self.P = np.asarray(self.P, dtype=np.float64)
        self.r_task = np.asarray(self.r_task, dtype=np.float64)
        self.durations = np.asarray(self.durations, dtype=np.float64)
        S, A, K, S2 = self.P.shape
        if S != S2:
            raise ValueError(f"P must have shape (S, A, K, S), got {self.P.shape}")
        if self.r_task.shape != (S, A, K):
            raise ValueError(f"r_task must have shape {(S, A, K)}, got {self.r_task.shape}")
        if self.durations.shape != (K,) or np.any(self.durations <= 0):
            raise ValueError(f"durations must be {K} positive values, got {self.durations}")
        if np.any(self.P < 0) or not np.allclose(self.P.sum(-1), 1.0):
            raise ValueError("P: rows must be probability distributions")

    @property
    def shape(self) -> tuple[int, int, int]:
        return self.r_task.shape

    @property
    def d_min(self) -> float:
        return float(self.durations.min())

    @classmethod
    def random(cls, n_states: int, n_actions: int, durations=(1, 2, 3), seed: int = 0,
               concentration: float = 1.0) -> "FiniteSMDP":
        """Seeded random SMDP: Dirichlet transitions; task reward ``u(s, a) * D``, u ~ U(0, 1).

        Longer holds collect proportionally more task reward, as progress does in racing.
        """
        if n_states < 1 or n_actions < 1:
            raise ValueError(f"n_states and n_actions must be >= 1, got {n_states}, {n_actions}")
        rng = np.random.default_rng(seed)
        d = np.asarray(durations, dtype=np.float64)
        P = rng.dirichlet(np.full(n_states, concentration), size=(n_states, n_actions, len(d)))
        r = rng.uniform(0, 1, (n_states, n_actions))[:, :, None] * d[None, None, :]
        return cls(P, r, d)

    # -- MOSEAC quantities -------------------------------------------------------
    def reward(self, alpha_m: float, eps_coef: float = PAPER_EPS_COEF) -> np.ndarray:
        """MOSEAC decision rewards ``R(s, a, d)`` (the library's moseac_reward)."""
        d = np.broadcast_to(self.durations, self.r_task.shape)
        return moseac_reward(self.r_task, d, alpha_m=alpha_m, d_min=self.d_min, eps_coef=eps_coef)

    def discounts(self, gamma: float, discount: str = "per-decision") -> np.ndarray:
        """Per-duration discount ``g[d]`` (the library's :func:`~lyap_rl.rewards.decision_discount`,
        durations in time units)."""
        return decision_discount(self.durations, gamma=gamma, mode=discount)


def soft_value(q: np.ndarray, temperature: float) -> np.ndarray:
    """``V(s) = T log sum_{a,d} exp(Q(s,a,d)/T)``."""
    S = q.shape[0]
    return temperature * logsumexp(q.reshape(S, -1) / temperature, axis=1)


def soft_bellman(q: np.ndarray, reward: np.ndarray, P: np.ndarray, g: np.ndarray, temperature: float) -> np.ndarray:
    """One application of the soft Bellman operator."""
    v = soft_value(q, temperature)
    return reward + g[None, None, :] * (P @ v)


@dataclass
class SoftQStar:
    """Exact soft Q* of a finite SMDP.

    ``q`` is within ``error_bound`` of the fixed point in the sup norm
    (``g/(1-g) ||Q_k - Q_{k-1}||``).
    """

    q: np.ndarray
    error_bound: float
    iterations: int
    modulus: float

    def policy(self, temperature: float) -> np.ndarray:
        """Soft-optimal policy ``pi(a, d | s) = exp((Q - V) / T)``."""
        v = soft_value(self.q, temperature)
        return np.exp((self.q - v[:, None, None]) / temperature)


def soft_q_star(mdp: FiniteSMDP, *, alpha_m: float, temperature: float, gamma: float,
                discount: str = "per-decision", eps_coef: float = PAPER_EPS_COEF, tol: float = 1e-10,
                max_iter: int = 100_000, reward: np.ndarray | None = None) -> SoftQStar:
    """Soft value iteration to a certified sup-norm tolerance ``tol``.

    Parameters
    ----------
    mdp
        The semi-MDP.
    alpha_m, eps_coef
        MOSEAC reward parameters (ignored if ``reward`` is given).
    temperature
        Entropy temperature T > 0.
    gamma, discount
        Discount and its mode (``"per-decision"`` or ``"per-second"``).
    tol
        Target bound on ``||Q - Q*||_inf``.
    reward
        Optional explicit reward array overriding the MOSEAC reward.
    """
    if not temperature > 0:
        raise ValueError(f"temperature must be > 0, got {temperature}")
    if not tol > 0:
        raise ValueError(f"tol must be > 0, got {tol}")
    g = mdp.discounts(gamma, discount)
    mod = float(g.max())
    r = mdp.reward(alpha_m, eps_coef) if reward is None else np.asarray(reward, dtype=np.float64)
    q = np.zeros(mdp.shape)
    for it in range(1, max_iter + 1):
        q_new = soft_bellman(q, r, mdp.P, g, temperature)
        step = float(np.abs(q_new - q).max())
        q = q_new
        bound = mod / (1 - mod) * step
        if bound <= tol:
            return SoftQStar(q, bound, it, mod)
    raise RuntimeError(f"soft value iteration did not reach tol={tol} in {max_iter} iterations (bound {bound:.3g})")


def soft_policy_evaluation(mdp: FiniteSMDP, policy: np.ndarray, reward: np.ndarray, gamma: float,
                           temperature: float, discount: str = "per-decision") -> np.ndarray:
    """Exact soft Q of a fixed policy by one linear solve (independent of value iteration).

    ``Q = R + g P (sum_{a,d} pi (Q - T log pi))`` is linear in Q.
    """
    S, A, K = mdp.shape
    g = mdp.discounts(gamma, discount)
    pi = policy.reshape(S, A * K)
    ent = -temperature * np.sum(pi * np.log(np.maximum(pi, 1e-300)), axis=1)  # soft bonus per state
    # M maps Q (flattened, S*A*K) to the expected next-state soft value
    Pg = (mdp.P * g[None, None, :, None]).reshape(S * A * K, S)
    Mpi = np.zeros((S, S * A * K))
    for s in range(S):
        Mpi[s, s * A * K:(s + 1) * A * K] = pi[s]
    lhs = np.eye(S * A * K) - Pg @ Mpi
    rhs = reward.reshape(-1) + Pg @ ent
    return np.linalg.solve(lhs, rhs).reshape(S, A, K)
