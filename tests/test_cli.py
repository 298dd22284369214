"""lyap_rl.cli: the commands end to end on tiny runs, and bad input as one line with exit code 2."""

import json

import numpy as np
import pytest
import torch

from cli_helpers import cfg_file as _cfg_file, cli as _cli, strict_json as _strict_json, train_tiny as _train_tiny
from lyap_rl.cli import main


# -- one-line errors (exit code 2, naming the file or field) ----------------------------------------

@pytest.mark.parametrize("section, expect", [
    ({"train": {"stepz": 5}}, "stepz"),
    ({"env": {"time_limt": 5}}, "time_limt"),
    ({"algo": None}, "algo"),
    ({"train": [1, 2]}, "train"),
    ({"env": {"fixed_rate_hz": 20}}, "fixed_rate_hz"),
    ({"algo": {"batch_size": True}}, "batch_size"),
    ({"algo": {"batch_size": 32.5}}, "batch_size"),
    ({"algo": {"hidden": "64"}}, "hidden"),
    ({"algo": {"relabel": "false"}}, "relabel"),
    ({"algo": {"k_init": False}}, "k_init"),
    ({"train": {"steps": True}}, "steps"),
    ({"train": {"steps": 40.5}}, "steps"),
    ({"bogus": {}}, "bogus"),
])
def test_bad_config_file_is_one_line_naming_the_field(tmp_path, capsys, section, expect):
    rc, err = _cli(capsys, "train", "--env", "point_mass", "--config", _cfg_file(tmp_path, section), "--out",
                   tmp_path / "r")
    assert rc == 2 and expect in err and len(err.splitlines()) == 1, err
    assert not (tmp_path / "r").exists()  # refused before anything started


def test_racing_pixels_must_be_a_bool(tmp_path, capsys):
    rc, err = _cli(capsys, "train", "--config", _cfg_file(tmp_path, {"env": {"pixels": "no"}}), "--out", tmp_path / "r")
    assert rc == 2 and "pixels" in err


def test_config_file_problems_name_the_file(tmp_path, capsys):
    rc, err = _cli(capsys, "train", "--env", "point_mass", "--config", tmp_path / "missing.json")
    assert rc == 2 and "missing.json" in err
    bad = tmp_path / "bad.json"
    bad.write_text('{"algo": {"psi": 0.1,}}')
    rc, err = _cli(capsys, "train", "--env", "point_mass", "--config", bad)
    assert rc == 2 and "bad.json" in err and "JSON" in err


def test_missing_run_folders_and_checkpoints(tmp_path, capsys):
    for argv in (["evaluate", tmp_path / "nope"], ["train", "--resume", tmp_path / "nope"],
                 ["compare", tmp_path / "nope", tmp_path / "nope2"]):
        rc, err = _cli(capsys, *argv)
        assert rc == 2 and "nope" in err and len(err.splitlines()) == 1, (argv, err)
    run = _train_tiny(tmp_path)
    (run / "checkpoint.pt").write_bytes((run / "checkpoint.pt").read_bytes()[:1000])  # truncated
    rc, err = _cli(capsys, "evaluate", run)
    assert rc == 2 and "checkpoint.pt" in err and "unreadable" in err
    (run / "checkpoint.pt").unlink()
    rc, err = _cli(capsys, "evaluate", run)
    assert rc == 2 and "checkpoint.pt" in err
    (run / "best_checkpoint.pt").unlink()
    rc, err = _cli(capsys, "evaluate", run, "--best")
    assert rc == 2 and "best_checkpoint.pt" in err


def test_out_must_not_be_a_file_and_existing_runs_are_refused(tmp_path, capsys):
    f = tmp_path / "file"
    f.write_text("x")
    rc, err = _cli(capsys, "train", "--env", "point_mass", "--out", f)
    assert rc == 2 and "file" in err
    run = _train_tiny(tmp_path)
    metrics = (run / "metrics.csv").read_text()
    rc, err = _cli(capsys, "train", "--algo", "seac", "--env", "point_mass", "--out", run, "--steps", 100)
    assert rc == 2 and "--overwrite" in err
    assert (run / "metrics.csv").read_text() == metrics  # nothing was touched
    assert json.loads((run / "config.json").read_text())["algo_name"] == "moseac"
    rc, _ = _cli(capsys, "train", "--algo", "seac", "--env", "point_mass", "--out", run, "--steps", 100,
                 "--config", _cfg_file(tmp_path), "--overwrite", "--eval-episodes", 0, "--no-progress")
    assert rc == 0 and json.loads((run / "config.json").read_text())["algo_name"] == "seac"


def test_resume_refuses_ignored_flags_and_shrinking_budgets(tmp_path, capsys):
    run = _train_tiny(tmp_path, steps=300)
    config = (run / "config.json").read_text()
    evals = (run / "eval_metrics.csv").read_text()
    for flag in (["--algo", "seac"], ["--env", "point_mass"], ["--seed", 3], ["--config", _cfg_file(tmp_path)],
                 ["--out", tmp_path / "x"], ["--overwrite"]):
        rc, err = _cli(capsys, "train", "--resume", run, *flag)
        assert rc == 2 and "--resume" in err, (flag, err)
    for steps in (100, 300):
        rc, err = _cli(capsys, "train", "--resume", run, "--steps", steps)
        assert rc == 2 and "300" in err, err
    rc, err = _cli(capsys, "train", "--resume", run)  # finished, no new budget
    assert rc == 2 and "--steps" in err
    assert (run / "config.json").read_text() == config and (run / "eval_metrics.csv").read_text() == evals


