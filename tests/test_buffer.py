"""lyap_rl.buffer: the ring buffer against a list that keeps the last ``capacity`` transitions."""

import numpy as np
import pytest
import torch
from hypothesis import given, settings, strategies as st

from lyap_rl.buffer import FIELDS, ReplayBuffer


def transition(i: int) -> dict:
    return {"obs": np.full(3, i, np.float32), "action": np.full(2, -i, np.float32), "duration": 0.01 * i,
            "r_task": float(i), "reward": 2.0 * i, "terminated": i % 3 == 0, "truncated": i % 5 == 0,
            "next_obs": np.full(3, i + 1, np.float32)}


@settings(max_examples=40, deadline=None)
@given(capacity=st.integers(1, 12), n=st.integers(1, 40))
def test_ring_keeps_the_last_capacity_transitions(capacity, n):
    buf = ReplayBuffer(capacity, 3, 2)
    for i in range(n):
        buf.add(**transition(i))
    assert buf.size == min(n, capacity) and buf.pos == n % capacity
    kept = sorted(int(x) for x in buf.data["r_task"][: buf.size])
    assert kept == list(range(max(0, n - capacity), n))  # the oldest overwritten first
    for k in range(buf.size):  # every field of a slot belongs to one transition
        i = int(buf.data["r_task"][k])
        want = transition(i)
        for f in FIELDS:
            np.testing.assert_array_equal(buf.data[f][k], want[f])


def test_sample_draws_from_the_filled_part_with_the_given_generator():
    buf = ReplayBuffer(100, 3, 2)
    for i in range(7):
        buf.add(**transition(i))
    a, b = buf.sample(500, np.random.default_rng(3)), buf.sample(500, np.random.default_rng(3))
    for f in FIELDS:
        np.testing.assert_array_equal(a[f], b[f])
    assert set(a["r_task"].astype(int)) == set(range(7))  # 500 draws from 7 slots hit each (P(miss) < 1e-30)
    np.testing.assert_array_equal(a["next_obs"][:, 0], a["r_task"] + 1)  # rows stay whole


def test_state_dict_round_trip_shares_memory_and_restores_the_ring():
    buf = ReplayBuffer(5, 3, 2)
    for i in range(8):
        buf.add(**transition(i))
    state = buf.state_dict()
    assert isinstance(state["obs"], torch.Tensor) and state["obs"].data_ptr() == buf.data["obs"].ctypes.data
    other = ReplayBuffer(5, 3, 2)
    other.load_state_dict(state)
    assert (other.pos, other.size) == (buf.pos, buf.size) == (3, 5)
    for f in FIELDS:
        np.testing.assert_array_equal(other.data[f], buf.data[f])
    other.add(**transition(8))  # the next write lands where the original's would
    assert int(other.data["r_task"][3]) == 8


def test_bad_input():
    with pytest.raises(ValueError, match="capacity"):
        ReplayBuffer(0, 3, 2)
    with pytest.raises(ValueError, match="capacity"):
        ReplayBuffer(2.5, 3, 2)
    buf = ReplayBuffer(4, 3, 2)
    with pytest.raises(ValueError, match="empty"):
        buf.sample(1, np.random.default_rng(0))
    t = transition(0)
    del t["reward"]
    with pytest.raises(ValueError, match="fields"):
        buf.add(**t)
