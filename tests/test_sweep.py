"""lyap-rl sweep and report: validation, Ray and serial backends, skip/resume, failures, aggregates."""

import csv
import math
import json
from pathlib import Path

import numpy as np
import pytest

from lyap_rl.cli import main
from lyap_rl.report import build_report, interval_estimates, iqm, probability_of_improvement, update_readme, \
    write_report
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
    import lyap_rl.sweep as sw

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

def test_iqm_by_hand():
    # 8 values: the middle 50% are the 3rd..6th smallest
    x = np.array([100.0, 1.0, 7.0, 3.0, 5.0, 4.0, -50.0, 6.0])
    assert iqm(x) == pytest.approx(np.mean([3.0, 4.0, 5.0, 6.0]))
    # 5 values: trim 25% = 1.25 values each side -> scipy.stats.trim_mean drops 1 each side
    assert iqm(np.array([0.0, 1.0, 2.0, 3.0, 10.0])) == pytest.approx(2.0)


def test_bootstrap_interval_against_numpy():
    rng = np.random.default_rng(0)
    x = rng.normal(size=10)
    est = interval_estimates({"a": x}, seed=1, reps=20_000)["a"]
    # independent percentile bootstrap of the IQM (resample the 10 runs with replacement)
    from scipy import stats

    boots = np.array([stats.trim_mean(rng.choice(x, size=10, replace=True), 0.25) for _ in range(20_000)])
    lo, hi = np.percentile(boots, [2.5, 97.5])
    assert est["iqm"] == pytest.approx(stats.trim_mean(x, 0.25))
    assert est["iqm_ci"][0] == pytest.approx(lo, abs=0.05) and est["iqm_ci"][1] == pytest.approx(hi, abs=0.05)
    assert est["median"] == pytest.approx(np.median(x))


def test_bootstrap_interval_follows_its_seed_alone():
    # rliable's stratified bootstrap resamples with numpy's global generator; the interval must not depend on
    # that generator's state, and computing it must leave that state as it found it
    x = {"a": np.array([29.9, 30.8, 28.9, 30.5, 29.2]), "b": np.array([27.0, 28.4, 28.1, 26.8])}
    seen = set()
    for outer in range(5):
        np.random.seed(outer)
        before = np.random.get_state()[1].copy()
        est = interval_estimates(x, seed=3, reps=500)
        assert np.array_equal(np.random.get_state()[1], before)
        seen.add(tuple(est["a"]["iqm_ci"] + est["b"]["iqm_ci"] + est["a"]["median_ci"]))
    assert len(seen) == 1
    # and another seed gives another resampling (500 resamples of 5 values: the bounds move)
    other = interval_estimates(x, seed=4, reps=500)
    assert tuple(other["a"]["iqm_ci"] + other["b"]["iqm_ci"] + other["a"]["median_ci"]) not in seen


def test_probability_of_improvement_by_hand():
    x, y = np.array([1.0, 2.0, 3.0]), np.array([2.0, 2.0, 0.0])
    # wins x_i > y_j: 1 > 0; 2 > 0; 3 > 2, 2, 0 -> 5; ties: 2 = 2 twice -> (5 + 2 / 2) / 9
    assert probability_of_improvement(x, y) == pytest.approx(6 / 9)
    # lower is better: x_i < y_j: 1 < 2 twice -> 2 wins, the same 2 ties -> (2 + 1) / 9
    assert probability_of_improvement(x, y, lower_is_better=True) == pytest.approx(3 / 9)


