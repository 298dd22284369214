"""The update-floor benchmark's recording is the real update: replayed, it gives the same parameters bit for bit.

(Its timings are figures it prints, never asserted.)
"""

import sys
from pathlib import Path

import pytest
import torch

BENCH = Path(__file__).resolve().parents[1] / "examples" / "benchmarks"


@pytest.fixture(scope="module")
def floor():
    sys.path.insert(0, str(BENCH))
    try:
        import bench_update_floor
    finally:
        sys.path.remove(str(BENCH))
    return bench_update_floor


def test_replay_reproduces_the_update_and_counts_its_matmuls(floor):
    result, replay = floor.measure(hidden=(16, 16), batch=32, reps=1, blocks=1, peak_gflops=100.0)
    assert result.replay_error == 0.0
    # by hand, for a 3-layer actor and 3-layer twin critic: forward 5 passes x 3 layers (actor at s', target
    # critic, critic, actor at s, critic at (s, a~pi)); backward of the critic loss 3 weight + 2 input grads;
    # of the actor loss 3 input grads through the frozen critic, then 3 weight + 2 input grads in the actor
    assert result.matmul_calls == 15 + 5 + 3 + 5
    assert sum(n in floor.MATMULS for n in replay.names) == result.matmul_calls
    assert result.calls > result.matmul_calls
    # FLOPs by hand: 2 m k n per product, per layer and pass
    from lyap_rl.environments import make_env

    env = make_env("racing", fixed_rate_hz=20.0)
    o, a = env.observation_space.shape[0], env.action_space.shape[0]
    env.close()
    B, h = 32, 16
    fa = [2 * B * k * n for k, n in ((o, h), (h, h), (h, 2 * a))]  # actor: trunk and (mean, log std) head
    fc = [2 * 2 * B * k * n for k, n in ((o + a, h), (h, h), (h, 1))]  # twin critic, 2 members
    flops = (2 * sum(fa) + 3 * sum(fc)  # forward
             + sum(fc) + fc[1] + fc[2]  # critic loss backward
             + sum(fc) + sum(fa) + fa[1] + fa[2])  # actor loss backward
    assert result.gflop * 1e9 == flops
    assert result.bound == pytest.approx(flops / 1e9 / 100.0)


def test_replay_keeps_no_recorded_tensor_alive(floor):
    # autograd copies a gradient that is referenced elsewhere instead of taking it; a recorder holding the
    # tensors would add those copies to the recording
    _, replay = floor.measure(hidden=(8,), batch=16, reps=1, blocks=1, peak_gflops=100.0)
    assert "aten.copy_" not in replay.names
    assert all(isinstance(v, torch.Tensor) for v in replay.values)
