"""Environments: the registry of named testbeds, and one way to name any other task.

An environment is named the same way everywhere (Python, the CLI's ``--env``, a config file, a
sweep config) by one of

* a registered name of :data:`ENVS` (``"racing"``, ``"point_mass"``, ``"cartpole_swingup"``...);
* ``"gym:ID"``: a Gymnasium id (``"gym:HalfCheetah-v5"``), made elastic by
  :class:`lyap_rl.envs.ElasticTimeStep`;
* ``"dmc:DOMAIN-TASK"``: any pair of ``dm_control.suite.ALL_TASKS`` (``"dmc:finger-spin"``), made
  elastic by :func:`lyap_rl.envs.elastic_suite`;
* ``"package.module:function"``: a factory returning a fixed-step Gymnasium env, made elastic
  by :class:`~lyap_rl.envs.ElasticTimeStep`;
* in Python, a callable returning a fixed-step Gymnasium env. An importable top-level function
  is recorded as its ``"module:function"``; any other callable (a lambda, a local function)
  trains in this process, but a run folder cannot record it, so resuming or evaluating that run
  later is refused.

The ``env`` config section holds the environment's settings: a registered env's typed
configuration, :class:`~lyap_rl.envs.elastic.SuiteConfig` for a dm_control pair, and for a
Gymnasium id or a factory the wrapper's ``d_min``, ``d_max``, ``dt``
(:class:`~lyap_rl.envs.wrapper.ElasticTimeStepConfig`) beside the keyword arguments of
``gymnasium.make`` or of the factory (e.g. ``{"d_max": 0.25, "frame_skip": 1}``).

Each :class:`EnvEntry` names a factory (``"module:callable"``, imported only when the env is
built, so listing or validating registered environments needs no simulator) that returns a
Gymnasium env whose action is the control followed, in elastic mode, by the duration, and whose
``env.unwrapped.durations`` is a :class:`~lyap_rl.durations.DurationSpec`. The CLI's
registered names, :func:`make_env` and the Gymnasium registration all read :data:`ENVS`, which the
tasks declare themselves (:mod:`lyap_rl.envs.registry`, re-exported here).
"""

from __future__ import annotations

import copy
import importlib
import itertools
import json
import math
import re
from dataclasses import dataclass
from typing import Any, Callable

import gymnasium as gym

from .durations import DurationSpec
from .envs.registry import ENV_NAMES, ENVS, SUITE_TASKS, EnvEntry, gym_ids, register_gym_ids  # noqa: F401




def resolve(path: str) -> Any:
    """Import ``"module:attribute"``."""
    module, _, attr = path.partition(":")
    return getattr(importlib.import_module(module), attr)


def env_entry(name: str) -> EnvEntry:
    if name not in ENVS:
        raise ValueError(f"env must be one of {list(ENV_NAMES)}, got {name!r}")
    return ENVS[name]


GYM, DMC, CALLABLE = "gym:", "dmc:", "callable:"
SOURCE_KINDS = ("registered", "gym", "dmc", "factory", "callable")
# ENV_PRESETS key of every task made elastic by ElasticTimeStep (a Gymnasium id, a factory, a callable)
WRAPPED = "elastic_time_step"
DM_CONTROL = "dm_control"  # ENV_PRESETS key of every dm_control suite task (dmc:DOMAIN-TASK)
_CALLABLES: dict[str, Callable[..., gym.Env]] = {}  # this process's unrecordable callables, by their names
_CALLABLE_IDS = itertools.count()
_NAMING = ("a registered name (" + ", ".join(ENV_NAMES) + "), 'gym:ID' (a Gymnasium id), 'dmc:DOMAIN-TASK' "
           "(a dm_control suite task), 'package.module:function' (a factory) or, in Python, a callable")