def test_readme_block_is_filled_from_the_summary(tmp_path):
    summary = {"envs": {"racing": {"methods": {"moseac": {
        "seeds": [0, 1], "first_success_train": [10.0, 20.0], "first_success_eval": [15.0, 25.0],
        **{w: {m: {"iqm": 1.0, "iqm_ci": [0.5, 1.5], "n": 2} for m in
               ("success_rate", "energy_per_success", "time_per_success", "mean_return")} for w in ("final", "best")}}},
        "probability_of_improvement": {}, "episodes": {}}}, "missing": []}
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    readme = tmp_path / "README.md"
    readme.write_text("intro\n<!-- sweep-table:begin -->\nold\n<!-- sweep-table:end -->\nafter\n")
    update_readme(tmp_path / "summary.json", readme)
    text = readme.read_text()
    assert "old" not in text and "| moseac | 2 | final | 1.00 [0.50, 1.50] (n=2)" in text
    assert "time to finish" not in text  # a summary without the failure-aware figures gets no such columns
    assert text.startswith("intro\n") and text.endswith("after\n")
    from lyap_rl.report import headline_table

    summary["envs"]["racing"]["lap_time_limit"] = {"t_star": 20.0, "best_lap_over_t_star": {"moseac": 1.0 / 20.0}}
    table = headline_table(summary)
    assert "| lap-time limit T* (car model, casadi) | - | standing start | - | - | 20.00 | - |" in table
    assert "1.00 [0.50, 1.50] (n=2) = 0.05 T*" in table
    # the stability table into a second block, with a snapshot budget column
    m = summary["envs"]["racing"]["methods"]["moseac"]
    m["stability"] = {"final_success_seeds": 1, "seeds": 2, "stays_lapped": 0.75, "final_over_best_time": 1.04,
                      "value_ratio": 0.25}
    m["collapses"] = [2, 1]
    m["snapshots"] = {"40000": {"final_success_seeds": 2, "seeds": 2, "stays_lapped_from": 0.9}}
    (tmp_path / "summary.json").write_text(json.dumps(summary))
    readme.write_text("<!-- stab:begin -->\n<!-- stab:end -->\n")
    update_readme(tmp_path / "summary.json", readme, block="stab", table="stability")
    text = readme.read_text()
    assert "at 40,000: laps >= 90%" in text and "stays lapped from 40,000" in text
    # a summary from before the Wilson intervals and the lap rate after the first lap: plain cells, no new column
    assert ("| moseac | 2 | 1.00 [0.50, 1.50] (n=2) | 1.00 [0.50, 1.50] (n=2) | 1 of 2 | 2 of 2 | 0.75 | 0.90 | 3 "
            "| 1.040 | 0.25 |") in text
    with pytest.raises(ValueError, match="no <!-- other:begin -->"):
        update_readme(tmp_path / "summary.json", readme, block="other")


def test_failure_points_count_where_failed_final_episodes_ended():
    from lyap_rl.report import RunRecord, failure_points

    def run(seed, *episodes):
        final = {"episodes": [{"success": ok, "progress": p} for ok, p in episodes]}
        return RunRecord(f"r{seed}", "sac", "sac", "racing", seed, [], [], final, None)

    runs = [run(0, (False, 0.389), (True, 1.0), (False, 0.35)),  # 0.35 / 0.05 is 6.999...: still the 0.35 bin
            run(1, (False, 0.384), (False, float("nan")), (False, 0.61)),
            RunRecord("r2", "sac", "sac", "racing", 2, [], [], None, None)]  # a run without its evaluation
    assert failure_points(runs) == {"0.35": 3, "0.60": 1}
    assert list(failure_points(runs, width=0.1)) == ["0.30", "0.60"]
    assert failure_points([run(3, (True, 1.0))]) == {}


def test_stability_figures_by_hand():
    from lyap_rl.report import RunRecord, stability, stays_lapped

    rows = lambda *rates: [{"success_rate": str(x)} for x in rates]  # noqa: E731
    assert stays_lapped(rows(0, 0, 0.33, 1, 1, 0.67, 1)) == pytest.approx(3 / 4)  # after the first lap: 1,1,.67,1
    assert math.isnan(stays_lapped(rows(0, 0))) and math.isnan(stays_lapped(rows(0, 1)))
    timed = [{"decision": str(2500 * (i + 1)), "success_rate": str(x)} for i, x in enumerate((0, 1, 0, 1, 0.67, 1))]
    assert stays_lapped(timed, start=10_000) == pytest.approx(2 / 3)  # decisions 10k, 12.5k, 15k: 1, .67, 1
    assert stays_lapped(timed, start=5_000) == pytest.approx(2 / 4)  # the first lap (5k) itself is not counted
    assert math.isnan(stays_lapped(timed, start=20_000))
    runs = [RunRecord(f"r{i}", "moseac", "moseac", "racing", i, [], rows(*ev), {"summary": {"success_rate": fin}}, None)
            for i, (fin, ev) in enumerate([(1.0, (0, 1, 1)), (0.9, (1, 0)), (0.0, (0, 0))])]
    st_ = stability(runs)
    assert st_["final_success_seeds"] == 2 and st_["seeds"] == 3 and st_["stays_lapped"] == pytest.approx(0.5)
    assert st_["value_ratio"] is None  # logs without the critic columns
    # per-episode lap rate after the first lap: 1 (run 0), 0 (run 1), never lapped counted 0 (run 2)
    assert st_["lap_rate_after_first_lap"]["mean"] == pytest.approx(1 / 3) and st_["lap_rate_after_first_lap"]["n"] == 3
    assert st_["never_lapped_in_training"] == 1 and st_["stays_lapped_seeds"] == 2
    lo, hi = st_["final_success_wilson"]  # 2 of 3, by the Wilson formula
    z = 1.959963984540054
    c, h = (2 / 3 + z * z / 6) / (1 + z * z / 3), z / (1 + z * z / 3) * math.sqrt(2 / 9 / 3 + z * z / 36)
    assert (lo, hi) == (pytest.approx(c - h), pytest.approx(c + h))
    # value ratios 0.5, 2.0 and NaN (G <= 0): the median of the two that exist
    logs = [[{"decision": "10", "q_start": str(q), "discounted_return": str(g)}] for q, g in [(1, 2), (4, 2), (1, 0)]]
    for r, m in zip(runs, logs):
        r.metrics = m
    st_ = stability(runs)
    assert st_["value_ratio"] == pytest.approx(1.25) and st_["value_ratio_per_seed"] == pytest.approx([0.5, 2.0])


