"""Helpers shared by the CLI and robustness tests (not a test module): tiny configurations and runs."""

import json
from pathlib import Path

from lyap_rl.cli import main

TINY = {"algo": {"hidden": [16, 16], "batch_size": 32, "k_init": 50},
        "train": {"eval_every": 0, "eval_episodes": 1, "checkpoint_every": 100}}


def cfg_file(tmp_path, d=TINY, name="cfg.json"):
    """``d`` written as a JSON config file in ``tmp_path``."""
    p = tmp_path / name
    p.write_text(json.dumps(d))
    return p


def cli(capsys, *argv):
    """Run the CLI: its exit code and its stderr (stripped)."""
    rc = main(list(map(str, argv)))
    err = capsys.readouterr().err.strip()
    return rc, err


def train_tiny(tmp_path, steps=200, out="run"):
    """A tiny MOSEAC run on the point mass in ``tmp_path / out``."""
    out = tmp_path / out
    assert main(["train", "--env", "point_mass", "--steps", str(steps), "--out", str(out), "--config",
                 str(cfg_file(tmp_path)), "--eval-episodes", "0", "--no-progress"]) == 0
    return out


def strict_json(path):
    """The JSON of ``path``, refusing the bare NaN / Infinity that strict JSON does not have."""
    def refuse(c):
        raise AssertionError(f"bare {c} in {path}")

    return json.loads(Path(path).read_text(), parse_constant=refuse)
