"""lyap-rl sweep: validation, Ray and serial backends, skip/resume, failures, the report of a sweep folder."""

import csv
import json
from pathlib import Path

import pytest

from lyap_rl.cli import main
from lyap_rl.report import build_report, write_report
from lyap_rl.sweep import SweepConfig, run_sweep

NET = {"hidden": [16, 16], "batch_size": 32, "k_init": 50}
TINY = {"algos": {"moseac": NET, "seac": NET}, "envs": ["point_mass"], "seeds": [0, 1],
        "train": {"steps": 300, "eval_every": 100, "eval_episodes": 1, "checkpoint_every": 100},
        "evaluation": {"final_episodes": 3, "best_episodes": 4, "seed": 7}}


def _rows(path):
    with open(path) as f:
        return [{k: v for k, v in r.items() if k not in ("decisions_per_s", "wall_time")} for r in csv.DictReader(f)]


def _strict(path):
    def refuse(c):
        raise AssertionError(f"bare {c} in {path}")

    return json.loads(Path(path).read_text(), parse_constant=refuse)


@pytest.mark.parametrize("patch, name", [
    ({"algos": {"moseacc": {}}}, "moseacc"),
    ({"envs": ["mars"]}, "mars"),
    ({"seeds": []}, "seeds"),
    ({"seeds": [0, True]}, "seeds"),
    ({"seeds": [1, 1]}, "seeds"),
    ({"bogus": 1}, "bogus"),
    ({"train": {"steps": 40.5}}, "steps"),
    ({"train": {"seed": 3}}, "train.seed"),
    ({"algos": {"moseac": {"hidden": "64"}}}, "hidden"),
    ({"algos": {"moseac": {"psy": 1}}}, "psy"),
    ({"envs": {"point_mass": {"time_limt": 3}}}, "time_limt"),
    ({"evaluation": {"best_episodes": 1}}, "best_episodes"),
    ({"algos": []}, "algos"),
    ({"algos": {"moseac@a/b": {}}}, "moseac@a/b"),
    ({"preset": "papr"}, "preset"),
    ({"algos": {"mosea@x": {}}}, "mosea"),
    ({"algos": {"moseac@lr": {"actor_lr": -1}}}, "actor_lr"),
])
def test_bad_sweep_configs_are_refused_naming_the_field(patch, name, tmp_path, capsys):
    with pytest.raises(ValueError, match=name):
        SweepConfig.from_dict({**TINY, **patch})
    p = tmp_path / "s.json"
    p.write_text(json.dumps({**TINY, **patch}))
    assert main(["sweep", str(p), "--out", str(tmp_path / "o"), "--backend", "serial"]) == 2
    err = capsys.readouterr().err.strip()
    assert name in err and len(err.splitlines()) == 1
    assert not (tmp_path / "o").exists()


def test_toml_config(tmp_path):
    p = tmp_path / "s.toml"
    p.write_text('envs = ["point_mass"]\nseeds = [3]\n[algos.sac]\nhidden = [8]\n[train]\nsteps = 50\n')
    cfg = SweepConfig.load(p)
    (run,) = cfg.runs()
    assert run.name == "sac-point_mass-s3" and run.config.algo.hidden == (8,) and run.config.train.steps == 50


@pytest.mark.slow
def test_ray_sweep_runs_in_parallel_skips_finished_runs_and_reports(tmp_path):
    cfg = SweepConfig.from_dict(TINY)
    res = run_sweep(cfg, tmp_path, backend="ray", cpus=2, poll_seconds=5, echo=None)
    assert res.status == {n: "trained" for n in ("moseac-point_mass-s0", "moseac-point_mass-s1",
                                                 "seac-point_mass-s0", "seac-point_mass-s1")}
    spans = sorted(res.spans.values())
    assert any(b[0] < a[1] for a, b in zip(spans, spans[1:]))  # two runs were in flight at once
    mtimes = {p: p.stat().st_mtime for p in tmp_path.glob("runs/*/checkpoint.pt")}
    again = run_sweep(cfg, tmp_path, backend="ray", cpus=2, poll_seconds=5, echo=None)
    assert set(again.status.values()) == {"skipped"}
    assert {p: p.stat().st_mtime for p in tmp_path.glob("runs/*/checkpoint.pt")} == mtimes
    path = write_report(build_report(tmp_path), figures=True)
    s = _strict(tmp_path / "summary.json")
    assert set(s["envs"]["point_mass"]["methods"]) == {"moseac", "seac"}
    assert "moseac>seac" in s["envs"]["point_mass"]["probability_of_improvement"]
    for f in s["figures"]["point_mass"]:
        assert (tmp_path / f).stat().st_size > 1000
    assert "## point_mass" in path.read_text()


