"""Deployment: a trained run's policy, to act without the trainer.

:func:`load_policy` rebuilds a run folder's deployed policy (its final or best checkpoint) as a
:class:`Policy` whose :meth:`Policy.predict` answers an observation with the control to apply
and how long to hold it, in the units of the environment the run trained on (Stable-Baselines3
calls this verb ``predict``). It runs on the raw task: for a run on a Gymnasium id or a factory
the control is in the base env's action bounds and the duration a whole number of its periods,
so a loop that steps the base env ``round(duration / dt)`` times per decision executes exactly
what the elastic env executed in training::

    policy = load_policy("runs/moseac-gym_Pendulum-v1-s0")
    env = gymnasium.make("Pendulum-v1")
    obs, _ = env.reset(seed=0)
    done = False
    while not done:
        control, duration = policy.predict(obs)
        for _ in range(round(duration / env.unwrapped.dt)):
            obs, reward, terminated, truncated, _ = env.step(control)
            done = terminated or truncated
            if done:
                break
"""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING, Any

import numpy as np

from .durations import DurationSpec

if TYPE_CHECKING:
    from .evaluate import EvalResult


class Policy:
    """A run's deployed policy with the environment it trained on (for its spaces and durations).

    Attributes
    ----------
    env
        A fresh environment of the run's kind (the library's elastic view); :meth:`act` gives its actions.
    durations : DurationSpec
        The admissible holds; every :meth:`predict` duration is one of them.
    algo, env_name : str
        The run's algorithm and environment (as its folder records them).
    """

    def __init__(self, agent: Any, env: Any, algo: str, env_name: str) -> None:
        self.agent = agent
        self.env = env
        self.algo = algo
        self.env_name = env_name
        self.durations: DurationSpec = env.unwrapped.durations

    def __repr__(self) -> str:
        d = self.durations
        hold = (f"fixed {d.fixed_duration:g} s" if d.fixed_duration is not None
                else f"D in [{d.d_min:g}, {d.d_max:g}] s")
        return (f"Policy(algo={self.algo!r}, env={self.env_name!r}, obs_dim={self._obs_dim}, {hold}, "
                f"base period {d.physics_dt:g} s)")

    @property
    def _obs_dim(self) -> int:
        return int(np.prod(self.env.observation_space.shape))

    def _observation(self, obs: Any) -> np.ndarray:
        if isinstance(obs, tuple) and len(obs) == 2 and isinstance(obs[1], dict):
            raise ValueError("obs must be the observation, got an (obs, info) pair: pass obs, e.g. "
                             "`obs, info = env.reset()` then predict(obs)")
        if isinstance(obs, dict):  # a Dict observation (a wrapped env's, a dm_control TimeStep's): flatten it
            base = getattr(self.env.unwrapped, "observation", None)
            if callable(base):
                obs = base(obs)
            else:  # as the library's dm_control adapter does: entries in sorted key order
                from .envs.gym_adapter import flatten_observation

                obs = flatten_observation(obs)
        x = np.asarray(obs, dtype=np.float32).reshape(-1)
        if x.shape != (self._obs_dim,):
            shape = self.env.observation_space.shape
            raise ValueError(f"obs must have {self._obs_dim} entries (the run's observation space {shape}), "
                             f"got {x.shape[0]}")
        if not np.all(np.isfinite(x)):
            raise ValueError("obs must be finite")
        return x

    def _is_batch(self, obs: Any) -> bool:
        return isinstance(obs, np.ndarray) and obs.ndim == 2 and obs.shape[1] == self._obs_dim

    def act(self, obs: Any, deterministic: bool = True) -> np.ndarray:
        """The action of the library's elastic env (``self.env``): the control(s), then the duration in s.
        A batch ``(k, obs_dim)`` gives ``(k, action_dim)``."""
        if self._is_batch(obs):
            return np.stack([self.act(o, deterministic) for o in obs])
        return self.agent.act(self._observation(obs), deterministic)

    def predict(self, obs: Any, deterministic: bool = True
                ) -> tuple[np.ndarray | list[np.ndarray], float | np.ndarray]:
        """The control to apply and how long to hold it (s) for observation ``obs``.

        Parameters
        ----------
        obs
            An observation of the run's environment (a raw Dict observation of a wrapped env is flattened
            as the wrapper does).
        deterministic
            The policy's mean action (True) or a sample.

        Returns
        -------
        control : numpy.ndarray
            In the environment's control bounds: shape ``(ctrl_dim,)``; for CTCO, whose decision is a
            time-varying control, shape ``(k, ctrl_dim)``, one row per base step of the hold.
        duration : float
            The executed hold ``k dt`` (quantised and clipped to ``[d_min, d_max]``; a fixed-rate run's
            period).

        A batch of observations, an array ``(n, obs_dim)``, gives ``(controls, durations)`` stacked over the
        batch (a list of controls for CTCO, whose holds differ in length). An ``(obs, info)`` pair is refused
        in one line; a Dict observation (a dm_control ``TimeStep.observation``) is flattened in sorted key order.

        Examples
        --------
        >>> import numpy as np
        >>> from lyap_rl import TrainConfig, Trainer, load_policy
        >>> tc = TrainConfig(steps=200, eval_every=0, eval_episodes=1, progress=False)
        >>> _ = Trainer("seac", "point_mass", "runs/doc-predict", {"k_init": 100}, tc).run(overwrite=True)
        >>> policy = load_policy("runs/doc-predict")
        >>> obs, _ = policy.env.reset(seed=0)
        >>> control, duration = policy.predict(obs)
        >>> control.shape, 0.05 <= duration <= 0.25
        ((1,), True)
        >>> controls, durations = policy.predict(np.stack([obs, obs]))  # a batch
        >>> controls.shape, durations.shape
        ((2, 1), (2,))
        >>> policy.close()
        """
        if self._is_batch(obs):
            pairs = [self.predict(o, deterministic) for o in obs]
            controls = [c for c, _ in pairs]
            same = len({np.shape(c) for c in controls}) == 1
            return (np.stack(controls) if same else controls), np.array([d for _, d in pairs])
        a = self.act(obs, deterministic)
        env = self.env.unwrapped
        if hasattr(env, "hold_controls"):  # a wrapped env: its own map from action to base controls
            controls, requested, n = env.hold_controls(a)
            return (controls if env.option is not None else controls[0]), n * self.durations.physics_dt
        elastic = self.durations.fixed_duration is None
        n, duration = self.durations.quantise(float(a[-1]) if elastic else 0.0)
        control = np.asarray(a[:-1] if elastic else a, np.float64)
        option = getattr(env, "option", None)
        if option is not None:  # the option's control at each physics step of the hold, as the env applies it
            low = getattr(env, "_ctrl_low", None)
            n_ctrl = option.ctrl_dim(len(control))
            low = -np.ones(n_ctrl) if low is None else low
            high = getattr(env, "_ctrl_high", np.ones(n_ctrl))
            seg = option.segments(n)
            return np.repeat(option.controls(control, low, high, seg), seg, axis=0), duration
        space = self.env.action_space
        return np.clip(control, space.low[:len(control)], space.high[:len(control)]), duration

    def rollout(self, env: Any, episodes: int = 1, seed: int = 0) -> "EvalResult":
        """Run the deterministic policy on ``env``, the raw task the user holds, executing each hold in the
        env's own steps; see :func:`evaluate_policy`."""
        return evaluate_policy(self, env, episodes, seed)

    def close(self) -> None:
        """Free the environment."""
        self.env.close()

    def __enter__(self) -> "Policy":
        return self

    def __exit__(self, *exc: Any) -> None:
        self.close()


