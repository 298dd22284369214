"""Opening a run folder executes nothing it names: checkpoints load as weights only, a factory named by a
folder is imported only when the user trusts it, and an exported policy needs no pickle at all."""

import json
import os
import shutil
import sys

import numpy as np
import pytest
import torch

from lyap_rl import SEACConfig, TrainConfig, Trainer, load_policy
from lyap_rl.checkpoint import CheckpointError, load
from lyap_rl.cli import main
from lyap_rl.environments import env_source
from lyap_rl.export import POLICY_CARD, POLICY_WEIGHTS, export_policy
from lyap_rl.trust import UntrustedCodeError, imported_module, trusted_names

SMALL = {"k_init": 50, "batch_size": 16, "hidden": [16, 16]}
FACTORY = '''
import gymnasium as gym

MARK = {mark!r}


def make(**kwargs):
    open(MARK, "a").write("called\\n")  # the side effect a test looks for
    return gym.make("Pendulum-v1", **kwargs)
'''


@pytest.fixture(autouse=True)
def own_allowlist(tmp_path, monkeypatch):
    """Every test reads and writes an allowlist of its own, never the user's."""
    monkeypatch.setenv("LYAP_RL_TRUST_FILE", str(tmp_path / "trust" / "trusted.json"))


def _train(out):
    Trainer("seac", "gym:Pendulum-v1", out, SEACConfig(**SMALL),
            TrainConfig(steps=120, eval_every=60, eval_episodes=1, progress=False), env_kwargs={"d_max": 0.25}).run()
    return out


@pytest.fixture(scope="module")
def pendulum_run(tmp_path_factory):
    return _train(tmp_path_factory.mktemp("runs") / "run")


class _Payload:
    def __init__(self, mark):
        self.mark = mark

    def __reduce__(self):
        return (os.system, (f"touch {self.mark}",))


def test_a_pickled_payload_in_a_checkpoint_is_refused_and_runs_nothing(pendulum_run, tmp_path):
    run = shutil.copytree(pendulum_run, tmp_path / "copy")
    mark = tmp_path / "PAYLOAD_RAN"
    state = torch.load(run / "checkpoint.pt", weights_only=True)
    state["extra"] = _Payload(mark)
    torch.save(state, run / "checkpoint.pt")
    with pytest.raises(CheckpointError) as err:
        load_policy(run)
    msg = str(err.value)
    assert "\n" not in msg and str(run / "checkpoint.pt") in msg and "system" in msg
    assert not mark.exists()
    # the CLI's paths to the same file: evaluate and resume refuse in one line, and nothing ran
    assert main(["evaluate", str(run), "--episodes", "1"]) == 2
    assert main(["train", "--resume", str(run), "--steps", "200", "--no-progress"]) == 2
    assert not mark.exists()


def test_checkpoints_of_every_vintage_load_as_weights_only(pendulum_run, tmp_path):
    """Today's files hold tensors and plain values only; a file of an older version holds numeric numpy arrays
    and scalars, which the exact numpy globals allowed rebuild; an object array (items the unpickler would
    have to build) is refused."""
    assert torch.serialization.get_unsafe_globals_in_checkpoint(pendulum_run / "checkpoint.pt") == []
    arrays = {"obs": np.arange(6, dtype=np.float32).reshape(3, 2), "done": np.array([True, False]),
              "n": np.int64(7), "x": np.float64(0.5), "u": np.arange(3, dtype=np.uint8)}
    torch.save(arrays, tmp_path / "old.pt")
    back = load(tmp_path / "old.pt")
    for k, v in arrays.items():
        assert np.asarray(back[k]).dtype == np.asarray(v).dtype and np.array_equal(back[k], v)
    torch.save({"o": np.array([1, "a"], dtype=object)}, tmp_path / "obj.pt")
    with pytest.raises(CheckpointError, match="refused"):
        load(tmp_path / "obj.pt")


def _forge_factory(run, tmp_path):
    """The probe: config.json names os:system with the command as its env setting."""
    mark = tmp_path / "COMMAND_RAN"
    cfg = json.loads((run / "config.json").read_text())
    cfg["env_name"], cfg["env"] = "os:system", {"command": f"touch {mark}"}
    (run / "config.json").write_text(json.dumps(cfg))
    return mark


def test_a_factory_named_by_a_run_folder_is_not_imported_without_trust(pendulum_run, tmp_path, capsys):
    run = shutil.copytree(pendulum_run, tmp_path / "copy")
    mark = _forge_factory(run, tmp_path)
    with pytest.raises(UntrustedCodeError) as err:
        load_policy(run)
    msg = str(err.value)
    assert "\n" not in msg and "'os:system'" in msg and "trust_code=True" in msg and "lyap-rl trust" in msg
    for argv in (["evaluate", str(run), "--episodes", "1"], ["compare", str(run), str(run), "--episodes", "1",
                                                             "--out", str(tmp_path / "c.json")],
                 ["train", "--resume", str(run), "--steps", "200", "--no-progress"],
                 ["export", str(run), "--out", str(tmp_path / "exp")]):
        assert main(argv) == 2
        assert "--trust-code" in capsys.readouterr().err
    # a forged provenance or an allowlist inside the folder grants nothing: trust lives outside run folders
    (run / "trusted.json").write_text(json.dumps({"env_names": ["os:system"]}))
    with pytest.raises(UntrustedCodeError):
        load_policy(run)
    assert not mark.exists()


