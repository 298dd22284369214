"""Falsification: search a box for an input that makes a margin negative.

Two searches share one margin expression (written with casadi operations so it
works on numbers and on symbols): seeded uniform sampling, then IPOPT local
minimisation from the best samples (multi-start). A negative value found is
re-evaluated in plain floating point before it is reported as a counterexample.
Finding nothing proves nothing: the verdict is then "inconclusive".
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Callable

import casadi as ca
import numpy as np


@dataclass
class FalsifyResult:
    min_margin: float
    argmin: np.ndarray
    n_evaluated: int
    found: bool


def falsify(margin: Callable[[ca.SX], ca.SX], lb: np.ndarray, ub: np.ndarray, *, n_samples: int = 2000,
            n_starts: int = 8, seed: int = 0, ipopt_iter: int = 200) -> FalsifyResult:
    """Minimise ``margin(x)`` over the box ``lb <= x <= ub``.

    Parameters
    ----------
    margin
        Callable building a casadi scalar expression from a casadi vector.
    lb, ub
        Box bounds.
    n_samples
        Uniform samples evaluated first.
    n_starts
        IPOPT runs, started from the lowest samples.
    seed
        Seeds the sampler.
    """
    lb = np.asarray(lb, dtype=np.float64)
    ub = np.asarray(ub, dtype=np.float64)
    n = len(lb)
    x = ca.SX.sym("x", n)
    expr = margin(x)
    f = ca.Function("margin", [x], [expr])
    rng = np.random.default_rng(seed)
    samples = lb + (ub - lb) * rng.uniform(size=(n_samples, n))
    vals = np.asarray(f.map(n_samples)(samples.T)).reshape(-1)
    order = np.argsort(vals)
    best_x, best_v = samples[order[0]], float(vals[order[0]])
    solver = ca.nlpsol("falsifier", "ipopt", {"x": x, "f": expr},
                       {"ipopt.print_level": 0, "print_time": 0, "ipopt.max_iter": ipopt_iter, "ipopt.sb": "yes"})
    evaluated = n_samples
    for i in order[:n_starts]:
        # IPOPT's failures (no convergence in ipopt_iter, invalid numbers) come back as a point, not an error:
        # the point is re-evaluated and kept only if it is better
        sol = solver(x0=samples[i], lbx=lb, ubx=ub)
        xs = np.clip(np.asarray(sol["x"]).reshape(-1), lb, ub)
        v = float(f(xs))  # re-evaluate at the clipped point
        evaluated += 1
        if v < best_v:
            best_x, best_v = xs, v
    return FalsifyResult(best_v, best_x, evaluated, best_v < 0)
