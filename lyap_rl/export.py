"""A shareable policy that needs no pickle: the deployed actor's weights as safetensors, its description as JSON.

``lyap-rl export RUN --out DIR`` (or :func:`export_policy`) writes into ``DIR``

* ``policy.safetensors``: the deployed policy's tensors (the parameter average where the run kept one), in
  the safetensors format, which holds named tensors and nothing that can execute;
* ``policy.json``: what rebuilds the network around them: the run's configuration (algorithm, environment and
  their settings, as ``config.json`` holds it), which checkpoint the weights come from, at which decision,
  and the weights file's SHA-256.

:func:`lyap_rl.load_policy` reads such a folder as it reads a run folder. Its environment name passes the same
trust check (:mod:`lyap_rl.trust`): the description is data from whoever sent it.
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

from .files import atomic_write, read_json, write_json
from .runfolder import BEST, CHECKPOINT, CONFIG

POLICY_WEIGHTS = "policy.safetensors"
POLICY_CARD = "policy.json"
FORMAT = "lyap_rl-policy"
VERSION = 1


def _sha256(path: Path) -> str:
    return hashlib.sha256(path.read_bytes()).hexdigest()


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

    from .checkpoint import load
    from .train import load_agent

    run_dir, out = Path(run_dir), Path(out)
    agent, env, trainer = load_agent(run_dir, best, trust_code=trust_code)
    env.close()
    decision = load(run_dir / BEST)["decision"] if best else load(run_dir / CHECKPOINT)["loop"]["decision"]
    tensors = {k: v.detach().cpu().contiguous() for k, v in agent.sac.policy.state_dict().items()}
    out.mkdir(parents=True, exist_ok=True)
    weights = out / POLICY_WEIGHTS
    atomic_write(weights, lambda f: f.write(save(tensors)))
    card = {"format": FORMAT, "version": VERSION, "run": read_json(run_dir / CONFIG, "run config"),
            "checkpoint": "best" if best else "final", "decision": int(decision), "weights": POLICY_WEIGHTS,
            "sha256": _sha256(weights)}
    write_json(out / POLICY_CARD, card)
    return out / POLICY_CARD


def is_policy_folder(path: str | Path) -> bool:
    """Whether ``path`` holds an exported policy (``policy.json``)."""
    return (Path(path) / POLICY_CARD).is_file()


def load_exported(folder: str | Path, trust_code: bool = False) -> tuple[Any, Any, Any]:
    """The agent, a fresh environment and the run configuration of an exported policy folder.

    Raises
    ------
    ValueError
        One line: not a policy description, an unknown format version, weights that do not match their
        recorded SHA-256 or do not fit the network, or an environment that imports untrusted code.
    """
    from safetensors.torch import load_file

    from .config import RunConfig
    from .train import build_agent, make_algo_env
    from .trust import require_trust

    folder = Path(folder)
    card_path = folder / POLICY_CARD
    card = read_json(card_path, "policy description")
    if not isinstance(card, dict) or card.get("format") != FORMAT or not isinstance(card.get("run"), dict):
        raise ValueError(f"{card_path}: not a lyap_rl policy description (format {FORMAT!r} with its run)")
    if card.get("version") != VERSION:
        raise ValueError(f"{card_path}: version must be {VERSION}, got {card.get('version')!r}")
    weights = folder / str(card.get("weights", POLICY_WEIGHTS))
    if weights.parent != folder or not weights.is_file():
        raise ValueError(f"{card_path}: weights must be a file beside it, got {card.get('weights')!r}")
    if _sha256(weights) != card.get("sha256"):
        raise ValueError(f"{weights}: its SHA-256 differs from the one {card_path.name} records")
    require_trust(card["run"].get("env_name"), card_path, trust_code)
    try:
        rc = RunConfig.from_dict(card["run"])
    except ValueError as exc:
        raise ValueError(f"{card_path}: {exc}") from None
    env = make_algo_env(rc.algo_name, rc.env_name, rc.algo, rc.env)
    agent = build_agent(rc.algo_name, env, rc.algo, rc.train.seed)
    try:
        agent.sac.policy.load_state_dict(load_file(weights))
    except (RuntimeError, KeyError) as exc:
        env.close()
        raise ValueError(f"{weights}: does not fit the network {card_path.name} describes "
                         f"({type(exc).__name__})") from None
    return agent, env, rc