def test_serial_sweep_resumes_an_interrupted_run_and_reports_a_failing_one(tmp_path, monkeypatch):
    cfg = SweepConfig.from_dict({**TINY, "algos": {"moseac": NET}})
    # reference: the same sweep, uninterrupted
    run_sweep(cfg, tmp_path / "ref", backend="serial", echo=None)
    # interrupt seed 0 of a second sweep in its first training
    from lyap_rl.algos.agent import Agent

    calls, orig = {"n": 0}, Agent.update

    def crash(self):
        calls["n"] += 1
        if calls["n"] == 120:
            raise KeyboardInterrupt
        return orig(self)

    monkeypatch.setattr(Agent, "update", crash)
    with pytest.raises(KeyboardInterrupt):
        run_sweep(cfg, tmp_path / "cut", backend="serial", echo=None)
    monkeypatch.undo()
    res = run_sweep(cfg, tmp_path / "cut", backend="serial", echo=None)
    assert res.status["moseac-point_mass-s0"] == "trained"
    for name in ("moseac-point_mass-s0", "moseac-point_mass-s1"):
        for f in ("metrics.csv", "eval_metrics.csv"):
            assert _rows(tmp_path / "ref/runs" / name / f) == _rows(tmp_path / "cut/runs" / name / f)
        a = _strict(tmp_path / "ref/runs" / name / "sweep_eval.json")
        b = _strict(tmp_path / "cut/runs" / name / "sweep_eval.json")
        assert a == b

    # a run that raises: reported with its log, the others go on, the report marks it missing
    import lyap_rl.sweep.worker as sw

    real = sw._run_one

    def failing(run_dir, rc, plan):
        if rc.train.seed == 1:
            raise RuntimeError("planted failure")
        return real(run_dir, rc, plan)

    monkeypatch.setattr(sw, "_run_one", failing)
    bad = run_sweep(cfg, tmp_path / "bad", backend="serial", echo=None)
    assert bad.status == {"moseac-point_mass-s0": "trained", "moseac-point_mass-s1": "failed"}
    assert "planted failure" in bad.logs["moseac-point_mass-s1"].read_text()
    assert build_report(tmp_path / "bad").missing == ["moseac-point_mass-s1"]


def test_changed_config_for_an_existing_run_folder_is_an_error(tmp_path):
    cfg = SweepConfig.from_dict({**TINY, "algos": {"sac": NET}, "seeds": [0],
                                 "train": {**TINY["train"], "steps": 150}})
    run_sweep(cfg, tmp_path, backend="serial", echo=None)
    changed = SweepConfig.from_dict({**TINY, "algos": {"sac": {**NET, "actor_lr": 1e-4}}, "seeds": [0],
                                     "train": {**TINY["train"], "steps": 150}})
    with pytest.raises(ValueError, match="actor_lr"):
        run_sweep(changed, tmp_path, backend="serial", echo=None)


# -- aggregates against independent computations ----------------------------------------------------------



