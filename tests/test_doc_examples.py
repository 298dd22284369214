"""The Examples sections of the entry points a user calls run as written (doctest), so they cannot go stale.

Each runs in a fresh working folder (the training examples write ``runs/``); a ``# doctest: +SKIP`` line is a
long run shown for reading, and every listed docstring has examples that do run."""

import doctest
import importlib
import warnings

import pytest

ENTRY_POINTS = [
    "lyap_rl.train:Trainer", "lyap_rl.policy:load_policy", "lyap_rl.policy:Policy.predict",
    "lyap_rl.envs.wrapper:ElasticTimeStep", "lyap_rl.envs.elastic:elastic_suite",
    "lyap_rl.envs.continuous:NewtonianTarget",
    "lyap_rl.triggering:SelfTriggeredLQR", "lyap_rl.robust_hold:RobustHold",
    "lyap_rl.verify.stepsizes:check_robbins_monro", "lyap_rl.verify.stepsizes:check_two_timescale",
    "lyap_rl.verify.alpha_m:check_alpha_m_schedule", "lyap_rl.verify.holds:check_sampled_data_decay",
    "lyap_rl.verify.holds:check_scale_invariance", "lyap_rl.verify.holds:check_robust_envelope",
    "lyap_rl.verify.strategies:finite_smdps", "lyap_rl.verify.strategies:alpha_m_params",
    "lyap_rl.report.compare:compare_policies", "lyap_rl.trust:imported_module",
]


def _resolve(path: str):
    module, _, qual = path.partition(":")
    obj = importlib.import_module(module)
    for part in qual.split("."):
        obj = getattr(obj, part)
    return obj


@pytest.mark.parametrize("path", ENTRY_POINTS)
def test_the_examples_run_as_written(path, tmp_path, monkeypatch):
    monkeypatch.chdir(tmp_path)
    obj = _resolve(path)
    doc = getattr(obj, "__wrapped__", obj).__doc__ or ""  # hypothesis' composite strategies keep it there
    globs = dict(vars(importlib.import_module(path.partition(":")[0])))  # as doctest runs a module's examples
    test = doctest.DocTestParser().get_doctest(doc, globs, path, None, 0)
    assert [e for e in test.examples if not e.options.get(doctest.SKIP)], f"{path} has no Examples that run"
    failures: list[str] = []
    runner = doctest.DocTestRunner(optionflags=doctest.ELLIPSIS | doctest.NORMALIZE_WHITESPACE)
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        result = runner.run(test, out=failures.append)
    assert result.failed == 0, "".join(failures)
