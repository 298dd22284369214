"""Schedules: the MOSEAC task-reward multiplier ``alpha_m`` and step sizes."""

from __future__ import annotations

import math
from collections import deque
from fractions import Fraction

import numpy as np


def trend_slope(values: np.ndarray) -> float:
    """Least-squares slope of ``values`` against their index 0..n-1.

    Computed on ``values / max|values|`` and scaled back, so finite values near the float64
    limit (1e308) give a slope of the right sign (possibly +-inf), never NaN from an overflowing mean.
    """
    y = np.asarray(values, dtype=np.float64)
    scale = float(np.max(np.abs(y))) if len(y) else 0.0
    if scale == 0.0 or not math.isfinite(scale):
        scale = 1.0
    y = y / scale
    x = np.arange(len(y), dtype=np.float64)
    xc = x - x.mean()
    with np.errstate(over="ignore"):
        return float(np.dot(xc, y - y.mean()) / np.dot(xc, xc) * scale)


def trend_sign(values) -> int:
    """Exact sign (-1, 0 or +1) of the least-squares slope of ``values`` against their index 0..n-1.

    The slope is ``sum_i (i - (n-1)/2) (y_i - ybar) / sum_i (i - (n-1)/2)^2``; its numerator equals
    ``sum_i (2i - (n-1)) y_i / 2`` because the weights sum to zero. Every float is an exact rational,
    so that sum is evaluated in :class:`fractions.Fraction` with no rounding: a window whose exact
    slope is 0 (``[0.1, 0.3, 0.3, 0.1]``) gives 0, and a tiny negative slope (``[1.1558e-232, 1, 0]``,
    whose float slope underflows to 0) gives -1. :func:`trend_slope` gives the magnitude in floats.
    """
    y = [float(v) for v in values]
    if not all(math.isfinite(v) for v in y):
        raise ValueError(f"values must be finite, got {y!r}")
    n = len(y)
    total = sum((Fraction(2 * i - (n - 1)) * Fraction(v) for i, v in enumerate(y)), Fraction(0))
    return (total > 0) - (total < 0)


