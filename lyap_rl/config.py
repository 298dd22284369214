"""Typed, validated configuration of the algorithms and the trainer.

Every field is checked in ``__post_init__``, first its type (strictly: a bool is
not an int, a string is not a bool, a float with a fraction is not an int), then
its range; a bad value raises ``ValueError`` naming the parameter and what is
allowed. Configurations round-trip through JSON (``to_dict`` / ``from_dict``);
``from_dict`` refuses unknown keys and sections that are not objects.
"""

from __future__ import annotations

from dataclasses import dataclass
from pathlib import Path
from typing import Any, ClassVar

from .files import read_json
from .configbase import MAX_SEED, ConfigBase, check_range
from .options import OPTION_KINDS
from .rewards import DISCOUNT_MODES, PAPER_EPS_COEF


DEVICES = ("cpu", "cuda", "auto")
PRECISIONS = ("float32", "bfloat16")


@dataclass
class LearnerConfig(ConfigBase):
    """The shared learner's hyper-parameters: the networks, optimisers and soft actor-critic update every method
    trains with (:class:`SACConfig` adds the discount of MOSEAC, SEAC and SAC; CTCO discounts by its own rate).

    Defaults are chosen so the racing task learns on 2 CPU cores within tens
    of minutes (see docs/studies/stability.md); the reference code's values are in brackets.

    Parameters
    ----------
    hidden : tuple of int
        Hidden widths of actor and critics [256, 256].
    actor_lr, critic_lr, temperature_lr : float
        Adam learning rates [2e-4, 3e-4].
    batch_size : int
        Minibatch size [256].
    buffer_size : int
        Replay capacity [1e5].
    tau : float
        Polyak averaging rate of the target critics [0.005].
    temperature : float or "auto"
        Fixed entropy temperature, or automatic tuning towards ``target_entropy``.
    init_temperature : float
        Initial temperature when automatic [0.01, the Trackmania code's fixed value]:
        TMRL-scale rewards are ~0.01-0.05 per decision, so a larger start lets
        the entropy bonus swamp the task for thousands of updates.
    target_entropy : float or None
        Entropy target; None means ``-act_dim``.
    utd : float
        Gradient updates per decision (update-to-data ratio).
    k_init : int
        Uniformly random warm-up decisions before learning [5000].
    critic_loss : str
        ``"huber"`` (default: twice the smooth L1 loss with threshold ``huber_delta``, equal to the
        squared error for |TD error| <= huber_delta, linear beyond) or ``"mse"`` (the SAC paper); why Huber
        is the default: docs/studies/stability.md.
    huber_delta : float
        Threshold of the Huber critic loss (> 0; default 1): squared below it, linear beyond. Only for
        ``critic_loss="huber"``. With rewards scaled by ``s`` the same fit needs ``huber_delta`` scaled by
        ``s``: the option is reward scaling as seen by the critic loss, the remaining knob between
        Huber-1 and MSE (``huber_delta -> inf``).
    critic_layer_norm : bool
        LayerNorm (with a per-critic affine) after every hidden layer of the critics, before
        the ReLU, as in DroQ and later SAC variants: bounds the features' scale, a proposed
        remedy for value divergence [False, the reference code].
    max_grad_norm : float or None
        Clip the global gradient norm of the critic and of the actor to this value before
        each Adam step (``torch.nn.utils.clip_grad_norm_``); None (default, as the
        reference code) does not clip.
    policy_reg : float
        Coefficient ``lambda`` >= 0 of ``lambda / 2 (mean mu^2 + mean log_std^2)`` added to the actor loss,
        ``mu, log_std`` the pre-squash Gaussian's parameters on the batch (:func:`lyap_rl.nets.gaussian_regulariser`;
        the original SAC code's ``reg = 1e-3``). Its gradient does not vanish where ``tanh`` saturates, so it
        holds the means back from saturated controls; 0 (default, as the reference code) is no penalty.
    policy_average_rate : float
        Rate ``beta`` in [0, 1] of a running average of the actor's parameters,
        ``theta_bar <- (1 - beta) theta_bar + beta theta`` after every actor step (an exponential moving
        average, time constant ``1 / beta`` updates; policy weight averaging as in Nikishin et al., 2018,
        "Improving stability in deep reinforcement learning with weight averaging"). The deterministic
        policy (evaluations, the best checkpoint, snapshots, ``lyap-rl evaluate``) is ``theta_bar``'s;
        exploration, targets and every loss use ``theta``, so training is the same as without it.
        0 (default) deploys ``theta`` itself.
    device : str
        ``"cpu"`` (default), ``"cuda"`` or ``"auto"`` (CUDA when available): where networks,
        batches and updates live. The environment and the replay buffer stay on the CPU.
    precision : str
        ``"float32"`` (default) or ``"bfloat16"``: the hidden layers' matrix products of actor
        and critics under ``torch.autocast`` in bfloat16 (Intel AMX on a CPU that has it, tensor
        cores on a GPU). Parameters, gradients, optimiser state, output layers, losses and
        targets stay float32. It pays only for wide networks (docs/benchmarks.md).
    lr_decay_power_actor, lr_decay_power_critic, lr_decay_k0 : float
        Step sizes ``lr_k = lr (k0 / (k + k0))^p`` over updates k; ``p = 0``
        (default, as all public SAC code) is a constant rate, which violates
        the Robbins-Monro conditions; ``1/2 < p <= 1`` satisfies them, and
        ``p_actor > p_critic`` gives the two-timescale ratio ``b_k / a_k -> 0``.
    """

    hidden: tuple[int, ...] = (64, 64)
    actor_lr: float = 3e-4
    critic_lr: float = 3e-4
    temperature_lr: float = 3e-4
    batch_size: int = 256
    buffer_size: int = 100_000
    tau: float = 0.005
    temperature: float | str = "auto"
    init_temperature: float = 0.01
    target_entropy: float | None = None
    utd: float = 1.0
    k_init: int = 2000
    critic_loss: str = "huber"
    huber_delta: float = 1.0
    critic_layer_norm: bool = False
    max_grad_norm: float | None = None
    policy_reg: float = 0.0
    policy_average_rate: float = 0.0
    lr_decay_power_actor: float = 0.0
    lr_decay_power_critic: float = 0.0
    lr_decay_k0: float = 1000.0
    device: str = "cpu"
    precision: str = "float32"

    def __post_init__(self) -> None:
        self._coerce_fields()
        if not self.hidden or any(h < 1 for h in self.hidden):
            raise ValueError(f"hidden must be a non-empty tuple of positive ints, got {self.hidden}")
        for name in ("actor_lr", "critic_lr", "temperature_lr", "init_temperature"):
            check_range(name, getattr(self, name), gt=0)
        check_range("batch_size", self.batch_size, ge=1)
        check_range("buffer_size", self.buffer_size, ge=self.batch_size, bound_of="batch_size")
        check_range("tau", self.tau, gt=0, le=1)
        check_range("policy_average_rate", self.policy_average_rate, ge=0, le=1)
        check_range("policy_reg", self.policy_reg, ge=0)
        check_range("utd", self.utd, gt=0)
        check_range("k_init", self.k_init, ge=0)
        check_range("lr_decay_power_actor", self.lr_decay_power_actor, ge=0, le=2)
        check_range("lr_decay_power_critic", self.lr_decay_power_critic, ge=0, le=2)
        check_range("lr_decay_k0", self.lr_decay_k0, gt=0)
        if self.device not in DEVICES:
            raise ValueError(f"device must be one of {DEVICES}, got {self.device!r}")
        if self.precision not in PRECISIONS:
            raise ValueError(f"precision must be one of {PRECISIONS}, got {self.precision!r}")
        check_range("huber_delta", self.huber_delta, gt=0)
        if self.critic_loss not in ("mse", "huber"):
            raise ValueError(f"critic_loss must be 'mse' or 'huber', got {self.critic_loss!r}")
        if self.temperature != "auto":
            check_range("temperature", self.temperature, gt=0)
        if self.target_entropy is not None:
            check_range("target_entropy", self.target_entropy)
        if self.max_grad_norm is not None:
            check_range("max_grad_norm", self.max_grad_norm, gt=0)


