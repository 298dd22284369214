"""Schedules: the MOSEAC task-reward multiplier ``alpha_m`` and step sizes."""

from __future__ import annotations

from collections import deque

import numpy as np


def trend_slope(values: np.ndarray) -> float:
    """Least-squares slope of ``values`` against their index 0..n-1."""
    y = np.asarray(values, dtype=np.float64)
    x = np.arange(len(y), dtype=np.float64)
    xc = x - x.mean()
    return float(np.dot(xc, y - y.mean()) / np.dot(xc, xc))


class AlphaMSchedule:
    """MOSEAC's ``alpha_m``: grows by ``psi`` when the reward trend falls, capped.

    At each episode end the episode's mean reward enters a window of the last
    ``window`` values (no zero padding). Once the window is full, if the
    least-squares slope of the window is negative,
    ``alpha_m <- min(alpha_m + psi, alpha_max)`` and the window is cleared
    (re-record under the new multiplier). Hence ``alpha_m`` is non-decreasing,
    stays in ``[alpha_m0, alpha_max]`` and increases at most
    ``ceil((alpha_max - alpha_m0) / psi)`` times.

    Parameters
    ----------
    alpha_m0 : float
        Initial value (> 0).
    psi : float
        Increment (> 0). Reference code: 1e-4.
    alpha_max : float
        Cap (>= alpha_m0). Reference code: 10 (Trackmania), 3 (Limo).
    window : int
        Trend window W (>= 2). Reference code: 20.
    """

    def __init__(self, alpha_m0: float = 1.0, psi: float = 1e-4, alpha_max: float = 10.0, window: int = 20) -> None:
        if not alpha_m0 > 0:
            raise ValueError(f"alpha_m0 must be > 0, got {alpha_m0}")
        if not psi > 0:
            raise ValueError(f"psi must be > 0, got {psi}")
        if not alpha_max >= alpha_m0:
            raise ValueError(f"alpha_max must be >= alpha_m0 = {alpha_m0}, got {alpha_max}")
        if int(window) != window or window < 2:
            raise ValueError(f"window must be an integer >= 2, got {window}")
        self.alpha_m0 = float(alpha_m0)
        self.psi = float(psi)
        self.alpha_max = float(alpha_max)
        self.window = int(window)
        self.alpha_m = float(alpha_m0)
        self.increases = 0
        self._rewards: deque[float] = deque(maxlen=self.window)

    def observe_episode(self, mean_reward: float) -> float:
        """Record one episode's mean reward; return the (possibly raised) ``alpha_m``."""
        if not np.isfinite(mean_reward):
            raise ValueError(f"mean_reward must be finite, got {mean_reward}")
        self._rewards.append(float(mean_reward))
        if len(self._rewards) == self.window and trend_slope(np.array(self._rewards)) < 0:
            if self.alpha_m < self._cap_threshold:
                self.increases += 1
                # from the count, not by accumulation: repeated += psi drifts below alpha_max in
                # floating point (1 + 900 * 0.01 summed 900 times is 9.99999999999998) and would
                # allow one increase more than ceil((alpha_max - alpha_m0) / psi)
                a = self.alpha_m0 + self.increases * self.psi
                self.alpha_m = self.alpha_max if a >= self._cap_threshold else a
            self._rewards.clear()
        return self.alpha_m

    @property
    def _cap_threshold(self) -> float:
        """alpha_m at or above this counts as capped (absorbs floating-point noise of 1e-12 relative)."""
        return self.alpha_max - 1e-12 * max(1.0, abs(self.alpha_max))

    @property
    def max_increases(self) -> int:
        """Number of increases that reach the cap: ``ceil((alpha_max - tol - alpha_m0) / psi)``,
        at most ``ceil((alpha_max - alpha_m0) / psi)``."""
        return max(0, int(np.ceil((self._cap_threshold - self.alpha_m0) / self.psi)))

    def state_dict(self) -> dict:
        return {"alpha_m": self.alpha_m, "increases": self.increases, "rewards": list(self._rewards)}

    def load_state_dict(self, state: dict) -> None:
        self.alpha_m = float(state["alpha_m"])
        self.increases = int(state["increases"])
        self._rewards = deque(state["rewards"], maxlen=self.window)


# -- step-size schedules ----------------------------------------------------------
# Each maps the update index k = 0, 1, 2, ... to a step size a_k > 0. The
# Robbins-Monro conditions are sum_k a_k = inf and sum_k a_k^2 < inf;
# lyap_rl.verify.check_robbins_monro gives exact verdicts for these families.


class StepSize:
    """Base class of step-size schedules ``k -> a_k``."""

    def __call__(self, k: int) -> float:
        raise NotImplementedError

    def factor(self, base: float):
        """``k -> a_k / base``: a multiplier for ``torch.optim.lr_scheduler.LambdaLR``."""
        return lambda k: self(k) / base


class Constant(StepSize):
    """``a_k = a`` (every Adam setup in public SAC code)."""

    def __init__(self, a: float) -> None:
        if not a > 0:
            raise ValueError(f"a must be > 0, got {a}")
        self.a = float(a)

    def __call__(self, k: int) -> float:
        return self.a