def test_paired_with_actor_counts_both_from_the_later_first_lap():
    from lyap_rl.report import RunRecord, paired_with_actor

    def rec(seed, *rates):
        rows = [{"decision": str(2500 * (i + 1)), "success_rate": str(x)} for i, x in enumerate(rates)]
        return RunRecord(f"r{seed}", "m", "sac", "racing", seed, [], rows, None, None)

    # seed 0: the actor laps first at 2.5k, the average at 5k, so both count from 7.5k on: 1, 1, .67 / 1, .67, .67
    # seed 1: neither laps (left out); seed 2: both from 2.5k: 1, 1 / 0, 1
    avg = [rec(0, 0, 1, 1, 1, 0.67), rec(1, 0, 0), rec(2, 1, 1, 1)]
    act = [rec(0, 1, 0.33, 1, 0.67, 0.67), rec(1, 0, 0), rec(2, 1, 0, 1)]
    p = paired_with_actor(avg, act)
    assert p["seeds"] == [0, 2] and p["start"] == [5000, 2500]
    assert p["stays_lapped_average"] == pytest.approx([2 / 3, 1.0]) and p["stays_lapped_actor"] == pytest.approx([1 / 3, 0.5])
    assert p["mean_average"] == pytest.approx(5 / 6) and p["mean_actor"] == pytest.approx(5 / 12)
    assert paired_with_actor(avg, []) is None
    from lyap_rl.report import paired_table

    summary = {"envs": {"racing": {"methods": {"m": {"paired_with_actor": p}, "m~actor": {}}}}}
    assert paired_table(summary).splitlines()[2] == "| m | 2 | 0.83 | 0.42 | 0: 0.67 / 0.33, 2: 1.00 / 0.50 |"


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


def test_snapshot_table_by_hand():
    """Per budget: seeds whose snapshot laps >= 90%, the IQM of the snapshot lap rates, and stays lapped from
    that budget on (mean over seeds)."""
    from lyap_rl.report import RunRecord, snapshot_table

    def ev(*rates):
        return [{"decision": str(10_000 * (i + 1)), "success_rate": str(x)} for i, x in enumerate(rates)]

    def snap(rate):
        return {"summary": {"success_rate": rate, "energy_per_success": 100.0, "time_per_success": 30.0}}

    runs = [RunRecord("a", "m", "moseac", "racing", 0, [], ev(0, 1, 0.67, 1, 1, 1), None, None, {40_000: snap(1.0)}),
            RunRecord("b", "m", "moseac", "racing", 1, [], ev(1, 1, 1, 0.33, 0, 1), None, None, {40_000: snap(0.8)}),
            RunRecord("c", "m", "moseac", "racing", 2, [], ev(0, 0, 0, 0, 0, 0), None, None, {40_000: snap(0.0)})]
    t = snapshot_table(runs)[40_000]
    assert t["final_success_seeds"] == 1 and t["seeds"] == 3
    # from 40k: seed 0 laps at 40k, 50k, 60k (1.0); seed 1 at 60k only of 40k-60k (1/3); seed 2 never lapped
    assert t["stays_lapped_from"] == pytest.approx((1.0 + 1 / 3) / 2)
    assert t["stays_lapped_from_per_seed"] == pytest.approx([1.0, 1 / 3])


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
    write_report(rep, figures=False)
    assert "seac@avg~actor" in (tmp_path / "c/report.md").read_text()
    # eval_actor only adds evaluations: the same sweep without it finds the run done
    without = SweepConfig.from_dict({**TINY, "algos": {"seac@avg": avg}, "seeds": [0],
                                     "train": {**TINY["train"], "snapshots": [200]}})
    assert run_sweep(without, tmp_path / "b", backend="serial", echo=None).status == {"seac@avg-point_mass-s0": "skipped"}
