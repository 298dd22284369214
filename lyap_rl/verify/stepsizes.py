"""Robbins-Monro conditions ``sum a_k = inf`` and ``sum a_k^2 < inf`` for step-size schedules.

Known families (``lyap_rl.schedules``) get exact verdicts from their closed
forms; a refutation carries a concrete certificate: a finite value the series
``sum a_k`` cannot exceed, or an index N by which the partial sum of ``a_k^2``
exceeds a stated level. Black-box callables get a numerical tail analysis and
are never given more than "inconclusive".
"""

from __future__ import annotations

import math
import time
from typing import Callable

import numpy as np

from ..schedules import Constant, Cosine, Exponential, LinearDecay, Piecewise, PowerDecay, StepDecay, StepSize
from .result import VerificationResult

STATEMENT = "sum_k a_k = inf and sum_k a_k^2 < inf (Robbins-Monro)"
LEVEL = 1e6  # partial-sum level used to certify divergence
NEAR_BOUNDARY = 0.15  # a black box's fitted exponent this close to 1/2 or 1 gets no lean
LOG_DRIFT = 0.01  # change of the local decay exponent between the tail's halves that signals a log factor


def _power_sum_bound(c: float, p: float, k0: float) -> float:
    """Upper bound of ``sum_{k>=0} c / (k + k0)^p`` for ``p > 1``: first term + integral."""
    return c * (k0 ** (-p) + k0 ** (1 - p) / (p - 1))


def _power_divergence_index(c: float, p: float, k0: float, level: float) -> int:
    """Index N with ``sum_{k<N} c/(k+k0)^p >= level`` for ``p <= 1`` (integral lower bound)."""
    # sum_{k<N} f(k) >= int_0^N f = c * ((N+k0)^{1-p} - k0^{1-p}) / (1-p)  (p<1),  c log((N+k0)/k0) (p=1)
    if p == 1:
        try:
            return int(math.ceil(k0 * math.exp(level / c) - k0))
        except OverflowError:  # the index is beyond floating point (-1 marks that)
            return -1
    try:
        return int(math.ceil((level * (1 - p) / c + k0 ** (1 - p)) ** (1 / (1 - p)) - k0))
    except OverflowError:
        return -1


KNOWN = (Constant, PowerDecay, Exponential, StepDecay, Cosine, LinearDecay, Piecewise)
PREFIX_LIMIT = 10**6  # longest finite prefix of black-box pieces a Piecewise check evaluates term by term


def family_of(schedule: object) -> type | None:
    """The known family whose closed form ``schedule`` really evaluates, or None.

    Being an instance is not enough: a subclass that overrides ``__call__`` behaves as it likes, so it
    gets no family proof. The parameters are validated now (they may have been changed since
    construction): out of range is a ValueError naming the parameter. A Piecewise counts only when its
    last piece (which decides convergence) is itself of a known family and each earlier piece is of a
    known family or spans at most ``PREFIX_LIMIT`` indices (evaluated term by term by the check).
    """
    for cls in KNOWN:
        if isinstance(schedule, cls):
            if type(schedule).__call__ is not cls.__call__:
                return None
            try:
                schedule.validate()
            except ValueError as err:
                raise ValueError(f"{type(schedule).__name__}: {err} (checked as it is now)") from None
            if cls is Piecewise:
                if family_of(schedule.pieces[-1]) is None:
                    return None
                for piece, (start, end) in zip(schedule.pieces[:-1], schedule.spans()):
                    if family_of(piece) is None and end - start > PREFIX_LIMIT:
                        return None
            return cls
    return None


def _prefix_terms(schedule: Piecewise) -> tuple[int, int]:
    """Evaluate the black-box pieces of a Piecewise prefix term by term; (pieces, terms) evaluated.

    A known family's values on a finite range are finite and >= 0 by its validated parameters; a
    black box's are checked: a NaN, infinite or negative step size is a ValueError naming its index."""
    pieces = terms = 0
    for i, (piece, (start, end)) in enumerate(zip(schedule.pieces[:-1], schedule.spans())):
        if family_of(piece) is not None:
            continue
        pieces += 1
        for j in range(end - start):
            a = float(piece(j))
            if not (math.isfinite(a) and a >= 0):
                raise ValueError(f"piece {i} gives a_{start + j} = {a!r}: step sizes must be finite and >= 0")
        terms += end - start
    return pieces, terms


