"""lyap_rl.files: atomic writes, the one strict-JSON rule, and one-line errors."""

import json
import math

import numpy as np
import pytest

from lyap_rl.files import (TMP_SUFFIX, atomic_write, atomic_write_text, read_json, remove_stale_temporaries,
                        strict_json, write_json)


def test_strict_json_by_hand():
    obj = {1: np.float32(0.5), "a": [np.int64(3), math.nan, (math.inf, -math.inf)], "b": np.array([1.0, 2.0]),
           "c": True, "d": None}
    assert strict_json(obj) == {"1": 0.5, "a": [3, None, [None, None]], "b": [1.0, 2.0], "c": True, "d": None}
    assert strict_json([math.nan, math.inf], "string") == ["nan", "inf"]
    with pytest.raises(ValueError, match="nonfinite must be"):
        strict_json(1.0, "zero")


def test_write_json_is_strict_and_read_json_names_the_file(tmp_path):
    p = tmp_path / "x.json"
    write_json(p, {"v": math.nan})
    assert json.loads(p.read_text()) == {"v": None} and "NaN" not in p.read_text()
    with pytest.raises(ValueError, match=r"run config .*missing.json: no such file"):
        read_json(tmp_path / "missing.json", "run config")
    (tmp_path / "bad.json").write_text("{")
    with pytest.raises(ValueError, match="not valid JSON"):
        read_json(tmp_path / "bad.json")


def test_an_interrupted_write_leaves_the_old_file_and_a_temporary_that_is_cleaned(tmp_path):
    p = tmp_path / "f.txt"
    atomic_write_text(p, "old")

    def fail(f):
        f.write(b"half")
        raise RuntimeError("killed")

    with pytest.raises(RuntimeError):
        atomic_write(p, fail)
    assert p.read_text() == "old"
    (tmp_path / ("g" + TMP_SUFFIX)).write_text("left by a kill")
    assert [q.name for q in remove_stale_temporaries(tmp_path)] == ["g" + TMP_SUFFIX]
    assert not list(tmp_path.glob("*" + TMP_SUFFIX))
