"""Parity study: lyap_rl's fixed-rate SAC against Stable-Baselines3's ``SAC`` at identical hyperparameters.

Both learners train on the same Gymnasium env, the library's fixed-rate view of the task
(:func:`lyap_rl.environments.make_env` with ``fixed_rate_hz`` at the task's own control rate, one base step per
decision, so the task is the standard one), and both are evaluated by the same function here, on the same
episodes (reset seeds ``EVAL_SEEDS``), with their deterministic policy every ``--eval-every`` decisions.

The settings (``HYPER``) are Stable-Baselines3's SAC defaults (REFERENCE.md, "Standard SAC settings") with
``learning_starts = k_init = 1000`` random decisions (SB3's default is 100, RL Zoo's MuJoCo value 10,000), on
both sides: learning rates 3e-4, batch 256, buffer 1e6, gamma 0.99 per decision, tau 0.005, one gradient step
per decision, the temperature learned from 1.0 towards -dim(A), squared-error critic loss, ReLU MLPs of the
chosen width. Widths: 64x64 on every task (the library's width), and 256x256 (SB3's default) on Hopper.

Decided before running (the equivalence rule of the closing summary): the two are *at parity* on a task when the
95% bootstrap interval of the seed-level difference of final mean returns (lyap_rl - SB3, 5 seeds each, the
library's :func:`lyap_rl.seed_level.seed_difference`, with its permutation p) lies inside +-15% of SB3's IQM of
final returns; *not shown equivalent* when the interval crosses a margin; *different* when it excludes 0 and
crosses a margin.

Each run writes one record, ``OUT/records/TASK-w{WIDTH}-IMPL-s{SEED}.json`` (atomically, when it finishes),
and is skipped when its record exists, so the study resumes after an interruption. Nothing is asserted.

Run::

    python examples/benchmarks/parity_sb3.py run --workers 2            # every missing record of the plan
    python examples/benchmarks/parity_sb3.py run --task hopper --width 64 --seeds 0 --steps 3000   # a smoke run
    python examples/benchmarks/parity_sb3.py summarise --fill           # summary.json, curves.png, the docs table

Needs ``pip install -e ".[bench]"`` (Stable-Baselines3).
"""

from __future__ import annotations

import argparse
import concurrent.futures as cf
import dataclasses
import platform
import sys
import tempfile
import time
from pathlib import Path
from typing import TYPE_CHECKING, Any, Callable

import numpy as np

if TYPE_CHECKING:
    from lyap_rl import FixedSACConfig

OUT = Path(__file__).resolve().parents[1] / "results" / "parity"
EVAL_SEEDS = tuple(range(1000, 1010))
SEEDS = (0, 1, 2, 3, 4)
MARGIN = 0.15  # of SB3's IQM: the equivalence margin, fixed before the study ran


@dataclasses.dataclass(frozen=True)
class Task:
    env: str  # a lyap_rl environment name
    rate_hz: float  # the task's own control rate: one base step per decision
    steps: int = 100_000


TASKS = {"hopper": Task("gym:Hopper-v5", 125.0), "halfcheetah": Task("gym:HalfCheetah-v5", 20.0),
         "reacher": Task("dmc:reacher-easy", 50.0)}
# (task, width) cells of the study, in the order they run
PLAN = (("hopper", 64), ("halfcheetah", 64), ("reacher", 64), ("hopper", 256))
HYPER = {"learning_rate": 3e-4, "batch_size": 256, "buffer_size": 1_000_000, "gamma": 0.99, "tau": 0.005,
         "learning_starts": 1000, "init_temperature": 1.0, "gradient_steps_per_decision": 1,
         "critic_loss": "mse", "activation": "relu", "target_entropy": "-dim(A)"}


def record_path(out: Path, task: str, width: int, impl: str, seed: int) -> Path:
    return out / "records" / f"{task}-w{width}-{impl}-s{seed}.json"


def evaluate(act: Callable[[np.ndarray], np.ndarray], env: Any, seeds: tuple[int, ...]) -> dict[str, list]:
    """Return and length of one deterministic episode per reset seed (the same function for both learners)."""
    returns, lengths = [], []
    for s in seeds:
        obs, _ = env.reset(seed=int(s))
        total, n, done = 0.0, 0, False
        while not done:
            obs, r, terminated, truncated, _ = env.step(act(obs))
            total, n, done = total + float(r), n + 1, terminated or truncated
        returns.append(total)
        lengths.append(n)
    return {"returns": returns, "lengths": lengths}


def make(task: Task) -> Any:
    from lyap_rl.environments import make_env

    return make_env(task.env, fixed_rate_hz=task.rate_hz)