def _exact(schedule: StepSize) -> tuple[bool, bool, dict, str]:
    """(sum a diverges, sum a^2 converges, certificate, reasoning) for a known family."""
    if isinstance(schedule, Constant):
        n = int(math.ceil(LEVEL / schedule.a**2))
        return True, False, {"sum_a2_exceeds": LEVEL, "by_index": n}, "a_k = a > 0: both series diverge"
    if isinstance(schedule, PowerDecay):
        c, p, k0 = schedule.c, schedule.p, schedule.k0
        sum_div = p <= 1
        sq_conv = 2 * p > 1
        cert: dict = {"p": p}
        if not sum_div:
            cert["sum_a_at_most"] = _power_sum_bound(c, p, k0)
        if not sq_conv:  # 2p <= 1: the squares a p-series with exponent 2p
            cert["sum_a2_exceeds"] = LEVEL
            cert["by_index"] = _power_divergence_index(c * c, 2 * p, k0, LEVEL)
        return sum_div, sq_conv, cert, ("p-series: sum (k+k0)^-p diverges iff p <= 1, "
                                        "sum (k+k0)^-2p converges iff 2p > 1")
    if isinstance(schedule, Exponential):
        if schedule.r == 1:
            return _exact(Constant(schedule.a0))
        return False, True, {"sum_a_equals": schedule.a0 / (1 - schedule.r)}, "geometric series"
    if isinstance(schedule, StepDecay):
        if schedule.gamma == 1:
            return _exact(Constant(schedule.a0))
        return False, True, {"sum_a_equals": schedule.a0 * schedule.every / (1 - schedule.gamma)}, "geometric blocks"
    if isinstance(schedule, (Cosine, LinearDecay)):
        tail = schedule.a_min if isinstance(schedule, Cosine) else schedule.a_end
        T = schedule.T
        head = float(sum(schedule(k) for k in range(T)))
        if tail > 0:
            return True, False, {"tail_constant": tail, "sum_a2_exceeds": LEVEL,
                                 "by_index": T + int(math.ceil(LEVEL / tail**2))}, "constant tail after T"
        return False, True, {"sum_a_equals": head}, "zero after T steps: finite sum"
    if isinstance(schedule, Piecewise):
        pieces, terms = _prefix_terms(schedule)
        s, q, cert, why = _exact(schedule.pieces[-1])
        checked = f" (black-box prefix pieces: {pieces}, {terms} terms checked finite)" if pieces else ""
        return s, q, {**cert, "decided_by": "last piece"}, \
            "a finite prefix of finite terms does not change convergence" + checked + "; " + why
    raise TypeError(f"no exact rule for {type(schedule).__name__}")


def _fit_offset(k: np.ndarray, log_a: np.ndarray) -> float:
    """The ``b >= 0`` for which ``log a`` is most nearly a straight line in ``log(k + b)`` (least squares), searched
    from 0 to ten times the tail's first index (a bounded scalar search on ``log b`` after a coarse grid)."""
    from scipy.optimize import minimize_scalar

    def ssr(b: float) -> float:
        x = np.log(k + b)
        coef = np.polyfit(x, log_a, 1)
        return float(np.sum((np.polyval(coef, x) - log_a) ** 2))

    if len(k) < 3:
        return 0.0
    grid = np.concatenate([[0.0], k[0] * np.logspace(-3, 1, 41)])
    errs = [ssr(b) for b in grid]
    best = int(np.argmin(errs))
    if best == 0 or errs[0] <= 1e-20 * len(k):  # already a straight line in log k (a constant, a pure power law)
        return 0.0
    lo, hi = math.log(grid[max(best - 1, 1)]), math.log(grid[min(best + 1, len(grid) - 1)])
    res = minimize_scalar(lambda lb: ssr(math.exp(lb)), bounds=(lo, hi), method="bounded",
                          options={"xatol": 1e-6})
    b = math.exp(res.x) if res.fun < errs[best] else float(grid[best])
    return b if ssr(b) < errs[0] else 0.0


