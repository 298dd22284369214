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

import dataclasses
import sys
import time
import tomllib
import traceback
from dataclasses import dataclass
from pathlib import Path
from typing import Any, Callable

from .config import ALGORITHMS, MAX_SEED, NAMED_PRESETS, ConfigBase, RunConfig, TrainConfig, check_range
from .environments import env_slug, env_source
from .runfolder import CHECKPOINT, CONFIG, CURVES, OUTPUT_ONLY, SWEEP_EVAL, run_name, snapshot_path, without
from .files import read_json, remove_stale_temporaries, write_json
from .locks import folder_lock
from .methods import ACTOR, Method
from .trust import require_trust

BACKENDS = ("ray", "serial")
EVAL_FILE = SWEEP_EVAL
MAX_RUNS = 1000  # a plan with more runs is refused unless forced (a typo in seeds can ask for 700k runs)
MAX_DECISIONS = 10**9  # likewise for the total number of decisions to train
RUN_LOCK_WAIT = 120.0  # seconds a run waits for its folder's lock (a killed driver's worker finishing a write)


class RunFolderMismatch(ValueError):
    """A run folder holds a run with another configuration (refused before the sweep starts)."""


@dataclass(frozen=True)
class EvalPlan(ConfigBase):
    """How every run is evaluated after training.

    Parameters
    ----------
    final_episodes : int
        Episodes for the final policy.
    best_episodes : int
        Episodes for the best checkpoint (the paper reports 30 evaluation runs).
    seed : int
        Episode seeds shared by every run, so methods meet the same starts.
    """

    final_episodes: int = 10
    best_episodes: int = 30
    seed: int = 12345

    def __post_init__(self) -> None:
        self._coerce_fields()
        check_range("evaluation.final_episodes", self.final_episodes, ge=1)
        check_range("evaluation.best_episodes", self.best_episodes, ge=2)
        check_range("evaluation.seed", self.seed, ge=0, le=MAX_SEED)


@dataclass(frozen=True)
class RunSpec:
    """One run of a sweep."""

    name: str
    method: str
    algo: str
    env: str
    seed: int
    config: RunConfig


