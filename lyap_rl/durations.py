"""Durations, the core of the agent-environment contract (no simulator needed).

* :class:`DurationSpec`: the admissible hold durations of an environment, quantised to
  its time step; every environment exposes one as ``env.unwrapped.durations``.
* The affine map between a normalised duration y in [-1, 1] and seconds D in
  [d_min, d_max], ``D = d_min + (d_max - d_min) (y + 1) / 2``. It works on floats, numpy
  arrays and torch tensors, so the actor, the agents and the Gymnasium adapter share one
  definition.

The rest of the contract is in ``info``: ``info["duration"]`` (executed seconds),
``info["sim_time"]`` and ``info["success"]`` (the episode reached its goal; for racing,
the lap), read by :func:`lyap_rl.evaluate.episode_outcome`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class DurationSpec:
    """Admissible hold durations.

    Parameters
    ----------
    d_min, d_max : float
        Bounds of D in seconds; both must be whole multiples of ``physics_dt``.
    physics_dt : float
        The simulator's timestep in seconds.
    fixed_duration : float or None
        If set, the duration is fixed to this value and is not part of the action
        (fixed-rate mode, e.g. ``1/20`` for the 20 Hz SAC baseline).
    """

    d_min: float
    d_max: float
    physics_dt: float
    fixed_duration: float | None = None

    def __post_init__(self) -> None:
        for name in ("d_min", "d_max", "physics_dt") + (("fixed_duration",) if self.fixed_duration is not None else ()):
            v = getattr(self, name)
            if isinstance(v, bool) or not isinstance(v, (int, float)) or not math.isfinite(v):
                raise ValueError(f"{name} must be a finite number of seconds, got {v!r}")
        if not self.physics_dt > 0:
            raise ValueError(f"physics_dt must be > 0, got {self.physics_dt}")
        if not 0 < self.d_min < self.d_max:
            raise ValueError(f"need 0 < d_min < d_max, got d_min={self.d_min}, d_max={self.d_max}")
        for name in ("d_min", "d_max") + (("fixed_duration",) if self.fixed_duration is not None else ()):
            v = getattr(self, name)
            ratio = v / self.physics_dt
            if abs(ratio - round(ratio)) > 1e-6 * max(1.0, ratio) or round(ratio) < 1:
                raise ValueError(
                    f"{name}={v} must be a whole multiple (>= 1) of physics_dt={self.physics_dt} (ratio {ratio:.6f})"
                )
        if self.fixed_duration is not None and not self.d_min - 1e-12 <= self.fixed_duration <= self.d_max + 1e-12:
            raise ValueError(f"fixed_duration={self.fixed_duration} must lie in [d_min, d_max] = [{self.d_min}, {self.d_max}]")

    @property
    def n_min(self) -> int:
        return int(round(self.d_min / self.physics_dt))

    @property
    def n_max(self) -> int:
        return int(round(self.d_max / self.physics_dt))

    def quantise(self, duration: float) -> tuple[int, float]:
        """Physics steps and executed duration for a requested ``duration``.

        ``n = clip(round(D / dt), n_min, n_max)``; the executed duration is ``n dt``.
        """
        if self.fixed_duration is not None:
            n = int(round(self.fixed_duration / self.physics_dt))
        else:
            if not math.isfinite(duration):
                raise ValueError(f"duration must be finite, got {duration}")
            n = int(np.clip(round(duration / self.physics_dt), self.n_min, self.n_max))
        return n, n * self.physics_dt



def to_seconds(y, d_min: float, d_max: float):
    """Normalised duration ``y`` in [-1, 1] -> seconds."""
    return d_min + (d_max - d_min) * (y + 1.0) * 0.5


def to_normalised(duration, d_min: float, d_max: float):
    """Seconds -> normalised duration in [-1, 1] (no clipping)."""
    return (duration - d_min) / (d_max - d_min) * 2.0 - 1.0


DURATION_ACTIONS = ("seconds", "normalised")


def action_bounds(spec: DurationSpec, n_ctrl: int, duration_action: str) -> tuple[np.ndarray, np.ndarray]:
    """Bounds of a simple elastic environment's action: ``n_ctrl`` controls in [-1, 1], then (elastic only)
    the duration, in seconds (``"seconds"``) or in [-1, 1] (``"normalised"``)."""
    if duration_action not in DURATION_ACTIONS:
        raise ValueError(f"duration_action must be 'seconds' or 'normalised', got {duration_action!r}")
    elastic = spec.fixed_duration is None
    normalised = duration_action == "normalised"
    lo = [-1.0] * n_ctrl + ([-1.0 if normalised else spec.d_min] if elastic else [])
    hi = [1.0] * n_ctrl + ([1.0 if normalised else spec.d_max] if elastic else [])
    return np.array(lo, np.float32), np.array(hi, np.float32)


def parse_action(action, shape: tuple[int, ...], spec: DurationSpec,
                 duration_action: str) -> tuple[np.ndarray, float | None, int, float]:
    """Check an action against ``shape`` (one-line errors) and read its duration.

    Returns ``(a, requested, n, d)``: the action as float64, the requested duration in seconds (None at a
    fixed rate), and the executed one as ``n`` time steps of ``d`` seconds in all (:meth:`DurationSpec.quantise`).
    """
    a = np.asarray(action, dtype=np.float64)
    if a.shape != shape:
        raise ValueError(f"action must have shape {shape}, got {a.shape}")
    if not np.all(np.isfinite(a)):
        raise ValueError(f"action must be finite, got {a}")
    requested = None
    if spec.fixed_duration is None:
        requested = float(a[-1])
        if duration_action == "normalised":
            requested = float(to_seconds(requested, spec.d_min, spec.d_max))
    n, d = spec.quantise(0.0 if requested is None else requested)
    return a, requested, n, d
