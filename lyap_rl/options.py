"""Options: a decision that is a time-varying control over its hold (CTCO's low-level controller).

An option is a parameter vector ``z`` in [-1, 1]^z_dim and a duration ``D``. Over the hold the
control is evaluated at control substeps of ``substep`` physics steps: segment ``k`` starts at
``t_k`` and applies ``a(t_k) = phi(t_k / D)^T W`` (kind ``"rbf"``; ``W`` is ``z`` scaled to the
control bounds and reshaped to ``(ctrl_dim, n_basis)``, ``phi`` are :func:`rbf_features`)
or the constant ``W`` (kind ``"hold"``, ``z_dim = ctrl_dim``, FiGAR-like). Because the features
sum to 1, the RBF control is a convex combination of in-bounds weights and stays in bounds.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from .configbase import ConfigBase, check_range

OPTION_KINDS = ("rbf", "hold")


def rbf_features(tau, n: int) -> np.ndarray:
    """Normalised Gaussian radial basis features of CTCO's option controller.

    ``phi_i(tau) = exp(-(tau - c_i)^2 / (2 h)) / sum_j exp(-(tau - c_j)^2 / (2 h))`` with centres
    ``c = linspace(-0.5/n, 1 + 0.5/n, n)`` and ``h = 0.5 ((1 + 1/n) / n)^2`` (Karimi et al. 2023,
    eqs. 7-8, as in their code); ``tau = t / D`` is the fraction of the hold elapsed.

    Parameters
    ----------
    tau
        Phases, shape ``(T,)`` (any real values; the option uses [0, 1)).
    n
        Number of basis functions, >= 1.

    Returns
    -------
    numpy.ndarray
        Shape ``(T, n)``; every row sums to 1.
    """
    if isinstance(n, bool) or not isinstance(n, (int, np.integer)) or n < 1:
        raise ValueError(f"n must be an integer >= 1, got {n!r}")
    t = np.asarray(tau, dtype=np.float64)
    if t.ndim != 1 or not np.all(np.isfinite(t)):
        raise ValueError(f"tau must be a finite 1-D array, got shape {t.shape}")
    c = np.linspace(-0.5 / n, 1 + 0.5 / n, n)
    h = 0.5 * ((1 + 1 / n) / n) ** 2
    logits = -((t[:, None] - c[None, :]) ** 2) / (2 * h)
    w = np.exp(logits - logits.max(axis=1, keepdims=True))  # shifted: the ratio is unchanged, no underflow
    return w / w.sum(axis=1, keepdims=True)


@dataclass(frozen=True)
class OptionSpec(ConfigBase):
    """How an option's parameters become controls.

    Parameters
    ----------
    kind : str
        ``"rbf"`` (default) or ``"hold"``.
    n_basis : int
        RBF centres per control dimension (``"rbf"`` only), >= 1.
    substep : int
        Physics steps per control substep (the rate at which the option's control is
        re-evaluated), >= 1.
    """

    kind: str = "rbf"
    n_basis: int = 4
    substep: int = 5

    def __post_init__(self) -> None:
        self._coerce_fields()
        if self.kind not in OPTION_KINDS:
            raise ValueError(f"option kind must be one of {OPTION_KINDS}, got {self.kind!r}")
        check_range("n_basis", self.n_basis, ge=1)
        check_range("substep", self.substep, ge=1)

    def z_dim(self, ctrl_dim: int) -> int:
        """Size of the option parameters for ``ctrl_dim`` controls."""
        return ctrl_dim * (self.n_basis if self.kind == "rbf" else 1)

    def ctrl_dim(self, z_dim: int) -> int:
        """The number of controls whose option parameters have size ``z_dim`` (the inverse of :meth:`z_dim`)."""
        per = self.n_basis if self.kind == "rbf" else 1
        if z_dim < per or z_dim % per:
            raise ValueError(f"z_dim must be a positive multiple of {per} for a {self.kind!r} option, got {z_dim}")
        return z_dim // per

    def segments(self, n_steps: int) -> np.ndarray:
        """Physics steps of each control segment of a hold of ``n_steps`` (the last may be shorter)."""
        k = math.ceil(n_steps / self.substep)
        seg = np.full(k, self.substep, dtype=np.int64)
        seg[-1] = n_steps - self.substep * (k - 1)
        return seg

    def controls(self, z: np.ndarray, low: np.ndarray, high: np.ndarray, segments: np.ndarray) -> np.ndarray:
        """Controls ``(K, ctrl_dim)`` of the segments of a hold, from option parameters ``z``.

        ``z`` in [-1, 1] is mapped affinely onto ``[low, high]`` per control; segment ``k`` uses
        the phase ``tau_k = t_k / D`` of its start (a ratio of physics steps: ``sum(segments[:k]) / sum(segments)``).
        """
        low, high = np.asarray(low, np.float64), np.asarray(high, np.float64)
        ctrl_dim = len(low)
        z = np.clip(np.asarray(z, dtype=np.float64), -1.0, 1.0)
        if z.shape != (self.z_dim(ctrl_dim),):
            raise ValueError(f"option parameters must have shape ({self.z_dim(ctrl_dim)},), got {z.shape}")
        cols = 1 if self.kind == "hold" else self.n_basis
        W = low[:, None] + (high - low)[:, None] * (z.reshape(ctrl_dim, cols) + 1.0) / 2.0
        if self.kind == "hold":
            return np.repeat(W.T, len(segments), axis=0)
        starts = np.concatenate([[0], np.cumsum(segments)[:-1]])
        tau = starts / float(np.sum(segments))
        return rbf_features(tau, self.n_basis) @ W.T