@dataclass
class SACConfig(LearnerConfig):
    """The shared learner (:class:`LearnerConfig`) with the discount of a decision: the configuration of SAC at a
    fixed rate and the base of MOSEAC's and SEAC's.

    Parameters
    ----------
    gamma : float
        Discount in (0, 1) [0.95 per decision].
    discount : str
        ``"per-decision"`` (gamma each decision, the paper) or ``"per-second"``
        (``gamma ** (D / dt_ref)``, semi-MDP-correct).
    dt_ref : float
        Reference duration (s) of one discount factor in per-second mode.
    """

    gamma: float = 0.99
    discount: str = "per-decision"
    dt_ref: float = 0.05

    def __post_init__(self) -> None:
        super().__post_init__()
        check_range("gamma", self.gamma, gt=0, lt=1)
        check_range("dt_ref", self.dt_ref, gt=0)
        if self.discount not in DISCOUNT_MODES:
            raise ValueError(f"discount must be one of {DISCOUNT_MODES}, got {self.discount!r}")


@dataclass
class MOSEACConfig(SACConfig):
    """MOSEAC: ``R = alpha_m R_t D_min/D - alpha_eps(alpha_m)`` with the alpha_m schedule.

    Parameters
    ----------
    alpha_m0, psi, alpha_max, window
        :class:`lyap_rl.schedules.AlphaMSchedule` parameters [1, 1e-4, 10, 20];
        the default psi is larger than the reference code's so alpha_m moves
        within a short run.
    eps_coef : float
        ``c`` in ``alpha_eps = c (1 - sigmoid(alpha_m - 1))``: 0.2 (paper),
        0.02 (Trackmania code).
    relabel : bool
        Score sampled batches with the current alpha_m (True) or use the
        reward scored at collection time (False, paper-faithful).
    """

    alpha_m0: float = 1.0
    psi: float = 0.01
    alpha_max: float = 10.0
    window: int = 20
    eps_coef: float = PAPER_EPS_COEF
    relabel: bool = False

    def __post_init__(self) -> None:
        super().__post_init__()
        check_range("alpha_m0", self.alpha_m0, gt=0)
        check_range("psi", self.psi, gt=0)
        check_range("alpha_max", self.alpha_max, ge=self.alpha_m0, bound_of="alpha_m0")
        check_range("window", self.window, ge=2)
        check_range("eps_coef", self.eps_coef, ge=0)