class PowerDecay(StepSize):
    """``a_k = c / (k + k0)^p``; Robbins-Monro exactly when ``1/2 < p <= 1``."""

    def __init__(self, c: float, p: float, k0: float = 1.0) -> None:
        if not c > 0:
            raise ValueError(f"c must be > 0, got {c}")
        if not p >= 0:
            raise ValueError(f"p must be >= 0, got {p}")
        if not k0 > 0:
            raise ValueError(f"k0 must be > 0, got {k0}")
        self.c, self.p, self.k0 = float(c), float(p), float(k0)

    def __call__(self, k: int) -> float:
        return self.c / (k + self.k0) ** self.p


class Exponential(StepSize):
    """``a_k = a0 r^k`` with ``0 < r <= 1`` (summable for r < 1: not Robbins-Monro)."""

    def __init__(self, a0: float, r: float) -> None:
        if not a0 > 0:
            raise ValueError(f"a0 must be > 0, got {a0}")
        if not 0 < r <= 1:
            raise ValueError(f"r must be in (0, 1], got {r}")
        self.a0, self.r = float(a0), float(r)

    def __call__(self, k: int) -> float:
        return self.a0 * self.r**k


class StepDecay(StepSize):
    """``a_k = a0 gamma^floor(k / every)`` (torch's StepLR)."""

    def __init__(self, a0: float, gamma: float, every: int) -> None:
        if not a0 > 0:
            raise ValueError(f"a0 must be > 0, got {a0}")
        if not 0 < gamma <= 1:
            raise ValueError(f"gamma must be in (0, 1], got {gamma}")
        if int(every) != every or every < 1:
            raise ValueError(f"every must be an integer >= 1, got {every}")
        self.a0, self.gamma, self.every = float(a0), float(gamma), int(every)

    def __call__(self, k: int) -> float:
        return self.a0 * self.gamma ** (k // self.every)


class Cosine(StepSize):
    """Cosine annealing from ``a0`` to ``a_min`` over ``T`` steps, then ``a_min``."""

    def __init__(self, a0: float, T: int, a_min: float = 0.0) -> None:
        if not a0 > 0:
            raise ValueError(f"a0 must be > 0, got {a0}")
        if int(T) != T or T < 1:
            raise ValueError(f"T must be an integer >= 1, got {T}")
        if not 0 <= a_min <= a0:
            raise ValueError(f"a_min must be in [0, a0], got {a_min}")
        self.a0, self.T, self.a_min = float(a0), int(T), float(a_min)

    def __call__(self, k: int) -> float:
        if k >= self.T:
            return self.a_min
        return self.a_min + 0.5 * (self.a0 - self.a_min) * (1 + np.cos(np.pi * k / self.T))


class LinearDecay(StepSize):
    """Linear decay from ``a0`` to ``a_end`` over ``T`` steps, then ``a_end`` (SB3's linear schedule)."""

    def __init__(self, a0: float, T: int, a_end: float = 0.0) -> None:
        if not a0 > 0:
            raise ValueError(f"a0 must be > 0, got {a0}")
        if int(T) != T or T < 1:
            raise ValueError(f"T must be an integer >= 1, got {T}")
        if not 0 <= a_end <= a0:
            raise ValueError(f"a_end must be in [0, a0], got {a_end}")
        self.a0, self.T, self.a_end = float(a0), int(T), float(a_end)

    def __call__(self, k: int) -> float:
        return self.a_end if k >= self.T else self.a0 + (self.a_end - self.a0) * k / self.T


class Piecewise(StepSize):
    """``pieces[i]`` for ``k < boundaries[i]``; the last piece for all later k (index shifted to start at 0)."""

    def __init__(self, pieces: list[StepSize], boundaries: list[int]) -> None:
        if len(pieces) != len(boundaries) + 1:
            raise ValueError("pieces must have one more entry than boundaries")
        if any(b2 <= b1 for b1, b2 in zip(boundaries, boundaries[1:])) or (boundaries and boundaries[0] < 1):
            raise ValueError(f"boundaries must be increasing positive integers, got {boundaries}")
        self.pieces, self.boundaries = list(pieces), [int(b) for b in boundaries]

    def __call__(self, k: int) -> float:
        start = 0
        for piece, b in zip(self.pieces, self.boundaries):
            if k < b:
                return piece(k - start)
            start = b
        return self.pieces[-1](k - start)


def trainer_step_sizes(config) -> dict[str, StepSize]:
    """The actor and critic step-size schedules a :class:`~lyap_rl.config.SACConfig` trains with.

    With ``lr_decay_power_* = 0`` (default) the learning rate is constant;
    otherwise ``lr_k = lr (k0 / (k + k0))^p`` (a :class:`PowerDecay`).
    """

    def make(lr: float, p: float) -> StepSize:
        if p == 0:
            return Constant(lr)
        k0 = config.lr_decay_k0
        return PowerDecay(lr * k0**p, p, k0)

    return {"actor": make(config.actor_lr, config.lr_decay_power_actor),
            "critic": make(config.critic_lr, config.lr_decay_power_critic)}
