"""The run folder's rules in one place: its file names, the run-name format, and the settings that do not
change what a run computes.

A run folder holds one run (:class:`lyap_rl.train.Trainer`): its configuration, its training and evaluation
logs, its checkpoints and what is derived from them. The trainer, the sweep, the report and the CLI read these
names from here, so a file is renamed in one place.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

CONFIG = "config.json"  # the run's RunConfig (algorithm, environment, their settings, the training budget)
METRICS = "metrics.csv"  # one row per training episode
EVALS = "eval_metrics.csv"  # one row per periodic evaluation
EVALS_ACTOR = "eval_actor_metrics.csv"  # TrainConfig.eval_actor: the trained actor's evaluations beside the average's
CHECKPOINT = "checkpoint.pt"  # everything a resume needs
BEST = "best_checkpoint.pt"  # the deployed policy of the best periodic evaluation
CURVES = "curves.png"  # derived from the logs (made again when lost)
TENSORBOARD = "tb"
SNAPSHOTS = "snapshots"  # TrainConfig.snapshots: the deployed policy at chosen decisions
EVAL = "eval.json"  # lyap-rl evaluate
EVAL_BEST = "eval_best.json"  # lyap-rl evaluate --best
SWEEP_EVAL = "sweep_eval.json"  # the sweep's evaluation of the final, best and snapshot policies
PROVENANCE = "provenance.json"  # which code trained it: one entry per start or resume (lyap_rl.provenance)

# what a run writes into its folder (--overwrite removes exactly these)
RUN_FILES = (CONFIG, METRICS, EVALS, EVALS_ACTOR, CHECKPOINT, BEST, CURVES, EVAL, EVAL_BEST, TENSORBOARD, SNAPSHOTS,
             PROVENANCE)
# a run's records: what a report reads (lyap-rl report --export copies them, without the checkpoints)
RECORD_FILES = (CONFIG, METRICS, EVALS, EVALS_ACTOR, SWEEP_EVAL, PROVENANCE)

# train settings that add output but do not change the training: a sweep finds its run in a folder whose
# configuration differs from the plan in these only
OUTPUT_ONLY = ("progress", "snapshots", "eval_actor")
# train settings a resume may change: the budget (extended), the progress bar, the snapshots (more files)
RESUMABLE = ("steps", "progress", "snapshots")


def run_name(method: str, env: str, seed: int) -> str:
    """A sweep's name of the run of ``method`` on ``env`` with training seed ``seed``: ``METHOD-ENV-sSEED``,
    the environment's name made safe for a folder (:func:`lyap_rl.environments.env_slug`)."""
    from .environments import env_slug

    return f"{method}-{env_slug(env)}-s{seed}"


def without(config: dict[str, Any], train_keys: tuple[str, ...]) -> dict[str, Any]:
    """A copy of a :meth:`RunConfig.to_dict` without the ``train`` settings ``train_keys``."""
    out = {k: (dict(v) if isinstance(v, dict) else v) for k, v in config.items()}
    for key in train_keys:
        out.get("train", {}).pop(key, None)
    return out


def snapshot_path(run_dir: str | Path, decision: int) -> Path:
    """Where the policy snapshot at ``decision`` of a run lives (:attr:`TrainConfig.snapshots`)."""
    return Path(run_dir) / SNAPSHOTS / f"policy-{decision}.pt"
