"""Command line: ``lyap-rl train | evaluate | compare | verify``.

``lyap-rl train`` with no arguments is the main job: MOSEAC on the racing task
with the default budget (about 10 minutes on 2 cores), then an evaluation,
leaving a run folder with config.json, metrics.csv, checkpoint.pt, curves.png
and eval.json.
"""

from __future__ import annotations

import argparse
import json
import math
import sys
from pathlib import Path

from .config import ALGO_CONFIGS, TrainConfig, default_algo_config, load_config_file
from .environments import ENV_NAMES

DEFAULT_STEPS = 60_000


def _fmt(v) -> str:
    if isinstance(v, float):
        return "nan" if math.isnan(v) else f"{v:.3f}"
    return str(v)


def format_table(rows: list[dict], columns: list[str]) -> str:
    """Plain-text table (one header line, one line per row)."""
    cells = [[_fmt(r.get(c, "")) for c in columns] for r in rows]
    widths = [max(len(c), *(len(x[i]) for x in cells)) for i, c in enumerate(columns)]
    line = lambda vals: "  ".join(v.rjust(w) for v, w in zip(vals, widths))  # noqa: E731
    return "\n".join([line(columns), line(["-" * w for w in widths]), *(line(x) for x in cells)])


def cmd_train(args: argparse.Namespace) -> int:
    from .train import Trainer

    if args.resume:
        overrides = {"steps": args.steps} if args.steps is not None else {}
        if args.no_progress:
            overrides["progress"] = False
        trainer = Trainer.from_run_dir(args.resume, **overrides)
        result = trainer.run(resume=True)
    else:
        file_cfg = load_config_file(args.config) if args.config else {}
        algo_cfg = default_algo_config(args.algo, args.env, **file_cfg.get("algo", {}))
        train_d = {"steps": DEFAULT_STEPS, **file_cfg.get("train", {})}
        if args.steps is not None:
            train_d["steps"] = args.steps
        if args.seed is not None:
            train_d["seed"] = args.seed
        if args.no_progress:
            train_d["progress"] = False
        train_cfg = TrainConfig(**train_d)
        out = args.out or f"runs/{args.algo}-{args.env}-s{train_cfg.seed}"
        trainer = Trainer(args.algo, args.env, out, algo_cfg, train_cfg, file_cfg.get("env", {}))
        result = trainer.run()
    print(f"trained {result.decisions} decisions, {result.episodes} episodes, {result.updates} updates "
          f"in {result.wall_time:.0f} s ({result.decisions_per_s:.0f} decisions/s) -> {result.run_dir}")
    if args.eval_episodes > 0:
        return _evaluate(result.run_dir, args.eval_episodes)
    return 0


def _evaluate(run_dir: str | Path, episodes: int, best: bool = False) -> int:
    from . import checkpoint as ckpt
    from .evaluate import evaluate
    from .train import BEST, load_agent

    run_dir = Path(run_dir)
    agent, env, trainer = load_agent(run_dir, best)
    if best:
        label = f"best policy (evaluated best at decision {ckpt.load(run_dir / BEST)['decision']})"
    else:
        label = "final policy"
    res = evaluate(agent, env, episodes, trainer.train_config.seed + 1)
    out = run_dir / ("eval_best.json" if best else "eval.json")
    out.write_text(json.dumps({"policy": label, **res.to_dict()}, indent=2))
    rows = [{"episode": i, "return": e.ret, "energy": e.energy, "sim_time": e.sim_time,
             "lap": e.lap_completed, "progress": e.progress} for i, e in enumerate(res.episodes)]
    print(format_table(rows, ["episode", "return", "energy", "sim_time", "lap", "progress"]))
    s = res.summary()
    print(f"laps {s['lap_rate'] * 100:.0f}%  energy/lap {_fmt(s['energy_per_lap'])}  lap time {_fmt(s['lap_time'])} s"
          f"  ({label}) -> {out}")
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    return _evaluate(args.run_dir, args.episodes, args.best)