@dataclass
class SEACConfig(SACConfig):
    """SEAC: ``R = w_task R_t - w_energy - w_time D`` (Trackmania weights by default).

    Parameters
    ----------
    w_task : float
        Weight of the task reward, >= 0 [3]. The weights scale with the task's reward: on a task of
        another reward scale, scale ``w_energy`` and ``w_time`` with it.
    w_energy : float
        Cost of one decision, >= 0 [0.001].
    w_time : float
        Cost per second of the hold, >= 0 [0.01].
    """

    w_task: float = 3.0
    w_energy: float = 0.001
    w_time: float = 0.01

    def __post_init__(self) -> None:
        super().__post_init__()
        for name in ("w_task", "w_energy", "w_time"):
            check_range(name, getattr(self, name), ge=0)


@dataclass
class FixedSACConfig(SACConfig):
    """SAC at a fixed control rate: no duration head; ``R = R_t``.

    Parameters
    ----------
    fixed_rate_hz : float
        The control rate (Hz), > 0 [20, the paper's baseline]; its period must be a whole multiple of the
        environment's time quantum.
    """

    fixed_rate_hz: float = 20.0

    def __post_init__(self) -> None:
        super().__post_init__()
        check_range("fixed_rate_hz", self.fixed_rate_hz, gt=0)


