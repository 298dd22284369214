"""Check any alpha_m schedule (an object with ``observe_episode(mean_reward) -> alpha_m``) for claim 1.

Properties, for every stream of episode mean rewards fed to a fresh schedule (``a_0 = alpha_m0``,
``a_t`` the value returned after the t-th episode):

1. ``alpha_m0 <= a_t <= alpha_max`` (bounded, the paper's cap);
2. ``a_t >= a_{t-1}`` (monotone);
3. at most ``ceil((alpha_max - alpha_m0) / psi)`` increases;
4. an increase at t is by ``psi`` (up to ``rtol``), or lands on the cap where one more ``psi`` would
   reach it (``a_{t-1} + psi >= alpha_max``): a jump to the cap from further below is a violation;
5. no increase without a falling trend: at an increase, the last ``window`` rewards since the previous
   increase (the window is cleared after each one) have a negative least-squares slope. Its sign is
   decided exactly: the textbook slope ``(n sum x y - sum x sum y) / (n sum x^2 - (sum x)^2)`` in
   :class:`fractions.Fraction` (every float is an exact rational), so rounding can neither hide a tiny
   negative slope nor invent one where the exact slope is 0.

The search is adversarial and driven by hypothesis (``hypothesis.find``): it looks for a stream that
violates a property and shrinks it to a small one, which is returned as the counterexample, re-checked
on a fresh schedule. A deterministic probe adds a strictly falling stream of
``2 * bound + 100`` full windows (``bound`` the increases the cap allows), far past the cap, cut at
``probe_limit`` episodes. A user's schedule is a black box: finding nothing
is "inconclusive" (tested, not proved); a violation is "refuted" with the stream.
"""

from __future__ import annotations

import math
import random
import time
from fractions import Fraction
from typing import Any, Callable, Protocol

import numpy as np
from .result import VerificationResult


class AlphaMLike(Protocol):
    def observe_episode(self, mean_reward: float) -> float: ...


def exact_slope(values: list[float]) -> Fraction:
    """Exact least-squares slope of ``values`` against 0..n-1 (n >= 2), in rational arithmetic."""
    n = len(values)
    xs = [Fraction(i) for i in range(n)]
    ys = [Fraction(float(v)) for v in values]
    sx, sy = sum(xs), sum(ys, Fraction(0))
    sxy = sum((x * y for x, y in zip(xs, ys)), Fraction(0))
    sxx = sum(x * x for x in xs)
    return (n * sxy - sx * sy) / (n * sxx - sx * sx)


def _violation(make_schedule: Callable[[], AlphaMLike], stream: list[float], *, alpha_m0: float, psi: float,
               alpha_max: float, window: int, bound: int, rtol: float) -> dict[str, Any] | None:
    """The first property violated by ``stream`` on a fresh schedule, or None."""
    sched = make_schedule()
    prev, increases, since = float(alpha_m0), 0, []
    tol = rtol * max(1.0, abs(alpha_max))
    for t, r in enumerate(stream, start=1):
        a = float(sched.observe_episode(float(r)))
        since.append(float(r))
        where = {"episode": t, "alpha_m": a, "previous": prev}
        # the bound and monotonicity are exact: one ulp over the cap is a violation
        if not math.isfinite(a) or a < alpha_m0 or a > alpha_max:
            return {"property": "bounded: alpha_m0 <= alpha_m <= alpha_max", **where}
        if a < prev:
            return {"property": "monotone: alpha_m never decreases", **where}
        if a > prev:
            increases += 1
            if increases > bound:
                return {"property": f"at most ceil((alpha_max - alpha_m0) / psi) = {bound} increases",
                        "increases": increases, **where}
            by_psi = math.isclose(a - prev, psi, rel_tol=rtol, abs_tol=tol)
            to_cap = abs(a - alpha_max) <= tol and prev + psi >= alpha_max - tol
            if not (by_psi or to_cap):
                return {"property": "an increase is by psi, or to the cap when a_{t-1} + psi >= alpha_max",
                        "step": a - prev, **where}
            last = since[-window:]
            slope = exact_slope(last) if len(last) == window else None
            if slope is None or not slope < 0:
                return {"property": "an increase needs a full window with a falling trend (exact slope)",
                        "window_rewards": last, "slope": math.nan if slope is None else float(slope),
                        "slope_exact": None if slope is None else str(slope), **where}
            since = []
        prev = a
    return None