def cmd_compare(args: argparse.Namespace) -> int:
    """Evaluate several runs on the same episode seeds; descriptives and paired tests against the first."""
    import numpy as np

    from .evaluate import evaluate
    from .stats import describe, paired_test
    from .train import load_agent

    results = {}
    for run in args.run_dirs:
        agent, env, trainer = load_agent(run, args.best)
        results[run] = evaluate(agent, env, args.episodes, seed=args.seed)
        env.close()
    ref = args.run_dirs[0]
    out = {"episodes": args.episodes, "seed": args.seed, "reference": ref, "runs": {}}
    rows = []
    for run, res in results.items():
        entry = {"lap_rate": res.lap_rate}
        laps = res.laps()
        for metric, get in (("energy", lambda e: e.energy), ("lap_time", lambda e: e.sim_time)):
            if len(laps) >= 2:
                entry[metric] = describe(np.array([get(e) for e in laps])).__dict__
            # pairs: episodes in which both this run and the reference completed the lap
            both = [(get(x), get(y)) for x, y in zip(res.episodes, results[ref].episodes)
                    if x.lap_completed and y.lap_completed]
            if run != ref and len(both) >= 2:
                a, b = np.array(both).T
                entry[f"{metric}_vs_reference"] = paired_test(a, b).to_dict()
        out["runs"][run] = entry
        e, t = entry.get("energy", {}), entry.get("lap_time", {})
        rows.append({"run": run, "laps": f"{res.lap_rate * 100:.0f}%", "energy": e.get("mean", float("nan")),
                     "energy_sd": e.get("sd", float("nan")), "lap_time": t.get("mean", float("nan")),
                     "lap_time_sd": t.get("sd", float("nan")),
                     "p_energy": entry.get("energy_vs_reference", {}).get("p_value", float("nan")),
                     "p_time": entry.get("lap_time_vs_reference", {}).get("p_value", float("nan"))})
    Path(args.out).write_text(json.dumps(out, indent=2))
    print(format_table(rows, ["run", "laps", "energy", "energy_sd", "lap_time", "lap_time_sd", "p_energy", "p_time"]))
    print(f"paired t-tests against {ref} on episodes both completed -> {args.out}")
    return 0


def cmd_verify(args: argparse.Namespace) -> int:
    from lyap_rl.proofs.runner import main as verify_main

    return verify_main(quick=args.quick, out=args.out, seed=args.seed, only=args.only)


def build_parser() -> argparse.ArgumentParser:
    p = argparse.ArgumentParser(prog="lyap-rl", description=__doc__.split("\n\n")[0])
    sub = p.add_subparsers(dest="command")
    t = sub.add_parser("train", help="train an agent (default: MOSEAC on the racing task, then evaluate)")
    t.add_argument("--algo", choices=sorted(ALGO_CONFIGS), default="moseac")
    t.add_argument("--env", choices=ENV_NAMES, default="racing")
    t.add_argument("--steps", type=int, default=None, help=f"decisions (default {DEFAULT_STEPS})")
    t.add_argument("--seed", type=int, default=None)
    t.add_argument("--out", default=None, help="run folder (default runs/ALGO-ENV-sSEED)")
    t.add_argument("--config", default=None, help='JSON file {"algo": {...}, "train": {...}, "env": {...}}')
    t.add_argument("--resume", default=None, metavar="DIR", help="continue the run in DIR from its checkpoint")
    t.add_argument("--eval-episodes", type=int, default=5, help="episodes of the final evaluation (0: none)")
    t.add_argument("--no-progress", action="store_true", help="no progress bar")
    t.set_defaults(func=cmd_train)
    e = sub.add_parser("evaluate", help="evaluate a run folder's checkpoint; writes DIR/eval.json")
    e.add_argument("run_dir")
    e.add_argument("--episodes", type=int, default=10)
    e.add_argument("--best", action="store_true", help="evaluate best_checkpoint.pt (writes eval_best.json)")
    e.set_defaults(func=cmd_evaluate)
    c = sub.add_parser("compare", help="evaluate runs on the same seeds; descriptives and paired t-tests")
    c.add_argument("run_dirs", nargs="+", help="run folders; the first is the reference")
    c.add_argument("--episodes", type=int, default=30)
    c.add_argument("--seed", type=int, default=12345)
    c.add_argument("--best", action="store_true", help="use each run's best_checkpoint.pt")
    c.add_argument("--out", default="compare.json")
    c.set_defaults(func=cmd_compare)
    v = sub.add_parser("verify", help="check the paper's mathematical claims; writes DIR/report.md and report.json")
    v.add_argument("--quick", action="store_true", help="small instances (about a minute)")
    v.add_argument("--out", default="verify_report")
    v.add_argument("--seed", type=int, default=0)
    v.add_argument("--only", nargs="*", default=None, help="claim module prefixes, e.g. claim3")
    v.set_defaults(func=cmd_verify)
    return p


def main(argv: list[str] | None = None) -> int:
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(argv or ["train"])
    if args.command is None:
        args = parser.parse_args(["train", *argv])
    try:
        return int(args.func(args) or 0)
    except ValueError as exc:  # configuration errors: one clear line, no traceback
        print(f"lyap-rl: error: {exc}", file=sys.stderr)
        return 2


if __name__ == "__main__":
    raise SystemExit(main())
