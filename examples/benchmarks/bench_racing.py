"""Benchmark: MOSEAC, SEAC, CTCO and SAC-20Hz on the racing task (one seed; ``lyap-rl sweep`` for several).

For each algorithm: decisions until the first completed lap (in training, and at
the periodic deterministic evaluations), then an evaluation of the final policy
and of the best evaluated policy: lap rate, energy (decisions) per lap, lap time.
Runs resume from their checkpoints, so an interrupted benchmark continues where it
stopped. Prints a markdown table and writes OUT/results.json. Nothing is asserted.

Run: ``python examples/benchmarks/bench_racing.py --steps 40000 --out runs/bench``
(``--jobs 2`` trains two algorithms at once on a 2-core machine).
"""

from __future__ import annotations

import argparse
import csv
import math
from concurrent.futures import ProcessPoolExecutor
from pathlib import Path

from lyap_rl.files import write_json

ALGOS = ("moseac", "seac", "ctco", "sac")


def train_one(algo: str, steps: int, seed: int, out: str, eval_every: int) -> str:
    from lyap_rl import Trainer, TrainConfig
    from lyap_rl import checkpoint as ckpt

    run = Path(out) / f"{algo}-s{seed}"
    tc = TrainConfig(steps=steps, seed=seed, eval_every=eval_every, eval_episodes=3, checkpoint_every=5000,
                     progress=False)
    if (run / "checkpoint.pt").exists():
        done = ckpt.load(run / "checkpoint.pt")["loop"]["decision"]
        if done < steps:
            Trainer.from_run_dir(run, steps=steps).run(resume=True)
    else:
        Trainer(algo, "racing", run, train_config=tc).run()
    return str(run)


def first_lap(run: Path) -> tuple[float, float]:
    with (run / "metrics.csv").open() as f:
        train = [int(r["decision"]) for r in csv.DictReader(f) if r["success"] == "1"]
    with (run / "eval_metrics.csv").open() as f:
        ev = [int(r["decision"]) for r in csv.DictReader(f) if float(r["success_rate"]) > 0]
    return (train[0] if train else math.nan), (ev[0] if ev else math.nan)


def evaluate_run(run: Path, episodes: int, best: bool) -> dict:
    from lyap_rl.evaluate import evaluate
    from lyap_rl.train import load_agent

    agent, env, _ = load_agent(run, best)
    return evaluate(agent, env, episodes, seed=10_000).summary()


def main() -> None:
    p = argparse.ArgumentParser()
    p.add_argument("--steps", type=int, default=40_000)
    p.add_argument("--seed", type=int, default=0)
    p.add_argument("--out", default="runs/bench")
    p.add_argument("--eval-every", type=int, default=2500)
    p.add_argument("--episodes", type=int, default=10)
    p.add_argument("--jobs", type=int, default=1)
    p.add_argument("--algos", nargs="+", default=list(ALGOS))
    a = p.parse_args()
    with ProcessPoolExecutor(a.jobs) as pool:
        runs = list(pool.map(train_one, a.algos, [a.steps] * len(a.algos), [a.seed] * len(a.algos),
                             [a.out] * len(a.algos), [a.eval_every] * len(a.algos)))
    rows = []
    for algo, run in zip(a.algos, map(Path, runs)):
        tr_lap, ev_lap = first_lap(run)
        final = evaluate_run(run, a.episodes, best=False)
        best = evaluate_run(run, a.episodes, best=True)
        rows.append({"algo": algo, "first_lap_train": tr_lap, "first_lap_eval": ev_lap, "final": final, "best": best})
    write_json(Path(a.out, "results.json"), {"steps": a.steps, "seed": a.seed, "rows": rows})

    def f(x, d=1):
        return "-" if x != x else f"{x:.{d}f}"

    print("| method | decisions to first lap (train / eval) | policy | laps | energy per lap | lap time (s) |")
    print("|---|---|---|---|---|---|")
    for r in rows:
        for which in ("final", "best"):
            s = r[which]
            print(f"| {r['algo']} | {f(r['first_lap_train'], 0)} / {f(r['first_lap_eval'], 0)} | {which} | "
                  f"{s['success_rate'] * 100:.0f}% of {s['episodes']} | {f(s['energy_per_success'])} +- {f(s['energy_per_success_sd'])} | "
                  f"{f(s['time_per_success'], 2)} +- {f(s['time_per_success_sd'], 2)} |")


if __name__ == "__main__":
    main()
