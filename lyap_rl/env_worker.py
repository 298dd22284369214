"""One environment stepped in a worker process, so that the learner updates while it simulates.

:class:`EnvWorker` is a single-env :class:`gymnasium.vector.AsyncVectorEnv` (autoreset disabled)
seen as a plain env: ``step_async(action)`` sends the action, ``step_wait()`` returns
``(obs, reward, terminated, truncated, info)`` of that one env, with the batched info unpacked.
The worker builds its env from a picklable factory, so nothing of the parent's simulator or
torch state crosses the process boundary; the ``forkserver`` start method keeps the parent's
threads (TensorBoard's writer) out of the child.
"""

from __future__ import annotations

from typing import Any, Callable

import gymnasium as gym
import numpy as np
from gymnasium.vector import AsyncVectorEnv, AutoresetMode


def _unbatch_info(info: dict[str, Any]) -> dict[str, Any]:
    """The one env's info from a vector env's batched info (value arrays plus ``_key`` masks)."""
    out = {}
    for key, value in info.items():
        if key.startswith("_") or not info.get("_" + key, np.ones(1, bool))[0]:
            continue
        v = value[0]
        out[key] = v.item() if isinstance(v, np.generic) else v
    return out


class EnvWorker:
    """A Gymnasium env built by ``factory()`` in a worker process.

    Parameters
    ----------
    factory
        Picklable zero-argument callable returning the env (e.g. a ``functools.partial`` of
        :func:`lyap_rl.environments.make_env`).
    context
        ``multiprocessing`` start method of the worker.

    Notes
    -----
    Observations pass through an array of the env's ``observation_space`` dtype, so an env that
    returns another dtype is cast; the built-in environments return their space's dtype.
    """

    def __init__(self, factory: Callable[[], gym.Env], context: str = "forkserver") -> None:
        self._vec = AsyncVectorEnv([factory], autoreset_mode=AutoresetMode.DISABLED, context=context)
        self.observation_space = self._vec.single_observation_space
        self.action_space = self._vec.single_action_space
        self._in_flight = False

    def reset(self, *, seed: int | None = None) -> tuple[np.ndarray, dict[str, Any]]:
        obs, info = self._vec.reset(seed=seed)
        return obs[0], _unbatch_info(info)

    def step_async(self, action: np.ndarray) -> None:
        """Send ``action``; the worker simulates while the caller goes on."""
        self._vec.step_async(np.asarray(action)[None])
        self._in_flight = True

    def step_wait(self) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        """The transition of the last :meth:`step_async` (blocks until the worker has it)."""
        obs, reward, terminated, truncated, info = self._vec.step_wait()
        self._in_flight = False
        return obs[0], float(reward[0]), bool(terminated[0]), bool(truncated[0]), _unbatch_info(info)

    def step(self, action: np.ndarray) -> tuple[np.ndarray, float, bool, bool, dict[str, Any]]:
        self.step_async(action)
        return self.step_wait()

    def close(self) -> None:
        """Stop the worker; a step still in flight (the caller failed mid-step) is collected first,
        and a worker that cannot deliver it is terminated."""
        terminate = False
        if self._in_flight:
            try:
                self._vec.step_wait(timeout=10.0)
            except Exception:  # the worker failed or hangs: nothing of it is needed any more
                terminate = True
            self._in_flight = False
        self._vec.close(terminate=terminate)
