"""Replay buffer of raw transition ingredients.

Stored per decision: observation, normalised action (the executed duration in
the last coordinate for elastic agents), executed duration ``D`` (s), task
reward ``R_t``, the reward as scored at collection time (paper-faithful
mode), ``terminated``, ``truncated`` and the next observation. Algorithms turn
the ingredients into their reward and discount when a batch is sampled.
"""

from __future__ import annotations

import numpy as np
import torch

FIELDS = ("obs", "action", "duration", "r_task", "reward", "terminated", "truncated", "next_obs")


class ReplayBuffer:
    """Fixed-capacity ring buffer (numpy) sampled uniformly with a numpy Generator."""

    def __init__(self, capacity: int, obs_dim: int, act_dim: int) -> None:
        if int(capacity) != capacity or capacity < 1:
            raise ValueError(f"capacity must be an integer >= 1, got {capacity}")
        self.capacity = int(capacity)
        self.data = {
            "obs": np.zeros((capacity, obs_dim), np.float32),
            "action": np.zeros((capacity, act_dim), np.float32),
            "duration": np.zeros(capacity, np.float64),
            "r_task": np.zeros(capacity, np.float64),
            "reward": np.zeros(capacity, np.float64),
            "terminated": np.zeros(capacity, np.bool_),
            "truncated": np.zeros(capacity, np.bool_),
            "next_obs": np.zeros((capacity, obs_dim), np.float32),
        }
        self.pos = 0
        self.size = 0

    def add(self, **transition: np.ndarray | float | bool) -> None:
        if set(transition) != set(FIELDS):
            raise ValueError(f"transition needs exactly the fields {FIELDS}, got {sorted(transition)}")
        for k, v in transition.items():
            self.data[k][self.pos] = v
        self.pos = (self.pos + 1) % self.capacity
        self.size = min(self.size + 1, self.capacity)

    def sample(self, batch_size: int, rng: np.random.Generator) -> dict[str, np.ndarray]:
        if self.size == 0:
            raise ValueError("cannot sample from an empty buffer")
        idx = rng.integers(0, self.size, size=batch_size)
        return {k: v[idx] for k, v in self.data.items()}

    def state_dict(self) -> dict:
        """The filled part as torch tensors sharing the arrays' memory (no copy): ``torch.save`` writes
        tensor storages directly, while pickling numpy arrays copies them, so saving a full buffer does
        not double the process's memory (``examples/benchmarks/bench_memory.py`` measures it)."""
        return {"pos": self.pos, "size": self.size,
                **{k: torch.from_numpy(v[: self.size]) for k, v in self.data.items()}}

    def load_state_dict(self, state: dict) -> None:
        self.pos, self.size = int(state["pos"]), int(state["size"])
        for k in FIELDS:
            v = state[k]
            self.data[k][: self.size] = v.numpy() if isinstance(v, torch.Tensor) else v