def _steps_per_hold(duration: float, step: float, what: str) -> int:
    k = duration / step
    if abs(k - round(k)) > 1e-6 or round(k) < 1:
        raise ValueError(f"env: the run's hold of {duration:g} s is {k:g} of this env's {what} of {step:g} s; "
                         "its holds cannot be replayed on it (use the run's own env, policy.env)")
    return int(round(k))


def evaluate_policy(policy: Policy, env: Any, episodes: int = 1, seed: int = 0) -> "EvalResult":
    """Run ``policy`` (deterministic) for ``episodes`` episodes on ``env``, the raw task: a Gymnasium env (the
    run's base env, e.g. ``gymnasium.make("Pendulum-v1")``) or a dm_control environment (``suite.load(...)``).

    Each decision's control is held for its duration in the env's own steps: ``round(D / dt)`` steps of a
    Gymnasium env's ``dt``; for dm_control, control steps of ``env.control_timestep()`` (a run whose holds are
    not whole control steps is refused in one line: its holds were physics steps of the suite's physics).
    A CTCO decision applies its per-base-step controls in turn.

    Parameters
    ----------
    policy
        A :class:`Policy` (:func:`load_policy`).
    env
        The raw task.
    episodes
        Episodes to run, >= 1.
    seed
        A Gymnasium env's episode ``j`` is reset with ``episode_seed(seed, "eval", j)``; a dm_control env keeps
        its own random state (seed it when you load it: ``task_kwargs={"random": seed}``).

    Returns
    -------
    EvalResult
        Per episode: the return (the env's rewards summed over its steps: dm_control's per control step), the
        decisions, the simulated seconds, and success where the env reports one (``info["is_success"]`` or
        ``info["success"]``).

    Examples
    --------
    >>> import gymnasium as gym
    >>> result = load_policy("runs/moseac-gym_Pendulum-v1-s0").rollout(gym.make("Pendulum-v1"), 5)  # doctest: +SKIP
    >>> result.summary()["mean_return"]  # doctest: +SKIP
    """
    from .evaluate import EpisodeStats, EvalResult
    from .seeding import episode_seed

    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes must be an integer >= 1, got {episodes!r}")
    dm = hasattr(env, "action_spec") and hasattr(env, "control_timestep")
    if not dm and not (hasattr(env, "step") and hasattr(env, "reset")):
        raise ValueError(f"env must be a Gymnasium env or a dm_control environment, got {type(env).__name__}")
    step = float(env.control_timestep()) if dm else float(getattr(env.unwrapped, "dt", float("nan")))
    if not np.isfinite(step):
        raise ValueError("env: a Gymnasium env with no dt (env.unwrapped.dt) cannot replay holds in seconds")
    what = "control steps" if dm else "steps"
    out = []
    for j in range(episodes):
        if dm:
            ts = env.reset()
            obs, done = ts.observation, False
        else:
            obs, info = env.reset(seed=episode_seed(seed, "eval", j))
            done = False
        ret, decisions, t, success = 0.0, 0, 0.0, False
        while not done:
            control, duration = policy.predict(obs)
            k = _steps_per_hold(float(duration), step, what)
            rows = control if control.ndim == 2 else np.repeat(control[None, :], k, axis=0)
            if len(rows) != k:  # CTCO: a control per base step of the run, finer than this env's step
                raise ValueError(f"env: the run's option changes its control every {duration / len(rows):g} s, "
                                 f"finer than this env's {what} of {step:g} s; replay it on policy.env")
            decisions += 1
            for u in rows:
                if dm:
                    ts = env.step(u)
                    ret += float(ts.reward or 0.0)
                    obs, done = ts.observation, ts.last()
                else:
                    obs, r, term, trunc, info = env.step(u.astype(np.float32))
                    ret += float(r)
                    done = term or trunc
                    success = bool(info.get("is_success", info.get("success", success)))
                t += step
                if done:
                    break
        out.append(EpisodeStats(ret, decisions, t, success, float("nan"), t if success else float("nan")))
    return EvalResult(out)