def test_variants_of_one_algorithm_are_methods_of_their_own(tmp_path):
    """``ALGO@LABEL`` trains ALGO with the variant's overrides; the report groups and compares by method."""
    cfg = SweepConfig.from_dict({**TINY, "algos": {"seac": NET, "seac@lr": {**NET, "actor_lr": 1e-4}}, "seeds": [0],
                                 "train": {**TINY["train"], "snapshots": [200]}})
    specs = {sp.name: sp for sp in cfg.runs()}
    assert set(specs) == {"seac-point_mass-s0", "seac@lr-point_mass-s0"}
    assert specs["seac@lr-point_mass-s0"].algo == "seac"
    assert specs["seac@lr-point_mass-s0"].config.algo.actor_lr == 1e-4
    assert specs["seac-point_mass-s0"].config.algo.actor_lr != 1e-4
    run_sweep(cfg, tmp_path, backend="serial", echo=None)
    saved = json.loads((tmp_path / "runs/seac@lr-point_mass-s0/config.json").read_text())
    assert saved["algo_name"] == "seac" and saved["algo"]["actor_lr"] == 1e-4
    summary = build_report(tmp_path, reference="seac").summary
    env = summary["envs"]["point_mass"]
    assert set(env["methods"]) == {"seac", "seac@lr"}
    assert summary["reference"] == "seac" and set(env["probability_of_improvement"]) == {"seac>seac@lr"}
    # the snapshot at 200 decisions is evaluated like a final policy and reported per budget
    ev = json.loads((tmp_path / "runs/seac-point_mass-s0/sweep_eval.json").read_text())
    assert len(ev["snapshots"]["200"]["episodes"]) == TINY["evaluation"]["final_episodes"]
    snap = env["methods"]["seac"]["snapshots"]["200"]
    assert snap["seeds"] == 1 and snap["success_rate"]["per_seed"] == [ev["snapshots"]["200"]["summary"]["success_rate"]]
    write_report(build_report(tmp_path, reference="seac"), figures=False)
    assert "| 200 | seac |" in (tmp_path / "report.md").read_text()
    # without sweep.json the method is read back from the folder name
    (tmp_path / "sweep.json").unlink()
    assert {r.method for r in build_report(tmp_path, limit=False).runs} == {"seac", "seac@lr"}
    # a variant's runs in a second sweep folder join the first's defaults in one report written elsewhere
    import shutil

    (tmp_path / "b/runs").mkdir(parents=True)
    shutil.move(tmp_path / "runs/seac@lr-point_mass-s0", tmp_path / "b/runs/seac@lr-point_mass-s0")
    both = build_report(tmp_path / "c", reference="seac", include=[tmp_path, tmp_path / "b"])
    assert {r.method for r in both.runs} == {"seac", "seac@lr"} and both.summary["seeds"] == [0]
    assert both.summary["sources"] == [str(tmp_path), str(tmp_path / "b")]
    # each run remembers its own folder (the duration maps load its best checkpoint from there)
    assert {r.method: r.folder for r in both.runs} == {"seac": tmp_path / "runs/seac-point_mass-s0",
                                                       "seac@lr": tmp_path / "b/runs/seac@lr-point_mass-s0"}
    write_report(both, figures=False)
    assert "Runs from the sweep folders" in (tmp_path / "c/report.md").read_text()
    assert build_report(tmp_path / "c", include=[tmp_path], seeds=[1]).runs == []  # no run of seed 1
    assert [r.method for r in build_report(tmp_path / "c", include=[tmp_path, tmp_path / "b"],
                                           methods=["seac@lr"]).runs] == ["seac@lr"]
    with pytest.raises(ValueError, match="seac@lr-point_mass-s0 is in both"):
        build_report(tmp_path / "c", include=[tmp_path / "b", tmp_path / "b"])
    assert main(["report", str(tmp_path / "d"), "--include", str(tmp_path), str(tmp_path / "b"), "--seeds", "0",
                 "--reference", "seac", "--no-figures"]) == 0
    assert set(json.loads((tmp_path / "d/summary.json").read_text())["envs"]["point_mass"]["methods"]) == \
        {"seac", "seac@lr"}
    # --from-summary fills a block from the summary as written: the folder's runs are not read again
    from lyap_rl.report import headline_table, read_summary

    page, written = tmp_path / "page.md", tmp_path / "summary.json"
    page.write_text("intro\n<!-- t:begin -->\nold\n<!-- t:end -->\n")
    before = (written.stat().st_mtime_ns, (tmp_path / "report.md").stat().st_mtime_ns)
    assert main(["report", str(tmp_path), "--from-summary", "--readme", str(page), "--block", "t",
                 "--env", "point_mass"]) == 0
    assert page.read_text() == f"intro\n<!-- t:begin -->\n{headline_table(read_summary(written), 'point_mass')}\n<!-- t:end -->\n"
    assert (written.stat().st_mtime_ns, (tmp_path / "report.md").stat().st_mtime_ns) == before
    assert main(["report", str(tmp_path), "--from-summary", "--seeds", "0", "--readme", str(page)]) == 2
    assert main(["report", str(tmp_path / "b"), "--from-summary", "--markdown"]) == 2  # no summary there
    assert main(["report", str(tmp_path), "--evaluated-only"]) == 2  # says which runs --export copies: needs it


SWEEPS = Path(__file__).resolve().parents[1] / "examples" / "sweeps"


@pytest.mark.parametrize("name", sorted(p.name for p in SWEEPS.glob("*.json")))
def test_the_committed_sweep_configs_validate(name):
    cfg = SweepConfig.load(SWEEPS / name)
    assert len(cfg.runs()) == len(cfg.algos) * len(cfg.envs) * len(cfg.seeds)


def test_runs_are_seed_major():
    """A sweep cut short holds every method on its first seeds: the plan runs seed by seed."""
    cfg = SweepConfig.from_dict({"algos": {"seac": {}, "sac": {}}, "envs": {"point_mass": {}}, "seeds": [3, 1],
                                 "train": {"steps": 100}}, "t")
    assert [r.name for r in cfg.runs()] == ["seac-point_mass-s3", "sac-point_mass-s3",
                                            "seac-point_mass-s1", "sac-point_mass-s1"]