def check_alpha_m_schedule(make_schedule: Callable[[], AlphaMLike], *, alpha_m0: float, psi: float, alpha_max: float,
                           window: int, max_examples: int = 300, max_length: int = 200, probe_limit: int = 200_000,
                           seed: int = 0, name: str = "schedule", rtol: float = 1e-12) -> VerificationResult:
    """Search for a reward stream on which a user's alpha_m schedule breaks claim 1's properties.

    Parameters
    ----------
    make_schedule
        Zero-argument factory of a fresh schedule (an object with ``observe_episode``).
    alpha_m0, psi, alpha_max, window
        The parameters the schedule claims to implement.
    max_examples, max_length
        Hypothesis budget: streams tried, and their longest length.
    probe_limit
        Longest falling stream of the cap probe (episodes).
    seed
        Seeds the search.
    rtol
        Relative tolerance of the size of an increase (``psi`` up to floating-point noise; also
        ``rtol * max(1, alpha_max)`` absolute, the noise of ``alpha_m0 + k psi``); the bounds,
        monotonicity and the trend's sign are checked exactly.

    Examples
    --------
    The library's schedule survives the search (a search that finds nothing is inconclusive); one that raises
    alpha_m whenever one episode is worse than the last, not when the window's trend falls, is refuted:

    >>> from lyap_rl.schedules import AlphaMSchedule
    >>> from lyap_rl.verify import check_alpha_m_schedule
    >>> check_alpha_m_schedule(lambda: AlphaMSchedule(1.0, 0.01, 10.0, 20), alpha_m0=1.0, psi=0.01,
    ...                        alpha_max=10.0, window=20, max_examples=20).status
    'inconclusive'
    >>> class LastEpisode:
    ...     def __init__(self):
    ...         self.alpha_m, self.last = 1.0, None
    ...     def observe_episode(self, r):
    ...         if self.last is not None and r < self.last:
    ...             self.alpha_m += 0.01
    ...         self.last = r
    ...         return self.alpha_m
    >>> check_alpha_m_schedule(LastEpisode, alpha_m0=1.0, psi=0.01, alpha_max=10.0, window=20,
    ...                        max_examples=50).status
    'refuted'
    """
    from hypothesis import HealthCheck, Phase, find, settings
    from hypothesis.errors import NoSuchExample

    from .strategies import reward_streams

    for label, v in (("alpha_m0", alpha_m0), ("psi", psi), ("alpha_max", alpha_max)):
        if not (isinstance(v, (int, float)) and math.isfinite(v) and v > 0):
            raise ValueError(f"{label} must be a finite number > 0, got {v!r}")
    if alpha_max < alpha_m0:
        raise ValueError(f"alpha_max must be >= alpha_m0 = {alpha_m0}, got {alpha_max}")
    if isinstance(window, bool) or not isinstance(window, int) or window < 2:
        raise ValueError(f"window must be an integer >= 2, got {window!r}")
    t0 = time.perf_counter()
    bound = max(0, math.ceil((alpha_max - alpha_m0) / psi))
    kw = dict(alpha_m0=alpha_m0, psi=psi, alpha_max=alpha_max, window=window, bound=bound, rtol=rtol)
    found: dict[str, Any] | None = None
    stream: list[float] = []
    # the cap probe: a strictly falling stream, one full window per increase, far past the cap (a
    # schedule may breach it only after many capped windows); cut at probe_limit episodes
    probe_len = min((2 * bound + 100) * window, max(probe_limit, 0))
    probed = probe_len >= window
    if probed:
        stream = list(np.linspace(1.0, -1.0, probe_len))
        found = _violation(make_schedule, stream, **kw)
        if found is not None:
            # a schedule sees only the past: the prefix up to the violation is the counterexample,
            # re-verified on a fresh schedule
            stream = stream[:found["episode"]]
            found = _violation(make_schedule, stream, **kw)
    n = 1 if probed else 0
    if found is None:
        counter = {"n": 0}

        def bad(s: list[float]) -> bool:
            counter["n"] += 1
            return _violation(make_schedule, s, **kw) is not None

        try:
            stream = find(reward_streams(window, max_length=max_length), bad,
                          # no deadline: a verdict must not depend on how busy the machine is
                          settings=settings(max_examples=max_examples, database=None, derandomize=False, deadline=None,
                                            phases=[Phase.generate, Phase.shrink],
                                            suppress_health_check=list(HealthCheck)),
                          random=random.Random(seed))
            found = _violation(make_schedule, stream, **kw)  # re-verified on a fresh schedule
        except NoSuchExample:
            found = None
        n += counter["n"]
    statement = (f"alpha_m in [alpha_m0, alpha_max], monotone, at most {bound} increases of psi, only on a falling "
                 f"window (alpha_m0={alpha_m0}, psi={psi}, alpha_max={alpha_max}, window={window})")
    method = ("hypothesis-driven adversarial search over reward streams (shrunk counterexample, re-checked on a fresh "
              f"schedule){' + a falling probe stream reaching the cap' if probed else ''}")
    if found is not None:
        return VerificationResult(f"alpha_m:{name}", statement, "refuted", -1.0, method, n, seed,
                                  {"stream": [float(x) for x in stream], **found}, time.perf_counter() - t0)
    return VerificationResult(f"alpha_m:{name}", statement, "inconclusive", math.nan, method, n, seed, None,
                              time.perf_counter() - t0,
                              {"note": "no violation found; a black-box schedule can be tested, not proved",
                               "cap_probe": probed, "cap_probe_episodes": probe_len,
                               "cap_probe_windows": probe_len // window,
                               "cap_probe_past_cap": probe_len >= (bound + 1) * window})
