"""Training loop: collect, update, evaluate, end the episode; logs and checkpoints are separate objects.

Determinism. Training episode ``k`` resets its env with
``episode_seed(seed, "train", k)``; warm-up actions, policy noise, network
initialisation and batch sampling come from generators seeded by ``seed`` and
saved in every checkpoint. Checkpoints are taken at episode ends (so no
mid-episode simulator state is needed) when :class:`~lyap_rl.checkpoint.CheckpointManager`
says one is due, at the start of a run and at its end: a run interrupted at any moment
and resumed from its last checkpoint gives the same metrics as an uninterrupted one
(same machine, same seed). The final checkpoint at ``steps`` may fall mid-episode;
extending a finished run with ``--resume --steps N`` starts a fresh episode there.
"""

from __future__ import annotations

import dataclasses
import functools
import math
import shutil
import time
import warnings
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any, ClassVar, Sequence

import numpy as np
import torch

from .algos import NonFiniteLossError
from .algos.sac_core import LOSS_NAMES
from .algos.agent import Agent, TrainedActor
from .checkpoint import BEST, CHECKPOINT, CheckpointError, CheckpointManager, load, save_atomic
from .config import ENV_PRESETS, LearnerConfig, RunConfig, TrainConfig, algorithm, check_algo, default_algo_config
from .env_worker import EnvWorker
from .environments import env_durations, env_source, make_env
from .provenance import provenance_entry
from .runfolder import CONFIG, PROVENANCE, RESUMABLE, RUN_FILES, snapshot_path, without
from .evaluate import EvalResult, episode_outcome, evaluate
from .files import read_json, remove_stale_temporaries, write_json
from .locks import folder_lock
from .runlog import EVAL_FIELDS, METRIC_FIELDS, RunLog, plot_curves, truncate_to_checkpoint
from .seeding import episode_seed
from .trust import require_trust

__all__ = ["BEST", "CHECKPOINT", "EVAL_FIELDS", "METRIC_FIELDS", "RunDirError", "TrainResult", "Trainer",
           "build_agent", "load_agent", "load_agent_at", "make_algo_env", "plot_curves"]


class RunDirError(ValueError):
    """A run folder is missing, is not a run folder, or cannot be used as asked."""


@dataclass
class TrainResult:
    """What a training run leaves behind.

    Attributes
    ----------
    run_dir : pathlib.Path
        The run folder.
    decisions, episodes, updates : int
        Decisions taken, episodes begun and gradient updates made, in all (a resumed run counts its earlier part).
    wall_time : float
        Seconds of training (a resumed run adds its earlier part).
    final_eval : EvalResult
        The final policy's evaluation at the end of training (``TrainConfig.eval_episodes`` episodes).
    stopped : bool
        A callback stopped the run before ``TrainConfig.steps`` (its checkpoint is written: resume it to go on).
    decisions_per_s : float
        ``decisions / wall_time``.
    """

    run_dir: Path
    decisions: int
    episodes: int
    updates: int
    wall_time: float
    final_eval: EvalResult | None
    stopped: bool = False

    @property
    def decisions_per_s(self) -> float:
        return self.decisions / self.wall_time if self.wall_time > 0 else float("nan")


@dataclass
class LoopState:
    """Everything the loop carries between decisions that a checkpoint must restore."""

    decision: int = 0
    episode: int = 0  # index of the next training episode
    updates: int = 0
    utd_acc: float = 0.0  # fractional updates owed (update-to-data ratio)
    next_ckpt: int = 0  # decision count at which the next decision-triggered checkpoint is due
    at_boundary: bool = True  # saved at an episode end (False only for the final, mid-episode one)
    wall_time: float = 0.0
    best_return: float = -math.inf
    best_time: float = math.inf  # mean simulated episode time of the best evaluation (the tie-break)
    metric_rows: int = 0
    eval_rows: int = 0
    last_episode: int = -1  # episode index of the last metrics row

    ADDED_LATER: ClassVar[frozenset[str]] = frozenset({"best_time"})

    @classmethod
    def from_dict(cls, d: dict[str, Any], path: Path) -> "LoopState":
        names = {f.name for f in dataclasses.fields(cls)}
        if isinstance(d, dict) and set(d) == names - cls.ADDED_LATER:  # a checkpoint written before they existed
            d = {**d, "best_time": math.nan}
        if not isinstance(d, dict) or set(d) != names:
            raise CheckpointError(f"checkpoint {path}: its loop state {sorted(d) if isinstance(d, dict) else d!r} is "
                                  f"not this version's ({sorted(names)})")
        return cls(**d)