@dataclass
class SweepConfig:
    """A validated sweep: algorithms with overrides, environments with settings, seeds, budget, evaluation."""

    algos: dict[str, dict[str, Any]]
    envs: dict[str, dict[str, Any]]
    seeds: tuple[int, ...]
    train: dict[str, Any]
    evaluation: EvalPlan
    preset: str | None = None
    per_env: dict[str, dict[str, Any]] = dataclasses.field(default_factory=dict)

    KEYS = ("algos", "envs", "seeds", "train", "evaluation", "preset", "per_env")

    @classmethod
    def from_dict(cls, d: Any, source: str = "sweep config", force: bool = False) -> "SweepConfig":
        """Validate everything before anything runs; errors are one line naming the field.

        A plan of more than ``MAX_RUNS`` runs or ``MAX_DECISIONS`` decisions is refused unless ``force``."""
        if not isinstance(d, dict):
            raise ValueError(f"{source}: must be an object with {', '.join(cls.KEYS)}")
        unknown = set(d) - set(cls.KEYS)
        if unknown:
            raise ValueError(f"{source}: unknown keys {sorted(map(str, unknown))}; allowed: {', '.join(cls.KEYS)}")
        for key in ("algos", "envs", "seeds"):
            if key not in d:
                raise ValueError(f"{source}: {key} is required")
        algos = cls._named(d["algos"], "algos", {n: a.config_cls for n, a in ALGORITHMS.items()}, source)
        envs = cls._named(d["envs"], "envs", None, source)
        seeds = d["seeds"]
        if not isinstance(seeds, list) or not seeds:
            raise ValueError(f"{source}: seeds must be a non-empty list of integers >= 0, got {seeds!r}")
        for s in seeds:
            if isinstance(s, bool) or not isinstance(s, int) or not 0 <= s <= MAX_SEED:
                raise ValueError(f"{source}: seeds must be integers in [0, {MAX_SEED}], got {s!r}")
        if len(set(seeds)) != len(seeds):
            raise ValueError(f"{source}: seeds must be distinct ({len(seeds) - len(set(seeds))} repeated)")
        n_runs = len(algos) * len(envs) * len(seeds)
        if n_runs > MAX_RUNS and not force:
            raise ValueError(f"{source}: {n_runs} runs ({len(algos)} methods x {len(envs)} envs x {len(seeds)} seeds) "
                             f"is more than {MAX_RUNS}; pass --force to run it anyway")
        train = cls._train_section(d.get("train", {}), "train", source)
        try:  # the train section alone first, so that its errors name train.FIELD
            TrainConfig.from_dict({"progress": False, **train, "seed": seeds[0]}, "train")
        except ValueError as exc:
            msg = str(exc)
            raise ValueError(f"{source}: {msg if msg.startswith('train') else 'train.' + msg}") from None
        evaluation = EvalPlan.from_dict(d.get("evaluation", {}), "evaluation")
        preset = d.get("preset")
        if preset is not None and preset not in NAMED_PRESETS:
            raise ValueError(f"{source}: preset must be one of {sorted(NAMED_PRESETS)} or null, got {preset!r}")
        per_env = cls._per_env(d.get("per_env", {}), algos, envs, source)
        cfg = cls(algos, envs, tuple(seeds), dict(train), evaluation, preset, per_env)
        runs = cfg.runs()  # builds (and so validates) every run's configuration
        total = sum(r.config.train.steps for r in runs)
        if total > MAX_DECISIONS and not force:
            raise ValueError(f"{source}: {total:,} decisions in all is more than {MAX_DECISIONS:,}; pass --force to "
                             "run it anyway")
        return cfg

    @staticmethod
    def _train_section(train: Any, key: str, source: str) -> dict[str, Any]:
        """A ``train`` section (the sweep's, or an environment's in ``per_env``): an object without ``seed``."""
        if not isinstance(train, dict):
            raise ValueError(f"{source}: {key} must be an object of TrainConfig fields, got {train!r}")
        if "seed" in train:
            raise ValueError(f"{source}: {key}.seed: the sweep's seeds list sets every run's seed")
        return train

    @staticmethod
    def _per_env(value: Any, algos: dict, envs: dict, source: str) -> dict[str, dict[str, Any]]:
        """The ``per_env`` section, checked: environments of ``envs``, methods of ``algos``, a ``train`` without
        ``seed`` (each value is validated with the run's whole configuration by :meth:`runs`)."""
        if not isinstance(value, dict):
            raise ValueError(f"{source}: per_env must be an object environment -> {{algos, train}}, got {value!r}")
        out = {}
        for env, entry in value.items():
            if env not in envs:
                raise ValueError(f"{source}: per_env: {env!r} is not one of envs ({', '.join(map(str, envs))})")
            if not isinstance(entry, dict) or set(entry) - {"algos", "train"}:
                raise ValueError(f"{source}: per_env.{env} must be an object with algos and/or train, got {entry!r}")
            over = entry.get("algos", {})
            if not isinstance(over, dict):
                raise ValueError(f"{source}: per_env.{env}.algos must be an object method -> overrides, got {over!r}")
            for method, settings in over.items():
                if method not in algos:
                    raise ValueError(f"{source}: per_env.{env}.algos: {method!r} is not one of algos "
                                     f"({', '.join(algos)})")
                if not isinstance(settings, dict):
                    raise ValueError(f"{source}: per_env.{env}.algos.{method} must be an object of settings, "
                                     f"got {settings!r}")
            train = SweepConfig._train_section(entry.get("train", {}), f"per_env.{env}.train", source)
            out[env] = {"algos": dict(over), "train": dict(train)}
        return out

    @staticmethod
    def _named(value: Any, key: str, allowed, source: str) -> dict[str, dict[str, Any]]:
        if isinstance(value, list):
            value = {name: {} for name in value}
        if not isinstance(value, dict) or not value:
            raise ValueError(f"{source}: {key} must be a non-empty list of names or an object name -> settings")
        for name, settings in value.items():
            if key == "algos":
                try:
                    method = Method.parse(name)
                except ValueError as exc:
                    raise ValueError(f"{source}: algos: {exc}") from None
                if method.actor:
                    raise ValueError(f"{source}: algos: {name!r}: {ACTOR} names a report's record, not a method to "
                                     "run; give eval_actor: true in train")
                name = method.algo
            if allowed is None:  # envs: any environment name (a registered one, gym:ID, dmc:DOMAIN-TASK, a factory)
                try:
                    env_source(str(name))
                except ValueError as exc:
                    raise ValueError(f"{source}: envs: {exc}") from None
            elif name not in allowed:
                raise ValueError(f"{source}: {key}: unknown name {name!r}; allowed: {sorted(allowed)}")
            if not isinstance(settings, dict):
                raise ValueError(f"{source}: {key}.{name} must be an object of settings, got {settings!r}")
        if allowed is None:
            slugs: dict[str, str] = {}
            for name in value:
                other = slugs.setdefault(env_slug(str(name)), str(name))
                if other != name:
                    raise ValueError(f"{source}: envs: {other!r} and {name!r} would share run folder names "
                                     f"({env_slug(str(name))!r})")
        return dict(value)

    @classmethod
    def load(cls, path: str | Path, force: bool = False) -> "SweepConfig":
        """Read a JSON or TOML (``.toml``, any case) sweep config."""
        path = Path(path)
        if path.suffix.lower() == ".toml":
            if not path.is_file():
                raise ValueError(f"sweep config {path}: no such file")
            try:
                d = tomllib.loads(path.read_text())
            except tomllib.TOMLDecodeError as exc:
                raise ValueError(f"sweep config {path}: not valid TOML ({exc})") from None
        else:
            d = read_json(path, "sweep config")
        return cls.from_dict(d, f"sweep config {path}", force=force)

    def runs(self) -> list[RunSpec]:
        out = []
        # seed-major: a sweep cut short holds every method on its first seeds, a balanced comparison
        for env, env_cfg in self.envs.items():
            own = self.per_env.get(env, {})
            for seed in self.seeds:
                for method, algo_cfg in self.algos.items():
                    algo = Method.parse(method).algo
                    settings = {"algo": {**algo_cfg, **own.get("algos", {}).get(method, {})}, "env": env_cfg,
                                "train": {"progress": False, **self.train, **own.get("train", {}), "seed": seed}}
                    try:
                        rc = RunConfig.build(algo, env, settings, preset=self.preset)
                    except ValueError as exc:
                        where = f" (with per_env.{env})" if own else ""
                        raise ValueError(f"algos.{method} on envs.{env}{where}: {exc}") from None
                    if rc.train.eval_actor and rc.algo.policy_average_rate == 0:
                        # a method without an average deploys its actor: the paired evaluation would be the
                        # plain one twice, so a sweep that mixes averaged and plain methods asks it of the former
                        rc = dataclasses.replace(rc, train=dataclasses.replace(rc.train, eval_actor=False))
                    out.append(RunSpec(run_name(method, env, seed), method, algo, env, seed, rc))
        return out


