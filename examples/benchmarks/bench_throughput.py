"""Benchmark: training throughput of lyap_rl's SAC vs Stable-Baselines3 SAC, side by side.

Same Gymnasium env (``lyap_rl/RacingFixed20Hz-v0``), same network sizes, batch size,
update-to-data ratio (one gradient step per decision), warm-up, buffer and one torch
thread each. Prints decisions/s of the learning phase (warm-up excluded) and the ratio.
Needs ``pip install -e ".[bench]"``. Nothing is asserted.

Run: ``python examples/benchmarks/bench_throughput.py [--decisions 3000] [--hidden 64 64]``
"""

from __future__ import annotations

import argparse
import tempfile
import time

import gymnasium as gym
import torch

import lyap_rl.envs  # noqa: F401  (registers the Gymnasium ids)
from lyap_rl import FixedSACConfig, Trainer, TrainConfig




def ours(decisions: int, warmup: int, hidden: list[int], batch: int) -> float:
    cfg = FixedSACConfig(hidden=tuple(hidden), batch_size=batch, k_init=warmup, buffer_size=100_000, utd=1.0)
    with tempfile.TemporaryDirectory() as tmp:
        # time the warm-up alone, then the whole run; the difference is the learning phase
        t0 = time.perf_counter()
        Trainer("sac", "racing", tmp + "/w", cfg, TrainConfig(steps=warmup, eval_every=0, eval_episodes=1,
                                                              progress=False)).run()
        t_warm = time.perf_counter() - t0
        t0 = time.perf_counter()
        Trainer("sac", "racing", tmp + "/r", cfg, TrainConfig(steps=warmup + decisions, eval_every=0,
                                                              eval_episodes=1, progress=False)).run()
        t_all = time.perf_counter() - t0
    return decisions / (t_all - t_warm)


def sb3(decisions: int, warmup: int, hidden: list[int], batch: int) -> float:
    from stable_baselines3 import SAC

    def run(total: int) -> float:
        env = gym.make("lyap_rl/RacingFixed20Hz-v0")
        model = SAC("MlpPolicy", env, learning_starts=warmup, batch_size=batch, buffer_size=100_000, train_freq=1,
                    gradient_steps=1, policy_kwargs={"net_arch": list(hidden)}, device="cpu", seed=0, verbose=0)
        t0 = time.perf_counter()
        model.learn(total_timesteps=total)
        return time.perf_counter() - t0

    t_warm = run(warmup)
    t_all = run(warmup + decisions)
    return decisions / (t_all - t_warm)


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--decisions", type=int, default=3000)
    p.add_argument("--warmup", type=int, default=1000)
    p.add_argument("--hidden", type=int, nargs="+", default=[64, 64])
    p.add_argument("--batch", type=int, default=256)
    a = p.parse_args()
    torch.set_num_threads(1)
    r_ours = ours(a.decisions, a.warmup, a.hidden, a.batch)
    r_sb3 = sb3(a.decisions, a.warmup, a.hidden, a.batch)
    print(f"learning-phase decisions/s (hidden {a.hidden}, batch {a.batch}, 1 update/decision, 1 thread)")
    print(f"  lyap_rl SAC : {r_ours:8.1f}")
    print(f"  SB3 SAC     : {r_sb3:8.1f}")
    print(f"  ratio       : {r_ours / r_sb3:8.2f}x")


if __name__ == "__main__":
    main()
