"""The affine map between a normalised duration y in [-1, 1] and seconds D in [d_min, d_max].

``D = d_min + (d_max - d_min) (y + 1) / 2``. Works on floats, numpy arrays and torch tensors,
so the actor, the agents and the Gymnasium adapter share one definition.
"""

from __future__ import annotations


def to_seconds(y, d_min: float, d_max: float):
    """Normalised duration ``y`` in [-1, 1] -> seconds."""
    return d_min + (d_max - d_min) * (y + 1.0) * 0.5


def to_normalised(duration, d_min: float, d_max: float):
    """Seconds -> normalised duration in [-1, 1] (no clipping)."""
    return (duration - d_min) / (d_max - d_min) * 2.0 - 1.0
