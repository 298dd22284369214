"""Verdicts of numerical checks.

Status rules (never overclaim):

* ``"holds"`` only when backed by an exact computation, an analytic argument
  encoded in the check, or exhaustion of a stated finite domain;
* ``"refuted"`` only with a concrete counterexample that the check re-verified;
* ``"inconclusive"`` otherwise, e.g. "no counterexample in N tries".
"""

from __future__ import annotations

import time
from contextlib import contextmanager
from dataclasses import asdict, dataclass, field
from typing import Any, Iterator

import numpy as np

from ..files import strict_json

STATUSES = ("holds", "refuted", "inconclusive")


def _jsonable(x: Any) -> Any:
    """JSON values for a verification report: :func:`lyap_rl.files.strict_json` with non-finite floats named."""
    return strict_json(x, nonfinite="string")


@dataclass
class VerificationResult:
    """Outcome of checking one claim.

    Attributes
    ----------
    claim_id, statement
        Which claim, in words.
    status
        ``"holds"``, ``"refuted"`` or ``"inconclusive"``.
    margin
        Smallest value of the claim's margin function found (>= 0 where it holds).
    counterexample
        The inputs that violate the claim (refuted only).
    method
        How the verdict was reached (exact / analytic / exhaustive / sampling / IPOPT).
    n_checked
        Number of instances evaluated.
    seed
        Seed of the generated instances.
    runtime
        Seconds.
    evidence
        Free-form figures a reader needs (bounds, trajectories, estimates).
    """

    claim_id: str
    statement: str
    status: str
    margin: float
    method: str
    n_checked: int
    seed: int | None = None
    counterexample: dict[str, Any] | None = None
    runtime: float = 0.0
    evidence: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        if self.status not in STATUSES:
            raise ValueError(f"status must be one of {STATUSES}, got {self.status!r}")
        if self.status == "refuted" and self.counterexample is None:
            raise ValueError("a refuted claim needs its counterexample")

    def to_dict(self) -> dict[str, Any]:
        return _jsonable(asdict(self))


def verdict_from_margins(margins: np.ndarray, *, exhaustive: bool) -> str:
    """``refuted`` if any margin < 0; ``holds`` only if the domain was exhausted and every margin was
    evaluated; else ``inconclusive``. A NaN (or None) margin is a case that could not be evaluated: it
    refutes nothing and proves nothing."""
    m = np.asarray(margins, dtype=np.float64)
    if np.any(m < 0):
        return "refuted"
    return "holds" if exhaustive and not np.any(np.isnan(m)) else "inconclusive"


@contextmanager
def timed() -> Iterator[dict[str, float]]:
    box = {"t0": time.perf_counter(), "runtime": 0.0}
    try:
        yield box
    finally:
        box["runtime"] = time.perf_counter() - box["t0"]