@dataclass
class CTCOConfig(LearnerConfig):
    """CTCO (Karimi et al. 2023): an option z and its duration D per decision; see :mod:`lyap_rl.algos.ctco`.

    CTCO discounts a decision by ``exp(-rho D)``, so it has no ``gamma``, ``discount`` or ``dt_ref`` (run folders
    written before they were removed hold them; :meth:`RunConfig.from_dict` drops them there, and a configuration
    that sets one is refused, naming ``rho``). ``temperature`` / ``init_temperature`` / ``target_entropy`` set the
    option's temperature; the duration has its own (``init_temperature`` too, target
    ``target_entropy_duration``).

    Parameters
    ----------
    rho : float
        Continuous-time discount rate (1/s), > 0 [0.4 in the original code, "good for 10 s episodes"].
    duration_penalty : float
        ``c_D >= 0``, subtracted from every option's reward [0.02 in the original's example config].
    option : str
        ``"rbf"`` (normalised Gaussian basis over the hold, the default) or ``"hold"`` (constant control).
    n_basis : int
        RBF centres per control dimension, >= 1.
    option_substep : int
        Physics steps (time quanta) between re-evaluations of the option's control, >= 1.
    target_actor_tau : float
        Polyak rate of the target actor that proposes the next option in the critic target [0.01].
    target_entropy_duration : float
        Entropy target of the duration head [-1].
    updates_per_second : float or None
        Tie updates to simulated time, as the original does (``updates_per_second * D`` updates owed
        per decision); None (default) uses the update-to-data ratio ``utd`` per decision, which
        gives every method equal update counts for equal decisions.
    """

    RETIRED: ClassVar[tuple[str, ...]] = ("gamma", "discount", "dt_ref")

    rho: float = 0.4
    duration_penalty: float = 0.02
    option: str = "rbf"
    n_basis: int = 4
    option_substep: int = 5
    target_actor_tau: float = 0.01
    target_entropy_duration: float = -1.0
    updates_per_second: float | None = None

    def __post_init__(self) -> None:
        super().__post_init__()
        check_range("rho", self.rho, gt=0)
        check_range("duration_penalty", self.duration_penalty, ge=0)
        if self.option not in OPTION_KINDS:
            raise ValueError(f"option must be one of {OPTION_KINDS}, got {self.option!r}")
        check_range("n_basis", self.n_basis, ge=1)
        check_range("option_substep", self.option_substep, ge=1)
        check_range("target_actor_tau", self.target_actor_tau, gt=0, le=1)
        check_range("target_entropy_duration", self.target_entropy_duration)
        if self.updates_per_second is not None:
            check_range("updates_per_second", self.updates_per_second, gt=0)

    @classmethod
    def from_dict(cls, d: Any, section: str | None = None) -> "CTCOConfig":
        if isinstance(d, dict) and (given := sorted(set(d) & set(cls.RETIRED))):
            raise ValueError(f"{section or cls.__name__}: ctco has no {', '.join(given)}: it discounts a decision "
                             "lasting D seconds by exp(-rho D); set rho (1/s) instead")
        return super().from_dict(d, section)


@dataclass
class TrainConfig(ConfigBase):
    """Trainer settings.

    Parameters
    ----------
    steps : int
        Total environment decisions.
    seed : int
        The one seed driving env, exploration, network init and sampling.
    eval_every : int
        Decisions between evaluations (0: only at the end).
    eval_episodes : int
        Episodes per evaluation.
    checkpoint_every : int
        A checkpoint is written at the first episode end after every this many
        decisions, and at the end of training.
    checkpoint_seconds : float
        ... or after this many seconds of wall time since the last one, whichever
        comes first, so a crash loses at most about ``min(checkpoint_every decisions,
        checkpoint_seconds)`` of work plus the episode in progress. Checkpoints
        consume no randomness: where they fall does not change the run.
    torch_threads : int
        Threads for torch (the machine has 2 cores).
    progress : bool
        Show a live progress bar.
    snapshots : tuple of int
        Decisions at which the policy is also saved (``snapshots/policy-N.pt``), so one run
        yields the final policy of every shorter budget: training does not depend on
        ``steps``, so the snapshot at N is the final policy of the same run with ``steps=N``.
    async_env : bool
        Step the training environment in a worker process (:class:`lyap_rl.env_worker.EnvWorker`)
        while the learner does the updates owed for the previous decision, on a second core.
        The policy that acts has then not yet had the previous decision's updates (one decision
        stale); every update still samples from the buffer it would sample from synchronously, and
        all pending updates are done before evaluations, snapshots and episode ends (so
        checkpoints fall at the same states). Deterministic for a seed, but a different run from
        the synchronous one of the same seed.
    eval_actor : bool
        With a policy average (``policy_average_rate > 0``): also evaluate the trained actor's own
        deterministic policy at every evaluation, on the same episodes, into ``eval_actor_metrics.csv``,
        and keep the actor in every snapshot. Training is the same either way, so the two logs are a
        paired measure of what the average changes.
    """

    steps: int = 60_000  # lyap-rl train's default too (cli.DEFAULT_STEPS)
    seed: int = 0
    eval_every: int = 10_000
    eval_episodes: int = 3
    checkpoint_every: int = 2_500
    checkpoint_seconds: float = 120.0
    torch_threads: int = 1
    progress: bool = True
    snapshots: tuple[int, ...] = ()
    async_env: bool = False
    eval_actor: bool = False

    def __post_init__(self) -> None:
        self._coerce_fields()
        check_range("steps", self.steps, ge=1)
        for n in self.snapshots:
            check_range("snapshots", n, ge=1, le=self.steps)
        if len(set(self.snapshots)) != len(self.snapshots):
            raise ValueError(f"snapshots must be distinct decisions, got {list(self.snapshots)}")
        check_range("seed", self.seed, ge=0, le=MAX_SEED)
        check_range("eval_every", self.eval_every, ge=0)
        check_range("eval_episodes", self.eval_episodes, ge=1)
        check_range("checkpoint_every", self.checkpoint_every, ge=1)
        check_range("checkpoint_seconds", self.checkpoint_seconds, gt=0)
        check_range("torch_threads", self.torch_threads, ge=1)