def check_robbins_monro(schedule: StepSize | Callable[[int], float], *, name: str = "schedule",
                        k_max: int = 10**7) -> VerificationResult:
    """Check the Robbins-Monro conditions for ``schedule``.

    Parameters
    ----------
    schedule
        A :mod:`lyap_rl.schedules` step-size object (exact verdict; see :func:`family_of`) or any
        callable ``k -> a_k`` (numerical tail analysis: always "inconclusive",
        with the fitted decay exponent as evidence; NaN, infinite or negative step sizes are a
        ValueError). The evidence leans ("holds"/"refuted") only where a power law decides: no lean
        within ``NEAR_BOUNDARY`` of p = 1/2 or p = 1, nor when the local exponent drifts along the
        tail (a log factor such as ``1/(k log k)``, which a fitted exponent misjudges). The fit is of
        ``log a_k = log c - p log(k + b)`` with the offset ``b >= 0`` fitted too (``c / (k + b)^p``, a standard
        step size, is a pure power law in ``k + b``; its exponent against ``k`` alone drifts).
    name
        Label in the result.
    k_max
        Largest index examined in the tail analysis of a black box.

    Examples
    --------
    >>> from lyap_rl.schedules import Constant, PowerDecay
    >>> from lyap_rl.verify import check_robbins_monro
    >>> check_robbins_monro(PowerDecay(3e-4, 0.6, k0=1000)).status, check_robbins_monro(Constant(3e-4)).status
    ('holds', 'refuted')
    >>> r = check_robbins_monro(lambda k: 5 / (k + 100) ** 0.7, name="c/(k+b)^p")  # a black box
    >>> r.status, r.evidence["evidence_leans"], round(r.evidence["fitted_exponent"], 3)
    ('inconclusive', 'holds', 0.7)
    """
    t0 = time.perf_counter()
    if family_of(schedule) is not None:
        sum_div, sq_conv, cert, why = _exact(schedule)
        ok = sum_div and sq_conv
        failed = [c for c, good in (("sum a_k = inf", sum_div), ("sum a_k^2 < inf", sq_conv)) if not good]
        return VerificationResult(
            claim_id=f"robbins-monro:{name}", statement=STATEMENT, status="holds" if ok else "refuted",
            # a series verdict has a certificate (in evidence), not a distance to the boundary
            margin=float("nan"), method=f"exact: closed form of {type(schedule).__name__} ({why})",
            n_checked=1, counterexample=None if ok else {"violated": failed, **cert},
            runtime=time.perf_counter() - t0, evidence=cert)
    # black box: fit log a_k = log c - p log k on a log-spaced tail
    ks = np.unique(np.logspace(3, math.log10(k_max), 60).astype(np.int64))
    a = np.array([float(schedule(int(k))) for k in ks])
    if np.any(~np.isfinite(a)) or np.any(a < 0):
        raise ValueError(f"{name}: step sizes must be finite and >= 0")
    if np.all(a == 0):
        p_hat, drift, offset = float("inf"), 0.0, 0.0
    else:
        pos = a > 0
        kp, la = ks[pos].astype(np.float64), np.log(a[pos])
        # an offset, c (k + b)^-p (a standard step size), bends log a against log k: its local exponent
        # p k / (k + b) rises towards p. Fit b too, so that only a log factor is left to drift
        offset = _fit_offset(kp, la)
        lk = np.log(kp + offset)
        p_hat = float(-np.polyfit(lk, la, 1)[0])
        # a log factor (1/(k log k), 1/(k log^2 k)) shows as a local exponent that drifts along the tail:
        # d log a / d log k = p + q / log k falls, which no offset b >= 0 (it makes the exponent rise) can absorb
        half = len(lk) // 2
        drift = float(-np.polyfit(lk[:half], la[:half], 1)[0] + np.polyfit(lk[half:], la[half:], 1)[0]) \
            if half >= 2 else 0.0
    log_factor = abs(drift) > LOG_DRIFT
    near = min(abs(p_hat - 0.5), abs(p_hat - 1.0)) < NEAR_BOUNDARY
    if near or log_factor:
        # near p = 1/2 or p = 1 a log factor decides convergence, and a finite tail cannot see it
        lean = "none"
    else:
        lean = "holds" if 0.5 < p_hat <= 1 else "refuted"
    return VerificationResult(
        claim_id=f"robbins-monro:{name}", statement=STATEMENT, status="inconclusive",
        margin=float("nan"), method="numerical tail analysis of a black-box callable (no proof possible)",
        n_checked=len(ks), runtime=time.perf_counter() - t0,
        evidence={"fitted_exponent": p_hat, "fitted_offset": offset, "evidence_leans": lean, "near_boundary": near,
                  "local_exponent_drift": drift, "log_factor_suspected": log_factor,
                  "k_range": [int(ks[0]), int(ks[-1])]})


def check_two_timescale(actor: StepSize, critic: StepSize, *, name: str = "actor/critic") -> VerificationResult:
    """Two-timescale condition ``b_k / a_k -> 0`` (actor steps ``b_k``, critic steps ``a_k``).

    Exact for Constant and PowerDecay pairs: ``b_k/a_k ~ (c_b/c_a) k^(p_a - p_b)`` tends to 0
    iff ``p_b > p_a``. Margin: ``p_b - p_a`` when it holds, minus the ratio's limit (``c_b/c_a`` or inf)
    when it does not.

    Examples
    --------
    >>> from lyap_rl.schedules import PowerDecay
    >>> from lyap_rl.verify import check_two_timescale
    >>> check_two_timescale(PowerDecay(3e-4, 1.0, k0=1000), PowerDecay(3e-4, 0.6, k0=1000)).status
    'holds'
    """
    t0 = time.perf_counter()

    def power_law(s: StepSize) -> tuple[float, float]:
        """``(c, p)`` of ``a_k ~ c k^-p``."""
        fam = family_of(s)
        if fam is Constant:
            return s.a, 0.0
        if fam is PowerDecay:
            return s.c, s.p
        raise TypeError(f"two-timescale check needs Constant or PowerDecay, got {type(s).__name__}")

    cb, pb = power_law(actor)
    ca, pa = power_law(critic)
    if pb > pa:
        status, margin, cert = "holds", pb - pa, None
    else:
        limit = cb / ca if pb == pa else float("inf")
        status, margin = "refuted", -limit
        cert = {"p_actor": pb, "p_critic": pa, "limit_of_ratio": limit, "ratio_at_k=1e9": actor(10**9) / critic(10**9)}
    return VerificationResult(
        claim_id=f"two-timescale:{name}", statement="b_k / a_k -> 0 (actor slower than critic)", status=status,
        margin=margin, method="exact: ratio of power laws", n_checked=1, counterexample=cert,
        runtime=time.perf_counter() - t0, evidence={"p_actor": pb, "p_critic": pa})