@dataclass(frozen=True)
class EnvSource:
    """Where an environment comes from (see the module docstring for the naming).

    Attributes
    ----------
    name
        How a run folder records it (``config.json``'s ``env_name``).
    kind
        One of :data:`SOURCE_KINDS`.
    target
        The registered name, the Gymnasium id, the ``(domain, task)`` pair, the ``"module:function"``
        path, or the callable.
    """

    name: str
    kind: str
    target: Any

    @property
    def recordable(self) -> bool:
        """Whether a later process can rebuild it from :attr:`name` (not a lambda or a local function)."""
        return self.kind != "callable"

    @property
    def preset(self) -> str:
        """The :data:`lyap_rl.config.ENV_PRESETS` key of its algorithm defaults."""
        return self.target if self.kind == "registered" else (WRAPPED if self.kind != "dmc" else DM_CONTROL)

    def _split(self, config: dict[str, Any]) -> tuple[dict[str, Any], dict[str, Any]]:
        from .envs.wrapper import WRAPPER_KEYS

        return ({k: v for k, v in config.items() if k in WRAPPER_KEYS},
                {k: v for k, v in config.items() if k not in WRAPPER_KEYS})

    def _elastic_factory(self) -> Callable[..., gym.Env] | None:
        """The factory of a factory or callable kind that speaks the elastic protocol itself (it takes
        ``duration_action`` and ``fixed_rate_hz``: :mod:`lyap_rl.envs.continuous`), else None."""
        if self.kind not in ("factory", "callable"):
            return None
        from .envs.continuous import is_elastic_factory

        fn = self.target if self.kind == "callable" else _import_factory(self.name)
        return fn if is_elastic_factory(fn) else None

    def _make_elastic(self, fn: Callable[..., gym.Env], duration_action: str, fixed_rate_hz: float | None,
                      option: Any, config: dict[str, Any]) -> gym.Env:
        import inspect

        extra = {}
        if option is not None:
            if "option" not in inspect.signature(fn).parameters:
                raise ValueError(f"env {self.name}: this elastic env takes no option (a CTCO decision); train MOSEAC, "
                                 "SEAC or SAC on it")
            extra["option"] = option
        try:
            env = fn(duration_action=duration_action, fixed_rate_hz=fixed_rate_hz, **extra, **config)
        except TypeError as exc:
            raise ValueError(f"env {self.name}: the factory refused its keyword arguments {sorted(config)}: {exc}") \
                from None
        if not isinstance(env, gym.Env) or not isinstance(getattr(env.unwrapped, "durations", None), DurationSpec):
            raise ValueError(f"env {self.name}: an elastic factory (one taking duration_action and fixed_rate_hz) "
                             "must return a gymnasium.Env whose unwrapped.durations is a DurationSpec")
        return env

    def _base(self, kwargs: dict[str, Any]) -> gym.Env:
        """The fixed-step base env of a wrapped kind (gym, factory, callable)."""
        if self.kind == "gym":
            import lyap_rl.envs  # noqa: F401  (the library's own ids, for the refusal below)

            try:
                base = gym.make(self.target, **kwargs)
            except gym.error.Error as exc:  # unknown id, namespace or version, a bad keyword
                raise ValueError(f"env {self.name}: {type(exc).__name__}: {str(exc).splitlines()[0]}") from None
            except TypeError as exc:
                raise ValueError(f"env {self.name}: gymnasium.make({self.target!r}, ...): {exc}"
                                 f"{_keyword_hint(exc)}") from None
        else:
            fn = self.target if self.kind == "callable" else _import_factory(self.name)
            try:
                base = fn(**kwargs)
            except TypeError as exc:
                raise ValueError(f"env {self.name}: the factory refused its keyword arguments {sorted(kwargs)}: "
                                 f"{exc}{_keyword_hint(exc)}") from None
            if not isinstance(base, gym.Env):
                raise ValueError(f"env {self.name}: the factory must return a gymnasium.Env, got "
                                 f"{type(base).__name__}")
        return base

    def validate(self, config: Any, *, fixed_rate_hz: float | None = None, build: bool = True) -> dict[str, Any]:
        """Check an ``env`` config section for this environment; returns its validated values.

        A registered env or a dm_control pair is checked by its typed configuration without a
        simulator; a wrapped kind is built once (with ``fixed_rate_hz``, when given) and closed, so a bad
        keyword, a non-Box action space or a duration that is not a whole number of periods fails here,
        before anything trains. ``build=False`` checks the section without building (a run folder's settings,
        validated when the run was written, whose env is built right after by whoever reads it).
        """
        if not isinstance(config, dict):
            raise ValueError(f"env must be an object of {self.name} settings, got {config!r}")
        if "fixed_rate_hz" in config:
            raise ValueError("env.fixed_rate_hz: the control rate belongs to the algorithm (algo.fixed_rate_hz of "
                             "'sac'); elastic algorithms choose their durations")
        if self.kind == "registered":
            cfg = resolve(ENVS[self.target].config).from_dict(config, "env").to_dict()
            return {k: cfg[k] for k in config}
        if self.kind == "dmc":
            from .envs.elastic import SuiteConfig, suite_task

            suite_task(*self.target)
            cfg = SuiteConfig.from_dict(config, "env").to_dict()
            return {k: cfg[k] for k in config}
        from .envs.wrapper import ElasticTimeStepConfig

        elastic = self._elastic_factory()
        if elastic is not None:  # its settings are its own keywords: built once to check them
            for k, v in config.items():
                try:
                    json.dumps(v, allow_nan=False)
                except (TypeError, ValueError):
                    raise ValueError(f"env.{k}: a run folder records its settings as JSON, got {v!r}") from None
            if build:
                self._make_elastic(elastic, "seconds", fixed_rate_hz, None, config).close()
            return dict(config)
        wrapper, kwargs = self._split(config)
        for k, v in kwargs.items():
            try:
                json.dumps(v, allow_nan=False)
            except (TypeError, ValueError):
                raise ValueError(f"env.{k}: a run folder records its settings as JSON, got {v!r}") from None
        wrapper = {k: v for k, v in ElasticTimeStepConfig.from_dict(wrapper, "env").to_dict().items() if k in wrapper}
        if build:
            self.make(fixed_rate_hz=fixed_rate_hz, **wrapper, **kwargs).close()
        return {**wrapper, **kwargs}

    def make(self, *, duration_action: str = "seconds", fixed_rate_hz: float | None = None, option: Any = None,
             **config: Any) -> gym.Env:
        """Build it: see :func:`make_env`."""
        extra = {} if option is None else {"option": option}
        if self.kind == "registered":
            entry = ENVS[self.target]
            resolve(entry.config).from_dict(config, "env")  # an unknown or misspelt setting: one line, a hint
            return resolve(entry.factory)(duration_action=duration_action, fixed_rate_hz=fixed_rate_hz, **extra,
                                          **entry.kwargs, **config)
        if self.kind == "dmc":
            from .envs.elastic import SuiteConfig
            from .envs.gym_adapter import make_suite_gym

            SuiteConfig.from_dict(config, "env")
            return make_suite_gym(*self.target, duration_action=duration_action, fixed_rate_hz=fixed_rate_hz,
                                  **extra, **config)
        from .envs.wrapper import ElasticTimeStep

        elastic = self._elastic_factory()
        if elastic is not None:
            return self._make_elastic(elastic, duration_action, fixed_rate_hz, option, config)
        wrapper, kwargs = self._split(config)
        base = self._base(kwargs)
        try:
            return ElasticTimeStep(base, fixed_rate_hz=fixed_rate_hz, duration_action=duration_action, **extra,
                                   **wrapper)
        except ValueError as exc:
            base.close()
            raise ValueError(f"env {self.name}: {exc}") from None

    def time_limit(self, config: dict[str, Any]) -> float:
        """The episode limit (s) its settings give, NaN where the settings do not say (a wrapped env's limit
        is its base env's, in steps)."""
        if self.kind == "registered":
            cls = resolve(ENVS[self.target].config)
        elif self.kind == "dmc":
            from .envs.elastic import SuiteConfig as cls
        else:
            return math.nan
        try:
            limit = getattr(cls.from_dict(config, "env"), "time_limit", None)
        except ValueError:
            return math.nan
        return math.nan if limit is None else float(limit)


