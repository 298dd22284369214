"""Benchmark: training throughput of lyap_rl's SAC vs Stable-Baselines3 SAC, side by side.

Same Gymnasium env (``lyap_rl/RacingFixed20Hz-v0``), same network sizes, batch size,
update-to-data ratio (one gradient step per decision), warm-up, buffer and one torch
thread each. Prints decisions/s of the learning phase (warm-up excluded) and the ratio,
the median of ``--repeats`` interleaved runs (this machine's speed drifts by +-20% over
minutes, so the two libraries are measured alternately).

It also prints the matmul bound: the measured single-thread float32 matmul peak
(1024 x 1024 products), the FLOPs of one update counted by ``torch.utils.flop_counter``
on the real update, the update time they imply, the measured update time and the
fraction of the bound reached. Needs ``pip install -e ".[bench]"``. Nothing is asserted.

With ``--bfloat16`` it also times ``SACConfig(precision="bfloat16")`` and prints the bfloat16 matmul peak.
With ``--async-env`` it also times ``TrainConfig(async_env=True)`` (the env steps in a worker process on
a second core while the learner updates), interleaved with the others and reported separately.

Run: ``python examples/benchmarks/bench_throughput.py [--decisions 3000] [--hidden 64 64] [--async-env]``
"""

from __future__ import annotations

import argparse
import statistics
import tempfile
import time

import gymnasium as gym
import torch

import lyap_rl.envs  # noqa: F401  (registers the Gymnasium ids)
from lyap_rl import FixedSACConfig, Trainer, TrainConfig


def ours(decisions: int, warmup: int, hidden: list[int], batch: int, async_env: bool = False,
         precision: str = "float32") -> float:
    cfg = FixedSACConfig(hidden=tuple(hidden), batch_size=batch, k_init=warmup, buffer_size=100_000, utd=1.0,
                         precision=precision)
    with tempfile.TemporaryDirectory() as tmp:
        # time the warm-up alone, then the whole run; the difference is the learning phase
        t0 = time.perf_counter()
        Trainer("sac", "racing", tmp + "/w", cfg, TrainConfig(steps=warmup, eval_every=0, eval_episodes=1,
                                                              progress=False, async_env=async_env)).run()
        t_warm = time.perf_counter() - t0
        t0 = time.perf_counter()
        Trainer("sac", "racing", tmp + "/r", cfg, TrainConfig(steps=warmup + decisions, eval_every=0,
                                                              eval_episodes=1, progress=False,
                                                              async_env=async_env)).run()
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


def matmul_peak(n: int = 1024, reps: int = 20, dtype: torch.dtype = torch.float32) -> float:
    """Single-thread GFLOP/s of an n x n x n product in ``dtype`` (best of three timings)."""
    a, b = torch.randn(n, n, dtype=dtype), torch.randn(n, n, dtype=dtype)
    for _ in range(3):
        a @ b
    best = float("inf")
    for _ in range(3):
        t0 = time.perf_counter()
        for _ in range(reps):
            a @ b
        best = min(best, (time.perf_counter() - t0) / reps)
    return 2 * n**3 / best / 1e9


def filled_agent(hidden: tuple[int, ...], batch: int, precision: str = "float32"):
    """A SAC agent on the 20 Hz racing task whose buffer holds ``2 * batch`` random-action transitions."""
    from lyap_rl.environments import make_env
    from lyap_rl.train import build_agent

    env = make_env("racing", fixed_rate_hz=20.0)
    cfg = FixedSACConfig(hidden=tuple(hidden), batch_size=batch, buffer_size=10_000, precision=precision)
    agent = build_agent("sac", env, cfg, 0)
    obs, _ = env.reset(seed=0)
    for i in range(2 * batch):
        y = agent.random_action()
        nxt, r, term, trunc, info = env.step(agent.normalised_to_env(y))
        agent.store(obs, y, info["duration"], r, term, trunc, nxt)
        obs = env.reset(seed=i)[0] if term or trunc else nxt
    env.close()
    return agent


