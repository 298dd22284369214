"""Benchmark: replay-buffer memory per racing transition, and the peak RSS of a 1M-transition buffer.

Run: ``python examples/benchmarks/bench_memory.py [--capacity 1000000]``. Fills a buffer of the
racing task's sizes with transitions (pages touched, so they count in RSS), saves it the way a
checkpoint does, and prints bytes per transition, the RSS before and after, and the peak RSS
(``resource.getrusage``). Nothing is asserted.
"""

from __future__ import annotations

import argparse
import os
import resource
import tempfile


from lyap_rl.buffer import ReplayBuffer
from lyap_rl.checkpoint import save_atomic
from lyap_rl.environments import make_env


def rss_mb() -> float:
    with open("/proc/self/statm") as f:
        return int(f.read().split()[1]) * os.sysconf("SC_PAGE_SIZE") / 2**20


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--capacity", type=int, default=1_000_000)
    a = p.parse_args()
    env = make_env("racing")
    obs_dim, act_dim = env.observation_space.shape[0], env.action_space.shape[0]
    env.close()
    base = rss_mb()
    buf = ReplayBuffer(a.capacity, obs_dim, act_dim)
    per = sum(v.nbytes for v in buf.data.values()) / a.capacity
    for k in buf.data:  # touch every page, as a full buffer does
        buf.data[k][...] = 1
    buf.pos, buf.size = 0, a.capacity
    filled = rss_mb()
    with tempfile.TemporaryDirectory() as tmp:
        save_atomic({"buffer": buf.state_dict()}, os.path.join(tmp, "c.pt"))
        size = os.path.getsize(os.path.join(tmp, "c.pt")) / 2**20
    peak = resource.getrusage(resource.RUSAGE_SELF).ru_maxrss / 1024
    print(f"racing transition: obs {obs_dim} floats, action {act_dim}: {per:.0f} bytes per transition")
    print(f"{a.capacity:,} transitions: {per * a.capacity / 2**20:,.0f} MiB of arrays; RSS {base:,.0f} -> "
          f"{filled:,.0f} MiB filled; checkpoint file {size:,.0f} MiB; peak RSS while saving {peak:,.0f} MiB")


if __name__ == "__main__":
    main()