@dataclass
class _Episode:
    """Accumulators of the training episode in progress (and its diagnostics)."""

    t0: float
    decision0: int
    task: float = 0.0
    shaped: float = 0.0
    decisions: int = 0
    rewards: list[float] = field(default_factory=list)
    first: tuple | None = None  # (obs, normalised action) of the first decision, for Q(s0, a0)
    discounted: float = 0.0  # sum_t (prod_{i<t} gamma_i) R_t with the algorithm's own discount
    discount_acc: float = 1.0
    act_saturated: int = 0  # decisions with a control at its bound (|y| > 0.99)
    dur_saturated: int = 0  # decisions whose executed D is D_min or D_max
    duration_sum: float = 0.0

    def add(self, agent: Agent, obs, y: np.ndarray, r_task: float, shaped: float | None, info: dict) -> None:
        d = float(info["duration"])
        self.decisions += 1
        self.task += r_task
        if self.first is None:
            self.first = (np.array(obs), np.array(y))
        if shaped is not None:
            self.shaped += shaped
            self.rewards.append(shaped)
            self.discounted += self.discount_acc * shaped
            self.discount_acc *= float(agent.discount(np.array([d]))[0])
        ctrl = y[:-1] if agent.elastic else y
        self.act_saturated += int(np.any(np.abs(ctrl) > 0.99))
        if agent.elastic:
            lo, hi = agent.duration_bounds
            self.dur_saturated += int(abs(d - lo) < 1e-9 or abs(d - hi) < 1e-9)
        self.duration_sum += d


def build_agent(algo: str, env, config: LearnerConfig, seed: int) -> Agent:
    """Instantiate algorithm ``algo`` for ``env`` (sizes and duration bounds from the env)."""
    cls = algorithm(algo).agent_cls
    durations = env_durations(env)
    obs_dim = int(np.prod(env.observation_space.shape))
    act_dim = int(np.prod(env.action_space.shape))
    if durations.fixed_duration is None:
        return cls(obs_dim, act_dim - 1, (durations.d_min, durations.d_max), config, seed)
    return cls(obs_dim, act_dim, None, config, seed, fixed_duration=durations.fixed_duration)


def make_algo_env(algo: str, env_name: Any, config: LearnerConfig, env_kwargs: dict | None = None):
    """The environment ``algo`` trains on (at its fixed rate, with its options, or plain elastic); ``env_name``
    is any name of :mod:`lyap_rl.environments`, a callable or an :class:`~lyap_rl.environments.EnvSource`."""
    return make_env(env_name, **algorithm(algo).agent_cls.env_options(config), **(env_kwargs or {}))


class PresetReplacedWarning(UserWarning):
    """A configuration object given for a task with a preset differs from the preset where it sets a value."""


def _warn_preset_replaced(algo: str, source: Any, config: LearnerConfig) -> None:
    """Say once which of the task's preset values a full configuration object replaced (a dataclass holds every
    field, so its defaults cannot be told from the caller's choices)."""
    preset = default_algo_config(algo, source)
    # the fields the task's preset sets, from the one preset table
    lost = [f"{k}={getattr(preset, k)!r} (given {getattr(config, k)!r})"
            for k in ENV_PRESETS.get(source.preset, {}).get(algo, {}) if getattr(preset, k) != getattr(config, k)]
    if lost:
        warnings.warn(f"algo_config replaces the {source.name} preset of {algo} whole: it sets {', '.join(lost)}; "
                      f"pass a dict of the settings to change (e.g. algo_config={{'eps_coef': 0.01}}) to keep the "
                      "preset's other values", PresetReplacedWarning, stacklevel=3)


class NoUpdatesWarning(UserWarning):
    """A run whose budget ends before its first gradient update (``steps <= k_init``)."""


class NonFiniteEnvError(ValueError):
    """The environment returned a non-finite observation, reward or duration (refused before it is stored)."""


