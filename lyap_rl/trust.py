"""Which environment names may import code when they come from a run folder.

A run folder records how to rebuild its environment (``config.json``'s ``env_name``). Most names import
nothing the library does not ship: a registered name, a dm_control pair ``dmc:DOMAIN-TASK``, a Gymnasium id
``gym:ID``. Two kinds import and run code that the name chooses: a factory ``package.module:function``
(imported, then called with the folder's env settings) and a Gymnasium id with a module prefix
(``gym:package.module:Env-v0``, which ``gymnasium.make`` imports). A folder is data someone may have sent you,
so such a name is imported from it only when

* the caller trusts the code (``trust_code=True``, the CLI's ``--trust-code``), or
* the name is on the user's allowlist, a file outside every run folder (:func:`trust_file`: the environment
  variable ``LYAP_RL_TRUST_FILE``, else ``$XDG_CONFIG_HOME/lyap_rl/trusted.json``, else
  ``~/.config/lyap_rl/trusted.json``), written by :func:`trust` (``lyap-rl trust NAME``).

Nothing inside a run folder can grant trust (its ``provenance.json`` can be forged). Names the user types
(``--env``, ``Trainer(...)``, a sweep config) are the user's own and are not checked here.
"""

from __future__ import annotations

import os
from pathlib import Path

from .files import read_json, write_json

TRUST_ENV_VAR = "LYAP_RL_TRUST_FILE"


class UntrustedCodeError(ValueError):
    """A run folder names code to import that the caller has not trusted."""


def trust_file() -> Path:
    """The allowlist's path (see the module docstring)."""
    if os.environ.get(TRUST_ENV_VAR):
        return Path(os.environ[TRUST_ENV_VAR])
    base = os.environ.get("XDG_CONFIG_HOME") or Path.home() / ".config"
    return Path(base) / "lyap_rl" / "trusted.json"


def imported_module(env_name: object) -> str | None:
    """The module that rebuilding environment ``env_name`` would import, None where it imports only what the
    library and Gymnasium's own registry provide.

    Examples
    --------
    >>> imported_module("mypkg.envs:make_env"), imported_module("gym:mypkg:Arm-v0")
    ('mypkg.envs', 'mypkg')
    >>> imported_module("racing"), imported_module("gym:Hopper-v5"), imported_module("dmc:walker-stand")
    (None, None, None)
    """
    from .environments import CALLABLE, DMC, ENVS, GYM

    if not isinstance(env_name, str) or env_name in ENVS or env_name.startswith((DMC, CALLABLE)):
        return None
    if env_name.startswith(GYM):
        module, sep, _ = env_name[len(GYM):].partition(":")
        return module if sep else None
    module, sep, _ = env_name.partition(":")
    return module if sep else None


def trusted_names() -> set[str]:
    """The names on the user's allowlist (empty when there is no allowlist file)."""
    path = trust_file()
    if not path.is_file():
        return set()
    d = read_json(path, "trust allowlist")
    names = d.get("env_names") if isinstance(d, dict) else None
    if not isinstance(names, list) or not all(isinstance(n, str) for n in names):
        raise ValueError(f"trust allowlist {path}: must be an object {{\"env_names\": [names...]}}")
    return set(names)


def trust(env_name: str, remove: bool = False) -> Path:
    """Add ``env_name`` to the user's allowlist (or take it off, ``remove=True``); returns the file written.

    Parameters
    ----------
    env_name
        An environment name that imports code (:func:`imported_module` is not None).
    remove
        Take the name off the list instead.
    """
    if imported_module(env_name) is None:
        raise ValueError(f"env_name: {env_name!r} imports no code of its own (a registered name, 'dmc:DOMAIN-TASK' "
                         "or 'gym:ID' without a module prefix is always allowed)")
    names = trusted_names()
    names = names - {env_name} if remove else names | {env_name}
    path = trust_file()
    path.parent.mkdir(parents=True, exist_ok=True)
    write_json(path, {"env_names": sorted(names)})
    return path


def require_trust(env_name: object, source: str | Path, trust_code: bool = False) -> None:
    """Refuse, in one line, to rebuild ``env_name`` read from ``source`` when that would import code the
    user has not trusted (neither ``trust_code`` nor the allowlist); otherwise return."""
    module = imported_module(env_name)
    if module is None or trust_code or env_name in trusted_names():
        return
    raise UntrustedCodeError(
        f"{source}: env_name {env_name!r} would import and run module {module!r}; if you trust that code, pass "
        f"trust_code=True (--trust-code) or allow it once with `lyap-rl trust '{env_name}'` ({trust_file()})")
