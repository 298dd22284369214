"""Crash safety, one-line errors, strict configuration types, env misuse, a core without MuJoCo."""

import csv
import json
import os
import signal
import subprocess
import sys
import time

import numpy as np
import pytest
import torch
from hypothesis import HealthCheck, given, settings
from hypothesis import strategies as st

from lyap_rl import MOSEACConfig, Trainer, TrainConfig
from lyap_rl.cli import main
from lyap_rl.config import ALGORITHMS, RunConfig, SECTIONS, TrainConfig as TC
from lyap_rl.environments import ENVS, make_env, resolve
from lyap_rl.files import atomic_write_text, dumps_json, remove_stale_temporaries

from cli_helpers import TINY, cfg_file as _cfg_file, cli as _cli, train_tiny as _train_tiny



# -- crash safety -------------------------------------------------------------------------------------

def _rows(path):
    with open(path) as f:
        return [{k: v for k, v in r.items() if k not in ("decisions_per_s", "wall_time")} for r in csv.DictReader(f)]


def test_a_run_killed_before_its_first_periodic_checkpoint_resumes(tmp_path):
    full = Trainer("moseac", "point_mass", tmp_path / "full", MOSEACConfig(**TINY["algo"]),
                   TrainConfig(steps=400, checkpoint_every=10_000, eval_every=200, eval_episodes=1, progress=False))
    full.run()
    part = Trainer("moseac", "point_mass", tmp_path / "part", MOSEACConfig(**TINY["algo"]),
                   TrainConfig(steps=400, checkpoint_every=10_000, eval_every=200, eval_episodes=1, progress=False))
    from lyap_rl.algos.agent import Agent

    calls = {"n": 0}
    orig = Agent.update

    def crash(self):
        calls["n"] += 1
        if calls["n"] == 100:
            raise KeyboardInterrupt
        return orig(self)

    Agent.update = crash
    try:
        with pytest.raises(KeyboardInterrupt):
            part.run()
    finally:
        Agent.update = orig
    assert torch.load(tmp_path / "part/checkpoint.pt", weights_only=False)["loop"]["decision"] == 0
    Trainer.from_run_dir(tmp_path / "part").run(resume=True)
    assert _rows(tmp_path / "full/metrics.csv") == _rows(tmp_path / "part/metrics.csv")
    assert _rows(tmp_path / "full/eval_metrics.csv") == _rows(tmp_path / "part/eval_metrics.csv")


def test_wall_time_triggers_checkpoints_without_changing_the_run(tmp_path):
    def run(name, seconds):
        tc = TrainConfig(steps=400, checkpoint_every=10_000, checkpoint_seconds=seconds, eval_every=0,
                         eval_episodes=1, progress=False)
        Trainer("moseac", "point_mass", tmp_path / name, MOSEACConfig(**TINY["algo"]), tc).run()
        return _rows(tmp_path / name / "metrics.csv")

    saves = []
    from lyap_rl import checkpoint as ck

    orig = ck.CheckpointManager.save
    ck.CheckpointManager.save = lambda self, state: (saves.append(state["loop"]["decision"]), orig(self, state))[1]
    try:
        often = run("often", 1e-9)
    finally:
        ck.CheckpointManager.save = orig
    assert len(saves) > 3  # one at the start, at every episode end, and the final one
    assert often == run("rare", 1e9)


def test_resume_refuses_logs_that_do_not_match_the_checkpoint(tmp_path, capsys):
    run = _train_tiny(tmp_path, steps=300)
    (run / "metrics.csv").write_text("")  # what a crash during a non-atomic rewrite left
    rc, err = _cli(capsys, "train", "--resume", run, "--steps", 400)
    assert rc == 2 and "metrics.csv" in err and "rows" in err


def test_stale_temporaries_are_removed_at_the_next_start(tmp_path):
    run = _train_tiny(tmp_path, steps=200)
    stale = run / "checkpoint.pt.abc123.tmp"
    stale.write_bytes(b"\0" * 1000)
    assert main(["train", "--resume", str(run), "--steps", "300", "--eval-episodes", "0", "--no-progress"]) == 0
    assert not stale.exists()