def check_env_output(decision: int, obs: Any, reward: Any, info: dict, checkpoint: Path) -> None:
    """Refuse, in one line, a decision whose observation, reward or executed duration is not finite, before
    it reaches the replay buffer (one NaN there poisons every later update, and the checkpointed buffer with
    it): names the decision, the field and, for a wrapped env's reward, the base step of the hold."""
    problems = []
    x = np.asarray(obs, dtype=np.float64)
    if not np.all(np.isfinite(x)):
        bad = np.flatnonzero(~np.isfinite(x.reshape(-1)))
        problems.append(f"observation (entries {bad[:5].tolist()}, after the hold's last base step)")
    if not math.isfinite(float(reward)):
        sub = np.asarray(info.get("substep_rewards", []), dtype=np.float64)
        where = f" at base step {int(np.flatnonzero(~np.isfinite(sub))[0]) + 1} of {len(sub)} in the hold" \
            if len(sub) and not np.all(np.isfinite(sub)) else ""
        problems.append(f"reward ({float(reward)}{where})")
    if "duration" in info and not math.isfinite(float(info["duration"])):
        problems.append(f"duration ({info['duration']})")
    if problems:
        raise NonFiniteEnvError(f"decision {decision}: the environment returned a non-finite {'; '.join(problems)}; "
                                f"nothing of it entered the replay buffer, and the run resumes from {checkpoint}")


RETURN_TIE = 1e-6  # relative: returns that differ by float rounding only (all episodes lapped) are a tie


def is_better(mean_return: float, mean_time: float, best_return: float, best_time: float) -> bool:
    """Whether an evaluation beats the best so far: a higher mean return, or, for an equal one (within
    :data:`RETURN_TIE` relative), a shorter mean simulated episode time.

    On the racing task every lapped episode returns the same (the track's progress plus the lap
    bonus), so without the tie-break the best checkpoint would be the first all-lap evaluation,
    however slow its laps.
    """
    tol = RETURN_TIE * max(1.0, abs(best_return)) if math.isfinite(best_return) else 0.0
    if mean_return > best_return + tol:
        return True
    return abs(mean_return - best_return) <= tol and mean_time < best_time


def load_agent(run_dir: str | Path, best: bool = False, snapshot: int | None = None, trust_code: bool = False):
    """Rebuild the agent of a run folder from its final (or best) checkpoint, or with the policy of
    its snapshot at decision ``snapshot`` (:func:`load_agent_at` with the checkpoint's decision left out).

    A best checkpoint or a snapshot holds the deployed policy (the parameter average, if the run kept
    one); a snapshot of a ``TrainConfig.eval_actor`` run holds the trained actor as well. A folder whose
    environment would import code (a factory) is refused unless ``trust_code`` or the user's allowlist
    allows it (:mod:`lyap_rl.trust`).

    Returns
    -------
    (agent, env, trainer)
        The agent, a fresh environment of the run's kind, and the run's :class:`Trainer`.
    """
    return load_agent_at(run_dir, best, snapshot, trust_code)[:3]


def load_agent_at(run_dir: str | Path, best: bool = False, snapshot: int | None = None, trust_code: bool = False):
    """:func:`load_agent`, and the decision at which the checkpoint it read was written, from the same read
    (a final checkpoint holds the replay buffer: read once).

    Returns
    -------
    (agent, env, trainer, decision)
        ``decision`` is None where the checkpoint does not record it.
    """
    run_dir = Path(run_dir)
    trainer = Trainer.from_run_dir(run_dir, trust_code=trust_code)
    if best and snapshot is not None:
        raise ValueError("load_agent: give best or snapshot, not both")
    path = snapshot_path(run_dir, snapshot) if snapshot is not None else run_dir / (BEST if best else CHECKPOINT)
    state = load(path)  # before building anything: a missing or truncated file is one line
    env = make_algo_env(trainer.algo, trainer.env_name, trainer.algo_config, trainer.env_kwargs)
    agent = build_agent(trainer.algo, env, trainer.algo_config, trainer.train_config.seed)
    try:
        if best or snapshot is not None:
            agent.learner.policy.load_state_dict(state["agent_policy"])  # the deployed policy (the average, if any)
            if "actor_policy" in state:  # a snapshot of an eval_actor run: its trained actor as well
                agent.learner.actor.load_state_dict(state["actor_policy"])
        else:
            agent.load_state_dict(state["agent"])
    except (KeyError, RuntimeError, TypeError) as exc:
        env.close()
        raise CheckpointError(f"checkpoint {path}: does not fit this run's agent ({type(exc).__name__})") from None
    # every writer stores the decision; a checkpoint without one still gives its agent, as load_agent always did
    decision = state.get("decision") if best or snapshot is not None else state.get("loop", {}).get("decision")
    return agent, env, trainer, None if decision is None else int(decision)


@dataclass(frozen=True)
class EpisodeSummary:
    """One finished training episode, as :meth:`Callback.on_episode` receives it.

    Attributes
    ----------
    episode, decision
        The episode's index and the decisions taken so far in the run.
    episode_return
        The sum of the task's rewards over the episode (before any method's shaping).
    length
        Its decisions.
    sim_time
        Its simulated seconds (NaN where the env does not say).
    success
        Whether it reached the task's goal (False on a task without one).
    """

    episode: int
    decision: int
    episode_return: float
    length: int
    sim_time: float
    success: bool


