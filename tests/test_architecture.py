"""The import contracts of docs/architecture.md (pyproject.toml's [tool.importlinter]) hold, every module has
its place in the layers, and the light parts of the library load without torch."""

import subprocess
import sys
import tomllib
from pathlib import Path

ROOT = Path(__file__).resolve().parents[1]
CONFIG = tomllib.loads((ROOT / "pyproject.toml").read_text())["tool"]["importlinter"]


def test_import_contracts_are_kept():
    from importlinter.cli import lint_imports

    sys.path.insert(0, str(ROOT))  # envs/ is analysed as the top-level package it is in the repository
    try:
        assert lint_imports(config_filename=str(ROOT / "pyproject.toml"), no_cache=True, no_logo=True) == 0, "run lint-imports"
    finally:
        sys.path.remove(str(ROOT))


def test_every_module_has_a_layer():
    """A new top-level module (or subpackage) must be placed in the layers, or nothing checks its imports."""
    layers = next(c for c in CONFIG["contracts"] if c["type"] == "layers")["layers"]
    placed = {m.strip() for layer in layers for m in layer.replace("|", ":").split(":")}
    modules = {f"lyap_rl.{p.stem}" for p in (ROOT / "lyap_rl").glob("*.py") if p.stem != "__init__"}
    modules |= {f"lyap_rl.{p.parent.name}" for p in (ROOT / "lyap_rl").glob("*/__init__.py")}
    assert modules - placed == set()
    assert placed - modules == {"envs"}


def test_light_parts_load_without_torch():
    probe = ("import sys; import lyap_rl, lyap_rl.envs.wrapper, lyap_rl.config, lyap_rl.environments, "
             "lyap_rl.triggering; assert 'torch' not in sys.modules, 'torch was imported'")
    r = subprocess.run([sys.executable, "-c", probe], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
