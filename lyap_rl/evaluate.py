"""Deterministic evaluation: return, energy (decisions), simulated time, success.

Generic over environments: "success" is the contract's ``info["success"]`` (for the
racing task, a completed lap), and the per-success figures are what the paper reports
per lap: energy = control decisions per successful episode, time = the simulated time of
the success: ``info["lap_time"]`` where the environment reports it (racing: the moment the
car crosses the line, interpolated between physics steps within the hold), otherwise the
episode's simulated time.
"""

from __future__ import annotations

from dataclasses import asdict, dataclass, field
from typing import Any, Mapping

import numpy as np

from .seeding import episode_seed


def episode_outcome(info: Mapping[str, Any]) -> bool:
    """Whether the episode that produced ``info`` (its last step) succeeded."""
    return bool(info.get("success", False))


@dataclass
class EpisodeStats:
    """One evaluation episode.

    ``energy`` is the number of control decisions (the paper's energy measure); ``sim_time`` the episode's
    simulated seconds (it ends with the hold in which it succeeded); ``success_time`` when it succeeded
    (racing: the lap time at the line, up to one hold before ``sim_time``).
    """

    ret: float
    energy: int
    sim_time: float
    success: bool
    progress: float
    success_time: float = float("nan")  # time of the success (racing: at the line); NaN without one


def success_time(e: Mapping[str, Any]) -> float:
    """The time of a stored episode's success (an :class:`EpisodeStats` dict; racing: the lap time at the
    line), NaN without one. Evaluations stored before ``success_time`` existed give the episode's end."""
    if not e["success"]:
        return float("nan")
    return float(e["success_time"]) if "success_time" in e else float(e["sim_time"])


def _mean(x: list[float]) -> float:
    return float(np.mean(x)) if x else float("nan")


def _sd(x: list[float]) -> float:
    return float(np.std(x, ddof=1)) if len(x) > 1 else float("nan")


@dataclass
class EvalResult:
    episodes: list[EpisodeStats] = field(default_factory=list)

    @property
    def mean_return(self) -> float:
        return _mean([e.ret for e in self.episodes])

    @property
    def success_rate(self) -> float:
        return _mean([float(e.success) for e in self.episodes])

    @property
    def mean_sim_time(self) -> float:
        return _mean([e.sim_time for e in self.episodes])

    def successes(self) -> list[EpisodeStats]:
        return [e for e in self.episodes if e.success]

    def summary(self) -> dict[str, float]:
        """Means over episodes; energy and time per success over successful episodes only (NaN if none)."""
        ok = self.successes()
        return {
            "episodes": len(self.episodes),
            "mean_return": self.mean_return,
            "success_rate": self.success_rate,
            "energy_per_success": _mean([e.energy for e in ok]),
            "energy_per_success_sd": _sd([e.energy for e in ok]),
            "time_per_success": _mean([e.success_time for e in ok]),
            "time_per_success_sd": _sd([e.success_time for e in ok]),
            "mean_energy": _mean([e.energy for e in self.episodes]),
            "mean_sim_time": self.mean_sim_time,
        }

    def to_dict(self) -> dict:
        return {"summary": self.summary(), "episodes": [asdict(e) for e in self.episodes]}


def run_episode(agent, env, seed: int, deterministic: bool = True) -> EpisodeStats:
    """Run one episode with ``agent.act``; the env is reset with ``seed``."""
    obs, info = env.reset(seed=seed)
    ret, n, done = 0.0, 0, False
    while not done:
        obs, r, term, trunc, info = env.step(agent.act(obs, deterministic))
        ret += r
        n += 1
        done = term or trunc
    success, sim_time = episode_outcome(info), float(info.get("sim_time", np.nan))
    return EpisodeStats(float(ret), n, sim_time, success, float(info.get("progress", np.nan)),
                        float(info.get("lap_time", sim_time)) if success else float("nan"))


def evaluate(agent, env, episodes: int, seed: int) -> EvalResult:
    """Evaluate the deterministic policy on ``episodes`` episodes seeded from ``seed``.

    Episode ``j`` uses ``episode_seed(seed, "eval", j)``: evaluations are
    reproducible and independent of the training stream.
    """
    if isinstance(episodes, bool) or not isinstance(episodes, int) or episodes < 1:
        raise ValueError(f"episodes must be an integer >= 1, got {episodes!r}")
    return EvalResult([run_episode(agent, env, episode_seed(seed, "eval", j)) for j in range(episodes)])