class Callback:
    """Hooks of :meth:`Trainer.run` (override what you need). Each may return ``False`` to stop the run
    cleanly: the loop ends after that decision, the final evaluation runs and the checkpoint is written, so
    ``Trainer.from_run_dir(out).run(resume=True)`` goes on from there (:attr:`TrainResult.stopped` is True).
    Any other return value (None) continues. Hooks observe: they must not draw randomness.

    * :meth:`on_update`: after each gradient update (``updates`` done so far, at decision ``decision``);
    * :meth:`on_episode_end` and :meth:`on_episode`: after each episode end (after the agent's own
      end-of-episode hook, so MOSEAC's alpha_m is already updated); :meth:`on_episode` receives the
      episode's return, length, simulated time and success;
    * :meth:`on_evaluation`: after each periodic evaluation of the deterministic policy (and the final one,
      whose return value is ignored), with its :class:`~lyap_rl.evaluate.EvalResult`;
    * :meth:`evaluation_due`: asked after every decision; ``True`` adds an evaluation there to
      ``TrainConfig.eval_every``'s schedule (which ``eval_every = 0`` turns off, leaving the schedule to callbacks).
    """

    def evaluation_due(self, decision: int) -> bool:
        return False


    def on_update(self, agent: Agent, updates: int, decision: int) -> bool | None:
        return None

    def on_episode_end(self, agent: Agent, episode: int, decision: int) -> bool | None:
        return None

    def on_episode(self, agent: Agent, summary: EpisodeSummary) -> bool | None:
        return None

    def on_evaluation(self, agent: Agent, result: EvalResult, decision: int) -> bool | None:
        return None