def lyap_rl_config(task: Task, width: int) -> FixedSACConfig:
    """lyap_rl's side of the study: SB3's settings (``HYPER``) spelled in the library's configuration."""
    from lyap_rl import FixedSACConfig

    return FixedSACConfig(hidden=(width, width), actor_lr=HYPER["learning_rate"], critic_lr=HYPER["learning_rate"],
                         temperature_lr=HYPER["learning_rate"], batch_size=HYPER["batch_size"],
                         buffer_size=HYPER["buffer_size"], gamma=HYPER["gamma"], tau=HYPER["tau"],
                         k_init=HYPER["learning_starts"], init_temperature=HYPER["init_temperature"],
                         temperature="auto", utd=1.0, critic_loss="mse", critic_layer_norm=False,
                         fixed_rate_hz=task.rate_hz)


def train_lyap_rl(task: Task, width: int, seed: int, steps: int, every: int) -> dict[str, Any]:
    from lyap_rl import TrainConfig, Trainer
    from lyap_rl.train import load_agent

    cfg = lyap_rl_config(task, width)
    marks = tuple(range(every, steps + 1, every))
    with tempfile.TemporaryDirectory() as tmp:
        run = Path(tmp) / "run"
        # one checkpoint at the end (the replay buffer of 1e6 is not rewritten every few thousand decisions)
        tc = TrainConfig(steps=steps, seed=seed, eval_every=0, eval_episodes=1, progress=False, snapshots=marks,
                         checkpoint_every=steps, checkpoint_seconds=1e9, torch_threads=1)
        t0, c0 = time.perf_counter(), time.process_time()
        Trainer("sac", task.env, run, cfg, tc).run()
        seconds, cpu = time.perf_counter() - t0, time.process_time() - c0
        curve = []
        for k in marks:
            agent, env, _ = load_agent(run, snapshot=k)
            curve.append({"decision": k, **evaluate(lambda o: agent.act(o, True), env, EVAL_SEEDS)})
            env.close()
    return {"train_seconds": seconds, "train_cpu_seconds": cpu, "curve": curve}


def train_sb3(task: Task, width: int, seed: int, steps: int, every: int) -> dict[str, Any]:
    import torch
    from stable_baselines3 import SAC
    from stable_baselines3.common.callbacks import BaseCallback

    torch.set_num_threads(1)
    env, eval_env = make(task), make(task)
    curve: list[dict] = []
    spent = [0.0, 0.0]  # wall and CPU seconds spent evaluating, taken out of the training time

    class Evaluate(BaseCallback):
        def _on_step(self) -> bool:
            if self.num_timesteps % every == 0:
                t0, c0 = time.perf_counter(), time.process_time()
                act = lambda o: self.model.predict(o, deterministic=True)[0]  # noqa: E731
                curve.append({"decision": self.num_timesteps, **evaluate(act, eval_env, EVAL_SEEDS)})
                spent[0] += time.perf_counter() - t0
                spent[1] += time.process_time() - c0
            return True

    model = SAC("MlpPolicy", env, learning_rate=HYPER["learning_rate"], buffer_size=HYPER["buffer_size"],
                learning_starts=HYPER["learning_starts"], batch_size=HYPER["batch_size"], tau=HYPER["tau"],
                gamma=HYPER["gamma"], train_freq=1, gradient_steps=1, ent_coef="auto_1.0",
                policy_kwargs={"net_arch": [width, width]}, device="cpu", seed=seed, verbose=0)
    t0, c0 = time.perf_counter(), time.process_time()
    model.learn(total_timesteps=steps, callback=Evaluate())
    seconds, cpu = time.perf_counter() - t0 - spent[0], time.process_time() - c0 - spent[1]
    env.close()
    eval_env.close()
    return {"train_seconds": seconds, "train_cpu_seconds": cpu, "curve": curve}


def run_one(out: Path, task_name: str, width: int, impl: str, seed: int, steps: int | None, every: int) -> Path:
    import torch

    from lyap_rl.files import write_json

    torch.set_num_threads(1)
    task = TASKS[task_name]
    steps = steps or task.steps
    train = {"lyap_rl": train_lyap_rl, "sb3": train_sb3}[impl]
    result = train(task, width, seed, steps, every)
    versions = {"python": platform.python_version(), "torch": torch.__version__}
    if impl == "sb3":
        import stable_baselines3

        versions["stable_baselines3"] = stable_baselines3.__version__
    record = {"task": task_name, "env": task.env, "rate_hz": task.rate_hz, "width": width, "impl": impl,
              "seed": seed, "steps": steps, "eval_every": every, "eval_seeds": list(EVAL_SEEDS), "hyper": HYPER,
              "seconds_per_decision": result["train_seconds"] / steps,
              "cpu_seconds_per_decision": result["train_cpu_seconds"] / steps, **result, "versions": versions,
              "machine": platform.processor() or platform.machine()}
    path = record_path(out, task_name, width, impl, seed)
    path.parent.mkdir(parents=True, exist_ok=True)
    write_json(path, record)
    return path


