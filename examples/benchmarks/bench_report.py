"""Benchmark: the time ``lyap-rl report`` takes to aggregate a sweep folder (``build_report``: bootstraps,
permutation tests, the minimum-time lap), with the bootstrap's statistic as the report computes it and, for
comparison, as rliable and numpy compute it through their public functions (the same values, bit for bit).

Run: ``python examples/benchmarks/bench_report.py [--folder examples/results/paper-10] [--repeats 1]``. Prints
the seconds of each, interleaved; writes nothing into the folder (it is aggregated, not written). Nothing is
asserted.
"""

from __future__ import annotations

import argparse
import time

import numpy as np


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--folder", default="examples/results/paper-10")
    p.add_argument("--repeats", type=int, default=1)
    a = p.parse_args()
    from rliable import metrics

    import lyap_rl.report.aggregate as aggregate

    ours = aggregate.iqm_and_median
    public = lambda x: np.array([metrics.aggregate_iqm(x), np.median(x)])  # noqa: E731
    for i in range(a.repeats):
        for name, fn in (("iqm_and_median", ours), ("rliable aggregate_iqm + np.median", public)):
            aggregate.iqm_and_median = fn
            t = time.perf_counter()
            aggregate.build_report(a.folder)
            print(f"repeat {i}: build_report({a.folder}) with {name}: {time.perf_counter() - t:.1f} s", flush=True)
    aggregate.iqm_and_median = ours


if __name__ == "__main__":
    main()
