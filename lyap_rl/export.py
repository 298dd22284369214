r"""Policies that leave the library: safetensors + JSON (no pickle), and ONNX (no torch, no lyap_rl).

``lyap-rl export RUN --out DIR`` (or :func:`export_policy`) writes into ``DIR``

* ``policy.safetensors``: the deployed policy's tensors (the parameter average where the run kept one), in
  the safetensors format, which holds named tensors and nothing that can execute;
* ``policy.json``: what rebuilds the network around them: the run's configuration (algorithm, environment and
  their settings, as ``config.json`` holds it), which checkpoint the weights come from, at which decision,
  and the weights file's SHA-256.

:func:`lyap_rl.load_policy` reads such a folder as it reads a run folder. Its environment name passes the same
trust check (:mod:`lyap_rl.trust`): the description is data from whoever sent it.

``lyap-rl export RUN --format onnx --out DIR`` (or :func:`export_onnx`) writes ``policy.onnx``: the deterministic
policy from observation to what :meth:`lyap_rl.policy.Policy.predict` answers, in the environment's units,

.. math::

    y = \tanh \mu_\theta(o), \qquad u = \ell + (h - \ell)\,\frac{y_{1..m} + 1}{2} \ \text{(a wrapped env; else }
    \operatorname{clip}(y_{1..m}, \ell, h)\text{)}, \qquad
    D = \Delta t\,\operatorname{clip}\!\Bigl(\operatorname{round}\frac{D_{min} + (D_{max} - D_{min})(y_{m+1} + 1)/2}
    {\Delta t},\ n_{min},\ n_{max}\Bigr)

(a fixed-rate run's ``D`` is its period), with inputs ``obs`` ``(n, obs_dim)`` and outputs ``control`` ``(n, m)`` and
``duration`` ``(n,)``: any runtime with ONNX (onnxruntime, TensorRT) deploys it. ``--format torchscript`` (or
:func:`export_torchscript`) writes the same computation as ``policy.torchscript.pt``, which ``torch.jit.load``
runs without lyap_rl (C++ included, through libtorch). CTCO's decision is a control that varies within its hold
(an option), which neither graph expresses: its export is refused.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any

from .files import atomic_write, read_json, write_json
# the folder's format lives with its reader; named here too, as the writer's vocabulary
from .policy_card import FORMAT, POLICY_CARD, POLICY_WEIGHTS, VERSION, is_policy_folder, load_exported, sha256
from .runfolder import CONFIG

__all__ = ["FORMAT", "POLICY_CARD", "POLICY_ONNX", "POLICY_TORCHSCRIPT", "POLICY_WEIGHTS", "VERSION", "export_onnx", "export_policy", "export_torchscript",
           "is_policy_folder", "load_exported"]


def export_policy(run_dir: str | Path, out: str | Path, best: bool = False, trust_code: bool = False) -> Path:
    """Write the deployed policy of run folder ``run_dir`` (final, or ``best``) to folder ``out``.

    Parameters
    ----------
    run_dir
        A run folder (its ``config.json`` and checkpoint).
    out
        The folder to write ``policy.safetensors`` and ``policy.json`` into (created; not the run folder's
        own files).
    best
        Export the best checkpoint's policy instead of the final one.
    trust_code
        Allow a run whose environment imports code (:func:`lyap_rl.trust.require_trust`).

    Returns
    -------
    pathlib.Path
        The description file written.
    """
    from safetensors.torch import save

    from .checkpoint import CheckpointError
    from .train import load_agent_at

    run_dir, out = Path(run_dir), Path(out)
    agent, env, trainer, decision = load_agent_at(run_dir, best, trust_code=trust_code)
    env.close()
    if decision is None:
        raise CheckpointError(f"{run_dir}: its {'best' if best else 'final'} checkpoint records no decision count; "
                              "train it with this version to export it")
    tensors = {k: v.detach().cpu().contiguous() for k, v in agent.learner.policy.state_dict().items()}
    out.mkdir(parents=True, exist_ok=True)
    weights = out / POLICY_WEIGHTS
    atomic_write(weights, lambda f: f.write(save(tensors)))
    card = {"format": FORMAT, "version": VERSION, "run": read_json(run_dir / CONFIG, "run config"),
            "checkpoint": "best" if best else "final", "decision": int(decision), "weights": POLICY_WEIGHTS,
            "sha256": sha256(weights)}
    write_json(out / POLICY_CARD, card)
    return out / POLICY_CARD


POLICY_ONNX = "policy.onnx"


def export_onnx(run_dir: str | Path, out: str | Path, best: bool = False, trust_code: bool = False) -> Path:
    """Write the deployed policy of run folder ``run_dir`` as ``out/policy.onnx`` (see the module docstring).

    Parameters
    ----------
    run_dir, out, best, trust_code
        As for :func:`export_policy`.

    Returns
    -------
    pathlib.Path
        The ONNX file written.
    """
    import torch

    def onnx(module, n_obs: int, buf) -> None:
        # dynamo=False: the TorchScript-based exporter, which needs no onnxscript (deprecated upstream)
        torch.onnx.export(module, (torch.zeros(1, n_obs),), buf, input_names=["obs"],
                          output_names=["control", "duration"],
                          dynamic_axes={"obs": {0: "n"}, "control": {0: "n"}, "duration": {0: "n"}}, dynamo=False)

    return _write_graph(run_dir, Path(out) / POLICY_ONNX, best, trust_code, onnx)


POLICY_TORCHSCRIPT = "policy.torchscript.pt"


def export_torchscript(run_dir: str | Path, out: str | Path, best: bool = False, trust_code: bool = False) -> Path:
    """Write the deployed policy of run folder ``run_dir`` as ``out/policy.torchscript.pt``: the computation
    :func:`export_onnx` writes (module docstring), traced by ``torch.jit.trace``; ``torch.jit.load(path)(obs)``
    returns ``(control, duration)`` for a batch ``obs`` ``(n, obs_dim)`` of float32.

    Parameters
    ----------
    run_dir, out, best, trust_code
        As for :func:`export_policy`.

    Returns
    -------
    pathlib.Path
        The TorchScript file written.
    """
    import torch

    def torchscript(module, n_obs: int, buf) -> None:
        # torch.jit is in maintenance upstream; the traced graph is what runs
        torch.jit.save(torch.jit.trace(module, (torch.zeros(2, n_obs),), check_trace=True), buf)

    return _write_graph(run_dir, Path(out) / POLICY_TORCHSCRIPT, best, trust_code, torchscript)


def _write_graph(run_dir: str | Path, path: Path, best: bool, trust_code: bool, serialise) -> Path:
    """Load the deployed policy of ``run_dir``, ``serialise(module, obs_dim, buffer)`` its
    :func:`_deployed_module` (warnings of the exporters silenced), and write the buffer to ``path`` atomically."""
    import io
    import warnings

    from .policy import load_policy

    policy = load_policy(run_dir, best, trust_code=trust_code)
    try:
        buf = io.BytesIO()
        with warnings.catch_warnings():
            warnings.simplefilter("ignore")
            serialise(_deployed_module(policy).eval(), policy._obs_dim, buf)
    finally:
        policy.close()
    path.parent.mkdir(parents=True, exist_ok=True)
    atomic_write(path, lambda f: f.write(buf.getvalue()))
    return path


def _deployed_module(policy: Any):
    """A torch module computing what ``policy.predict`` answers, in operations ONNX has."""
    import numpy as np
    import torch

    if policy.algo == "ctco":
        raise ValueError("format: onnx and torchscript export a constant control per hold; CTCO's option varies "
                         "within its hold (export it as safetensors instead)")
    env = policy.env.unwrapped
    d = policy.durations
    space = policy.env.action_space
    wrapped = hasattr(env, "hold_controls")
    elastic = d.fixed_duration is None
    m = int(np.prod(space.shape)) - (1 if elastic else 0)
    low = np.asarray(env._ctrl_low if wrapped else space.low[:m], np.float64)
    high = np.asarray(env._ctrl_high if wrapped else space.high[:m], np.float64)
    net = policy.agent.learner.policy

    class Deployed(torch.nn.Module):
        def __init__(self) -> None:
            super().__init__()
            self.net = net
            self.register_buffer("low", torch.as_tensor(low, dtype=torch.float64))
            self.register_buffer("high", torch.as_tensor(high, dtype=torch.float64))

        def forward(self, obs: torch.Tensor):
            # the network in float32 as in training; the map to the env's units in float64, as predict does it
            y = self.net.sample(obs, deterministic=True).double()
            yc = y[:, :m]
            if wrapped:
                control = self.low + (self.high - self.low) * (torch.clamp(yc, -1.0, 1.0) + 1.0) / 2.0
            else:
                control = torch.minimum(torch.maximum(yc, self.low), self.high)
            if elastic:
                seconds = d.d_min + (d.d_max - d.d_min) * (y[:, m] + 1.0) * 0.5
                n = torch.clamp(torch.round(seconds / d.physics_dt), d.n_min, d.n_max)
                duration = n * d.physics_dt
            else:
                duration = torch.full_like(y[:, 0], float(d.quantise(0.0)[1]))
            return control, duration

    return Deployed().eval()