def cmd_run(args: argparse.Namespace) -> None:
    cells = [(t, w) for t, w in PLAN if (args.task in (None, t)) and (args.width in (None, w))]
    jobs = [(t, w, impl, s) for t, w in cells for s in args.seeds for impl in ("lyap_rl", "sb3")
            if args.force or not record_path(args.out, t, w, impl, s).exists()]
    print(f"{len(jobs)} runs to do")
    with cf.ProcessPoolExecutor(max_workers=args.workers, max_tasks_per_child=1) as pool:
        futures = {pool.submit(run_one, args.out, t, w, impl, s, args.steps, args.eval_every): (t, w, impl, s)
                   for t, w, impl, s in jobs}
        for f in cf.as_completed(futures):
            try:
                print("done", f.result(), flush=True)
            except Exception as exc:  # one failed run does not stop the others
                print("failed", futures[f], f"{type(exc).__name__}: {exc}", flush=True)


def iqm(x: np.ndarray) -> float:
    from scipy.stats import trim_mean

    return float(trim_mean(x, 0.25))


def _median(records: list[dict], key: str) -> float | None:
    values = [r[key] for r in records if key in r]
    return float(np.median(values)) if values else None


def summarise(out: Path) -> dict[str, Any]:
    """Per (task, width): each learner's final returns, IQM, the seed-level difference and the verdict."""
    from lyap_rl.files import read_json
    from lyap_rl.seed_level import seed_difference

    records = [read_json(p, "parity record") for p in sorted((out / "records").glob("*.json"))]
    cells = []
    for task, width in PLAN:
        rec = {impl: sorted((r for r in records if (r["task"], r["width"], r["impl"]) == (task, width, impl)),
                            key=lambda r: r["seed"]) for impl in ("lyap_rl", "sb3")}
        if not rec["lyap_rl"] or not rec["sb3"]:
            continue
        final = {impl: np.array([np.mean(r["curve"][-1]["returns"]) for r in rs]) for impl, rs in rec.items()}
        d = seed_difference(final["lyap_rl"], final["sb3"])
        margin = MARGIN * abs(iqm(final["sb3"]))
        if d.ci is None:
            verdict = "too few seeds"
        elif -margin <= d.ci[0] and d.ci[1] <= margin:
            verdict = "at parity"
        elif d.ci[0] > 0 or d.ci[1] < 0:
            verdict = "different"
        else:
            verdict = "not shown equivalent"
        cells.append({
            "task": task, "env": TASKS[task].env, "width": width,
            "seeds": {impl: [r["seed"] for r in rs] for impl, rs in rec.items()},
            "final_returns": {impl: v.tolist() for impl, v in final.items()},
            "final_lengths": {impl: [float(np.mean(r["curve"][-1]["lengths"])) for r in rs] for impl, rs in rec.items()},
            "iqm": {impl: iqm(v) for impl, v in final.items()},
            "seconds_per_decision": {impl: _median(rs, "seconds_per_decision") for impl, rs in rec.items()},
            # CPU time of the one-threaded run: unaffected by what else the machine ran (records that have it)
            "cpu_seconds_per_decision": {impl: _median(rs, "cpu_seconds_per_decision") for impl, rs in rec.items()},
            # JSON has no NaN: an undefined p (too few seeds) is null, in the file and in memory alike
            "difference": {k: (None if isinstance(v, float) and v != v else v) for k, v in d.to_dict().items()},
            "margin": margin, "verdict": verdict,
            "curves": {impl: {"decisions": [c["decision"] for c in rs[0]["curve"]],
                              "mean_return": [[float(np.mean(c["returns"])) for c in r["curve"]] for r in rs]}
                       for impl, rs in rec.items()}})
    return {"margin_fraction": MARGIN, "eval_seeds": list(EVAL_SEEDS), "hyper": HYPER, "cells": cells}


def _ms(v: float | None) -> str:
    return "-" if v is None else f"{1e3 * v:.2f}"


