"""Benchmark: per-decision latency of a deployed policy, lyap_rl's Policy.predict against the exported ONNX graph
in onnxruntime (no torch in the loop), one observation at a time as a controller calls it.

Trains nothing: the policy is a freshly initialised MOSEAC of the given width on Pendulum-v1 (the latency of a
forward pass does not depend on the weights' values). Prints the median and the 95th percentile over
``--decisions`` calls after a warm-up, each on its own fresh observation. Nothing is asserted.

Run: ``python examples/benchmarks/bench_onnx_latency.py [--decisions 5000] [--hidden 64 64]``
(needs ``pip install -e ".[export]"``).
"""

from __future__ import annotations

import argparse
import tempfile
import time

import numpy as np


def main() -> None:
    import onnxruntime as ort
    import torch

    from lyap_rl import TrainConfig, Trainer, load_policy
    from lyap_rl.config import default_algo_config
    from lyap_rl.export import export_onnx

    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--decisions", type=int, default=5000)
    ap.add_argument("--hidden", type=int, nargs="+", default=[64, 64])
    args = ap.parse_args()
    torch.set_num_threads(1)
    with tempfile.TemporaryDirectory() as tmp:
        cfg = default_algo_config("moseac", "gym:Pendulum-v1", hidden=tuple(args.hidden), k_init=100)
        Trainer("moseac", "gym:Pendulum-v1", f"{tmp}/run", cfg,
                TrainConfig(steps=1, eval_every=0, eval_episodes=1, progress=False), env_kwargs={"d_max": 0.25}).run()
        path = export_onnx(f"{tmp}/run", f"{tmp}/onnx")
        opts = ort.SessionOptions()
        opts.intra_op_num_threads = opts.inter_op_num_threads = 1
        session = ort.InferenceSession(str(path), opts, providers=["CPUExecutionProvider"])
        obs = np.random.default_rng(0).normal(size=(args.decisions + 200, 3)).astype(np.float32)
        with load_policy(f"{tmp}/run") as policy:
            rows = {"Policy.predict (torch)": lambda o: policy.predict(o),
                    "onnxruntime": lambda o: session.run(None, {"obs": o[None, :]})}
            for name, call in rows.items():
                for o in obs[:200]:  # warm-up
                    call(o)
                times = []
                for o in obs[200:]:
                    t0 = time.perf_counter()
                    call(o)
                    times.append(time.perf_counter() - t0)
                t = 1e6 * np.array(times)
                print(f"{name:24s} median {np.median(t):7.1f} us   p95 {np.percentile(t, 95):7.1f} us   "
                      f"({args.decisions} decisions, hidden {args.hidden})")


if __name__ == "__main__":
    main()
