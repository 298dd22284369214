"""One run of a sweep, trained (or resumed) and evaluated: the Ray task, or a call in this process."""

from __future__ import annotations

import time
import traceback
from pathlib import Path
from typing import Any

from ..config import RunConfig
from ..files import remove_stale_temporaries, write_json
from ..locks import folder_lock
from ..runfolder import CURVES, snapshot_path
from .schema import EvalPlan
from .state import EVAL_FILE, run_state

RUN_LOCK_WAIT = 120.0  # seconds a run waits for its folder's lock (a killed driver's worker finishing a write)


def run_one(run_dir: str, config: dict[str, Any], evaluation: dict[str, Any], log: str) -> dict[str, Any]:
    """Train (or resume) one run, then evaluate its final and best policies; returns a status dict.

    Module-level and picklable: this is the Ray task. Any exception is written with its traceback
    to ``log`` and raised again.
    """
    start = time.time()
    try:
        # the run folder is this task's for its lifetime; a worker of a killed driver still finishing its
        # last write holds it a few seconds longer, and is waited for
        with folder_lock(run_dir, "lyap-rl sweep run", timeout=RUN_LOCK_WAIT):
            try:
                res = _run_one(Path(run_dir), RunConfig.from_dict(config), EvalPlan.from_dict(evaluation))
            except ValueError as exc:  # the trainer's advice names a flag the sweep does not have
                msg = str(exc)
                for advice in ("start it again with --overwrite",
                               "start it again (run(overwrite=True), lyap-rl train --overwrite)"):
                    msg = msg.replace(advice, f"remove {run_dir} to train it anew")
                if msg != str(exc):
                    raise ValueError(msg) from exc
                raise
        return {**res, "start": start, "end": time.time()}
    except BaseException:
        Path(log).parent.mkdir(parents=True, exist_ok=True)
        Path(log).write_text(traceback.format_exc())
        raise


def _run_one(run_dir: Path, rc: RunConfig, plan: EvalPlan) -> dict[str, Any]:
    from ..algos.agent import TrainedActor
    from ..checkpoint import BEST, load
    from ..evaluate import evaluate
    from ..runlog import plot_curves
    from ..train import Trainer, load_agent

    t0 = time.perf_counter()
    state = run_state(run_dir, rc, plan)
    remove_stale_temporaries(run_dir)  # what a kill during an atomic write left behind
    if state in ("trained", "done") and not (run_dir / CURVES).is_file():
        plot_curves(run_dir)  # a derived file lost to a kill is made again
    if state == "done":
        return {"status": "skipped", "wall_time": 0.0}
    if state in ("new", "partial"):
        trainer = Trainer.from_config(rc, run_dir)
        trainer.run(resume=state == "partial", overwrite=state == "new")
    def evaluated(episodes: int, actor: bool = False, **which) -> dict:
        # run_state found this folder's configuration, environment included, to be the sweep's own
        agent, env, _ = load_agent(run_dir, trust_code=True, **which)
        try:
            return evaluate(TrainedActor(agent) if actor else agent, env, episodes, plan.seed).to_dict()
        finally:
            env.close()

    def snapshots(actor: bool = False) -> dict:
        # the final policy of each shorter budget (a run trained before the snapshot was asked for has none)
        return {str(n): evaluated(plan.final_episodes, actor=actor, snapshot=n) for n in sorted(rc.train.snapshots)
                if snapshot_path(run_dir, n).is_file()}

    out = {"eval_seed": plan.seed, "final": evaluated(plan.final_episodes),
           "best": evaluated(plan.best_episodes, best=True), "best_decision": load(run_dir / BEST)["decision"]}
    if snaps := snapshots():
        out["snapshots"] = snaps
    if rc.train.eval_actor:  # the trained actor beside the deployed average, on the same episodes (paired)
        out["final_actor"] = evaluated(plan.final_episodes, actor=True)
        if snaps_actor := snapshots(actor=True):
            out["snapshots_actor"] = snaps_actor
    write_json(run_dir / EVAL_FILE, out)
    return {"status": "trained" if state != "trained" else "evaluated", "wall_time": time.perf_counter() - t0}


