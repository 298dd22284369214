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

    from hypothesis import given
    from lyap_rl.verify.strategies import alpha_m_params, reward_streams

    @given(alpha_m_params(), reward_streams(window=5))
    def test_my_schedule_stays_capped(params, stream):
        a0, psi, a_max, w = params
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
    """A finite semi-MDP: Dirichlet-like transitions from drawn weights, task rewards in
    ``[-reward_bound, reward_bound]``, durations from :func:`duration_sets`."""
    n_s = draw(st.integers(1, max_states))
    n_a = draw(st.integers(1, max_actions))
    d = draw(duration_sets(max_size=max_durations))
    shape = (n_s, n_a, len(d))
    w = np.array(draw(st.lists(st.floats(0.0, 1.0), min_size=int(np.prod(shape)) * n_s,
                               max_size=int(np.prod(shape)) * n_s))).reshape(*shape, n_s) + 1e-3
    r = np.array(draw(st.lists(st.floats(-reward_bound, reward_bound), min_size=int(np.prod(shape)),
                               max_size=int(np.prod(shape))))).reshape(shape)
    return FiniteSMDP(w / w.sum(-1, keepdims=True), r, d)


@st.composite
def reward_streams(draw, window: int = 20, max_length: int = 200) -> list[float]:
    """Episode mean rewards in blocks: strictly falling runs of a window's length (they trigger an
    alpha_m increase), rising runs, flat runs, and free values."""
    out: list[float] = []
    while len(out) < max_length and draw(st.integers(0, 5)) > 0:
        kind = draw(st.sampled_from(["falling", "rising", "flat", "free"]))
        start = draw(_REWARD)
        if kind == "free":
            out += draw(st.lists(_REWARD, min_size=1, max_size=window))
            continue
        step = draw(st.floats(1e-3, 10.0)) * {"falling": -1, "rising": 1, "flat": 0}[kind]
        out += [start + step * i for i in range(window)]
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
    """``(alpha_m0, psi, alpha_max, window)`` valid for :class:`~lyap_rl.schedules.AlphaMSchedule`."""
    a0 = draw(st.floats(1e-3, 100.0))
    psi = draw(st.floats(1e-6, 10.0))
    a_max = a0 + draw(st.floats(0.0, 1000.0))
    return a0, psi, a_max, draw(st.integers(2, max_window))
