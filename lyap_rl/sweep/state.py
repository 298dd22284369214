"""A run folder's state for a sweep: new, partial (resume it), trained (evaluate it) or done, and the
changes that make a folder another run's."""

from __future__ import annotations

from pathlib import Path
from typing import Any

from ..config import RunConfig
from ..files import read_json
from ..runfolder import CHECKPOINT, CONFIG, OUTPUT_ONLY, SWEEP_EVAL, snapshot_path, without
from ..trust import require_trust
from .schema import EvalPlan

EVAL_FILE = SWEEP_EVAL


class RunFolderMismatch(ValueError):
    """A run folder holds a run with another configuration (refused before the sweep starts)."""


def evaluated_plan(run_dir: Path) -> dict[str, Any]:
    """The evaluation plan a run's stored ``sweep_eval.json`` was made with, read from its contents.

    Raises ValueError when the file is unreadable or not a sweep evaluation."""
    d = read_json(run_dir / EVAL_FILE, "sweep evaluation")
    try:
        return {"seed": d["eval_seed"], "final_episodes": len(d["final"]["episodes"]),
                "best_episodes": len(d["best"]["episodes"]), "snapshots": sorted(int(k) for k in d.get("snapshots", {})),
                "eval_actor": "final_actor" in d}
    except (KeyError, TypeError, ValueError, AttributeError):
        raise ValueError(f"sweep evaluation {run_dir / EVAL_FILE}: not a sweep evaluation (missing eval_seed, final or "
                         "best episodes)") from None


def wanted_plan(run_dir: Path, config: RunConfig, plan: EvalPlan) -> dict[str, Any]:
    """The evaluation plan the sweep asks of this run (snapshots: those the run has saved)."""

    return {"seed": plan.seed, "final_episodes": plan.final_episodes, "best_episodes": plan.best_episodes,
            "snapshots": sorted(n for n in config.train.snapshots if snapshot_path(run_dir, n).is_file()),
            "eval_actor": bool(config.train.eval_actor)}


def run_state(run_dir: Path, config: RunConfig, plan: EvalPlan | None = None) -> str:
    """``"new"``, ``"partial"`` (resume from its checkpoint), ``"trained"`` (evaluate only) or ``"done"``.

    A finished run whose stored evaluation was made with another plan than ``plan`` (episode seed, episode
    counts, snapshots) is ``"trained"``: its saved policies are evaluated again. A finished run's exported
    records (no checkpoints, its evaluation kept) are ``"done"``, so a sweep continues from records copied
    into its folder, in another session or on another machine.

    Raises
    ------
    RunFolderMismatch
        The folder holds a run with a different configuration.
    ValueError
        A file of the run cannot be read (the run is broken; the sweep reports it and goes on).
    """
    return run_status(run_dir, config, plan)[0]


def run_status(run_dir: Path, config: RunConfig, plan: EvalPlan | None = None) -> tuple[str, int, list[str]]:
    """:func:`run_state` with the decisions its checkpoint has done and, for a finished run evaluated again,
    the evaluation fields that changed (:func:`plan_changes`); each file is read once."""
    from ..checkpoint import load

    if not (run_dir / CONFIG).is_file():
        return "new", 0, []
    found = read_json(run_dir / CONFIG, "run config")
    # the folder's environment is rebuilt only when it is the one this sweep's own config names
    require_trust(found.get("env_name") if isinstance(found, dict) else None, run_dir / CONFIG,
                  trust_code=isinstance(found, dict) and found.get("env_name") == config.env_name)
    try:
        existing = RunConfig.from_dict(found).to_dict()
    except (ValueError, KeyError, TypeError, AttributeError) as exc:
        raise ValueError(f"{run_dir / CONFIG}: not a valid run configuration ({exc})") from None
    # snapshots and the trained actor's evaluation add files, they do not change the training
    existing, wanted = without(existing, OUTPUT_ONLY), without(config.to_dict(), OUTPUT_ONLY)
    if existing != wanted:
        diff = sorted(f"{sec}.{k}" for sec in ("algo", "train", "env") for k in
                      set(existing.get(sec, {})) | set(wanted.get(sec, {}))
                      if existing.get(sec, {}).get(k) != wanted.get(sec, {}).get(k))
        raise RunFolderMismatch(f"{run_dir}: holds a run with a different configuration ({', '.join(diff) or 'algo/env'}); "
                                "a run folder holds one run: use another --out or remove it")
    if not (run_dir / CHECKPOINT).is_file():
        if (run_dir / EVAL_FILE).is_file():
            # a finished run's records without its checkpoints (lyap-rl report --export, copied back): its
            # evaluation stands, but nothing is left to evaluate again
            changed = plan_changes(run_dir, config, plan) if plan is not None else []
            if changed:
                raise ValueError(f"{run_dir}: a run's records without its checkpoints (exported) cannot be evaluated "
                                 f"again for the plan's {', '.join(changed)}; remove the folder to train it anew")
            return "done", config.train.steps, []
        return "new", 0, []
    try:
        done = load(run_dir / CHECKPOINT)["loop"]["decision"]
    except Exception as exc:  # noqa: BLE001 - a truncated or foreign file: this run is broken, not the sweep
        raise ValueError(f"{run_dir / CHECKPOINT}: unreadable checkpoint ({type(exc).__name__}: {exc}); remove the run "
                         "folder to train it anew") from None
    if done < config.train.steps:
        return "partial", done, []
    if not (run_dir / EVAL_FILE).is_file():
        return "trained", done, []
    changed = plan_changes(run_dir, config, plan) if plan is not None else []
    return ("trained" if changed else "done"), done, changed


def plan_changes(run_dir: Path, config: RunConfig, plan: EvalPlan) -> list[str]:
    """The evaluation fields in which a finished run's stored evaluation falls short of ``plan``.

    The episode seed and counts must be equal; stored snapshots and the trained actor's evaluation may go
    beyond what is asked (they add evaluations, they do not change the others)."""
    if not (run_dir / EVAL_FILE).is_file():
        return []
    have, want = evaluated_plan(run_dir), wanted_plan(run_dir, config, plan)
    short = [k for k in ("seed", "final_episodes", "best_episodes") if have[k] != want[k]]
    if not set(want["snapshots"]) <= set(have["snapshots"]):
        short.append("snapshots")
    if want["eval_actor"] and not have["eval_actor"]:
        short.append("eval_actor")
    return short


