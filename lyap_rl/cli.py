"""Command line: ``lyap-rl train | evaluate | compare | export | trust | sweep | report | verify``.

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

import numpy as np

from .config import ALGORITHMS, NAMED_PRESETS, TrainConfig, load_config_file
from .environments import ENV_NAMES
from .runfolder import run_name

DEFAULT_STEPS = TrainConfig.steps  # one default for the CLI and the Python API
TRUST_HELP = ("rebuild an environment that imports code (a factory 'package.module:function') named by the run "
              "folder; only for folders whose code you trust (lyap_rl.trust)")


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
    from .config import RunConfig
    from .train import Trainer

    if args.resume:
        clash = [f"--{k.replace('_', '-')}" for k in ("algo", "env", "config", "seed", "out", "preset", "env_kwarg")
                 if getattr(args, k) is not None]
        if clash or args.overwrite:
            raise ValueError(f"--resume continues the run as configured in its folder; {', '.join(clash or ['--overwrite'])}"
                             " cannot be combined with it (only --steps, --eval-episodes, --no-progress)")
        overrides = {"steps": args.steps} if args.steps is not None else {}
        if args.no_progress:
            overrides["progress"] = False
        trainer = Trainer.from_run_dir(args.resume, trust_code=args.trust_code, **overrides)
        result = trainer.run(resume=True)
    else:
        algo, env = args.algo or "moseac", args.env or "racing"
        sections = load_config_file(args.config) if args.config else {}
        if args.env_kwarg:
            kwargs = _env_kwargs(args.env_kwarg)
            twice = sorted(set(kwargs) & set(sections.get("env", {})))
            if twice:
                raise ValueError(f"--env-kwarg {', '.join(twice)}: also set in {args.config}'s env section; give "
                                 "each setting once")
            sections = {**sections, "env": {**sections.get("env", {}), **kwargs}}
        train = {"steps": DEFAULT_STEPS, **sections.get("train", {})}
        # resolved once (its env built once to check it); the file is validated as written, so a flag
        # overriding a field must not hide a bad value there
        try:
            rc = RunConfig.build(algo, env, {**sections, "train": train}, preset=args.preset)
        except ValueError as err:
            raise ValueError(f"{args.config}: {err}" if args.config else str(err)) from None
        for key, value in (("steps", args.steps), ("seed", args.seed)):
            if value is not None:
                train[key] = value
        if args.no_progress:
            train["progress"] = False
        rc.train = TrainConfig.from_dict(train, "train")  # the flags touch the train section only
        out = args.out or f"runs/{run_name(algo, rc.env_name, rc.train.seed)}"
        trainer = Trainer.from_config(rc, out)
        result = trainer.run(overwrite=args.overwrite)
    print(f"trained {result.decisions} decisions, {result.episodes} episodes, {result.updates} updates "
          f"in {result.wall_time:.0f} s ({result.decisions_per_s:.0f} decisions/s) -> {result.run_dir}")
    if args.eval_episodes > 0:
        # a new run's environment is the one typed on this command line: the user's own
        return _evaluate(result.run_dir, args.eval_episodes, trust_code=args.trust_code or not args.resume)
    return 0


def _env_kwargs(items: list[str]) -> dict:
    """``["d_max=0.2", "frame_skip=1"]`` -> ``{"d_max": 0.2, "frame_skip": 1}``: each value read as JSON where it
    parses (a number, true/false, a list), else kept as a string."""
    out: dict = {}
    for item in items:
        key, sep, raw = item.partition("=")
        key = key.strip()
        if not sep or not key:
            raise ValueError(f"--env-kwarg must be KEY=VALUE (e.g. d_max=0.2), got {item!r}")
        if key in out:
            raise ValueError(f"--env-kwarg {key}: given twice")
        try:
            out[key] = json.loads(raw)
        except json.JSONDecodeError:
            out[key] = raw
    return out


def _evaluate(run_dir: str | Path, episodes: int, best: bool = False, trust_code: bool = False) -> int:
    from .evaluate import evaluate
    from .files import write_json
    from .train import load_agent_at

    run_dir = Path(run_dir)
    agent, env, trainer, decision = load_agent_at(run_dir, best, trust_code=trust_code)
    try:
        res = evaluate(agent, env, episodes, trainer.train_config.seed + 1)
    finally:
        env.close()
    if best:
        label = f"best policy (evaluated best at decision {decision})"
    else:
        label = "final policy"
    from .runfolder import EVAL, EVAL_BEST

    out = run_dir / (EVAL_BEST if best else EVAL)
    write_json(out, {"policy": label, **res.to_dict()})
    rows = [{"episode": i, "return": e.ret, "energy": e.energy, "sim_time": e.sim_time,
             "success": e.success, "success_time": e.success_time, "progress": e.progress}
            for i, e in enumerate(res.episodes)]
    print(format_table(rows, ["episode", "return", "energy", "sim_time", "success", "success_time", "progress"]))
    s = res.summary()
    n = s["episodes"]
    spread = (f"sd {_fmt(float(np.std([e.ret for e in res.episodes], ddof=1)))} over {n} episodes" if n > 1
              else "1 episode")
    line = (f"return {_fmt(s['mean_return'])} ({spread})  decisions/episode {_fmt(s['mean_energy'])}  "
            f"time {_fmt(s['mean_sim_time'])} s")
    if res.successes():  # a task read by its goal as well; one without a success is read by its return alone
        line += (f"  success {s['success_rate'] * 100:.0f}%  energy/success {_fmt(s['energy_per_success'])}  "
                 f"time/success {_fmt(s['time_per_success'])} s")
    else:
        line += "  (no episode succeeded)"
    print(f"{line}  ({label}) -> {out}")
    return 0


def cmd_evaluate(args: argparse.Namespace) -> int:
    rc = _evaluate(args.run_dir, args.episodes, args.best, args.trust_code)
    if args.video:
        from .train import load_agent

        agent, env, trainer = load_agent(args.run_dir, args.best, trust_code=args.trust_code)
        try:
            from .envs.registry import has_laps

            if not has_laps(trainer.env_name):
                raise ValueError(f"--video renders a task whose success is a lap of a track (racing); this run "
                                 f"trained on {trainer.env_name!r}")
            from .envs.render import render_policy
            from .seeding import episode_seed

            # the start of the evaluation's episode 0 above, so the video shows that episode
            res = render_policy(agent, env, args.video, seed=episode_seed(trainer.train_config.seed + 1, "eval", 0))
        finally:
            env.close()
        print(f"video of episode 0: {res['decisions']} decisions, {res['sim_time']:.2f} s simulated, "
              f"{'lap' if res['success'] else 'no lap'} -> {res['path']}")
    return rc


def cmd_compare(args: argparse.Namespace) -> int:
    """Evaluate several runs on the same episode seeds and compare them with the first
    (:func:`lyap_rl.report.compare_policies`)."""
    from .evaluate import evaluate
    from .files import write_json
    from .report import compare_policies
    from .report.records import time_limit_of
    from .train import load_agent

    out_path = Path(args.out) if args.out is not None else Path(args.run_dirs[0]) / "compare.json"
    if out_path.is_dir():
        raise ValueError(f"--out {out_path} is a folder; give a file name such as compare.json")
    loaded = {run: load_agent(run, args.best, trust_code=args.trust_code) for run in args.run_dirs}  # a bad folder fails before any evaluation
    limits = {run: time_limit_of(tr.env_name, tr.env_kwargs) for run, (_, _, tr) in loaded.items()}
    stated = [t for t in limits.values() if math.isfinite(t)]
    if len(set(stated)) > 1:
        for _, env, _ in loaded.values():
            env.close()
        raise ValueError(f"run_dirs must share one episode time limit to be compared episode by episode, got {limits}")
    # the time to finish needs the limit a failure is counted at; without one for every run there is no such figure
    limit = stated[0] if len(stated) == len(limits) else None
    results = {}
    for run, (agent, env, _) in loaded.items():
        try:
            results[run] = evaluate(agent, env, args.episodes, seed=args.seed)
        finally:
            env.close()
    comparison = compare_policies(results, args.run_dirs[0], time_limit=limit, seed=args.seed)
    write_json(out_path, comparison.to_dict())
    print(comparison.table())
    finish = (f"time to finish, a failure at the {limit:g} s limit" if limit is not None
              else "no time to finish: the task's settings state no time limit")
    if comparison.has_goal:
        print(f"p: paired t-test / Wilcoxon signed-rank against {args.run_dirs[0]}, over every episode (return, "
              f"decisions, {finish}) and over the episodes both succeeded in (energy); these {args.episodes} episodes "
              f"compare these policies, not their methods -> {out_path}")
    else:
        print(f"p: paired t-test / Wilcoxon signed-rank against {args.run_dirs[0]}, over every episode (no episode "
              f"succeeded, so the task is compared by its return); these {args.episodes} episodes compare these "
              f"policies, not their methods -> {out_path}")
    return 0


def cmd_export(args: argparse.Namespace) -> int:
    from .export import export_policy

    which = "best" if args.best else "final"
    if args.format in ("onnx", "torchscript"):
        from .export import export_onnx, export_torchscript

        write = export_onnx if args.format == "onnx" else export_torchscript
        path = write(args.run_dir, args.out, best=args.best, trust_code=args.trust_code)
        print(f"{which} policy of {args.run_dir} -> {path} (inputs obs (n, obs_dim); outputs control, duration in s)")
        return 0
    card = export_policy(args.run_dir, args.out, best=args.best, trust_code=args.trust_code)
    print(f"{which} policy of {args.run_dir} -> {card.parent} ({card.name}, policy.safetensors); load it with "
          "lyap_rl.load_policy")
    return 0


def cmd_trust(args: argparse.Namespace) -> int:
    from .trust import trust, trust_file, trusted_names

    if args.list:
        if args.env_name:
            raise ValueError("--list takes no env_name")
        names = sorted(trusted_names())
        print("\n".join(names) if names else f"no trusted names ({trust_file()})")
        return 0
    if not args.env_name:
        raise ValueError("env_name: give the environment name to trust (e.g. 'mypkg.envs:make_env'), or --list")
    path = trust(args.env_name, remove=args.remove)
    print(f"{'removed' if args.remove else 'trusted'} {args.env_name!r} -> {path}")
    return 0


def cmd_sweep(args: argparse.Namespace) -> int:
    from .sweep import main_sweep

    return main_sweep(args.config, args.out, args.backend, args.address, args.cpus, force=args.force)


def cmd_report(args: argparse.Namespace) -> int:
    from .report import REFERENCE, build_report, headline_table, read_summary, update_readme, write_report

    d = Path(args.dir)
    if args.evaluated_only and not args.export:
        raise ValueError("--evaluated-only says which runs --export copies; give --export DEST with it")
    if args.from_summary:
        rebuilding = [flag for flag, given in (("--include", args.include), ("--seeds", args.seeds),
                                                ("--methods", args.methods), ("--export", args.export),
                                                ("--reference", args.reference), ("--anchor", args.anchor),
                                                ("--evaluated-only", args.evaluated_only))
                     if given]
        if rebuilding:
            raise ValueError(f"--from-summary reads {d / 'summary.json'} as written; {', '.join(rebuilding)} "
                             "would rebuild the report (leave out --from-summary)")
        if not (d / "summary.json").is_file():
            raise ValueError(f"--from-summary: no summary.json in {d} (run lyap-rl report {d} first)")
    from .report.archive import has_records

    if args.from_summary or (not has_records(d) and (d / "summary.json").is_file() and not args.include):
        # a copied report, or one already written: its summary is the source
        summary = read_summary(d / "summary.json", args.env if args.markdown else None)
        message = f"summary {d / 'summary.json'}"
    else:
        report = build_report(d, reference=args.reference or REFERENCE, include=args.include, seeds=args.seeds,
                              methods=args.methods, anchor=args.anchor)
        path = write_report(report, figures="keep" if args.keep_figures else not args.no_figures)
        inv = report.inventory
        message = (f"{len(inv.to_dict()['used'])} runs used ({len(inv.missing)} missing, {len(inv.broken)} broken, "
                   f"{len(inv.unplanned)} outside the plan, {len(inv.incomplete)} used in part) -> {path}")
        summary = report.summary
        if args.export:
            from .report import export_records

            files = export_records(d, args.export, evaluated_only=args.evaluated_only)
            message += f"; {len(files)} record files -> {args.export}"
        for kind in ("broken", "unplanned"):
            for name, why in getattr(inv, kind).items():
                print(f"left out {name}: {why}", file=sys.stderr)
    if args.readme:
        update_readme(d / "summary.json", args.readme, env=args.env, block=args.block, table=args.table,
                      against=args.against)
    print(headline_table(summary, args.env) if args.markdown else message)
    return 0


def cmd_pack(args: argparse.Namespace) -> int:
    from .report.archive import pack, unpack

    if args.unpack:
        files = unpack(args.dir)
        print(f"{len(files)} record files -> {Path(args.dir) / 'runs'}")
    else:
        path = pack(args.dir)
        print(f"runs packed -> {path} ({path.stat().st_size / 1e6:.2f} MB)")
    return 0


def cmd_verify(args: argparse.Namespace) -> int:
    from lyap_rl.proofs.runner import main as verify_main

    if Path(args.out).exists() and not Path(args.out).is_dir():
        raise ValueError(f"--out {args.out} is a file; give a folder for report.md and report.json")

    return verify_main(quick=args.quick, out=args.out, seed=args.seed, only=args.only)


def _int_at_least(lo: int):
    def parse(text: str) -> int:
        try:
            v = int(text)
        except ValueError:
            raise argparse.ArgumentTypeError(f"must be an integer >= {lo}, got {text!r}") from None
        if v < lo:
            raise argparse.ArgumentTypeError(f"must be an integer >= {lo}, got {v}")
        return v

    parse.__name__ = f"integer >= {lo}"
    return parse


def build_parser() -> argparse.ArgumentParser:
    # the docstring's first line without its reStructuredText markup: --help is plain text
    p = argparse.ArgumentParser(prog="lyap-rl", description=__doc__.split("\n\n")[0].replace("``", ""))
    sub = p.add_subparsers(dest="command")
    t = sub.add_parser("train", help="train an agent (default: MOSEAC on the racing task, then evaluate)")
    t.add_argument("--algo", choices=sorted(ALGORITHMS), default=None, help="algorithm (default moseac)")
    t.add_argument("--env", default=None, metavar="ENV",
                   help=f"environment (default racing): {', '.join(ENV_NAMES)}, gym:ID (a Gymnasium id), "
                   "dmc:DOMAIN-TASK (a dm_control suite task) or package.module:function (a factory of a "
                   "fixed-step Gymnasium env); its settings go in the config file's env section")
    t.add_argument("--steps", type=_int_at_least(1), default=None, help=f"decisions (default {DEFAULT_STEPS})")
    t.add_argument("--seed", type=_int_at_least(0), default=None)
    t.add_argument("--out", default=None, help="run folder (default runs/ALGO-ENV-sSEED)")
    t.add_argument("--config", default=None, help='JSON file {"algo": {...}, "train": {...}, "env": {...}}')
    t.add_argument("--env-kwarg", action="append", default=None, metavar="KEY=VALUE",
                   help="an env setting (repeatable), e.g. --env-kwarg d_max=0.2: the wrapper's d_min, d_max, dt, "
                        "a registered task's settings or a Gymnasium env's keyword arguments")
    t.add_argument("--preset", choices=sorted(NAMED_PRESETS), default=None,
                   help="named settings under --config: 'paper' = the reference code's hyper-parameters")
    t.add_argument("--resume", default=None, metavar="DIR", help="continue the run in DIR from its checkpoint")
    t.add_argument("--overwrite", action="store_true", help="replace the run already in the --out folder (its own files only)")
    t.add_argument("--eval-episodes", type=_int_at_least(0), default=5,
                   help="episodes of the final evaluation (0: none)")
    t.add_argument("--no-progress", action="store_true", help="no progress bar")
    t.add_argument("--trust-code", action="store_true", help=TRUST_HELP)
    t.set_defaults(func=cmd_train)
    e = sub.add_parser("evaluate", help="evaluate a run folder's checkpoint; writes DIR/eval.json")
    e.add_argument("run_dir")
    e.add_argument("--episodes", type=_int_at_least(1), default=10)
    e.add_argument("--trust-code", action="store_true", help=TRUST_HELP)
    e.add_argument("--best", action="store_true", help="evaluate best_checkpoint.pt (writes eval_best.json)")
    e.add_argument("--video", default=None, metavar="PATH",
                   help="also render one episode (racing) to PATH (.gif; .mp4 with imageio-ffmpeg), D on each frame")
    e.set_defaults(func=cmd_evaluate)
    c = sub.add_parser("compare", help="evaluate policies on the same episodes; successes, time to finish, paired tests vs the first")
    c.add_argument("run_dirs", nargs="+", help="run folders; the first is the reference")
    c.add_argument("--episodes", type=_int_at_least(1), default=30)
    c.add_argument("--seed", type=_int_at_least(0), default=12345)
    c.add_argument("--best", action="store_true", help="use each run's best_checkpoint.pt")
    c.add_argument("--out", default=None, help="the comparison's JSON file (default RUN_DIR/compare.json of the first run)")
    c.add_argument("--trust-code", action="store_true", help=TRUST_HELP)
    c.set_defaults(func=cmd_compare)

    x = sub.add_parser("export", help="write a run's deployed policy as safetensors + JSON (no pickle), or ONNX")
    x.add_argument("run_dir")
    x.add_argument("--out", required=True, help="folder for policy.safetensors and policy.json")
    x.add_argument("--best", action="store_true", help="export best_checkpoint.pt's policy")
    x.add_argument("--format", choices=["safetensors", "onnx", "torchscript"], default="safetensors",
                   help="safetensors + JSON (lyap_rl.load_policy reads it), ONNX (any ONNX runtime) or TorchScript "
                        "(torch.jit.load, no lyap_rl)")
    x.add_argument("--trust-code", action="store_true", help=TRUST_HELP)
    x.set_defaults(func=cmd_export)

    u = sub.add_parser("trust", help="allow an environment name that imports code to be rebuilt from run folders")
    u.add_argument("env_name", nargs="?", help="e.g. 'mypkg.envs:make_env'")
    u.add_argument("--remove", action="store_true", help="take the name off the allowlist")
    u.add_argument("--list", action="store_true", help="print the allowlist")
    u.set_defaults(func=cmd_trust)

    w = sub.add_parser("sweep", help="methods x envs x seeds (Ray), then the report")
    w.add_argument("config", help="sweep config (JSON or TOML), e.g. examples/sweeps/paper.json")
    w.add_argument("--out", required=True, help="sweep folder (runs/, logs/, report.md, summary.json)")
    w.add_argument("--backend", choices=["ray", "serial"], default="ray")
    w.add_argument("--address", default=None, help="join a running Ray cluster (default: start a local one)")
    w.add_argument("--cpus", type=_int_at_least(1), default=None, help="CPUs of the local Ray instance (default all)")
    w.add_argument("--force", action="store_true",
                   help="run a plan of more than 1,000 runs or 10^9 decisions (refused without it)")
    w.set_defaults(func=cmd_sweep)
    r = sub.add_parser("report", help="aggregate a sweep folder: report.md, summary.json, figures")
    r.add_argument("dir", help="a sweep folder, or a folder holding a copied summary.json (--readme/--markdown only)")
    r.add_argument("--markdown", action="store_true", help="print the headline table (markdown)")
    r.add_argument("--readme", default=None,
                   help="fill a block of this Markdown file (README.md, a docs page) from summary.json")
    r.add_argument("--block", default="sweep-table", help="block to fill: <!-- BLOCK:begin --> ... <!-- BLOCK:end -->")
    r.add_argument("--env", default="racing", help="the environment whose table --readme writes and --markdown prints "
                   "(--table overview: 'all' or a comma-separated list of environments)")
    r.add_argument("--table", choices=["headline", "stability", "paired", "seed-level", "returns", "reading", "budget",
                                                 "verdict", "overview", "baseline", "verdict-change"],
                   default="headline",
                   help="what --readme writes (verdict-change: against the earlier summary --against)")
    r.add_argument("--against", default=None, metavar="SUMMARY",
                   help="the earlier study's summary.json that --table verdict-change compares the verdicts with")
    r.add_argument("--anchor", default=None, metavar="PARITY_SUMMARY",
                   help="a parity study's summary.json (examples/results/parity/summary.json): Stable-Baselines3's "
                   "final returns on a task, at the reference's width, against which the report checks that the "
                   "reference learned it")
    figs = r.add_mutually_exclusive_group()
    figs.add_argument("--no-figures", action="store_true")
    figs.add_argument("--keep-figures", action="store_true",
                      help="draw no figures; list those DIR's previous summary.json named that are still there "
                      "(re-deriving a packed study whose duration maps needed checkpoints)")
    r.add_argument("--from-summary", action="store_true",
                   help="fill --readme / print --markdown from DIR/summary.json as written, without rebuilding the "
                   "report from DIR's runs (several blocks of one report in seconds each)")
    r.add_argument("--include", nargs="+", default=(), metavar="SWEEP_DIR",
                   help="further sweep folders whose runs join DIR's (DIR may then hold no runs; "
                   "the report goes there)")
    r.add_argument("--seeds", nargs="+", type=int, default=None, help="report only these training seeds")
    r.add_argument("--methods", nargs="+", default=None, help="report only these methods (ALGO or ALGO@LABEL)")
    r.add_argument("--export", default=None, metavar="DEST",
                   help="also copy the runs' records (configs, logs, evaluations; no checkpoints) to DEST")
    r.add_argument("--evaluated-only", action="store_true",
                   help="with --export, copy only the runs that have their evaluation (not those still training)")
    r.add_argument("--reference", default=None,
                   help="method the others are compared with (paired tests, probability of improvement; "
                   "default moseac)")
    r.set_defaults(func=cmd_report)
    k = sub.add_parser("pack", help="store a finished sweep folder's run records as one file (DIR/runs.jsonl.gz)")
    k.add_argument("dir", help="sweep folder whose runs/ holds only records (no checkpoints)")
    k.add_argument("--unpack", action="store_true", help="give the run folders back (DIR/runs/) from DIR/runs.jsonl.gz")
    k.set_defaults(func=cmd_pack)
    v = sub.add_parser("verify", help="check the paper's mathematical claims; writes DIR/report.md and report.json")
    v.add_argument("--quick", action="store_true", help="small instances (about a minute)")
    v.add_argument("--out", default="verify_report")
    v.add_argument("--seed", type=_int_at_least(0), default=0)
    v.add_argument("--only", nargs="+", default=None, help="claim module prefixes, e.g. claim3")
    v.set_defaults(func=cmd_verify)
    return p


def _one_line_warning(message, category, filename, lineno, file=None, line=None) -> None:
    print(f"lyap-rl: warning: {error_line(str(message))}", file=sys.stderr if file is None else file)


def main(argv: list[str] | None = None) -> int:
    import warnings

    with warnings.catch_warnings():  # the CLI's warnings read like its errors, one line; restored after
        warnings.showwarning = _one_line_warning
        return _main(argv)


def _main(argv: list[str] | None) -> int:
    parser = build_parser()
    argv = list(sys.argv[1:] if argv is None else argv)
    args = parser.parse_args(argv or ["train"])
    if args.command is None:
        args = parser.parse_args(["train", *argv])
    try:
        return int(args.func(args) or 0)
    except (ValueError, OSError) as exc:  # bad input or files: one clear line, no traceback
        print(f"lyap-rl: error: {error_line(str(exc))}", file=sys.stderr)
        return 2


def error_line(message: str, limit: int = 1500) -> str:
    """``message`` on one line of at most about ``limit`` characters (a bad value can be megabytes long)."""
    message = " ".join(message.split("\n"))
    if len(message) <= limit:
        return message
    return f"{message[:limit - 120]} ...[{len(message) - limit + 40:,} characters left out]... {message[-80:]}"


if __name__ == "__main__":
    raise SystemExit(main())
