"""The sweep config: methods x environments x seeds, their evaluation, and the runs they plan (one
:class:`RunSpec` each, its :class:`~lyap_rl.config.RunConfig` resolved once)."""

from __future__ import annotations

import dataclasses
import json
import tomllib
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from ..config import ALGORITHMS, MAX_SEED, NAMED_PRESETS, ConfigBase, RunConfig, TrainConfig, check_range
from ..environments import env_slug, env_source
from ..files import read_json
from ..methods import ACTOR, Method
from ..runfolder import run_name

BACKENDS = ("ray", "serial")
MAX_RUNS = 1000  # a plan with more runs is refused unless forced (a typo in seeds can ask for 700k runs)
MAX_DECISIONS = 10**9  # likewise for the total number of decisions to train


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
        built: set[tuple] = set()  # (env, its settings, fixed rate) already built to check: once, not per run
        # seed-major: a sweep cut short holds every method on its first seeds, a balanced comparison
        for env, env_cfg in self.envs.items():
            own = self.per_env.get(env, {})
            for seed in self.seeds:
                for method, algo_cfg in self.algos.items():
                    algo = Method.parse(method).algo
                    settings = {"algo": {**algo_cfg, **own.get("algos", {}).get(method, {})}, "env": env_cfg,
                                "train": {"progress": False, **self.train, **own.get("train", {}), "seed": seed}}
                    try:
                        rc = RunConfig.build(algo, env, settings, preset=self.preset, build_env=False)
                        rate = getattr(rc.algo, "fixed_rate_hz", None)
                        key = (env, json.dumps(rc.env, sort_keys=True), rate)
                        if key not in built:
                            env_source(env).validate(rc.env, fixed_rate_hz=rate)
                            built.add(key)
                    except ValueError as exc:
                        where = f" (with per_env.{env})" if own else ""
                        raise ValueError(f"algos.{method} on envs.{env}{where}: {exc}") from None
                    if rc.train.eval_actor and rc.algo.policy_average_rate == 0:
                        # a method without an average deploys its actor: the paired evaluation would be the
                        # plain one twice, so a sweep that mixes averaged and plain methods asks it of the former
                        rc = dataclasses.replace(rc, train=dataclasses.replace(rc.train, eval_actor=False))
                    out.append(RunSpec(run_name(method, env, seed), method, algo, env, seed, rc))
        return out