class AlphaMSchedule:
    """MOSEAC's ``alpha_m``: grows by ``psi`` when the reward trend falls, capped.

    At each episode end the episode's mean reward enters a window of the last
    ``window`` values (no zero padding). Once the window is full, if the
    least-squares slope of the window is negative (its sign decided exactly, in rational
    arithmetic, by :func:`trend_sign`: a zero slope never raises alpha_m),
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
        from .config import check_range  # (config imports this module's users, not this module)

        check_range("alpha_m0", alpha_m0, gt=0)
        check_range("psi", psi, gt=0)  # finite: psi = inf would jump to the cap in one step
        # finite: with alpha_max = inf the cap test is meaningless
        check_range("alpha_max", alpha_max, ge=alpha_m0, bound_of="alpha_m0")
        if isinstance(window, bool) or not isinstance(window, (int, np.integer)) or window < 2:
            raise ValueError(f"window must be an integer >= 2, got {window!r}")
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
        if len(self._rewards) == self.window and trend_sign(self._rewards) < 0:
            if self.alpha_m < self._cap_threshold:
                self.increases += 1
                # from the count, not by accumulation: repeated += psi drifts below alpha_max in
                # floating point (1 + 900 * 0.01 summed 900 times is 9.99999999999998) and would
                # allow one increase more than ceil((alpha_max - alpha_m0) / psi)
                self.alpha_m = self._alpha_after(self.increases)
            self._rewards.clear()
        return self.alpha_m

    @property
    def _cap_threshold(self) -> float:
        """alpha_m at or above this counts as capped (absorbs floating-point noise of 1e-12 relative)."""
        return self.alpha_max - 1e-12 * max(1.0, abs(self.alpha_max))

    @property
    def max_increases(self) -> int:
        """Number of increases that reach the cap: ``ceil((alpha_max - tol - alpha_m0) / psi)``,
        at most ``ceil((alpha_max - alpha_m0) / psi)``; exact rational arithmetic (no overflow)."""
        ratio = (Fraction(self._cap_threshold) - Fraction(self.alpha_m0)) / Fraction(self.psi)
        return max(0, math.ceil(ratio))

    def _alpha_after(self, increases: int) -> float:
        a = self.alpha_m0 + increases * self.psi
        return self.alpha_max if a >= self._cap_threshold else a

    def state_dict(self) -> dict:
        return {"alpha_m": self.alpha_m, "increases": self.increases, "rewards": list(self._rewards)}

    def load_state_dict(self, state: dict) -> None:
        """Restore; refuses a state this schedule cannot reach (alpha_m off its increase count, out of
        [alpha_m0, alpha_max], too many increases, a window longer than ``window`` or not finite)."""
        alpha_m, k, rewards = float(state["alpha_m"]), state["increases"], list(state["rewards"])
        if isinstance(k, bool) or not isinstance(k, (int, np.integer)) or not 0 <= k <= self.max_increases:
            raise ValueError(f"increases must be an integer in [0, {self.max_increases}], got {k!r}")
        if not self.alpha_m0 <= alpha_m <= self.alpha_max or alpha_m != self._alpha_after(int(k)):
            raise ValueError(f"alpha_m = {alpha_m!r} does not follow from {k} increases of psi = {self.psi} from "
                             f"alpha_m0 = {self.alpha_m0} capped at alpha_max = {self.alpha_max}")
        if len(rewards) > self.window or not all(math.isfinite(float(r)) for r in rewards):
            raise ValueError(f"rewards must be at most window = {self.window} finite values, got {len(rewards)}")
        self.alpha_m, self.increases = alpha_m, int(k)
        self._rewards = deque((float(r) for r in rewards), maxlen=self.window)


# -- step-size schedules ----------------------------------------------------------
# Each maps the update index k = 0, 1, 2, ... to a step size a_k > 0. The
# Robbins-Monro conditions are sum_k a_k = inf and sum_k a_k^2 < inf;
# lyap_rl.verify.check_robbins_monro gives exact verdicts for these families.


class StepSize:
    """Base class of step-size schedules ``k -> a_k``.

    Subclasses check their parameters in :meth:`validate`, which the constructor calls and which
    :func:`lyap_rl.verify.check_robbins_monro` calls again at check time, so a parameter changed after
    construction is judged as it is then, not as it was built.
    """

    def __call__(self, k: int) -> float:
        raise NotImplementedError

    def validate(self) -> None:
        """Raise ValueError naming the first parameter outside its allowed range."""

    def factor(self, base: float):
        """``k -> a_k / base``: a multiplier for ``torch.optim.lr_scheduler.LambdaLR``."""
        return lambda k: self(k) / base


def _number(name: str, v, rule: str) -> float:
    if isinstance(v, bool) or not isinstance(v, (int, float, np.floating, np.integer)) or math.isnan(v):
        raise ValueError(f"{name} must be {rule}, got {v!r}")
    return float(v)


def _positive(name: str, v) -> None:
    if not (_number(name, v, "> 0") > 0 and math.isfinite(v)):
        raise ValueError(f"{name} must be > 0{'' if v <= 0 else ' and finite'}, got {v!r}")


def _in_range(name: str, v, lo: str, hi: str, lo_open: bool, lo_val: float, hi_val: float) -> None:
    rule = f"in {'(' if lo_open else '['}{lo}, {hi}]"
    x = _number(name, v, rule)
    if not ((lo_val < x if lo_open else lo_val <= x) and x <= hi_val):
        raise ValueError(f"{name} must be {rule}, got {v!r}")


def _count(name: str, v, least: int) -> None:
    if isinstance(v, bool) or not isinstance(v, (int, np.integer)) or v < least:
        raise ValueError(f"{name} must be an integer >= {least}, got {v!r}")


class Constant(StepSize):
    """``a_k = a`` (every Adam setup in public SAC code)."""

    def __init__(self, a: float) -> None:
        _positive("a", a)
        self.a = float(a)

    def validate(self) -> None:
        _positive("a", self.a)

    def __call__(self, k: int) -> float:
        return self.a


class PowerDecay(StepSize):
    """``a_k = c / (k + k0)^p``; Robbins-Monro exactly when ``1/2 < p <= 1``."""

    def __init__(self, c: float, p: float, k0: float = 1.0) -> None:
        self.c, self.p, self.k0 = c, p, k0
        self.validate()
        self.c, self.p, self.k0 = float(c), float(p), float(k0)

    def validate(self) -> None:
        _positive("c", self.c)
        if not (_number("p", self.p, ">= 0") >= 0 and math.isfinite(self.p)):
            raise ValueError(f"p must be >= 0{' and finite' if self.p > 0 else ''}, got {self.p!r}")
        _positive("k0", self.k0)

    def __call__(self, k: int) -> float:
        return self.c / (k + self.k0) ** self.p


class Exponential(StepSize):
    """``a_k = a0 r^k`` with ``0 < r <= 1`` (summable for r < 1: not Robbins-Monro)."""

    def __init__(self, a0: float, r: float) -> None:
        self.a0, self.r = a0, r
        self.validate()
        self.a0, self.r = float(a0), float(r)

    def validate(self) -> None:
        _positive("a0", self.a0)
        _in_range("r", self.r, "0", "1", True, 0.0, 1.0)

    def __call__(self, k: int) -> float:
        return self.a0 * self.r**k


class StepDecay(StepSize):
    """``a_k = a0 gamma^floor(k / every)`` (torch's StepLR)."""

    def __init__(self, a0: float, gamma: float, every: int) -> None:
        if isinstance(every, float) and every.is_integer():
            every = int(every)
        self.a0, self.gamma, self.every = a0, gamma, every
        self.validate()
        self.a0, self.gamma, self.every = float(a0), float(gamma), int(every)

    def validate(self) -> None:
        _positive("a0", self.a0)
        _in_range("gamma", self.gamma, "0", "1", True, 0.0, 1.0)
        _count("every", self.every, 1)

    def __call__(self, k: int) -> float:
        return self.a0 * self.gamma ** (k // self.every)


class Cosine(StepSize):
    """Cosine annealing from ``a0`` to ``a_min`` over ``T`` steps, then ``a_min``."""

    def __init__(self, a0: float, T: int, a_min: float = 0.0) -> None:
        if isinstance(T, float) and T.is_integer():
            T = int(T)
        self.a0, self.T, self.a_min = a0, T, a_min
        self.validate()
        self.a0, self.T, self.a_min = float(a0), int(T), float(a_min)

    def validate(self) -> None:
        _positive("a0", self.a0)
        _count("T", self.T, 1)
        _in_range("a_min", self.a_min, "0", "a0", False, 0.0, self.a0)

    def __call__(self, k: int) -> float:
        if k >= self.T:
            return self.a_min
        return self.a_min + 0.5 * (self.a0 - self.a_min) * (1 + np.cos(np.pi * k / self.T))


class LinearDecay(StepSize):
    """Linear decay from ``a0`` to ``a_end`` over ``T`` steps, then ``a_end`` (SB3's linear schedule)."""

    def __init__(self, a0: float, T: int, a_end: float = 0.0) -> None:
        if isinstance(T, float) and T.is_integer():
            T = int(T)
        self.a0, self.T, self.a_end = a0, T, a_end
        self.validate()
        self.a0, self.T, self.a_end = float(a0), int(T), float(a_end)

    def validate(self) -> None:
        _positive("a0", self.a0)
        _count("T", self.T, 1)
        _in_range("a_end", self.a_end, "0", "a0", False, 0.0, self.a0)

    def __call__(self, k: int) -> float:
        return self.a_end if k >= self.T else self.a0 + (self.a_end - self.a0) * k / self.T


class Piecewise(StepSize):
    """``pieces[i]`` for ``k < boundaries[i]``; the last piece for all later k (index shifted to start at 0).

    A piece may be any callable ``k -> a_k``; only the library's families get closed-form verdicts.
    """

    def __init__(self, pieces: list[StepSize], boundaries: list[int]) -> None:
        self.pieces, self.boundaries = list(pieces), list(boundaries)
        self.validate()
        self.boundaries = [int(b) for b in boundaries]

    def validate(self) -> None:
        if len(self.pieces) != len(self.boundaries) + 1:
            raise ValueError("pieces must have one more entry than boundaries")
        if not all(callable(p) for p in self.pieces):
            raise ValueError("pieces must be callables k -> a_k")
        b = self.boundaries
        if any(isinstance(x, bool) or not isinstance(x, (int, np.integer)) for x in b) or \
                any(b2 <= b1 for b1, b2 in zip(b, b[1:])) or (b and b[0] < 1):
            raise ValueError(f"boundaries must be increasing positive integers, got {b}")

    def spans(self) -> list[tuple[int, int | None]]:
        """``(start, end)`` of each piece's index range (``end`` None for the last, unbounded one)."""
        starts = [0, *self.boundaries]
        return list(zip(starts, [*self.boundaries, None]))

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