@dataclass(frozen=True)
class Algorithm:
    """One entry of the algorithm registry :data:`ALGORITHMS`: what a name means everywhere (the CLI's
    ``--algo``, a config file, a sweep, a run folder's ``config.json``, the report, the docs' tables).

    Attributes
    ----------
    name
        The name a user types (``"moseac"``).
    config_cls
        Its configuration dataclass.
    agent
        ``"module:Class"`` of its agent, imported when :attr:`agent_cls` is first read: the agents import
        torch, the configuration does not.
    """

    name: str
    config_cls: type[LearnerConfig]
    agent: str

    @property
    def agent_cls(self) -> type:
        """The agent class (a :class:`lyap_rl.algos.Agent` subclass whose ``config_cls`` is :attr:`config_cls`)."""
        import importlib

        module, cls = self.agent.split(":")
        return getattr(importlib.import_module(module), cls)


# The one algorithm registry, in the order the docs and the CLI list them.
ALGORITHMS: dict[str, Algorithm] = {a.name: a for a in (
    Algorithm("moseac", MOSEACConfig, "lyap_rl.algos.moseac:MOSEAC"),
    Algorithm("seac", SEACConfig, "lyap_rl.algos.seac:SEAC"),
    Algorithm("ctco", CTCOConfig, "lyap_rl.algos.ctco:CTCO"),
    Algorithm("sac", FixedSACConfig, "lyap_rl.algos.sac:SAC"),
)}


# The field's standard SAC settings where the library's defaults (chosen on the racing task) differ from them
# (Stable-Baselines3's SAC, Haarnoja et al. 2018; REFERENCE.md "Standard SAC settings"): the temperature
# starts at 1.0 and is tuned, the critics regress with the squared error (a Huber loss with delta 1 caps the
# critic's gradient when returns are in the hundreds), a replay buffer of 1e6, 1,000 decisions of warm-up
# (RL Zoo's MuJoCo value is 10,000, SB3's default 100). They are exactly the lyap_rl side of the parity study
# against Stable-Baselines3 (examples/benchmarks/parity_sb3.py, docs/results/parity.md; a test binds the two);
# the width stays the library's 64x64.
STANDARD_SAC: dict[str, Any] = {"init_temperature": 1.0, "critic_loss": "mse", "buffer_size": 1_000_000,
                                "k_init": 1000}