def load_policy(run_dir: str | Path, best: bool = False, trust_code: bool = False) -> Policy:
    """The deployed policy of a run folder (its final checkpoint, or its best one with ``best=True``), or of a
    folder an export wrote (``policy.safetensors`` + ``policy.json``, :mod:`lyap_rl.export`).

    A run that kept a policy average deploys the average, as its evaluations did. Nothing the folder holds
    is executed: checkpoints load as weights only, and an environment that would import code (a factory
    ``package.module:function``) is refused unless ``trust_code`` is True or the name is on the user's
    allowlist (:mod:`lyap_rl.trust`). ``run_dir`` may also name the run's ``checkpoint.pt`` (its final policy) or
    ``best_checkpoint.pt`` (its best). Errors are one line: no such folder, not a run folder, a missing or
    truncated checkpoint, untrusted code, a run whose environment cannot be rebuilt (a Python callable of an
    earlier process).

    Examples
    --------
    >>> from lyap_rl import TrainConfig, Trainer, load_policy
    >>> tc = TrainConfig(steps=200, eval_every=0, eval_episodes=1, progress=False)
    >>> _ = Trainer("sac", "point_mass", "runs/doc-sac", {"k_init": 100}, tc).run(overwrite=True)
    >>> with load_policy("runs/doc-sac") as policy:
    ...     print(policy)
    ...     print(policy.predict(policy.env.reset(seed=0)[0])[1])  # SAC's hold: its fixed period
    Policy(algo='sac', env='point_mass', obs_dim=3, fixed 0.05 s, base period 0.05 s)
    0.05
    """
    from .policy_card import is_policy_folder, load_exported
    from .runfolder import BEST, CHECKPOINT
    from .train import load_agent

    path = Path(run_dir)
    if path.is_file() and path.name in (CHECKPOINT, BEST):  # a checkpoint file of a run folder: that folder
        if best and path.name == CHECKPOINT:
            raise ValueError(f"best: {path} is the final checkpoint; give its folder with best=True, or "
                             f"{path.parent / BEST}")
        run_dir, best = path.parent, path.name == BEST
    elif path.is_file():
        raise ValueError(f"run_dir: {path} is a file; give its run folder (the folder holding {CHECKPOINT}) or an "
                         "exported policy's folder")
    if is_policy_folder(run_dir):
        if best:
            raise ValueError(f"best: {run_dir} holds one exported policy; export the best checkpoint with "
                             "lyap-rl export --best")
        agent, env, rc = load_exported(run_dir, trust_code=trust_code)
        return Policy(agent, env, rc.algo_name, rc.env_name)
    agent, env, trainer = load_agent(run_dir, best, trust_code=trust_code)
    return Policy(agent, env, trainer.algo, trainer.env_name)
