"""Check any alpha_m schedule (an object with ``observe_episode(mean_reward) -> alpha_m``) for claim 1.

Properties, for every stream of episode mean rewards fed to a fresh schedule (``a_0 = alpha_m0``,
``a_t`` the value returned after the t-th episode):

1. ``alpha_m0 <= a_t <= alpha_max`` (bounded, the paper's cap);
2. ``a_t >= a_{t-1}`` (monotone);
3. at most ``ceil((alpha_max - alpha_m0) / psi)`` increases;
4. an increase at t is by ``psi`` or to the cap;
5. no increase without a falling trend: at an increase, the last ``window`` rewards since the previous
   increase (the window is cleared after each one) have a negative least-squares slope, computed here
   independently with ``scipy.stats.linregress``.

The search is adversarial and driven by hypothesis (``hypothesis.find``): it looks for a stream that
violates a property and shrinks it to a small one, which is returned as the counterexample, re-checked
on a fresh schedule. A deterministic probe adds a strictly falling stream long enough to reach the cap
(when that takes at most ``probe_limit`` episodes). A user's schedule is a black box: finding nothing
is "inconclusive" (tested, not proved); a violation is "refuted" with the stream.
"""

from __future__ import annotations

import math
import random
import time
from typing import Any, Callable, Protocol

import numpy as np
from scipy import stats

from .result import VerificationResult


class AlphaMLike(Protocol):
    def observe_episode(self, mean_reward: float) -> float: ...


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
            if not (math.isclose(a - prev, psi, rel_tol=1e-6, abs_tol=tol) or abs(a - alpha_max) <= tol):
                return {"property": "an increase is by psi or to the cap", "step": a - prev, **where}
            last = since[-window:]
            slope = stats.linregress(np.arange(len(last)), last).slope if len(last) == window else math.nan
            if len(since) < window or not slope < 0:
                return {"property": "an increase needs a full window with a falling trend",
                        "window_rewards": last, "slope": slope, **where}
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
        Relative tolerance of the size of an increase (psi, up to floating-point noise); the bounds
        and monotonicity are checked exactly.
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
    # the cap probe: a strictly falling stream, one full window per increase, past the cap
    probe_len = (bound + 2) * window
    probed = probe_len <= probe_limit
    if probed:
        stream = list(np.linspace(1.0, -1.0, probe_len))
        found = _violation(make_schedule, stream, **kw)
    n = 1 if probed else 0
    if found is None:
        counter = {"n": 0}

        def bad(s: list[float]) -> bool:
            counter["n"] += 1
            return _violation(make_schedule, s, **kw) is not None

        try:
            stream = find(reward_streams(window, max_length=max_length), bad,
                          settings=settings(max_examples=max_examples, database=None, derandomize=False,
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
                               "cap_probe": probed, "cap_probe_episodes": probe_len})
