"""Training loop: collect, update, evaluate, log, checkpoint, resume.

Determinism. Training episode ``k`` resets its env with
``episode_seed(seed, "train", k)``; warm-up actions, policy noise, network
initialisation and batch sampling come from generators seeded by ``seed`` and
saved in every checkpoint. Periodic checkpoints are taken at the first episode
end after every ``checkpoint_every`` decisions, so no mid-episode simulator
state is needed: a run interrupted and resumed from its last checkpoint gives
the same metrics as an uninterrupted one (same machine, same seed). The final
checkpoint at ``steps`` may fall mid-episode; extending a finished run with
``--resume`` starts a fresh episode there.
"""

from __future__ import annotations

import csv
import json
import math
import time
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import torch

from . import checkpoint as ckpt
from .algos import ALGORITHMS, NonFiniteLossError
from .algos.agent import Agent
from .config import ALGO_CONFIGS, SACConfig, TrainConfig, default_algo_config
from .environments import env_durations, make_env
from .evaluate import EvalResult, evaluate
from .seeding import episode_seed

METRIC_FIELDS = ["decision", "episode", "return", "shaped_return", "energy", "sim_time", "lap_completed", "progress",
                 "alpha_m", "alpha_eps", "critic_loss", "actor_loss", "temperature", "entropy", "updates",
                 "decisions_per_s", "wall_time"]
EVAL_FIELDS = ["decision", "episode", "mean_return", "lap_rate", "energy_per_lap", "lap_time", "mean_energy",
               "mean_sim_time"]
CHECKPOINT = "checkpoint.pt"
BEST = "best_checkpoint.pt"


@dataclass
class TrainResult:
    """What a training run leaves behind."""

    run_dir: Path
    decisions: int
    episodes: int
    updates: int
    wall_time: float
    final_eval: EvalResult | None

    @property
    def decisions_per_s(self) -> float:
        return self.decisions / self.wall_time if self.wall_time > 0 else float("nan")


def build_agent(algo: str, env, config: SACConfig, seed: int) -> Agent:
    """Instantiate algorithm ``algo`` for ``env`` (sizes and duration bounds from the env)."""
    if algo not in ALGORITHMS:
        raise ValueError(f"algo must be one of {sorted(ALGORITHMS)}, got {algo!r}")
    durations = env_durations(env)
    obs_dim = int(np.prod(env.observation_space.shape))
    act_dim = int(np.prod(env.action_space.shape))
    if durations.fixed_duration is None:
        return ALGORITHMS[algo](obs_dim, act_dim - 1, (durations.d_min, durations.d_max), config, seed)
    return ALGORITHMS[algo](obs_dim, act_dim, None, config, seed, fixed_duration=durations.fixed_duration)


def load_agent(run_dir: str | Path, best: bool = False):
    """Rebuild the agent of a run folder from its final (or best) checkpoint.

    Returns
    -------
    (agent, env, trainer)
        The agent, a fresh environment of the run's kind, and the run's :class:`Trainer`.
    """
    run_dir = Path(run_dir)
    trainer = Trainer.from_run_dir(run_dir)
    env = make_algo_env(trainer.algo, trainer.env_name, trainer.algo_config, trainer.env_kwargs)
    agent = build_agent(trainer.algo, env, trainer.algo_config, trainer.train_config.seed)
    if best:
        agent.sac.actor.load_state_dict(ckpt.load(run_dir / BEST)["agent_policy"])
    else:
        agent.load_state_dict(ckpt.load(run_dir / CHECKPOINT)["agent"])
    return agent, env, trainer


def make_algo_env(algo: str, env_name: str, config: SACConfig, env_kwargs: dict | None = None):
    rate = getattr(config, "rate_hz", None) if algo == "sac" else None
    return make_env(env_name, rate_hz=rate, **(env_kwargs or {}))


