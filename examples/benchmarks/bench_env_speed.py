"""Benchmark: racing-task decisions/s and physics steps/s vs raw ``mujoco.mj_step``.

Modes: random D (one ``physics.step(n)`` per decision), 20 Hz, and the option path of CTCO
(a time-varying control re-evaluated every 5 physics steps, with a progress update per segment),
for RBF options with 4 centres per control and for constant ("hold") options.

Run: ``python examples/benchmarks/bench_env_speed.py [--seconds 5]``. Prints a table;
nothing is asserted. The overhead ratio compares our env's physics steps per
second (all Python work included) with raw ``mj_step`` on the same compiled
model (sensors on, as a plain loop would run it).
"""

from __future__ import annotations

import argparse
import time

import mujoco
import numpy as np

from lyap_rl.envs import RacingConfig, make_racing
from lyap_rl.environments import make_env
from lyap_rl.options import OptionSpec


def env_rate(fixed_hz: float | None, seconds: float, seed: int = 0) -> tuple[float, float]:
    env = make_racing(RacingConfig(fixed_rate_hz=fixed_hz), seed=seed)
    rng = np.random.default_rng(seed)
    ts = env.reset()
    decisions = steps = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        a = rng.uniform(-1, 1, 3)
        a[0] = abs(a[0])  # mostly throttle so episodes last
        if fixed_hz is None:
            a = np.append(a, rng.uniform(1 / 30, 1 / 5))
        ts = env.step(a)
        decisions += 1
        steps += env.info["physics_steps"]
        if ts.last():
            env.reset()
    dt = time.perf_counter() - t0
    return decisions / dt, steps / dt


def option_rate(option: OptionSpec, seconds: float, seed: int = 0) -> tuple[float, float]:
    """The option path (Gymnasium env with an option, durations in seconds), random options and D."""
    env = make_env("racing", option=option)
    rng = np.random.default_rng(seed)
    env.reset(seed=seed)
    z_dim = env.action_space.shape[0] - 1
    decisions = steps = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        z = rng.uniform(-1, 1, z_dim)
        z[: z_dim // 3] = np.abs(z[: z_dim // 3])  # the gas weights: mostly throttle
        _, _, term, trunc, info = env.step(np.append(z, rng.uniform(1 / 30, 1 / 5)))
        decisions += 1
        steps += info["physics_steps"]
        if term or trunc:
            env.reset(seed=seed + decisions)
    dt = time.perf_counter() - t0
    env.close()
    return decisions / dt, steps / dt


def raw_rate(seconds: float, sensors: bool) -> float:
    env = make_racing()
    m, d = env.physics.model.ptr, env.physics.data.ptr
    if not sensors:
        m.opt.disableflags |= int(mujoco.mjtDisableBit.mjDSBL_SENSOR)
    d.ctrl[2:4] = 0.5
    n = 0
    t0 = time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        mujoco.mj_step(m, d, 100)
        n += 100
        if n % 20000 == 0:
            mujoco.mj_resetData(m, d)
            d.ctrl[2:4] = 0.5
    return n / (time.perf_counter() - t0)


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--seconds", type=float, default=5.0)
    a = p.parse_args()
    raw = raw_rate(a.seconds, sensors=True)
    raw_ns = raw_rate(a.seconds, sensors=False)
    print(f"raw mj_step: {raw:,.0f} steps/s with sensors, {raw_ns:,.0f} without")
    print(f"{'mode':<12}{'decisions/s':>14}{'physics steps/s':>18}{'raw/env':>10}")
    for name, hz in (("random D", None), ("20 Hz", 20.0)):
        dec, st = env_rate(hz, a.seconds)
        print(f"{name:<12}{dec:>14,.0f}{st:>18,.0f}{raw / st:>10.2f}")
    for name, opt in (("option rbf", OptionSpec("rbf", 4, 5)), ("option hold", OptionSpec("hold", substep=5))):
        dec, st = option_rate(opt, a.seconds)
        print(f"{name:<12}{dec:>14,.0f}{st:>18,.0f}{raw / st:>10.2f}")


if __name__ == "__main__":
    main()
