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
            if self.alpha_m < self.alpha_max:
                self.alpha_m = min(self.alpha_m + self.psi, self.alpha_max)
                self.increases += 1
            self._rewards.clear()
        return self.alpha_m

    @property
    def max_increases(self) -> int:
        """Upper bound ``ceil((alpha_max - alpha_m0) / psi)`` on the number of increases."""
        return int(np.ceil((self.alpha_max - self.alpha_m0) / self.psi - 1e-12))

    def state_dict(self) -> dict:
        return {"alpha_m": self.alpha_m, "increases": self.increases, "rewards": list(self._rewards)}

    def load_state_dict(self, state: dict) -> None:
        self.alpha_m = float(state["alpha_m"])
        self.increases = int(state["increases"])
        self._rewards = deque(state["rewards"], maxlen=self.window)
