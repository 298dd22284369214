"""`lyap_rl.verify.result`: the verification result, its JSON and the verdict from margins."""

import math
import numpy as np
import pytest
from lyap_rl.verify.result import VerificationResult, _jsonable, timed, verdict_from_margins


def test_verification_result_checks_and_json():
    with pytest.raises(ValueError) as err:
        VerificationResult("c", "s", "maybe", 0.0, "m", 1)
    assert str(err.value) == "status must be one of ('holds', 'refuted', 'inconclusive'), got 'maybe'"
    with pytest.raises(ValueError) as err:
        VerificationResult("c", "s", "refuted", -1.0, "m", 1)
    assert str(err.value) == "a refuted claim needs its counterexample"
    r = VerificationResult("c", "s", "refuted", -1.0, "m", 2, seed=None, counterexample={"x": np.array([1.5])})
    assert r.to_dict() == {"claim_id": "c", "statement": "s", "status": "refuted", "margin": -1.0, "method": "m",
                           "n_checked": 2, "seed": None, "counterexample": {"x": [1.5]}, "runtime": 0.0,
                           "evidence": {}}
    j = _jsonable({1: (np.float32(0.5), np.int64(3), np.bool_(True), math.inf, -math.inf, math.nan, "s", None)})
    assert j == {"1": [0.5, 3, True, "inf", "-inf", "nan", "s", None]}
    assert type(j["1"][1]) is int and type(j["1"][2]) is bool and type(j["1"][0]) is float
    assert _jsonable(np.arange(2).reshape(1, 2)) == [[0, 1]]
    assert verdict_from_margins(np.array([0.0, 1.0]), exhaustive=True) == "holds"  # a zero margin holds
    assert verdict_from_margins(np.array([-1e-300]), exhaustive=True) == "refuted"
    with timed() as box:
        pass
    assert box["runtime"] >= 0.0 and "t0" in box
    with pytest.raises(KeyError):
        with timed() as box:
            raise KeyError("x")
    assert box["runtime"] >= 0.0


# -- second round: survivors of the first mutation run --------------------------------------------------------
def test_a_margin_that_could_not_be_evaluated_proves_nothing():
    assert verdict_from_margins(np.array([1.0, math.nan]), exhaustive=True) == "inconclusive"
    assert verdict_from_margins([1.0, None], exhaustive=True) == "inconclusive"
    assert verdict_from_margins([math.nan, -1.0], exhaustive=True) == "refuted"