def update_flops_and_time(hidden: list[int], batch: int, reps: int = 200,
                          precision: str = "float32") -> tuple[float, float]:
    """FLOPs of one real update (torch's FlopCounterMode) and its measured time (s), on racing-sized inputs."""
    from torch.utils.flop_counter import FlopCounterMode

    agent = filled_agent(tuple(hidden), batch, precision)
    for _ in range(10):
        agent.update()
    with FlopCounterMode(display=False) as counter:
        agent.update()
    t0 = time.perf_counter()
    for _ in range(reps):
        agent.update()
    return float(counter.get_total_flops()), (time.perf_counter() - t0) / reps


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--decisions", type=int, default=3000)
    p.add_argument("--warmup", type=int, default=1000)
    p.add_argument("--hidden", type=int, nargs="+", default=[64, 64])
    p.add_argument("--batch", type=int, default=256)
    p.add_argument("--repeats", type=int, default=3)
    p.add_argument("--async-env", action="store_true",
                   help="also time lyap_rl with TrainConfig(async_env=True): the env on a second core")
    p.add_argument("--bfloat16", action="store_true",
                   help="also time lyap_rl with SACConfig(precision='bfloat16') (autocast hidden layers)")
    a = p.parse_args()
    torch.set_num_threads(1)
    r_ours, r_sb3, r_async, r_bf16 = [], [], [], []
    for _ in range(a.repeats):
        r_ours.append(ours(a.decisions, a.warmup, a.hidden, a.batch))
        r_sb3.append(sb3(a.decisions, a.warmup, a.hidden, a.batch))
        if a.async_env:
            r_async.append(ours(a.decisions, a.warmup, a.hidden, a.batch, async_env=True))
        if a.bfloat16:
            r_bf16.append(ours(a.decisions, a.warmup, a.hidden, a.batch, precision="bfloat16"))
    mo, ms = statistics.median(r_ours), statistics.median(r_sb3)
    print(f"learning-phase decisions/s (hidden {a.hidden}, batch {a.batch}, 1 update/decision, 1 thread), "
          f"median of {a.repeats} interleaved runs")
    print(f"  lyap_rl SAC : {mo:8.1f}   (runs: {', '.join(f'{x:.1f}' for x in r_ours)})")
    print(f"  SB3 SAC     : {ms:8.1f}   (runs: {', '.join(f'{x:.1f}' for x in r_sb3)})")
    print(f"  ratio       : {mo / ms:8.2f}x  (per-pair ratios: "
          f"{', '.join(f'{x / y:.2f}' for x, y in zip(r_ours, r_sb3))})")
    if r_async:
        ma = statistics.median(r_async)
        print(f"  lyap_rl SAC, async_env (env in a worker process, 2 cores): {ma:8.1f}   "
              f"({ma / mo:.2f}x the synchronous run, {ma / ms:.2f}x SB3; runs: {', '.join(f'{x:.1f}' for x in r_async)})")
    if r_bf16:
        mb = statistics.median(r_bf16)
        print(f"  lyap_rl SAC, precision='bfloat16': {mb:8.1f}   ({mb / mo:.2f}x float32, {mb / ms:.2f}x SB3; runs: "
              f"{', '.join(f'{x:.1f}' for x in r_bf16)})")
    peak = matmul_peak()
    flops, t_update = update_flops_and_time(a.hidden, a.batch)
    bound = flops / (peak * 1e9)
    print(f"matmul peak {peak:.1f} GFLOP/s (float32); one update {flops / 1e9:.3f} GFLOP -> bound {bound * 1e3:.2f} ms "
          f"({1 / bound:.0f} updates/s); measured {t_update * 1e3:.2f} ms per update: {bound / t_update:.0%} of the "
          f"bound")
    print(f"decisions/s against the update-only bound: {mo * bound:.0%}")
    if r_bf16:
        peak16 = matmul_peak(dtype=torch.bfloat16)
        _, t16 = update_flops_and_time(a.hidden, a.batch, precision="bfloat16")
        print(f"bfloat16: matmul peak {peak16:.1f} GFLOP/s; measured {t16 * 1e3:.2f} ms per update "
              f"({t_update / t16:.2f}x float32): {bound / t16:.0%} of the float32 bound, "
              f"{flops / (peak16 * 1e9) / t16:.0%} of the bfloat16 one")


if __name__ == "__main__":
    main()