def _keyword_hint(exc: BaseException) -> str:
    """For a base env that refused a keyword: the wrapper's settings it may have meant (``dmax`` -> ``d_max``),
    or, where none is near, where those settings go."""
    from .configbase import did_you_mean
    from .envs.wrapper import WRAPPER_KEYS

    m = re.search(r"unexpected keyword argument '([^']+)'", str(exc))
    if m is None:
        return ""
    hint = did_you_mean([m.group(1)], WRAPPER_KEYS)
    return hint or (f" (the elastic wrapper's own settings are {', '.join(sorted(WRAPPER_KEYS))}; any other goes to "
                    "the base env)")


def _import_factory(path: str) -> Callable[..., gym.Env]:
    module, _, attr = path.partition(":")
    if not module or not attr:
        raise ValueError(f"env must be {_NAMING}, got {path!r}")
    try:
        fn = getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError) as exc:
        raise ValueError(f"env {path}: cannot import the factory ({type(exc).__name__}: {exc})") from None
    if not callable(fn):
        raise ValueError(f"env {path}: {attr} is not callable")
    return fn


def _recorded_path(fn: Callable) -> str | None:
    """``"module:qualname"`` when importing it gives ``fn`` back (a top-level function or class)."""
    module, qual = getattr(fn, "__module__", None), getattr(fn, "__qualname__", None)
    if not module or not qual or "<" in qual or module == "__main__":
        return None
    try:
        obj: Any = importlib.import_module(module)
        for part in qual.split("."):
            obj = getattr(obj, part)
    except (ImportError, AttributeError):
        return None
    return f"{module}:{qual}" if obj is fn else None