class Trainer:
    """Train one algorithm on one environment, writing a run folder.

    Parameters
    ----------
    algo
        ``"moseac"``, ``"seac"`` or ``"sac"``.
    env_name
        Environment name (see :func:`lyap_rl.environments.make_env`).
    out_dir
        Run folder: config.json, metrics.csv, eval_metrics.csv, checkpoint.pt,
        TensorBoard events under tb/.
    algo_config, train_config
        Configurations; None means :func:`~lyap_rl.config.default_algo_config`
        (dataclass defaults plus the environment's preset) and ``TrainConfig()``.
    env_kwargs
        Extra environment configuration.
    """

    def __init__(self, algo: str, env_name: str, out_dir: str | Path, algo_config: SACConfig | None = None,
                 train_config: TrainConfig | None = None, env_kwargs: dict[str, Any] | None = None) -> None:
        if algo not in ALGO_CONFIGS:
            raise ValueError(f"algo must be one of {sorted(ALGO_CONFIGS)}, got {algo!r}")
        self.algo = algo
        self.env_name = env_name
        self.algo_config = algo_config if algo_config is not None else default_algo_config(algo, env_name)
        self.train_config = train_config or TrainConfig()
        self.env_kwargs = dict(env_kwargs or {})
        self.out = Path(out_dir)

    # -- persistence -------------------------------------------------------------
    def _config_dict(self) -> dict:
        return {"algo_name": self.algo, "env_name": self.env_name, "algo": self.algo_config.to_dict(),
                "train": self.train_config.to_dict(), "env": self.env_kwargs}

    @classmethod
    def from_run_dir(cls, run_dir: str | Path, **overrides: Any) -> "Trainer":
        """Rebuild the trainer of an existing run folder (for ``--resume``)."""
        d = json.loads((Path(run_dir) / "config.json").read_text())
        train = {**d["train"], **overrides}
        return cls(d["algo_name"], d["env_name"], run_dir, ALGO_CONFIGS[d["algo_name"]].from_dict(d["algo"]),
                   TrainConfig(**train), d["env"])

    def _save(self, agent: Agent, state: dict) -> None:
        torch_state = torch.get_rng_state()
        ckpt.save_atomic({"agent": agent.state_dict(), "loop": state, "torch_rng": torch_state,
                          "config": self._config_dict()}, self.out / CHECKPOINT)

    @staticmethod
    def _truncate_csv(path: Path, keep) -> None:
        if not path.exists():
            return
        with path.open() as f:
            rows = list(csv.DictReader(f))
            fields = rows[0].keys() if rows else None
        with path.open("w", newline="") as f:
            if fields is None:
                return
            w = csv.DictWriter(f, fieldnames=list(fields))
            w.writeheader()
            w.writerows(r for r in rows if keep(r))

    # -- the loop ----------------------------------------------------------------
    def run(self, resume: bool = False) -> TrainResult:
        """Train until ``train_config.steps`` decisions; returns a :class:`TrainResult`."""
        tc, ac = self.train_config, self.algo_config
        torch.set_num_threads(tc.torch_threads)
        self.out.mkdir(parents=True, exist_ok=True)
        env = make_algo_env(self.algo, self.env_name, ac, self.env_kwargs)
        eval_env = make_algo_env(self.algo, self.env_name, ac, self.env_kwargs)
        agent = build_agent(self.algo, env, ac, tc.seed)
        loop = {"decision": 0, "episode": 0, "updates": 0, "utd_acc": 0.0, "next_ckpt": tc.checkpoint_every,
                "at_boundary": True, "wall_time": 0.0, "best_return": -math.inf}
        if resume:
            state = ckpt.load(self.out / CHECKPOINT)
            agent.load_state_dict(state["agent"])
            torch.set_rng_state(state["torch_rng"])
            loop.update(state["loop"])
            loop["utd_acc"] = loop["utd_acc"] if loop["at_boundary"] else 0.0
            self._truncate_csv(self.out / "metrics.csv", lambda r: int(r["episode"]) < loop["episode"])
            self._truncate_csv(self.out / "eval_metrics.csv", lambda r: int(r["decision"]) <= loop["decision"])
        else:
            for name in ("metrics.csv", "eval_metrics.csv"):
                (self.out / name).unlink(missing_ok=True)
        (self.out / "config.json").write_text(json.dumps(self._config_dict(), indent=2))

        metrics_f = (self.out / "metrics.csv").open("a", newline="")
        metrics = csv.DictWriter(metrics_f, fieldnames=METRIC_FIELDS)
        if metrics_f.tell() == 0:
            metrics.writeheader()
        eval_f = (self.out / "eval_metrics.csv").open("a", newline="")
        evals = csv.DictWriter(eval_f, fieldnames=EVAL_FIELDS)
        if eval_f.tell() == 0:
            evals.writeheader()
        tb = _tensorboard(self.out / "tb", purge_step=loop["decision"] if resume else None)
        bar = _progress(tc.steps, loop["decision"], tc.progress)

        decision, episode, updates = loop["decision"], loop["episode"], loop["updates"]
        self._best = loop["best_return"]
        utd_acc, next_ckpt = loop["utd_acc"], loop["next_ckpt"]
        wall0 = time.perf_counter() - loop["wall_time"]
        losses = torch.full((4,), float("nan"))
        obs, info = env.reset(seed=episode_seed(tc.seed, "train", episode))
        ep_task, ep_shaped, ep_rewards, ep_decisions = 0.0, 0.0, [], 0
        ep_t0, ep_dec0 = time.perf_counter(), decision
        final_eval = None

        def loop_state(next_episode: int, at_boundary: bool) -> dict:
            return {"decision": decision, "episode": next_episode, "updates": updates, "utd_acc": utd_acc,
                    "next_ckpt": next_ckpt, "at_boundary": at_boundary, "wall_time": time.perf_counter() - wall0,
                    "best_return": self._best}

        try:
            while decision < tc.steps:
                y = agent.random_action() if decision < ac.k_init else agent.sac.act(obs)
                next_obs, r_task, term, trunc, info = env.step(agent.normalised_to_env(y))
                decision += 1
                ep_decisions += 1
                ep_task += r_task
                if not info.get("diverged", False):
                    shaped = agent.store(obs, y, float(info["duration"]), float(r_task), bool(term), bool(trunc), next_obs)
                    ep_shaped += shaped
                    ep_rewards.append(shaped)
                obs = next_obs
                if decision > ac.k_init and agent.buffer.size >= ac.batch_size:
                    utd_acc += ac.utd
                    while utd_acc >= 1.0:
                        losses = agent.update()
                        updates += 1
                        utd_acc -= 1.0
                        if not bool(torch.isfinite(losses).all()):
                            raise NonFiniteLossError(
                                f"non-finite loss at decision {decision} (critic, actor, temperature, entropy = "
                                f"{losses.tolist()}); the last good checkpoint is {self.out / CHECKPOINT}")
                if term or trunc:
                    sched = agent.on_episode_end(np.array(ep_rewards if ep_rewards else [0.0]))
                    now = time.perf_counter()
                    row = {
                        "decision": decision, "episode": episode, "return": ep_task, "shaped_return": ep_shaped,
                        "energy": ep_decisions, "sim_time": info.get("sim_time", math.nan),
                        "lap_completed": int(bool(info.get("lap_completed", info.get("success", False)))),
                        "progress": info.get("progress", math.nan),
                        "alpha_m": sched.get("alpha_m", math.nan), "alpha_eps": sched.get("alpha_eps", math.nan),
                        "critic_loss": float(losses[0]), "actor_loss": float(losses[1]),
                        "temperature": agent.sac.temperature, "entropy": float(losses[3]), "updates": updates,
                        "decisions_per_s": (decision - ep_dec0) / max(now - ep_t0, 1e-9),
                        "wall_time": now - wall0,
                    }
                    metrics.writerow(row)
                    metrics_f.flush()
                    _tb_write(tb, row, decision)
                    if bar is not None:
                        bar.set_postfix(ret=f"{ep_task:.2f}", alpha_m=f"{sched.get('alpha_m', math.nan):.3f}",
                                        lap=row["lap_completed"], refresh=False)
                    episode += 1
                    obs, info = env.reset(seed=episode_seed(tc.seed, "train", episode))
                    ep_task, ep_shaped, ep_rewards, ep_decisions = 0.0, 0.0, [], 0
                    ep_t0, ep_dec0 = time.perf_counter(), decision
                    if decision >= next_ckpt:
                        while next_ckpt <= decision:
                            next_ckpt += tc.checkpoint_every
                        self._save(agent, loop_state(episode, True))
                if tc.eval_every and decision % tc.eval_every == 0 and decision < tc.steps:
                    res = evaluate(agent, eval_env, tc.eval_episodes, tc.seed)
                    self._eval_row(evals, eval_f, tb, res, decision, episode)
                    self._track_best(agent, res, decision)
                if bar is not None:
                    bar.update(1)
            final_eval = evaluate(agent, eval_env, tc.eval_episodes, tc.seed)
            self._eval_row(evals, eval_f, tb, final_eval, decision, episode)
            self._track_best(agent, final_eval, decision)
            self._save(agent, loop_state(episode + (1 if ep_decisions else 0), ep_decisions == 0))
        finally:
            if bar is not None:
                bar.close()
            metrics_f.close()
            eval_f.close()
            if tb is not None:
                tb.close()
            env.close()
            eval_env.close()
        self.agent = agent
        plot_curves(self.out)
        return TrainResult(self.out, decision, episode, updates, time.perf_counter() - wall0, final_eval)

    def _track_best(self, agent: Agent, res: EvalResult, decision: int) -> None:
        """Keep the policy with the best evaluation return in best_checkpoint.pt (ties: the earliest)."""
        if res.mean_return > self._best:
            self._best = res.mean_return
            ckpt.save_atomic({"agent_policy": agent.sac.actor.state_dict(), "decision": decision,
                              "eval": res.to_dict(), "config": self._config_dict()}, self.out / BEST)

    @staticmethod
    def _eval_row(writer, f, tb, res: EvalResult, decision: int, episode: int) -> None:
        s = res.summary()
        row = {"decision": decision, "episode": episode, **{k: s[k] for k in EVAL_FIELDS[2:]}}
        writer.writerow(row)
        f.flush()
        if tb is not None:
            for k in EVAL_FIELDS[2:]:
                tb.add_scalar(f"eval/{k}", s[k], decision)