# Per-environment recommended overrides, applied on top of the dataclass
# defaults when no configuration is given (documented in docs/studies/stability.md).
# lr (k0 / (k + k0))^p over updates k: the actor's rate falls to about 0.15x and the critic's to 0.32x by 60k decisions
_DECAY = {"lr_decay_power_actor": 1.0, "lr_decay_power_critic": 0.6, "lr_decay_k0": 10_000}
ENV_PRESETS: dict[str, dict[str, dict[str, Any]]] = {
    # why each racing default is what it is, with the seeds it was chosen on and the evidence:
    # docs/studies/stability.md, "Why the racing defaults are what they are"
    "racing": {"moseac": {"eps_coef": 0.01, "policy_average_rate": 5e-4},
               "ctco": {"rho": 0.1, "duration_penalty": 0.01, **_DECAY},
               "seac": {"critic_layer_norm": True, **_DECAY}, "sac": {"critic_layer_norm": True}},
    # the point mass's time quantum is 0.05 s: re-evaluate the option's control every quantum
    "point_mass": {"ctco": {"option_substep": 1}},
    # a task made elastic by ElasticTimeStep (a Gymnasium id, a factory): the field's standard SAC settings for
    # the shared learner (docs/results/parity.md); its quantum is the base env's period, a control step already,
    # so the option's control is re-evaluated at every base step
    "elastic_time_step": {"moseac": {**STANDARD_SAC}, "seac": {**STANDARD_SAC}, "sac": {**STANDARD_SAC},
                          "ctco": {**STANDARD_SAC, "option_substep": 1}},
    # a dm_control suite task (dmc:DOMAIN-TASK): the same standard settings
    "dm_control": {a: {**STANDARD_SAC} for a in ("moseac", "seac", "sac", "ctco")},
}


# The reference code's settings (REFERENCE.md, "Reference hyperparameters"): the Trackmania MOSEAC code for
# the shared SAC and MOSEAC (psi = 1e-4, alpha_max = 10, window 20, c = 0.02), its SEAC weights, and the
# original CTCO code's example values where the CTCO paper gives none (rho = 0.4, c_D = 0.02, tau = 0.01,
# batch 100). The paper's squared-error critic loss and per-decision discount are kept too.
_PAPER_SAC = {"hidden": (256, 256), "actor_lr": 2e-4, "critic_lr": 3e-4, "batch_size": 256, "buffer_size": 100_000,
              "gamma": 0.95, "discount": "per-decision", "tau": 0.005, "temperature": 0.01, "k_init": 5000,
              "critic_loss": "mse", "critic_layer_norm": False,
              "lr_decay_power_actor": 0.0, "lr_decay_power_critic": 0.0, "lr_decay_k0": 1000.0,
              "policy_average_rate": 0.0, "policy_reg": 0.0}
NAMED_PRESETS: dict[str, dict[str, dict[str, Any]]] = {
    "paper": {"moseac": {**_PAPER_SAC, "psi": 1e-4, "alpha_max": 10.0, "window": 20, "eps_coef": 0.02},
              "seac": {**_PAPER_SAC, "w_task": 3.0, "w_energy": 0.001, "w_time": 0.01},
              "sac": {**_PAPER_SAC, "fixed_rate_hz": 20.0},
              "ctco": {**{k: v for k, v in _PAPER_SAC.items() if k not in CTCOConfig.RETIRED}, "rho": 0.4,
                       "duration_penalty": 0.02, "tau": 0.01, "batch_size": 100}},
}


def check_algo(algo: Any) -> str:
    """``algo`` if it names an algorithm (a key of :data:`ALGORITHMS`), else a one-line ValueError."""
    if not isinstance(algo, str) or algo not in ALGORITHMS:
        raise ValueError(f"algo must be one of {sorted(ALGORITHMS)}, got {algo!r}")
    return algo


def algorithm(algo: Any) -> Algorithm:
    """The registry entry of ``algo`` (checked by :func:`check_algo`)."""
    return ALGORITHMS[check_algo(algo)]


def default_algo_config(algo: str, env_name: Any, preset: str | None = None, **overrides: Any) -> SACConfig:
    """The configuration used when none is given: dataclass defaults + ``ENV_PRESETS`` (of the registered
    name, or of every task made elastic by the wrapper) + the named ``preset`` (:data:`NAMED_PRESETS`, e.g.
    ``"paper"``) + ``overrides``. ``env_name`` is any environment name of :mod:`lyap_rl.environments`."""
    from .environments import env_source

    check_algo(algo)
    if preset is not None and preset not in NAMED_PRESETS:
        raise ValueError(f"preset must be one of {sorted(NAMED_PRESETS)} or None, got {preset!r}")
    named = NAMED_PRESETS[preset][algo] if preset is not None else {}
    env_preset = ENV_PRESETS.get(env_source(env_name).preset, {}).get(algo, {})
    return ALGORITHMS[algo].config_cls.from_dict({**env_preset, **named, **overrides}, "algo")


