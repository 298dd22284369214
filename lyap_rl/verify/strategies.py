"""Hypothesis strategies for property tests of elastic-time-step RL code (yours or ours).

* :func:`duration_sets`: sorted sets of distinct positive durations (whole multiples of a time unit).
* :func:`finite_smdps`: random finite semi-MDPs (:class:`~lyap_rl.verify.FiniteSMDP`) with valid
  transition kernels, for checking against the exact soft Q* of :func:`~lyap_rl.verify.soft_q_star`.
* :func:`reward_streams`: streams of episode mean rewards built from falling, rising, flat and random
  blocks, the adversarial input of an alpha_m schedule.
* :func:`step_size_schedules`: the library's step-size schedules with their parameters.
* :func:`alpha_m_params`: valid ``(alpha_m0, psi, alpha_max, window)`` for
  :class:`~lyap_rl.schedules.AlphaMSchedule`.

Example, a property test of your own schedule::

    from hypothesis import given, strategies as st
    from lyap_rl.verify.strategies import alpha_m_params, reward_streams

    @given(alpha_m_params(max_window=5), st.data())
    def test_my_schedule_stays_capped(params, data):
        a0, psi, a_max, w = params
        stream = data.draw(reward_streams(window=w))
        s = MySchedule(a0, psi, a_max, w)
        assert all(a0 <= s.observe_episode(r) <= a_max for r in stream)
"""

from __future__ import annotations

import numpy as np
from hypothesis import strategies as st

from .. import schedules as S
from .smdp import FiniteSMDP

_REWARD = st.floats(-1e3, 1e3, allow_nan=False, allow_infinity=False)


@st.composite
def duration_sets(draw, max_size: int = 4, unit: float = 1.0, max_multiple: int = 6) -> np.ndarray:
    """Sorted distinct durations ``k * unit`` with ``1 <= k <= max_multiple`` (at least one)."""
    ks = draw(st.lists(st.integers(1, max_multiple), min_size=1, max_size=max_size, unique=True))
    return np.array(sorted(ks), dtype=np.float64) * unit


@st.composite
def finite_smdps(draw, max_states: int = 4, max_actions: int = 3, max_durations: int = 3,
                 reward_bound: float = 1.0) -> FiniteSMDP:
    """A finite semi-MDP with task rewards in ``[-reward_bound, reward_bound]`` and durations from
    :func:`duration_sets`.

    Each row ``P[s, a, D, :]`` has a drawn dominant next state (weight 1) plus drawn weights times a
    noise level chosen per SMDP from {0, 1e-3, 0.1, 1}: level 0 gives deterministic kernels, and since
    hypothesis favours small indices, funnels (many rows into one state) are common. These are the
    SMDPs on which the sum of squared Q errors grows along exact value iteration (claim 3b).

    Examples
    --------
    >>> import numpy as np
    >>> from hypothesis import given, settings
    >>> from lyap_rl.verify.strategies import finite_smdps
    >>> @settings(max_examples=20, deadline=None)
    ... @given(finite_smdps())
    ... def kernels_are_stochastic(mdp):
    ...     assert np.allclose(mdp.P.sum(axis=-1), 1.0) and np.all(mdp.durations > 0)
    >>> kernels_are_stochastic()
    """
    n_s = draw(st.integers(1, max_states))
    n_a = draw(st.integers(1, max_actions))
    d = draw(duration_sets(max_size=max_durations))
    shape = (n_s, n_a, len(d))
    rows = int(np.prod(shape))
    noise = draw(st.sampled_from([0.0, 1e-3, 0.1, 1.0]))
    dominant = np.array(draw(st.lists(st.integers(0, n_s - 1), min_size=rows, max_size=rows)))
    w = noise * np.array(draw(st.lists(st.floats(0.0, 1.0), min_size=rows * n_s, max_size=rows * n_s)))
    w = w.reshape(rows, n_s)
    w[np.arange(rows), dominant] += 1.0
    w = w.reshape(*shape, n_s)
    r = np.array(draw(st.lists(st.floats(-reward_bound, reward_bound), min_size=rows,
                               max_size=rows))).reshape(shape)
    return FiniteSMDP(w / w.sum(-1, keepdims=True), r, d)


@st.composite
def reward_streams(draw, window: int = 20, max_length: int = 200) -> list[float]:
    """Episode mean rewards in blocks, up to ``max_length`` values: runs of strictly falling windows
    (each window triggers an alpha_m increase; a run repeats up to ``max_length // window`` of them, so
    a stream can reach the cap and go far past it), rising and flat windows, and free values.

    Pass the ``window`` of the schedule under test: the blocks are sized by it.
    """
    if isinstance(window, bool) or not isinstance(window, int) or window < 1:
        raise ValueError(f"window must be an integer >= 1, got {window!r}")
    out: list[float] = []
    max_windows = max(1, max_length // window)
    n_blocks = draw(st.integers(0, max(1, max_length // max(1, min(window, 5)))))
    for _ in range(n_blocks):
        if len(out) >= max_length:
            break
        kind = draw(st.sampled_from(["falling", "rising", "flat", "free"]))
        start = draw(_REWARD)
        if kind == "free":
            out += draw(st.lists(_REWARD, min_size=1, max_size=window))
            continue
        # the extreme slopes drawn on purpose: a float range's end is otherwise reached only by chance, and how
        # often depends on which constants Hypothesis has collected from the modules loaded in the process
        step = draw(st.one_of(st.sampled_from([1e-3, 10.0]), st.floats(1e-3, 10.0))) * {
            "falling": -1, "rising": 1, "flat": 0}[kind]
        repeats = draw(st.integers(1, max_windows)) if kind == "falling" else 1
        out += [start + step * i for i in range(window)] * repeats
    return out[:max_length]


def step_size_schedules() -> st.SearchStrategy:
    """The library's step-size schedules with valid parameters (Constant, PowerDecay, Exponential, StepDecay)."""
    lr = st.floats(1e-6, 1.0)
    return st.one_of(
        st.builds(S.Constant, lr),
        st.builds(S.PowerDecay, lr, st.floats(0.05, 2.0), st.floats(1.0, 1e4)),
        st.builds(S.Exponential, lr, st.floats(0.5, 1.0)),
        st.builds(S.StepDecay, lr, st.floats(0.1, 1.0), st.integers(1, 1000)),
    )


@st.composite
def alpha_m_params(draw, max_window: int = 30) -> tuple[float, float, float, int]:
    """``(alpha_m0, psi, alpha_max, window)`` valid for :class:`~lyap_rl.schedules.AlphaMSchedule`.

    Examples
    --------
    The library's schedule against adversarial reward streams (:func:`reward_streams`):

    >>> from hypothesis import given, settings, strategies as st
    >>> from lyap_rl.schedules import AlphaMSchedule
    >>> from lyap_rl.verify.strategies import alpha_m_params, reward_streams
    >>> @settings(max_examples=20, deadline=None)
    ... @given(alpha_m_params(max_window=5), st.data())
    ... def stays_capped(params, data):
    ...     a0, psi, a_max, w = params
    ...     s = AlphaMSchedule(a0, psi, a_max, w)
    ...     assert all(a0 <= s.observe_episode(r) <= a_max for r in data.draw(reward_streams(window=w)))
    >>> stays_capped()
    """
    a0 = draw(st.floats(1e-3, 100.0))
    psi = draw(st.floats(1e-6, 10.0))
    a_max = a0 + draw(st.floats(0.0, 1000.0))
    return a0, psi, a_max, draw(st.integers(2, max_window))