# -- one run (a Ray task, or a call in this process) ----------------------------------------------------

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
    from .checkpoint import load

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
                msg = str(exc).replace("start it again with --overwrite", f"remove {run_dir} to train it anew")
                if msg != str(exc):
                    raise ValueError(msg) from exc
                raise
        return {**res, "start": start, "end": time.time()}
    except BaseException:
        Path(log).parent.mkdir(parents=True, exist_ok=True)
        Path(log).write_text(traceback.format_exc())
        raise


def _run_one(run_dir: Path, rc: RunConfig, plan: EvalPlan) -> dict[str, Any]:
    from .algos.agent import TrainedActor
    from .checkpoint import BEST, load
    from .evaluate import evaluate
    from .runlog import plot_curves
    from .train import Trainer, load_agent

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


# -- the driver -----------------------------------------------------------------------------------------

@dataclass
class SweepResult:
    """What a sweep did: per run, its status (skipped/trained/evaluated/failed) and, if it failed, its log."""

    out: Path
    status: dict[str, str]
    logs: dict[str, Path]
    wall_time: float
    spans: dict[str, tuple[float, float]] = dataclasses.field(default_factory=dict)  # (start, end) epoch seconds

    @property
    def failed(self) -> list[str]:
        return [n for n, s in self.status.items() if s == "failed"]


def _live_row(run_dir: Path) -> tuple[str, str]:
    """Decisions per second of the last training episode and the last evaluation's success rate."""
    from .runlog import EVALS, METRICS, read_rows

    m, e = read_rows(run_dir / METRICS), read_rows(run_dir / EVALS)
    dps = f"{float(m[-1]['decisions_per_s']):.0f}" if m else "-"
    lap = f"{float(e[-1]['success_rate']):.2f}" if e else "-"
    return dps, lap


