"""Methods x environments x seeds as one command: ``lyap-rl sweep CONFIG --out DIR``.

A sweep config (JSON or TOML)::

    {"algos": {"moseac": {}, "seac": {}, "ctco": {}, "sac": {}},   # method -> algo overrides (or a list)
     "envs": {"racing": {}},                                       # name -> env settings (or a list)
     "seeds": [0, 1, 2, 3, 4],
     "train": {"steps": 60000, "eval_every": 2500, "eval_episodes": 3},
     "evaluation": {"final_episodes": 10, "best_episodes": 30, "seed": 12345},
     "preset": null,                                               # or "paper": the reference code's settings
     "per_env": {"gym:Hopper-v5": {"algos": {"sac": {"fixed_rate_hz": 125.0}},   # optional: what differs per task
                                   "train": {"steps": 100000}}}}

A method is an algorithm name, or ``ALGO@LABEL`` for a variant of it (``"moseac@lr1e-4": {"actor_lr":
1e-4}`` next to ``"moseac": {}`` compares one change against the defaults in one sweep; the report
groups runs by method). Every (method, env, seed) is one run of the library's :class:`~lyap_rl.train.Trainer` into
``DIR/runs/METHOD-ENV-sSEED``, then an evaluation of its final policy (``final_episodes``), of its
best checkpoint (``best_episodes``) and of each policy snapshot (``train.snapshots``, e.g.
``[40000]`` in a 60k run: the final policy of the 40k budget, ``final_episodes``), all on the episode seeds of ``evaluation.seed`` so that the
methods are compared on the same starts (``sweep_eval.json`` in the run folder). ``train.eval_actor``
applies to the methods with a policy average (``policy_average_rate > 0``) and is dropped for the others,
whose deployed policy is their actor, so one sweep can pair averaged methods and run plain ones. With the Ray
backend each run is one Ray task (``num_cpus=1``) on a local Ray instance started here (all
cores, or ``--cpus N``) or on an existing cluster (``--address``; the output folder must then be
on a filesystem all nodes share). ``--backend serial`` runs in this process.

Re-running skips finished runs and resumes interrupted ones from their checkpoints; a run folder
whose config.json differs from what the sweep would train is an error before anything starts. A
run that raises is reported with its log (``DIR/logs/NAME.log``); the others go on.

``per_env`` holds what differs from one environment to another in a study over several tasks: per environment
of ``envs``, ``algos`` (method -> overrides on top of that method's, e.g. SAC's fixed rate at the task's own
rate) and ``train`` (on top of the sweep's, e.g. the task's decision budget). A run's configuration is then
the method's overrides, then its environment's; an environment without an entry runs as the sweep says.
"""

from __future__ import annotations

from .driver import SweepPlan, SweepResult, main_sweep, run_sweep, sweep_plan
from .schema import BACKENDS, MAX_DECISIONS, MAX_RUNS, EvalPlan, RunSpec, SweepConfig
from .state import EVAL_FILE, RunFolderMismatch, evaluated_plan, plan_changes, run_state, run_status, wanted_plan
from .worker import run_one

__all__ = ["BACKENDS", "EVAL_FILE", "MAX_DECISIONS", "MAX_RUNS", "EvalPlan", "RunFolderMismatch", "RunSpec",
           "SweepConfig", "SweepPlan", "SweepResult", "evaluated_plan", "main_sweep", "plan_changes", "run_one",
           "run_state", "run_status", "run_sweep", "sweep_plan", "wanted_plan"]