def table(summary: dict[str, Any]) -> str:
    """Markdown: one row per (task, width): each learner's final mean returns by seed (n = seeds), their IQMs,
    the seed-level difference with its interval and permutation p, the margin, the verdict, and the median
    wall-clock and CPU milliseconds per decision of training."""
    lines = ["| task | width | lyap_rl final returns | SB3 final returns | IQM lyap_rl / SB3 | lyap_rl - SB3 [95% CI] "
             "| permutation p | margin | verdict | ms per decision, wall (CPU): lyap_rl / SB3 |",
             "|---|---|---|---|---|---|---|---|---|---|"]
    for c in summary["cells"]:
        d = c["difference"]
        ci = "" if d["ci"] is None else f" [{d['ci'][0]:,.0f}, {d['ci'][1]:,.0f}]"
        p = "-" if d["p_value"] is None else f"{d['p_value']:.3g}"
        fr = {k: ", ".join(f"{x:,.0f}" for x in v) for k, v in c["final_returns"].items()}
        wall, cpu = c["seconds_per_decision"], c["cpu_seconds_per_decision"]
        lines.append(f"| {c['env']} | {c['width']}x{c['width']} | {fr['lyap_rl']} (n={d['n_x']}) | {fr['sb3']} "
                     f"(n={d['n_y']}) | {c['iqm']['lyap_rl']:,.0f} / {c['iqm']['sb3']:,.0f} | {d['difference']:,.0f}{ci} "
                     f"| {p} | +-{c['margin']:,.0f} | {c['verdict']} | {_ms(wall['lyap_rl'])} ({_ms(cpu['lyap_rl'])}) / "
                     f"{_ms(wall['sb3'])} ({_ms(cpu['sb3'])}) |")
    return "\n".join(lines)


def figure(summary: dict[str, Any], path: Path) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    cells = summary["cells"]
    fig, axes = plt.subplots(1, max(len(cells), 1), figsize=(4.2 * max(len(cells), 1), 3.4), squeeze=False)
    for ax, c in zip(axes[0], cells):
        for impl, colour in (("lyap_rl", "tab:blue"), ("sb3", "tab:orange")):
            cv = c["curves"][impl]
            x = np.array(cv["decisions"]) / 1000
            for y in cv["mean_return"]:
                ax.plot(x, y, color=colour, alpha=0.25, lw=0.8)
            ax.plot(x, np.median(np.array(cv["mean_return"]), axis=0), color=colour, lw=2,
                    label=f"{impl} (median of {len(cv['mean_return'])})")
        ax.set_title(f"{c['env']} {c['width']}x{c['width']}", fontsize=9)
        ax.set_xlabel("decisions (thousands)")
        ax.set_ylabel("mean return, 10 episodes")
        ax.legend(fontsize=7)
    fig.tight_layout()
    fig.savefig(path, dpi=110)
    plt.close(fig)


ROOT = Path(__file__).resolve().parents[2]
PAGES = (("docs/results/parity.md", "parity-table"),)  # where the table goes (a test binds it to summary.json)


def cmd_summarise(args: argparse.Namespace) -> None:
    from lyap_rl.files import write_json
    from lyap_rl.report import fill_block

    s = summarise(args.out)
    args.out.mkdir(parents=True, exist_ok=True)
    write_json(args.out / "summary.json", s)
    figure(s, args.out / "curves.png")
    if args.fill:
        for page, block in PAGES:
            fill_block(ROOT / page, block, table(s))
    print(table(s))


def main(argv: list[str] | None = None) -> None:
    p = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    sub = p.add_subparsers(dest="cmd", required=True)
    r = sub.add_parser("run", help="train and evaluate every missing run of the plan")
    r.add_argument("--task", choices=sorted(TASKS))
    r.add_argument("--width", type=int, choices=sorted({w for _, w in PLAN}))
    r.add_argument("--seeds", type=int, nargs="+", default=list(SEEDS))
    r.add_argument("--steps", type=int, help="decisions per run (default: the task's budget)")
    r.add_argument("--eval-every", type=int, default=10_000)
    r.add_argument("--workers", type=int, default=1)
    r.add_argument("--force", action="store_true", help="redo runs whose record exists")
    r.add_argument("--out", type=Path, default=OUT)
    s = sub.add_parser("summarise", help="summary.json and curves.png from the records, the table printed")
    s.add_argument("--out", type=Path, default=OUT)
    s.add_argument("--fill", action="store_true", help="also write the table into the docs page (PAGES)")
    args = p.parse_args(argv)
    {"run": cmd_run, "summarise": cmd_summarise}[args.cmd](args)


if __name__ == "__main__":
    sys.exit(main())