class Trainer:
    """Train one algorithm on one environment, writing a run folder.

    ``Trainer(run_config, out_dir)`` trains a :class:`~lyap_rl.config.RunConfig` (a run described once, e.g. by
    ``RunConfig.build``, or read from a run folder's ``config.json`` with ``RunConfig.from_dict``) as it is.

    Parameters
    ----------
    algo : str
        ``"moseac"``, ``"seac"``, ``"ctco"`` or ``"sac"`` (SAC at a fixed rate).
    env_name : str, callable or gymnasium.Env
        The environment: a registered name (:data:`lyap_rl.environments.ENVS`), ``"gym:ID"``,
        ``"dmc:DOMAIN-TASK"``, ``"package.module:function"``, a callable returning a fixed-step
        Gymnasium env, or such an env object (deep-copied for each env the trainer builds; like a lambda, a
        later process cannot rebuild it). See :mod:`lyap_rl.environments`.
    out_dir : str or pathlib.Path
        Run folder: config.json, metrics.csv, eval_metrics.csv, checkpoint.pt,
        best_checkpoint.pt, curves.png, TensorBoard events under tb/.
    algo_config : LearnerConfig, dict or None
        The algorithm's configuration. A dict holds the settings to change, each on top of the environment's
        preset (:func:`~lyap_rl.config.default_algo_config`: dataclass defaults, then the preset, then the
        dict); None is the preset itself. A configuration object (:class:`~lyap_rl.config.MOSEACConfig`,
        ``SEACConfig``, ``CTCOConfig``, ``FixedSACConfig``) is used as it is, replacing the preset whole, and a
        :class:`PresetReplacedWarning` names the preset values it changed.
    train_config : TrainConfig or None
        The training budget and schedule; None means ``TrainConfig()``.
    env_kwargs : dict or None
        The environment's configuration (validated here).

    Examples
    --------
    A short run on the point mass (a setting given as a dict goes on top of the task's preset):

    >>> from lyap_rl import TrainConfig, Trainer
    >>> tc = TrainConfig(steps=200, eval_every=0, eval_episodes=1, progress=False)
    >>> result = Trainer("seac", "point_mass", "runs/doc-seac", {"k_init": 100, "batch_size": 32}, tc).run()
    >>> result.decisions, result.updates, result.run_dir.name
    (200, 100, 'doc-seac')

    A Gymnasium task made elastic, holds of up to 0.25 s:

    >>> result = Trainer("seac", "gym:Pendulum-v1", "runs/pendulum", train_config=TrainConfig(steps=20_000),
    ...                  env_kwargs={"d_max": 0.25}).run()  # doctest: +SKIP
    >>> result.final_eval.summary()["mean_return"]  # doctest: +SKIP
    """

    def __init__(self, algo: "str | RunConfig", env_name: Any, out_dir: str | Path | None = None,
                 algo_config: LearnerConfig | None = None, train_config: TrainConfig | None = None,
                 env_kwargs: dict[str, Any] | None = None) -> None:
        if isinstance(algo, RunConfig):  # Trainer(run_config, out_dir): the resolved description, as it is
            if out_dir is not None or algo_config is not None or train_config is not None or env_kwargs is not None:
                raise ValueError("Trainer(run_config, out_dir) takes the folder only: the description holds the "
                                 "algorithm, environment and training settings")
            self._adopt(algo, env_name)
            return
        if out_dir is None:
            raise ValueError("out_dir: give the run folder, Trainer(algo, env_name, out_dir, ...)")
        self.algo = check_algo(algo)
        self.env_source = env_source(env_name)
        self.env_name = self.env_source.name  # as the run folder records it
        if algo_config is None or isinstance(algo_config, dict):  # overrides, field by field, on the preset
            algo_config = default_algo_config(algo, self.env_source, **(algo_config or {}))
        elif not isinstance(algo_config, algorithm(algo).config_cls):
            raise ValueError(f"algo_config must be a {algorithm(algo).config_cls.__name__} for {algo!r} or a dict of its "
                             f"settings, got {type(algo_config).__name__}")
        else:
            _warn_preset_replaced(algo, self.env_source, algo_config)
        self.algo_config = algo_config
        self.env_kwargs = self.env_source.validate(dict(env_kwargs or {}),
                                                   fixed_rate_hz=getattr(self.algo_config, "fixed_rate_hz", None))
        self._finish(train_config or TrainConfig(), out_dir)

    @classmethod
    def from_config(cls, run_config: RunConfig, out_dir: str | Path) -> "Trainer":
        """The trainer of a resolved run description (:meth:`RunConfig.build` validated it, its env included):
        nothing is resolved or built again, so the CLI, a sweep and a run folder hand one description on."""
        self = cls.__new__(cls)
        self._adopt(run_config, out_dir)
        return self

    def _adopt(self, run_config: RunConfig, out_dir: str | Path) -> None:
        self.algo = run_config.algo_name
        self.env_source = env_source(run_config.env_name)
        self.env_name = self.env_source.name
        self.algo_config, self.env_kwargs = run_config.algo, dict(run_config.env)
        self._finish(run_config.train, out_dir)

    def _finish(self, train_config: TrainConfig, out_dir: str | Path) -> None:
        self.train_config = train_config
        if self.train_config.async_env and not self.env_source.recordable:
            raise ValueError(f"train.async_env: the env {self.env_name} is a Python callable of this process, which "
                             "a worker process cannot rebuild; give a factory 'package.module:function'")
        if self.train_config.eval_actor and self.algo_config.policy_average_rate == 0:
            raise ValueError("eval_actor needs a policy average to compare with (policy_average_rate > 0), got "
                             "policy_average_rate=0")
        self.out = Path(out_dir)

    # -- the run folder ----------------------------------------------------------
    @property
    def run_config(self) -> RunConfig:
        return RunConfig(self.algo, self.env_name, self.algo_config, self.train_config, self.env_kwargs)

    @classmethod
    def from_run_dir(cls, run_dir: str | Path, trust_code: bool = False, **train_overrides: Any) -> "Trainer":
        """Rebuild the trainer of an existing run folder (for ``--resume``, evaluation).

        An environment name that would import code (a factory ``package.module:function``) is refused before
        anything is imported, unless ``trust_code`` or the user's allowlist allows it
        (:func:`lyap_rl.trust.require_trust`): a run folder is data, and may come from someone else.
        """
        run_dir = Path(run_dir)
        if not run_dir.is_dir():
            raise RunDirError(f"run folder {run_dir}: no such folder")
        if not (run_dir / CONFIG).is_file():
            raise RunDirError(f"{run_dir} is not a run folder (no {CONFIG})")
        d = read_json(run_dir / CONFIG, "run config")
        require_trust(d.get("env_name") if isinstance(d, dict) else None, run_dir / CONFIG, trust_code)
        try:
            rc = RunConfig.from_dict(d)
            if train_overrides:
                rc.train = TrainConfig.from_dict({**rc.train.to_dict(), **train_overrides}, "train")
        except ValueError as exc:
            raise RunDirError(f"{run_dir / CONFIG}: {exc}") from None
        return cls.from_config(rc, run_dir)

    def _prepare_folder(self, resume: bool, overwrite: bool) -> None:
        if self.out.exists() and not self.out.is_dir():
            raise RunDirError(f"run folder {self.out} is a file, not a folder")
        if resume:
            if not (self.out / CONFIG).is_file():
                raise RunDirError(f"cannot resume {self.out}: not a run folder (no {CONFIG})")
        else:
            present = [n for n in RUN_FILES if (self.out / n).exists()]
            if present and not overwrite:
                raise RunDirError(f"{self.out} already holds a run ({', '.join(present)}); resume it "
                                  "(run(resume=True), lyap-rl train --resume) or replace it (run(overwrite=True), "
                                  "--overwrite)")
            for n in present:
                p = self.out / n
                shutil.rmtree(p) if p.is_dir() else p.unlink()
        self.out.mkdir(parents=True, exist_ok=True)
        remove_stale_temporaries(self.out)  # what a crash during an atomic write left behind

    def _record_provenance(self, decision: int) -> None:
        """Append this process's code (:func:`lyap_rl.provenance.provenance_entry`) to the run's history."""
        path = self.out / PROVENANCE
        history = read_json(path, "run provenance") if path.is_file() else []
        if not isinstance(history, list):
            raise RunDirError(f"{path}: not a provenance record (a list of entries)")
        write_json(path, [*history, provenance_entry(decision)])

    def _save(self, ckpts: CheckpointManager, agent: Agent, s: LoopState) -> None:
        ckpts.save({"agent": agent.state_dict(), "loop": dataclasses.asdict(s), "torch_rng": torch.get_rng_state(),
                    "config": self.run_config.to_dict()})

    def _restore(self, ckpts: CheckpointManager, agent: Agent) -> LoopState:
        state = ckpts.load()
        s = LoopState.from_dict(state["loop"], ckpts.path)
        saved, now = dict(state.get("config", {})), self.run_config.to_dict()
        try:  # a checkpoint written before a setting existed gets that setting's default
            saved = RunConfig.from_dict(saved).to_dict()
        except ValueError as exc:
            raise CheckpointError(f"checkpoint {ckpts.path}: its configuration is not valid here ({exc})") from None
        if without(saved, RESUMABLE) != without(now, RESUMABLE):
            raise RunDirError(f"{self.out / CONFIG} differs from the configuration its checkpoint was trained with; "
                              "a run folder holds one run")
        if s.decision >= self.train_config.steps:
            raise RunDirError(f"run {self.out} has done {s.decision} decisions, steps={self.train_config.steps}: "
                              f"to extend it pass --steps N with N > {s.decision}")
        agent.load_state_dict(state["agent"])
        torch.set_rng_state(state["torch_rng"])
        if not s.at_boundary:  # a fresh episode starts here: no update is owed
            s.utd_acc = 0.0
        truncate_to_checkpoint(self.out, s.metric_rows, s.eval_rows, s.last_episode)
        return s

    # -- the loop ----------------------------------------------------------------
    def run(self, resume: bool = False, overwrite: bool = False,
            callbacks: "Sequence[Callback]" = ()) -> TrainResult:
        """Train until ``train_config.steps`` decisions; returns a :class:`TrainResult`.

        Parameters
        ----------
        resume
            Continue the run in ``out_dir`` from its checkpoint.
        overwrite
            Replace a run already in ``out_dir`` (without it, that is an error).
        callbacks
            :class:`Callback` objects called after every gradient update, every episode end and every
            evaluation (e.g. :class:`lyap_rl.verify.LyapunovMonitor`); they observe, must not draw randomness,
            and stop the run cleanly by returning ``False``.
        """
        if self.out.exists() and not self.out.is_dir():
            raise RunDirError(f"run folder {self.out} is a file, not a folder")
        if resume and not (self.out / CONFIG).is_file():
            raise RunDirError(f"cannot resume {self.out}: not a run folder (no {CONFIG})")
        if self.train_config.steps <= self.algo_config.k_init:
            warnings.warn(f"steps = {self.train_config.steps} <= k_init = {self.algo_config.k_init}: the run takes "
                          "random actions only and makes no gradient update, so it saves the initial network; "
                          "train more steps than k_init or lower k_init", NoUpdatesWarning, stacklevel=2)
        # one process per run folder, for the run's lifetime: a second one is refused before it writes
        with folder_lock(self.out, f"training {self.algo} on {self.env_name}"):
            return self._run(resume, overwrite, callbacks)

    def _run(self, resume: bool, overwrite: bool, callbacks: "Sequence[Callback]") -> TrainResult:
        self._callbacks = tuple(callbacks)
        self._stop = False
        tc = self.train_config
        torch.set_num_threads(tc.torch_threads)
        self._prepare_folder(resume, overwrite)
        ckpts = CheckpointManager(self.out, tc.checkpoint_every, tc.checkpoint_seconds)
        make = functools.partial(make_algo_env, self.algo, self.env_source, self.algo_config, self.env_kwargs)
        eval_env = make()
        env = EnvWorker(make) if tc.async_env else make()
        try:
            agent = build_agent(self.algo, eval_env, self.algo_config, tc.seed)
            if resume:
                s = self._restore(ckpts, agent)
                write_json(self.out / CONFIG, self.run_config.to_dict())  # the budget may have grown
            else:
                write_json(self.out / CONFIG, self.run_config.to_dict())
                s = LoopState(next_ckpt=ckpts.first_due(0))
                self._save(ckpts, agent, s)  # from here on, --resume always has something to continue
            self._record_provenance(s.decision)
            with RunLog(self.out, tc.steps, s.decision, tc.progress, s.metric_rows, s.eval_rows,
                        purge_tensorboard=resume, actor_evals=tc.eval_actor) as log:
                wall0 = time.perf_counter() - s.wall_time
                final_eval = self._loop(agent, env, eval_env, s, log, ckpts, wall0)
        finally:
            env.close()
            eval_env.close()
        self.agent = agent
        plot_curves(self.out)
        return TrainResult(self.out, s.decision, s.episode, s.updates, time.perf_counter() - wall0, final_eval,
                           stopped=self._stop and s.decision < self.train_config.steps)

    def _loop(self, agent: Agent, env, eval_env, s: LoopState, log: RunLog, ckpts: CheckpointManager,
              wall0: float) -> EvalResult:
        tc, ac = self.train_config, self.algo_config
        losses = torch.full((len(LOSS_NAMES),), float("nan"))
        obs, _ = env.reset(seed=episode_seed(tc.seed, "train", s.episode))
        ep = _Episode(time.perf_counter(), s.decision)
        pending: float | None = None  # async_env: duration of the decision whose updates are still owed
        while s.decision < tc.steps and not self._stop:
            # collect one decision (async_env: the worker simulates while the previous decision's updates run)
            y = agent.random_action() if s.decision < ac.k_init else agent.learner.act(obs)
            if tc.async_env:
                env.step_async(agent.normalised_to_env(y))
                if pending is not None:
                    losses, pending = self._update(agent, s, losses, pending), None
                next_obs, r_task, term, trunc, info = env.step_wait()
            else:
                next_obs, r_task, term, trunc, info = env.step(agent.normalised_to_env(y))
            s.decision += 1
            if not info.get("diverged", False):  # a diverged physics step is the env's own, handled below
                check_env_output(s.decision, next_obs, r_task, info, self.out / CHECKPOINT)
            shaped = None
            if not info.get("diverged", False):
                shaped = agent.store(obs, y, float(info["duration"]), float(r_task), bool(term), bool(trunc), next_obs,
                                     info)
            ep.add(agent, obs, y, float(r_task), shaped, info)
            obs = next_obs
            # learn
            if s.decision > ac.k_init and agent.buffer.size >= ac.batch_size:
                pending = float(info["duration"])
            eval_due = s.decision < tc.steps and ((bool(tc.eval_every) and s.decision % tc.eval_every == 0)
                                                  or any(cb.evaluation_due(s.decision) for cb in self._callbacks))
            if pending is not None and (not tc.async_env or eval_due or term or trunc or s.decision in tc.snapshots
                                        or s.decision >= tc.steps):
                losses, pending = self._update(agent, s, losses, pending), None
            if s.decision in tc.snapshots:
                path = snapshot_path(self.out, s.decision)
                path.parent.mkdir(exist_ok=True)
                snap = {"agent_policy": agent.learner.policy.state_dict(), "decision": s.decision,
                        "config": self.run_config.to_dict()}
                if tc.eval_actor:
                    snap["actor_policy"] = agent.learner.actor.state_dict()
                save_atomic(snap, path)
            # evaluate
            if eval_due:
                self._evaluate(agent, eval_env, s, log, ckpts)
            # end of episode: log it, start the next, checkpoint if due
            if term or trunc:
                self._end_episode(agent, s, ep, info, losses, log, wall0)
                obs, _ = env.reset(seed=episode_seed(tc.seed, "train", s.episode))
                ep = _Episode(time.perf_counter(), s.decision)
                if ckpts.due(s.decision, s.next_ckpt):
                    s.next_ckpt = ckpts.first_due(s.decision)
                    s.wall_time = time.perf_counter() - wall0
                    self._save(ckpts, agent, s)
            log.advance()
        final_eval = self._evaluate(agent, eval_env, s, log, ckpts)
        if ep.decisions:  # the final checkpoint falls mid-episode: a resume starts a fresh one
            s.episode += 1
            s.at_boundary = False
        s.wall_time = time.perf_counter() - wall0
        self._save(ckpts, agent, s)
        return final_eval

    def _update(self, agent: Agent, s: LoopState, losses: torch.Tensor, duration: float) -> torch.Tensor:
        s.utd_acc += agent.updates_owed(duration)
        while s.utd_acc >= 1.0:
            losses = agent.update()
            s.updates += 1
            s.utd_acc -= 1.0
            for cb in self._callbacks:
                self._stop |= cb.on_update(agent, s.updates, s.decision) is False
            if not bool(torch.isfinite(losses).all()):
                named = ", ".join(f"{n} = {v:.4g}" for n, v in zip(LOSS_NAMES, losses.tolist()))
                raise NonFiniteLossError(f"non-finite loss at decision {s.decision} ({named}); the last good "
                                         f"checkpoint is {self.out / CHECKPOINT}")
        return losses

    def _end_episode(self, agent: Agent, s: LoopState, ep: _Episode, info: dict, losses: torch.Tensor, log: RunLog,
                     wall0: float) -> None:
        sched = agent.on_episode_end(np.array(ep.rewards if ep.rewards else [0.0]))
        summary = EpisodeSummary(s.episode, s.decision, float(ep.task), int(ep.decisions),
                                 float(info.get("sim_time", math.nan)), bool(episode_outcome(info)))
        for cb in self._callbacks:
            self._stop |= cb.on_episode_end(agent, s.episode, s.decision) is False
            self._stop |= cb.on_episode(agent, summary) is False
        now = time.perf_counter()
        loss = dict(zip(LOSS_NAMES, losses.tolist()))  # by name: the update's tensor follows LOSS_NAMES
        log.episode({
            "decision": s.decision, "episode": s.episode, "return": ep.task, "shaped_return": ep.shaped,
            "energy": ep.decisions, "sim_time": info.get("sim_time", math.nan), "success": int(episode_outcome(info)),
            "progress": info.get("progress", math.nan),
            "alpha_m": sched.get("alpha_m", math.nan), "alpha_eps": sched.get("alpha_eps", math.nan),
            "critic_loss": loss["critic_loss"], "actor_loss": loss["actor_loss"], "temperature": agent.learner.temperature,
            "entropy": loss["entropy"], "updates": s.updates,
            "q_mean": loss["q_mean"], "td_abs": loss["td_abs"],
            "q_start": agent.learner.q_value(*ep.first) if ep.first is not None else math.nan,
            "discounted_return": ep.discounted,
            "act_saturation": ep.act_saturated / max(ep.decisions, 1),
            "dur_saturation": ep.dur_saturated / max(ep.decisions, 1) if agent.elastic else math.nan,
            "mean_duration": ep.duration_sum / max(ep.decisions, 1),
            "decisions_per_s": (s.decision - ep.decision0) / max(now - ep.t0, 1e-9), "wall_time": now - wall0,
        })
        s.metric_rows, s.last_episode = log.metric_rows, s.episode
        s.episode += 1

    def _evaluate(self, agent: Agent, eval_env, s: LoopState, log: RunLog, ckpts: CheckpointManager) -> EvalResult:
        """Evaluate the deterministic policy; keep it in best_checkpoint.pt if it is the best so far
        (:func:`is_better`)."""
        res = evaluate(agent, eval_env, self.train_config.eval_episodes, self.train_config.seed)
        if self.train_config.eval_actor:  # the same episodes, driven by the trained actor (written first: a
            # crash between the two rows leaves the actor log one row ahead, which a resume cuts back)
            log.evaluation(evaluate(TrainedActor(agent), eval_env, self.train_config.eval_episodes,
                                    self.train_config.seed), s.decision, s.episode, actor=True)
        log.evaluation(res, s.decision, s.episode)
        s.eval_rows = log.eval_rows
        for cb in self._callbacks:
            self._stop |= cb.on_evaluation(agent, res, s.decision) is False
        if is_better(res.mean_return, res.mean_sim_time, s.best_return, s.best_time):
            s.best_return, s.best_time = res.mean_return, res.mean_sim_time
            save_atomic({"agent_policy": agent.learner.policy.state_dict(), "decision": s.decision, "eval": res.to_dict(),
                         "config": self.run_config.to_dict()}, ckpts.best_path)
        return res