def test_eval_actor_runs_report_the_trained_actor_beside_the_average(tmp_path):
    """An eval_actor run gives two methods: its average and (``~actor``) its trained actor, which is the plain
    run's policy, so the actor's figures equal the plain method's; the average's differ."""
    avg = {**NET, "policy_average_rate": 0.05}
    # one sweep mixes a plain and an averaged method: eval_actor applies to the averaged one only
    mixed = SweepConfig.from_dict({**TINY, "algos": {"seac": NET, "seac@avg": avg}, "seeds": [0],
                                   "train": {**TINY["train"], "snapshots": [200], "eval_actor": True}})
    assert {r.method: r.config.train.eval_actor for r in mixed.runs()} == {"seac": False, "seac@avg": True}
    run_sweep(mixed, tmp_path / "b", backend="serial", echo=None)
    ev_plain = _strict(tmp_path / "b/runs/seac-point_mass-s0/sweep_eval.json")
    ev = _strict(tmp_path / "b/runs/seac@avg-point_mass-s0/sweep_eval.json")
    assert "final_actor" not in ev_plain and not (tmp_path / "b/runs/seac-point_mass-s0/eval_actor_metrics.csv").exists()
    assert ev["final_actor"] == ev_plain["final"] and ev["snapshots_actor"] == ev_plain["snapshots"]
    assert ev["final"] != ev_plain["final"]
    rep = build_report(tmp_path / "c", include=[tmp_path / "b"], reference="seac", limit=False)
    methods = rep.summary["envs"]["point_mass"]["methods"]
    assert set(methods) == {"seac", "seac@avg", "seac@avg~actor"}
    plain, actor = methods["seac"], methods["seac@avg~actor"]
    for key in ("final", "snapshots"):
        assert actor[key] == plain[key]
    assert actor["stability"]["stays_lapped_per_seed"] == plain["stability"]["stays_lapped_per_seed"]
    assert actor["best"]["success_rate"]["per_seed"] == []  # the actor has no best checkpoint of its own
    assert "paired_with_actor" not in actor  # the actor is the second half of its average's pair, not a pair of its own
    write_report(rep, figures=False)
    assert "seac@avg~actor" in (tmp_path / "c/report.md").read_text()
    # eval_actor only adds evaluations: the same sweep without it finds the run done
    without = SweepConfig.from_dict({**TINY, "algos": {"seac@avg": avg}, "seeds": [0],
                                     "train": {**TINY["train"], "snapshots": [200]}})
    assert run_sweep(without, tmp_path / "b", backend="serial", echo=None).status == {"seac@avg-point_mass-s0": "skipped"}


def test_per_env_overrides_reach_each_tasks_runs_only():
    cfg = SweepConfig.from_dict({
        "algos": {"moseac": {"batch_size": 64}, "sac": {"batch_size": 64}}, "envs": ["point_mass", "gym:Pendulum-v1"],
        "seeds": [0, 1], "train": {"steps": 500, "eval_every": 100},
        "per_env": {"gym:Pendulum-v1": {"algos": {"sac": {"fixed_rate_hz": 10.0}}, "train": {"steps": 800}}}}, "t")
    runs = {r.name: r.config for r in cfg.runs()}
    assert runs["sac-gym_Pendulum-v1-s1"].algo.fixed_rate_hz == 10.0 and runs["sac-point_mass-s1"].algo.fixed_rate_hz == 20.0
    assert runs["sac-gym_Pendulum-v1-s0"].algo.batch_size == 64  # the method's own overrides stay underneath
    assert {n: c.train.steps for n, c in runs.items() if "Pendulum" in n} == dict.fromkeys(
        ["moseac-gym_Pendulum-v1-s0", "sac-gym_Pendulum-v1-s0", "moseac-gym_Pendulum-v1-s1", "sac-gym_Pendulum-v1-s1"], 800)
    assert all(c.train.steps == 500 and c.train.eval_every == 100 for n, c in runs.items() if "point_mass" in n)
    assert runs["moseac-gym_Pendulum-v1-s0"].train.eval_every == 100 and runs["moseac-gym_Pendulum-v1-s1"].train.seed == 1


@pytest.mark.parametrize("per_env, name", [
    ({"racing": {}}, "per_env: 'racing' is not one of envs"),
    ({"point_mass": {"algos": {"seac": {}}}}, "per_env.point_mass.algos: 'seac' is not one of algos"),
    ({"point_mass": {"train": {"seed": 3}}}, "per_env.point_mass.train.seed"),
    ({"point_mass": {"env": {}}}, "per_env.point_mass must be an object with algos and/or train"),
    ({"point_mass": {"algos": {"sac": {"fixed_rate_hz": -1}}}}, r"algos.sac on envs.point_mass \(with per_env.point_mass\): .*fixed_rate_hz"),
    ({"point_mass": {"train": {"steps": 0}}}, r"\(with per_env.point_mass\): .*steps"),
    ([1], "per_env must be an object"),
])
def test_bad_per_env_is_refused_naming_the_field(per_env, name):
    with pytest.raises(ValueError, match=name) as exc:
        SweepConfig.from_dict({"algos": ["moseac", "sac"], "envs": ["point_mass"], "seeds": [0],
                               "train": {"steps": 100}, "per_env": per_env}, "t")
    assert "\n" not in str(exc.value)
