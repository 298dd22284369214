"""Deterministic evaluation: return, energy (decisions), simulated time, lap completion."""

from __future__ import annotations

from dataclasses import asdict, dataclass, field

import numpy as np

from .seeding import episode_seed


@dataclass
class EpisodeStats:
    """One evaluation episode.

    ``energy`` is the number of control decisions (the paper's energy measure).
    """

    ret: float
    energy: int
    sim_time: float
    lap_completed: bool
    progress: float


@dataclass
class EvalResult:
    episodes: list[EpisodeStats] = field(default_factory=list)

    @property
    def mean_return(self) -> float:
        return float(np.mean([e.ret for e in self.episodes]))

    @property
    def lap_rate(self) -> float:
        return float(np.mean([e.lap_completed for e in self.episodes]))

    def laps(self) -> list[EpisodeStats]:
        return [e for e in self.episodes if e.lap_completed]

    def summary(self) -> dict[str, float]:
        """Means over episodes; energy/lap and lap time over completed laps only (NaN if none)."""
        laps = self.laps()
        return {
            "episodes": len(self.episodes),
            "mean_return": self.mean_return,
            "lap_rate": self.lap_rate,
            "energy_per_lap": float(np.mean([e.energy for e in laps])) if laps else float("nan"),
            "energy_per_lap_sd": float(np.std([e.energy for e in laps], ddof=1)) if len(laps) > 1 else float("nan"),
            "lap_time": float(np.mean([e.sim_time for e in laps])) if laps else float("nan"),
            "lap_time_sd": float(np.std([e.sim_time for e in laps], ddof=1)) if len(laps) > 1 else float("nan"),
            "mean_energy": float(np.mean([e.energy for e in self.episodes])),
            "mean_sim_time": float(np.mean([e.sim_time for e in self.episodes])),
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
    return EpisodeStats(float(ret), n, float(info.get("sim_time", np.nan)), bool(info.get("lap_completed", info.get("success", False))),
                        float(info.get("progress", np.nan)))


def evaluate(agent, env, episodes: int, seed: int) -> EvalResult:
    """Evaluate the deterministic policy on ``episodes`` episodes seeded from ``seed``.

    Episode ``j`` uses ``episode_seed(seed, "eval", j)``: evaluations are
    reproducible and independent of the training stream.
    """
    if episodes < 1:
        raise ValueError(f"episodes must be >= 1, got {episodes}")
    return EvalResult([run_episode(agent, env, episode_seed(seed, "eval", j)) for j in range(episodes)])