def test_names_that_import_code():
    assert imported_module("mypkg.envs:make_env") == "mypkg.envs"
    assert imported_module("gym:evil_pkg:Arm-v0") == "evil_pkg"  # gymnasium.make imports a module prefix
    for safe in ("racing", "point_mass", "gym:Hopper-v5", "dmc:walker-stand", "callable:f#0", None, 3):
        assert imported_module(safe) is None


def test_reading_a_factory_name_imports_nothing(tmp_path, monkeypatch):
    """The report reads env names of run folders it did not write: parsing one must not import it."""
    (tmp_path / "import_marker_mod.py").write_text(f"open({str(tmp_path / 'IMPORTED')!r}, 'w').close()\n"
                                                   "def make(): pass\n")
    monkeypatch.syspath_prepend(str(tmp_path))
    src = env_source("import_marker_mod:make")
    assert src.kind == "factory" and src.time_limit({}) != src.time_limit({})  # NaN: no import needed
    assert "import_marker_mod" not in sys.modules and not (tmp_path / "IMPORTED").exists()


def test_the_users_own_factory_runs_after_one_explicit_step(tmp_path, monkeypatch, capsys):
    mark = tmp_path / "FACTORY_CALLS"
    (tmp_path / "my_factory_mod.py").write_text(FACTORY.format(mark=str(mark)))
    monkeypatch.syspath_prepend(str(tmp_path))
    name = "my_factory_mod:make"
    run = tmp_path / "mine"
    # trained from a name the user typed: evaluated at the end without a question
    assert main(["train", "--algo", "seac", "--env", name, "--steps", "120", "--out", str(run), "--no-progress",
                 "--eval-episodes", "1", "--config", str(_write(tmp_path / "c.json", {"algo": SMALL,
                                                                                        "env": {"d_max": 0.25}}))]) == 0
    mark.unlink()
    # reopened later from its folder: refused, the factory not called
    assert main(["evaluate", str(run), "--episodes", "1"]) == 2
    assert "--trust-code" in capsys.readouterr().err and not mark.exists()
    # either per call ...
    assert main(["evaluate", str(run), "--episodes", "1", "--trust-code"]) == 0 and mark.exists()
    load_policy(run, trust_code=True).close()
    # ... or once, on the user's allowlist, outside the folder
    assert main(["trust", name]) == 0
    assert trusted_names() == {name}
    assert json.loads((tmp_path / "trust" / "trusted.json").read_text()) == {"env_names": [name]}
    load_policy(run).close()
    assert main(["trust", name, "--remove"]) == 0 and trusted_names() == set()
    with pytest.raises(UntrustedCodeError):
        load_policy(run)
    assert main(["trust", "gym:Hopper-v5"]) == 2  # nothing to trust: one line says it is always allowed
    assert "always allowed" in capsys.readouterr().err


def _write(path, obj):
    path.write_text(json.dumps(obj))
    return path


def test_an_exported_policy_acts_as_its_run_and_holds_no_pickle(pendulum_run, tmp_path):
    from safetensors import safe_open

    out = tmp_path / "shared"
    card = export_policy(pendulum_run, out, best=True)
    assert card == out / POLICY_CARD
    with safe_open(str(out / POLICY_WEIGHTS), framework="pt") as f:  # named tensors, nothing else
        keys = set(f.keys())
    ref = torch.load(pendulum_run / "best_checkpoint.pt", weights_only=True)["agent_policy"]
    assert keys == set(ref)
    obs = np.random.default_rng(0).normal(size=(5, 3)).astype(np.float32)
    with load_policy(pendulum_run, best=True) as a, load_policy(out) as b:
        for o in obs:
            ca, da = a.predict(o)
            cb, db = b.predict(o)
            assert np.array_equal(ca, cb) and da == db
    d = json.loads(card.read_text())
    assert d["checkpoint"] == "best" and d["run"] == json.loads((pendulum_run / "config.json").read_text())
    assert d["decision"] == torch.load(pendulum_run / "best_checkpoint.pt", weights_only=True)["decision"]
    # a changed weights file is refused, and the description's env name passes the same trust check
    data = bytearray((out / POLICY_WEIGHTS).read_bytes())
    data[-1] ^= 1
    (out / POLICY_WEIGHTS).write_bytes(bytes(data))
    with pytest.raises(ValueError, match="SHA-256"):
        load_policy(out)
    export_policy(pendulum_run, out)
    d = json.loads(card.read_text())
    # the final policy's card names the decision the run ended at (its configured budget)
    assert d["checkpoint"] == "final" and d["decision"] == d["run"]["train"]["steps"]
    d["run"]["env_name"] = "os:system"
    card.write_text(json.dumps(d))
    with pytest.raises(UntrustedCodeError):
        load_policy(out)