def _table(specs: list[RunSpec], out: Path, status: dict[str, str], started: float) -> str:
    counts = {"done": 0, "running": 0, "queued": 0, "failed": 0}
    lines = []
    for sp in specs:
        run_dir = out / "runs" / sp.name
        st = status.get(sp.name)
        if st is None:
            ck = run_dir / CHECKPOINT
            st = "running" if ck.exists() and ck.stat().st_mtime >= started else "queued"
        key = st if st in counts else "done"
        counts[key] += 1
        if key == "running":
            dps, lap = _live_row(run_dir)
            lines.append(f"  {sp.name:<28} running  {dps:>6} decisions/s  last success rate {lap}")
    head = ", ".join(f"{k} {v}" for k, v in counts.items())
    return "\n".join([f"[{time.strftime('%H:%M:%S')}] {head}", *lines])


def run_sweep(cfg: SweepConfig, out: str | Path, *, backend: str = "ray", address: str | None = None,
              cpus: int | None = None, poll_seconds: float = 30.0,
              echo: Callable[[str], None] | None = print) -> SweepResult:
    """Run every run of ``cfg`` into ``out/runs``; finished runs are skipped, partial ones resumed."""
    if backend not in BACKENDS:
        raise ValueError(f"backend must be one of {BACKENDS}, got {backend!r}")
    if cpus is not None:
        check_range("cpus", cpus, ge=1)
    out = Path(out)
    if out.exists() and not out.is_dir():
        raise ValueError(f"--out {out} is a file, not a folder")
    with folder_lock(out, "lyap-rl sweep"):
        return _run_sweep(cfg, out, backend, address, cpus, poll_seconds, echo or (lambda s: None))


@dataclass
class SweepPlan:
    """What a sweep will do, before it starts: each run's state, and the runs it cannot use."""

    states: dict[str, str]  # run name -> new / partial / trained / done
    broken: dict[str, str]  # run name -> why its folder cannot be used (reported as failed; the others run)
    reevaluate: dict[str, list[str]]  # finished runs evaluated again -> the evaluation fields that changed
    decisions: int  # decisions still to train
    decisions_per_s: float | None  # measured by the finished episodes of this folder's runs, if any

    def describe(self) -> str:
        count = {k: sum(v == k for v in self.states.values()) for k in ("new", "partial", "trained", "done")}
        line = (f"plan: {len(self.states) + len(self.broken)} runs (new {count['new']}, partial {count['partial']}, "
                f"to evaluate {count['trained']}, done {count['done']}, broken {len(self.broken)}); "
                f"{self.decisions:,} decisions to train")
        if self.decisions and self.decisions_per_s:
            line += (f", about {self.decisions / self.decisions_per_s / 3600:.1f} core-hours at the "
                     f"{self.decisions_per_s:.0f} decisions/s measured in this folder")
        elif self.decisions:
            line += " (no speed measured in this folder yet)"
        lines = [line]
        lines += [f"  {n}: evaluated again ({', '.join(f)} changed)" for n, f in self.reevaluate.items()]
        lines += [f"  {n}: BROKEN, not run: {why}" for n, why in self.broken.items()]
        return "\n".join(lines)