SECTIONS = ("algo", "train", "env")


def load_config_file(path: str | Path) -> dict[str, dict[str, Any]]:
    """Read a JSON config file ``{"algo": {...}, "train": {...}, "env": {...}}``.

    Returns the sections present, each a dict; a missing file, malformed JSON, an
    unknown section or a section that is not an object is a ValueError naming the file.
    """
    d = read_json(path, "config file")
    if not isinstance(d, dict):
        raise ValueError(f"config file {path}: must be an object with sections {', '.join(SECTIONS)}")
    unknown = set(d) - set(SECTIONS)
    if unknown:
        raise ValueError(f"config file {path}: unknown sections {sorted(unknown)}; allowed: {', '.join(SECTIONS)}")
    for name, section in d.items():
        if not isinstance(section, dict):
            raise ValueError(f"config file {path}: section {name!r} must be an object, got {section!r}")
    return d


@dataclass
class RunConfig:
    """Everything that defines a training run: algorithm, environment and their configurations."""

    algo_name: str
    env_name: str
    algo: LearnerConfig
    train: TrainConfig
    env: dict[str, Any]

    @classmethod
    def build(cls, algo_name: str, env_name: Any, sections: dict[str, Any] | None = None,
              preset: str | None = None, build_env: bool = True) -> "RunConfig":
        """Validate ``sections`` (``algo`` / ``train`` / ``env``, as in a config file) for ``algo_name`` on
        ``env_name`` (any name of :mod:`lyap_rl.environments`, or a callable); the algorithm section goes on
        top of :func:`default_algo_config` (with ``preset``). A wrapped env is built once to check its settings
        unless ``build_env=False`` (:meth:`lyap_rl.environments.EnvSource.validate`)."""
        from .environments import env_source

        sections = dict(sections or {})
        unknown = set(sections) - set(SECTIONS)
        if unknown:
            raise ValueError(f"unknown config sections {sorted(map(str, unknown))}; allowed: {', '.join(SECTIONS)}")
        for name in SECTIONS:
            if not isinstance(sections.get(name, {}), dict):
                raise ValueError(f"config section {name!r} must be an object, got {sections[name]!r}")
        source = env_source(env_name)
        algo = default_algo_config(algo_name, source, preset, **sections.get("algo", {}))
        # a fixed rate must be a whole number of a wrapped env's periods: checked here, before anything trains
        env = source.validate(sections.get("env", {}), fixed_rate_hz=getattr(algo, "fixed_rate_hz", None),
                              build=build_env)
        train = TrainConfig.from_dict(sections.get("train", {}), "train")
        return cls(algo_name, source.name, algo, train, env)

    def to_dict(self) -> dict[str, Any]:
        return {"algo_name": self.algo_name, "env_name": self.env_name, "algo": self.algo.to_dict(),
                "train": self.train.to_dict(), "env": dict(self.env)}

    @classmethod
    def from_dict(cls, d: Any, build_env: bool = False) -> "RunConfig":
        """Rebuild from :meth:`to_dict` output (a run folder's config.json): every section validated, the env
        not built unless ``build_env`` (whoever reads a run folder builds its env next, and a bad setting
        fails there)."""
        if not isinstance(d, dict) or not {"algo_name", "env_name"} <= set(d):
            raise ValueError("run config must be an object with algo_name, env_name, algo, train, env")
        sections = {k: d.get(k, {}) for k in SECTIONS}
        entry = ALGORITHMS.get(d["algo_name"]) if isinstance(d["algo_name"], str) else None
        retired = getattr(entry.config_cls, "RETIRED", ()) if entry is not None else ()
        if retired and isinstance(sections.get("algo"), dict):  # settings an older version wrote and never used
            sections["algo"] = {k: v for k, v in sections["algo"].items() if k not in retired}
        return cls.build(d["algo_name"], d["env_name"], sections, build_env=build_env)