def _object_source(env: gym.Env) -> EnvSource:
    """An env object the caller built: each env the library needs (to train on, to evaluate on) is a deep copy of
    it, wrapped as a callable's would be, so it trains in this process and a run folder cannot record it."""
    for name, fn in _CALLABLES.items():
        if getattr(fn, "template", None) is env:
            return EnvSource(name, "callable", fn)
    kind = type(env.unwrapped).__name__
    if hasattr(env.unwrapped, "durations"):
        raise ValueError(f"env: this {kind} object is already elastic (it declares its durations); pass its name "
                         "(e.g. 'point_mass'), or a function that builds it")
    try:
        copy.deepcopy(env)
    except Exception as exc:  # noqa: BLE001  (whatever the object's own copy refuses)
        raise ValueError(f"env: a {kind} object cannot be copied for the trainer's training and evaluation envs "
                         f"({type(exc).__name__}); pass a function that builds it instead, e.g. "
                         f"Trainer(algo, lambda: {kind}(...), out)") from None

    def copies(**kwargs: Any) -> gym.Env:
        if kwargs:
            raise ValueError(f"env: an env object takes no settings of its own, got {sorted(kwargs)}; build it "
                             "with them (or pass a function that takes them)")
        return copy.deepcopy(env)

    copies.template = env  # type: ignore[attr-defined]
    name = f"{CALLABLE}{kind}-object#{next(_CALLABLE_IDS)}"
    _CALLABLES[name] = copies
    return EnvSource(name, "callable", copies)


