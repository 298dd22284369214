"""An exported policy's folder: the description (``policy.json``) beside its weights (``policy.safetensors``), what
it must hold, and reading it back (:func:`load_exported`, which :func:`lyap_rl.load_policy` calls).

:mod:`lyap_rl.export` writes these folders; this module only reads and checks them, so loading a policy does not
import the exporters (nor they the loader through it).
"""

from __future__ import annotations

import hashlib
from pathlib import Path
from typing import Any

from .files import read_json

POLICY_WEIGHTS = "policy.safetensors"
POLICY_CARD = "policy.json"
FORMAT = "lyap_rl-policy"
VERSION = 1


def sha256(path: Path) -> str:
    """The SHA-256 of a file's bytes (hex), as the description records its weights'."""
    return hashlib.sha256(path.read_bytes()).hexdigest()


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
    if sha256(weights) != card.get("sha256"):
        raise ValueError(f"{weights}: its SHA-256 differs from the one {card_path.name} records")
    require_trust(card["run"].get("env_name"), card_path, trust_code)
    try:
        rc = RunConfig.from_dict(card["run"])
    except ValueError as exc:
        raise ValueError(f"{card_path}: {exc}") from None
    env = make_algo_env(rc.algo_name, rc.env_name, rc.algo, rc.env)
    agent = build_agent(rc.algo_name, env, rc.algo, rc.train.seed)
    try:
        agent.learner.policy.load_state_dict(load_file(weights))
    except (RuntimeError, KeyError) as exc:
        env.close()
        raise ValueError(f"{weights}: does not fit the network {card_path.name} describes "
                         f"({type(exc).__name__})") from None
    return agent, env, rc