def test_atomic_write_keeps_the_old_file_when_interrupted(tmp_path, monkeypatch):
    target = tmp_path / "f.txt"
    target.write_text("old")

    def boom(*a):
        raise KeyboardInterrupt

    monkeypatch.setattr(os, "replace", boom)
    with pytest.raises(KeyboardInterrupt):
        atomic_write_text(target, "new")
    monkeypatch.undo()
    assert target.read_text() == "old" and list(tmp_path.iterdir()) == [target]
    (tmp_path / "f.txt.x.tmp").write_text("left by a SIGKILL")
    assert [p.name for p in remove_stale_temporaries(tmp_path)] == ["f.txt.x.tmp"]


@pytest.mark.slow
def test_sigkill_at_a_random_moment_then_resume_matches_an_uninterrupted_run(tmp_path):
    cfg = _cfg_file(tmp_path, {"algo": {"hidden": [16, 16], "batch_size": 32, "k_init": 50},
                               "train": {"eval_every": 500, "eval_episodes": 1, "checkpoint_every": 150}})
    base = [sys.executable, "-m", "lyap_rl.cli", "train", "--env", "point_mass", "--steps", "2000", "--config",
            str(cfg), "--eval-episodes", "0", "--no-progress"]
    subprocess.run(base + ["--out", str(tmp_path / "full")], check=True, capture_output=True)
    proc = subprocess.Popen(base + ["--out", str(tmp_path / "part")], stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    ckpt, t0 = tmp_path / "part" / "checkpoint.pt", time.time()
    while time.time() - t0 < 60:  # kill once the run is past its second periodic checkpoint
        if ckpt.exists() and (tmp_path / "part" / "metrics.csv").exists() and \
                len((tmp_path / "part" / "metrics.csv").read_text().splitlines()) > 8:
            break
        time.sleep(0.02)
    proc.send_signal(signal.SIGKILL)
    proc.wait()
    killed_at = torch.load(ckpt, weights_only=False)["loop"]["decision"]
    assert 0 < killed_at < 2000  # it really was killed mid-run, after a periodic checkpoint
    r = subprocess.run([sys.executable, "-m", "lyap_rl.cli", "train", "--resume", str(tmp_path / "part"),
                        "--eval-episodes", "0", "--no-progress"], capture_output=True, text=True)
    assert r.returncode == 0, r.stderr
    assert _rows(tmp_path / "full/metrics.csv") == _rows(tmp_path / "part/metrics.csv")
    assert _rows(tmp_path / "full/eval_metrics.csv") == _rows(tmp_path / "part/eval_metrics.csv")


# -- strict types: the whole configuration space --------------------------------------------------------

_VALUES = st.one_of(st.none(), st.booleans(), st.integers(-10, 10**30), st.floats(), st.text(max_size=4),
                    st.lists(st.one_of(st.integers(-3, 70), st.floats(0, 70), st.text(max_size=2)), max_size=3),
                    st.dictionaries(st.text(max_size=3), st.integers(), max_size=2))


def _keys(cls):
    import dataclasses

    return sorted(f.name for f in dataclasses.fields(cls))


@st.composite
def _config_sections(draw):
    algo = draw(st.sampled_from(sorted(ALGORITHMS)))
    env = draw(st.sampled_from(["point_mass", "racing", "cartpole_swingup"]))
    env_keys = _keys(resolve(ENVS[env].config)) + ["fixed_rate_hz"]
    keys = {"algo": _keys(ALGORITHMS[algo].config_cls) + ["psy"], "train": _keys(TC) + ["stepz"], "env": env_keys + ["x"]}
    sections = {}
    for name in draw(st.lists(st.sampled_from(SECTIONS + ("extra",)), unique=True, max_size=4)):
        if draw(st.integers(0, 9)) == 0:
            sections[name] = draw(_VALUES)  # not an object
        else:
            ks = draw(st.lists(st.sampled_from(keys.get(name, ["k"])), unique=True, max_size=4))
            sections[name] = {k: draw(_VALUES) for k in ks}
    return algo, env, sections


@settings(max_examples=400, deadline=None, suppress_health_check=[HealthCheck.too_slow])
@given(_config_sections())
def test_config_space_fuzz_valid_or_value_error_naming_a_field(case):
    algo, env, sections = case
    try:
        rc = RunConfig.build(algo, env, sections)
    except ValueError as exc:
        named = set(sections) | {k for s in sections.values() if isinstance(s, dict) for k in s}
        msg = str(exc)
        assert "\n" not in msg and any(str(n) in msg for n in named), msg
        return
    # valid: every field has exactly its declared type
    import typing

    for cfg in (rc.algo, rc.train):
        hints = typing.get_type_hints(type(cfg))
        for name, value in cfg.to_dict().items():
            tp = hints[name]
            if tp is int:
                assert type(value) is int
            elif tp is bool:
                assert type(value) is bool
            elif tp is float:
                assert type(value) is float
    assert RunConfig.from_dict(json.loads(dumps_json(rc.to_dict()))) == rc  # strict-JSON round trip


# -- environments -------------------------------------------------------------------------------------------

@pytest.mark.parametrize("env_id", ["lyap_rl/Racing-v0", "lyap_rl/ElasticPointMass-v0"])
def test_step_after_the_end_needs_reset_and_bad_shapes_are_refused(env_id):
    import gymnasium as gym

    env = gym.make(env_id).unwrapped
    with pytest.raises(RuntimeError, match="reset"):
        env.step(env.action_space.sample())
    env.reset(seed=0)
    n = env.action_space.shape[0]
    for bad in (np.zeros((2, 4)), np.float64(0.3), np.zeros(n + 1)):
        with pytest.raises(ValueError, match="shape"):
            env.step(bad)
    done = False
    while not done:  # brake and wait: the episode ends (no progress, or the time limit)
        a = np.full(n, -1.0)
        _, _, term, trunc, _ = env.step(a)
        done = term or trunc
    with pytest.raises(RuntimeError, match="reset"):
        env.step(a)
    env.reset(seed=1)
    env.step(a)
    env.close()
    env.close()  # idempotent


def test_requested_duration_is_reported_before_clipping():
    env = make_env("racing")
    env.reset(seed=0)
    _, _, _, _, info = env.step(np.array([0.0, -1.0, 0.0, 0.9]))
    assert info["requested_duration"] == 0.9 and info["duration"] == pytest.approx(0.2)
    env.close()
    import gymnasium as gym

    genv = gym.make("lyap_rl/Racing-v0")
    genv.reset(seed=0)
    _, _, _, _, info = genv.step(np.array([0.0, -1.0, 0.0, 3.0], np.float32))  # normalised 3 -> beyond D_max
    assert info["requested_duration"] == pytest.approx(1 / 30 + (0.2 - 1 / 30) * 2.0)
    assert info["duration"] == pytest.approx(0.2)
    genv.close()


def test_gym_close_frees_the_physics():
    import gymnasium as gym

    env = gym.make("lyap_rl/Racing-v0")
    env.reset(seed=0)
    physics = env.unwrapped.env.physics
    env.close()
    with pytest.raises(Exception):
        physics.model.nq  # freed


# -- architecture: one registry, a core without MuJoCo ---------------------------------------------------



def test_core_trains_the_point_mass_without_mujoco(tmp_path):
    code = f"""
import sys
for m in ("mujoco", "dm_control", "dm_env"):
    sys.modules[m] = None  # any import of these now fails
from lyap_rl import MOSEACConfig, Trainer, TrainConfig
import lyap_rl.envs
r = Trainer("moseac", "point_mass", {str(tmp_path / 'r')!r}, MOSEACConfig(hidden=(8,), batch_size=16, k_init=20),
            TrainConfig(steps=120, eval_every=0, eval_episodes=1, progress=False)).run()
assert r.decisions == 120
print("ok")
"""
    r = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True)
    assert r.returncode == 0 and r.stdout.strip() == "ok", r.stderr


def test_atomic_writes_get_ordinary_permissions(tmp_path):
    import stat

    atomic_write_text(tmp_path / "a.txt", "x")
    (tmp_path / "b.txt").write_text("x")  # what open() gives under this umask
    assert stat.S_IMODE((tmp_path / "a.txt").stat().st_mode) == stat.S_IMODE((tmp_path / "b.txt").stat().st_mode)