def env_source(env: "str | Callable[..., gym.Env] | gym.Env | EnvSource") -> EnvSource:
    """Parse an environment's name (a callable, or an env object) into its :class:`EnvSource`; one-line errors.

    An env object (a ``gymnasium.Env`` instance) is deep-copied for each env the library builds from it; like a
    lambda, it trains in this process only (a later process cannot rebuild it)."""
    if isinstance(env, EnvSource):
        return env
    if isinstance(env, gym.Env):
        return _object_source(env)
    if callable(env):
        path = _recorded_path(env)
        if path is not None:
            return EnvSource(path, "factory", path)
        for name, fn in _CALLABLES.items():
            if fn is env:
                return EnvSource(name, "callable", fn)
        name = f"{CALLABLE}{getattr(env, '__qualname__', type(env).__name__)}#{next(_CALLABLE_IDS)}"
        _CALLABLES[name] = env
        return EnvSource(name, "callable", env)
    if not isinstance(env, str):
        raise ValueError(f"env must be {_NAMING}, got {env!r}")
    if env in ENVS:
        return EnvSource(env, "registered", env)
    if env.startswith(GYM):
        gid = env[len(GYM):]
        if not gid:
            raise ValueError(f"env {env!r}: give a Gymnasium id after 'gym:', e.g. 'gym:Pendulum-v1'")
        return EnvSource(env, "gym", gid)
    if env.startswith(DMC):
        domain, sep, task = env[len(DMC):].partition("-")
        if not domain or not sep or not task:
            raise ValueError(f"env {env!r}: give a dm_control pair as 'dmc:DOMAIN-TASK', e.g. 'dmc:finger-spin'")
        from .envs.elastic import suite_task

        try:
            suite_task(domain, task)
        except ValueError as exc:
            raise ValueError(f"env {env}: {exc}") from None
        return EnvSource(env, "dmc", (domain, task))
    if env.startswith(CALLABLE):
        if env in _CALLABLES:
            return EnvSource(env, "callable", _CALLABLES[env])
        raise ValueError(f"env {env}: the run trained on a Python callable (a lambda or a local function) of an "
                         "earlier process, which a run folder cannot record; to resume or evaluate it, train with "
                         "a factory 'package.module:function' instead")
    if ":" in env:
        module, _, attr = env.partition(":")
        if not module or not attr:
            raise ValueError(f"env must be {_NAMING}, got {env!r}")
        # parsed only: the factory is imported when the env is built (validated or made), so reading a name
        # (a report over someone else's run folders) imports nothing
        return EnvSource(env, "factory", env)
    raise ValueError(f"env must be {_NAMING}, got {env!r}")


def env_slug(name: str) -> str:
    """An environment's name as it enters a folder name (``runs/ALGO-ENV-sSEED``, a sweep's run names):
    every run of characters other than letters, digits, ``_ . -`` becomes ``_`` (``gym:Pendulum-v1`` ->
    ``gym_Pendulum-v1``); registered names are unchanged."""
    return re.sub(r"[^A-Za-z0-9_.-]+", "_", name)


def validate_env_config(name: "str | Callable | EnvSource", config: Any, *,
                        fixed_rate_hz: float | None = None) -> dict[str, Any]:
    """Check an ``env`` config section for environment ``name``; returns its validated values.

    The control rate is not an environment setting here: a fixed-rate agent sets it
    (``algo.fixed_rate_hz``, checked against a wrapped env's period when given), an elastic agent
    chooses durations, so ``fixed_rate_hz`` in the section is refused. See :meth:`EnvSource.validate`.
    """
    return env_source(name).validate(config, fixed_rate_hz=fixed_rate_hz)


def make_env(name: "str | Callable | EnvSource", *, fixed_rate_hz: float | None = None, option: Any = None,
             **config: Any) -> gym.Env:
    """Build environment ``name`` for the trainer (duration in seconds).

    Parameters
    ----------
    name
        Any name of the module docstring (a registered name, ``"gym:ID"``, ``"dmc:DOMAIN-TASK"``,
        ``"module:function"``), a callable, or an :class:`EnvSource`.
    fixed_rate_hz
        Fixed control rate (Hz) for fixed-rate agents; None for elastic durations.
    option
        An :class:`~lyap_rl.options.OptionSpec`: each decision is an option (a time-varying control
        over its hold, CTCO); None for a constant control per decision.
    config
        The environment's configuration (e.g. ``time_limit``), see :func:`validate_env_config`.

    Returns
    -------
    gymnasium.Env
        Its action is the control followed (elastic) by the duration in seconds;
        ``env.unwrapped.durations`` is the :class:`~lyap_rl.durations.DurationSpec`;
        ``info["duration"]`` is the executed duration.
    """
    return env_source(name).make(fixed_rate_hz=fixed_rate_hz, option=option, **config)


def env_durations(env: gym.Env) -> DurationSpec:
    """The :class:`DurationSpec` of an environment built by :func:`make_env`."""
    return env.unwrapped.durations
