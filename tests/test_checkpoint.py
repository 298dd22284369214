"""lyap_rl.checkpoint: atomic checkpoint files, one-line errors, and when a periodic checkpoint is due."""

import numpy as np
import pytest
import torch

from lyap_rl import checkpoint as ck
from lyap_rl.checkpoint import CheckpointError, CheckpointManager, load, save_atomic


def test_round_trip_keeps_tensors_and_numpy_states(tmp_path):
    state = {"w": torch.arange(6.0).reshape(2, 3), "rng": np.random.default_rng(4).bit_generator.state,
             "buf": np.arange(5, dtype=np.float32)}
    save_atomic(state, tmp_path / "c.pt")
    back = load(tmp_path / "c.pt")
    assert torch.equal(back["w"], state["w"]) and back["rng"] == state["rng"]
    np.testing.assert_array_equal(back["buf"], state["buf"])
    assert [p.name for p in tmp_path.iterdir()] == ["c.pt"]  # no temporary left beside it


@pytest.mark.parametrize("damage", ["truncated", "garbage", "empty"])
def test_unreadable_files_are_one_line_naming_the_file(tmp_path, damage):
    path = tmp_path / "c.pt"
    save_atomic({"w": torch.zeros(1000)}, path)
    data = path.read_bytes()
    path.write_bytes({"truncated": data[: len(data) // 2], "garbage": b"not a checkpoint", "empty": b""}[damage])
    with pytest.raises(CheckpointError) as exc:
        load(path)
    msg = str(exc.value)
    assert str(path) in msg and "unreadable" in msg and len(msg.splitlines()) == 1


def test_missing_file_and_a_folder_without_a_checkpoint(tmp_path):
    with pytest.raises(CheckpointError, match="no such file"):
        load(tmp_path / "nope.pt")
    with pytest.raises(CheckpointError, match="before its first checkpoint"):
        CheckpointManager(tmp_path, every=10, seconds=60).load()


def test_manager_refuses_a_file_that_is_not_a_training_checkpoint(tmp_path):
    m = CheckpointManager(tmp_path, every=10, seconds=60)
    save_atomic({"agent": {}}, m.path)
    with pytest.raises(CheckpointError, match="not a training checkpoint"):
        m.load()
    m.save({"agent": {}, "loop": {"decision": 3}, "torch_rng": torch.get_rng_state()})
    assert m.load()["loop"] == {"decision": 3}
    assert m.path.name == "checkpoint.pt" and m.best_path.name == "best_checkpoint.pt"


def test_due_by_decisions_or_by_wall_time(tmp_path, monkeypatch):
    clock = {"t": 100.0}
    monkeypatch.setattr(ck.time, "monotonic", lambda: clock["t"])
    m = CheckpointManager(tmp_path, every=250, seconds=30)
    # the next multiple of `every` strictly after the decision count
    assert [m.first_due(d) for d in (0, 1, 249, 250, 251)] == [250, 250, 250, 500, 500]
    assert not m.due(249, 250) and m.due(250, 250)
    clock["t"] = 129.9
    assert not m.due(10, 250)
    clock["t"] = 130.0
    assert m.due(10, 250)  # 30 s since the manager started
    m.save({"agent": {}, "loop": {}, "torch_rng": torch.get_rng_state()})
    assert not m.due(10, 250)  # the clock restarts at every save