def _tensorboard(path: Path, purge_step: int | None):
    try:
        from torch.utils.tensorboard import SummaryWriter
    except ImportError:  # tensorboard is a dependency; tolerate a minimal install
        return None
    return SummaryWriter(str(path), purge_step=purge_step)


def _tb_write(tb, row: dict, step: int) -> None:
    if tb is None:
        return
    for k in ("return", "shaped_return", "energy", "sim_time", "lap_completed", "alpha_m", "alpha_eps", "critic_loss",
              "actor_loss", "temperature", "entropy", "decisions_per_s"):
        v = row[k]
        if v == v:  # skip NaN
            tb.add_scalar(f"train/{k}", v, step)


def _progress(total: int, initial: int, enabled: bool):
    if not enabled:
        return None
    from tqdm.auto import tqdm

    return tqdm(total=total, initial=initial, unit="dec", dynamic_ncols=True, mininterval=1.0)


def plot_curves(run_dir: str | Path) -> Path | None:
    """Write run_dir/curves.png: episode return and alpha_m against decisions."""
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    run_dir = Path(run_dir)
    with (run_dir / "metrics.csv").open() as f:
        rows = list(csv.DictReader(f))
    if not rows:
        return None
    x = np.array([float(r["decision"]) for r in rows])
    fig, axes = plt.subplots(1, 2, figsize=(10, 3.5))
    axes[0].plot(x, [float(r["return"]) for r in rows], lw=0.8, label="train (task return)")
    ev_path = run_dir / "eval_metrics.csv"
    if ev_path.exists():
        with ev_path.open() as f:
            ev = list(csv.DictReader(f))
        if ev:
            axes[0].plot([float(r["decision"]) for r in ev], [float(r["mean_return"]) for r in ev], "o-", label="eval")
    axes[0].set_xlabel("decisions")
    axes[0].set_ylabel("episode return")
    axes[0].legend()
    axes[1].plot(x, [float(r["alpha_m"]) for r in rows])
    axes[1].set_xlabel("decisions")
    axes[1].set_ylabel("alpha_m")
    fig.tight_layout()
    out = run_dir / "curves.png"
    fig.savefig(out, dpi=90)
    plt.close(fig)
    return out