def sweep_plan(cfg: SweepConfig, out: str | Path, specs: list[RunSpec] | None = None) -> SweepPlan:
    """Inspect ``out`` for ``cfg``'s runs without changing anything.

    Raises
    ------
    RunFolderMismatch
        A run folder holds a run with a different configuration (nothing starts).
    """
    from .runlog import METRICS, read_rows

    out = Path(out)
    states, broken, reevaluate = {}, {}, {}
    decisions, rates = 0, []
    for sp in cfg.runs() if specs is None else specs:
        run_dir = out / "runs" / sp.name
        try:
            st, done, changed = run_status(run_dir, sp.config, cfg.evaluation)
        except RunFolderMismatch:
            raise
        except ValueError as exc:
            broken[sp.name] = str(exc)
            continue
        states[sp.name] = st
        if changed:
            reevaluate[sp.name] = changed
        decisions += sp.config.train.steps - done if st in ("new", "partial") else 0
        try:
            rows = read_rows(run_dir / METRICS)
            rates += [float(r["decisions_per_s"]) for r in rows[-20:] if float(r["decisions_per_s"]) > 0]
        except (OSError, ValueError, KeyError):
            pass
    rate = float(sorted(rates)[len(rates) // 2]) if rates else None
    return SweepPlan(states, broken, reevaluate, decisions, rate)


def _run_sweep(cfg: SweepConfig, out: Path, backend: str, address: str | None, cpus: int | None,
               poll_seconds: float, echo: Callable[[str], None]) -> SweepResult:
    specs = cfg.runs()
    plan = sweep_plan(cfg, out, specs)  # a folder holding another run is refused before anything starts
    echo(plan.describe())
    specs = [sp for sp in specs if sp.name not in plan.broken]
    (out / "runs").mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(out)  # a report killed while writing its figures
    write_json(out / "sweep.json", {"algos": cfg.algos, "envs": cfg.envs, "seeds": list(cfg.seeds),
                                    "train": cfg.train, "evaluation": dataclasses.asdict(cfg.evaluation),
                                    "preset": cfg.preset, **({"per_env": cfg.per_env} if cfg.per_env else {})})
    args = {sp.name: (str(out / "runs" / sp.name), sp.config.to_dict(), dataclasses.asdict(cfg.evaluation),
                      str(out / "logs" / f"{sp.name}.log")) for sp in specs}
    status: dict[str, str] = {n: "failed" for n in plan.broken}
    spans: dict[str, tuple[float, float]] = {}
    logs = {n: Path(a[3]) for n, a in args.items()}
    for name, why in plan.broken.items():
        logs[name] = out / "logs" / f"{name}.log"
        logs[name].parent.mkdir(parents=True, exist_ok=True)
        logs[name].write_text(f"not run: {why}\n")
    t0, started = time.perf_counter(), time.time() - 1.0
    if backend == "serial":
        for sp in specs:
            echo(_table(specs, out, status, started))
            try:
                r = run_one(*args[sp.name])
                status[sp.name], spans[sp.name] = r["status"], (r["start"], r["end"])
            except Exception as exc:  # noqa: BLE001 - reported, the sweep goes on
                status[sp.name] = "failed"
                echo(f"  {sp.name} FAILED ({type(exc).__name__}: {exc}); log: {logs[sp.name]}")
    else:
        import ray

        ray.init(address=address, num_cpus=None if address else cpus, include_dashboard=False, log_to_driver=False,
                 ignore_reinit_error=True, configure_logging=False)
        try:
            task = ray.remote(num_cpus=1, max_retries=0)(run_one)
            pending = {task.remote(*args[sp.name]): sp.name for sp in specs}
            last = 0.0
            while pending:
                ready, _ = ray.wait(list(pending), num_returns=1, timeout=poll_seconds)
                for ref in ready:
                    name = pending.pop(ref)
                    try:
                        r = ray.get(ref)
                        status[name], spans[name] = r["status"], (r["start"], r["end"])
                    except Exception as exc:  # noqa: BLE001 - a RayTaskError wraps the run's exception
                        status[name] = "failed"
                        echo(f"  {name} FAILED ({type(exc).__name__}); log: {logs[name]}")
                if time.monotonic() - last >= poll_seconds or not pending:
                    echo(_table(specs, out, status, started))
                    last = time.monotonic()
        finally:
            ray.shutdown()
    return SweepResult(out, status, logs, time.perf_counter() - t0, spans)


def main_sweep(config: str, out: str, backend: str, address: str | None, cpus: int | None,
               force: bool = False) -> int:
    """``lyap-rl sweep``: run, then write the report; exit code 1 if any run failed."""
    from .report import build_report, write_report

    cfg = SweepConfig.load(config, force=force)
    if Path(out).exists() and not Path(out).is_dir():
        raise ValueError(f"--out {out} is a file, not a folder")
    with folder_lock(out, "lyap-rl sweep"):  # held through the report: nobody writes the folder meanwhile
        res = run_sweep(cfg, out, backend=backend, address=address, cpus=cpus)
        report = build_report(out)
        write_report(report, out)
    print(f"sweep of {len(res.status)} runs in {res.wall_time:.0f} s: "
          + ", ".join(f"{s} {sum(v == s for v in res.status.values())}" for s in
                      ("trained", "evaluated", "skipped", "failed"))
          + f" -> {Path(out) / 'report.md'}")
    for name in res.failed:
        print(f"failed: {name}; log: {res.logs[name]}", file=sys.stderr)
    return 1 if res.failed else 0