def test_bad_numbers_on_the_command_line(tmp_path, capsys):
    with pytest.raises(SystemExit) as e:
        main(["train", "--env", "point_mass", "--eval-episodes", "-3"])
    assert e.value.code == 2 and "eval-episodes" in capsys.readouterr().err
    rc, err = _cli(capsys, "verify", "--only", "claim99", "--out", tmp_path / "v")
    assert rc == 2 and "claim99" in err


# -- the commands end to end ----------------------------------------------------------------------

def test_cli_train_and_evaluate_smoke(tmp_path, capsys):
    cfg = tmp_path / "cfg.json"
    cfg.write_text(json.dumps({"algo": {"hidden": [16, 16], "batch_size": 32, "k_init": 50},
                               "train": {"eval_every": 0, "eval_episodes": 1}}))
    out = tmp_path / "run"
    rc = main(["train", "--algo", "seac", "--env", "point_mass", "--steps", "200", "--seed", "1", "--out", str(out),
               "--config", str(cfg), "--eval-episodes", "2", "--no-progress"])
    assert rc == 0
    for name in ("config.json", "metrics.csv", "checkpoint.pt", "curves.png", "eval.json"):
        assert (out / name).exists(), name
    ev = json.loads((out / "eval.json").read_text())
    assert len(ev["episodes"]) == 2 and {"ret", "energy", "sim_time", "success"} <= set(ev["episodes"][0])
    assert main(["evaluate", str(out), "--episodes", "1"]) == 0
    assert "energy" in capsys.readouterr().out
    assert (out / "best_checkpoint.pt").exists()
    assert main(["evaluate", str(out), "--episodes", "1", "--best"]) == 0
    best_at = torch.load(out / "best_checkpoint.pt", weights_only=True)["decision"]
    assert json.loads((out / "eval_best.json").read_text())["policy"] == (f"best policy (evaluated best at decision "
                                                                         f"{best_at})")
    cmp_out = tmp_path / "cmp.json"
    assert main(["compare", str(out), str(out), "--episodes", "3", "--out", str(cmp_out)]) == 0
    cmp = json.loads(cmp_out.read_text())
    assert cmp["reference"] == str(out) and cmp["episodes"] == 3


def test_cli_bad_config_is_a_clear_error(tmp_path, capsys):
    cfg = tmp_path / "cfg.json"
    cfg.write_text(json.dumps({"algo": {"psi": -1}}))
    assert main(["train", "--env", "point_mass", "--steps", "10", "--config", str(cfg), "--out", str(tmp_path / "r")]) == 2
    assert "psi" in capsys.readouterr().err


def test_cli_resume_extends_a_run(tmp_path):
    cfg = tmp_path / "cfg.json"
    cfg.write_text(json.dumps({"algo": {"hidden": [16, 16], "batch_size": 32, "k_init": 50},
                               "train": {"eval_every": 0, "eval_episodes": 1, "checkpoint_every": 100}}))
    out = tmp_path / "run"
    assert main(["train", "--env", "point_mass", "--steps", "200", "--out", str(out), "--config", str(cfg),
                 "--eval-episodes", "0", "--no-progress"]) == 0
    assert main(["train", "--resume", str(out), "--steps", "400", "--eval-episodes", "0", "--no-progress"]) == 0
    state = torch.load(out / "checkpoint.pt", weights_only=False)
    assert state["loop"]["decision"] == 400
    assert json.loads((out / "config.json").read_text())["train"]["steps"] == 400


def test_eval_and_compare_json_are_strict(tmp_path):
    run = _train_tiny(tmp_path)
    assert main(["evaluate", str(run), "--episodes", "2"]) == 0
    ev = _strict_json(run / "eval.json")
    assert ev["summary"]["energy_per_success"] is None or ev["summary"]["success_rate"] > 0
    out = tmp_path / "cmp.json"
    assert main(["compare", str(run), str(run), "--episodes", "2", "--out", str(out)]) == 0
    _strict_json(out)


def test_evaluate_video_of_a_policy(tmp_path, capsys):
    import imageio.v2 as imageio

    out = tmp_path / "run"
    cfg = _cfg_file(tmp_path, {"algo": {"hidden": [8], "batch_size": 16, "k_init": 10},
                               "env": {"time_limit": 2.0, "grace_time": 0.5, "no_progress_time": 0.5},
                               "train": {"eval_every": 0, "eval_episodes": 1}})
    assert main(["train", "--steps", "40", "--out", str(out), "--config", str(cfg), "--eval-episodes", "0",
                 "--no-progress"]) == 0
    gif = tmp_path / "lap.gif"
    assert main(["evaluate", str(out), "--episodes", "1", "--video", str(gif)]) == 0
    frames = imageio.mimread(gif)
    printed = capsys.readouterr().out
    n = int(printed.split("video of episode 0: ")[1].split(" decisions")[0])
    assert len(frames) == n and frames[0].shape[:2] == (240, 320)
    # the video drives the evaluation's episode 0: the same start, so the same decisions
    assert n == json.loads((out / "eval.json").read_text())["episodes"][0]["energy"]
    assert np.abs(frames[0][2:14, 2:60].astype(int) - 0).max() > 100  # the caption (yellow on black) is drawn


def test_the_cli_refuses_bad_envs_with_exit_2(tmp_path, capsys):
    for env in ("gym:NoSuchEnv-v0", "dmc:finger-spiin", "nope"):
        assert main(["train", "--env", env, "--steps", "10", "--out", str(tmp_path / "r"), "--no-progress"]) == 2
        err = capsys.readouterr().err.strip()
        assert err.count("\n") == 0 and "env" in err
    assert not (tmp_path / "r").exists()  # refused before anything was written
