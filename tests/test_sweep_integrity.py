"""Sweep and run folders that cannot be silently corrupted: locks, a plan that matches what was run,
broken runs isolated, reports that say which runs they used, leftovers cleaned, validation at the edges."""

from __future__ import annotations

import csv
import json
import os
import signal
import subprocess
import sys
import textwrap
from pathlib import Path

import pytest

from lyap_rl.cli import error_line, main
from lyap_rl.locks import HOLDER_FILE, FolderLockedError, folder_lock, holder
from lyap_rl.report import build_report, inventory, write_report
from lyap_rl.sweep import MAX_RUNS, SweepConfig, run_sweep

NET = {"hidden": [16, 16], "batch_size": 32, "k_init": 50}
ONE = {"algos": {"sac": NET}, "envs": ["point_mass"], "seeds": [0],
       "train": {"steps": 200, "eval_every": 100, "eval_episodes": 1, "checkpoint_every": 100},
       "evaluation": {"final_episodes": 2, "best_episodes": 2, "seed": 7}}
RUN = "sac-point_mass-s0"


def _rows(path):
    with open(path) as f:
        return [{k: v for k, v in r.items() if k not in ("decisions_per_s", "wall_time")} for r in csv.DictReader(f)]


def _holder_process(folder: Path) -> subprocess.Popen:
    """A second process that takes ``folder``'s lock and holds it until its stdin closes."""
    code = textwrap.dedent(f"""
        import sys
        from lyap_rl.locks import folder_lock
        with folder_lock({str(folder)!r}, "test holder"):
            print("locked", flush=True)
            sys.stdin.read()
    """)
    p = subprocess.Popen([sys.executable, "-c", code], stdin=subprocess.PIPE, stdout=subprocess.PIPE, text=True)
    assert p.stdout.readline().strip() == "locked"
    return p


def _write(tmp_path, cfg, name="s.json") -> Path:
    p = tmp_path / name
    p.write_text(json.dumps(cfg))
    return p


# -- 1. locks -------------------------------------------------------------------------------------------

def test_a_second_sweep_on_a_locked_folder_is_refused_naming_the_holder(tmp_path, capsys):
    out = tmp_path / "sweep"
    holder_proc = _holder_process(out)
    try:
        assert main(["sweep", str(_write(tmp_path, ONE)), "--out", str(out), "--backend", "serial"]) == 2
        err = capsys.readouterr().err.strip()
        assert len(err.splitlines()) == 1 and f"PID {holder_proc.pid}" in err and "test holder" in err
        assert not (out / "runs").exists()  # nothing was written
    finally:
        holder_proc.communicate("")
    assert holder(out) is None  # the holder record goes with the lock


def test_two_sweeps_at_once_leave_the_data_of_one(tmp_path):
    cfg = _write(tmp_path, ONE)
    run_sweep(SweepConfig.load(cfg), tmp_path / "ref", backend="serial", echo=None)
    out = tmp_path / "both"
    cmd = [sys.executable, "-m", "lyap_rl.cli", "sweep", str(cfg), "--out", str(out), "--backend", "serial"]
    procs = [subprocess.Popen(cmd, stdout=subprocess.PIPE, stderr=subprocess.PIPE, text=True) for _ in range(2)]
    codes = sorted(p.wait(timeout=600) for p in procs)
    errs = [p.stderr.read() for p in procs]
    # either the second was refused while the first held the folder, or it came after and found the run done
    assert codes in ([0, 0], [0, 2]), errs
    if codes == [0, 2]:
        assert any("is in use by PID" in e for e in errs), errs
    for f in ("metrics.csv", "eval_metrics.csv"):
        assert _rows(tmp_path / "ref/runs" / RUN / f) == _rows(out / "runs" / RUN / f)
    assert json.loads((tmp_path / "ref/runs" / RUN / "sweep_eval.json").read_text()) == \
        json.loads((out / "runs" / RUN / "sweep_eval.json").read_text())


def test_train_resume_on_a_locked_run_folder_is_refused(tmp_path, capsys):
    run = tmp_path / "run"
    assert main(["train", "--algo", "sac", "--env", "point_mass", "--steps", "60", "--out", str(run),
                 "--eval-episodes", "0", "--no-progress"]) == 0
    before = (run / "metrics.csv").read_text()
    holder_proc = _holder_process(run)
    try:
        capsys.readouterr()
        assert main(["train", "--resume", str(run), "--steps", "120", "--no-progress", "--eval-episodes", "0"]) == 2
        err = capsys.readouterr().err
        assert f"PID {holder_proc.pid}" in err
        assert (run / "metrics.csv").read_text() == before
    finally:
        holder_proc.communicate("")


def test_a_lock_of_a_killed_process_is_released(tmp_path):
    folder = tmp_path / "f"
    p = _holder_process(folder)
    with pytest.raises(FolderLockedError, match=f"PID {p.pid}"):
        with folder_lock(folder, "me"):
            pass
    p.send_signal(signal.SIGKILL)
    p.wait()
    assert holder(folder)["pid"] == p.pid  # its record is left behind ...
    with folder_lock(folder, "me"):  # ... but the system released its lock
        assert holder(folder)["pid"] == os.getpid()
    assert not (folder / HOLDER_FILE).exists()


def test_a_refusal_waits_for_the_holder_record_of_a_lock_just_taken(tmp_path):
    """A process that has just acquired the lock writes its record a moment later: a refusal in that moment
    waits for it and names the holder (the race behind a flaky two-sweeps-at-once run)."""
    import threading

    from filelock import FileLock

    from lyap_rl.files import write_json
    from lyap_rl.locks import LOCK_FILE

    other = FileLock(str((tmp_path / LOCK_FILE).resolve()), thread_local=False)  # another open file: flock conflicts
    other.acquire()
    try:
        late = threading.Timer(0.2, write_json, (tmp_path / HOLDER_FILE, {"host": "h", "pid": 4242, "started": 0.0,
                                                                           "what": "late writer"}))
        late.start()
        with pytest.raises(FolderLockedError, match="PID 4242 on h"):
            with folder_lock(tmp_path, "me"):
                pass
        late.join()
        (tmp_path / HOLDER_FILE).unlink()
        with pytest.raises(FolderLockedError, match="another process \\(no holder record\\)"):
            with folder_lock(tmp_path, "me"):
                pass
    finally:
        other.release()


def test_locks_are_reentrant_within_a_process(tmp_path):
    with folder_lock(tmp_path, "outer"):
        with folder_lock(tmp_path, "inner"):
            assert holder(tmp_path)["what"] == "outer"
        assert holder(tmp_path)["what"] == "outer"  # the inner exit keeps the lock
    assert holder(tmp_path) is None


# -- 2. the plan and the results agree --------------------------------------------------------------------

def test_a_changed_evaluation_is_evaluated_again(tmp_path):
    out = tmp_path / "s"
    run_sweep(SweepConfig.from_dict(ONE), out, backend="serial", echo=None)
    ev = json.loads((out / "runs" / RUN / "sweep_eval.json").read_text())
    assert ev["eval_seed"] == 7 and len(ev["final"]["episodes"]) == 2
    lines = []
    changed = {**ONE, "evaluation": {"final_episodes": 5, "best_episodes": 2, "seed": 8}}
    res = run_sweep(SweepConfig.from_dict(changed), out, backend="serial", echo=lines.append)
    assert res.status == {RUN: "evaluated"}
    assert any("evaluated again (seed, final_episodes changed)" in line for line in lines)
    ev = json.loads((out / "runs" / RUN / "sweep_eval.json").read_text())
    assert ev["eval_seed"] == 8 and len(ev["final"]["episodes"]) == 5
    # the same plan again: nothing to do
    assert run_sweep(SweepConfig.from_dict(changed), out, backend="serial", echo=None).status == {RUN: "skipped"}


def test_runs_dropped_from_the_plan_are_listed_by_the_report(tmp_path):
    out = tmp_path / "s"
    run_sweep(SweepConfig.from_dict({**ONE, "seeds": [0, 1]}), out, backend="serial", echo=None)
    run_sweep(SweepConfig.from_dict(ONE), out, backend="serial", echo=None)  # seed 1 dropped
    report = build_report(out, limit=False)
    assert [r.name for r in report.runs] == [RUN]
    assert list(report.inventory.unplanned) == ["sac-point_mass-s1"]
    text = write_report(report, figures=False).read_text()
    assert "Outside the plan (left out)" in text and "`sac-point_mass-s1`" in text
    assert report.summary["runs"]["used"] == [RUN]


# -- 3. one broken run does not block the others ----------------------------------------------------------

def test_a_truncated_checkpoint_is_isolated(tmp_path):
    out = tmp_path / "s"
    run_sweep(SweepConfig.from_dict(ONE), out, backend="serial", echo=None)
    ck = out / "runs" / RUN / "checkpoint.pt"
    ck.write_bytes(ck.read_bytes()[:100])
    lines = []
    res = run_sweep(SweepConfig.from_dict({**ONE, "seeds": [0, 1]}), out, backend="serial", echo=lines.append)
    assert res.status == {RUN: "failed", "sac-point_mass-s1": "trained"}
    assert any("BROKEN" in line and "unreadable checkpoint" in line for line in lines)
    assert "unreadable checkpoint" in res.logs[RUN].read_text()


@pytest.mark.parametrize("file, content, reason", [
    ("config.json", "{not json", "not valid JSON"),
    ("config.json", '{"foo": 1}', "not a run configuration"),
    ("sweep_eval.json", "garbage", "not valid JSON"),
    ("sweep_eval.json", '{"final": 1}', "not a sweep evaluation"),
])
def test_a_broken_run_file_is_listed_and_the_others_are_reported(tmp_path, capsys, file, content, reason):
    out = tmp_path / "s"
    run_sweep(SweepConfig.from_dict({**ONE, "seeds": [0, 1]}), out, backend="serial", echo=None)
    (out / "runs" / RUN / file).write_text(content)
    assert main(["report", str(out), "--no-figures"]) == 0
    captured = capsys.readouterr()
    assert f"left out {RUN}" in captured.err and reason in captured.err
    summary = json.loads((out / "summary.json").read_text())
    assert summary["runs"]["used"] == ["sac-point_mass-s1"] and reason in summary["runs"]["broken"][RUN]
    assert summary["envs"]["point_mass"]["methods"]["sac"]["seeds"] == [1]


# -- 4. the report says what it used ----------------------------------------------------------------------

def test_a_lost_eval_log_is_reported_as_used_in_part(tmp_path):
    out = tmp_path / "s"
    run_sweep(SweepConfig.from_dict(ONE), out, backend="serial", echo=None)
    (out / "runs" / RUN / "eval_metrics.csv").unlink()
    inv = inventory(out)
    assert "eval_metrics.csv missing" in inv.incomplete[RUN] and not inv.missing


def test_unrelated_folders_without_a_plan_are_not_missing_runs(tmp_path):
    out = tmp_path / "s"
    run_sweep(SweepConfig.from_dict(ONE), out, backend="serial", echo=None)
    (out / "sweep.json").unlink()
    (out / "runs" / "notes").mkdir()
    inv = inventory(out)
    assert [r.name for r in inv.runs] == [RUN] and not inv.missing
    assert inv.unplanned == {"notes": "not a run folder (no config.json)"}


@pytest.mark.parametrize("content", ['{"foo": 1}', '{"envs": {"racing": 3}}', "[1, 2]"])
def test_a_foreign_summary_json_is_refused_in_one_line(tmp_path, capsys, content):
    (tmp_path / "summary.json").write_text(content)
    assert main(["report", str(tmp_path), "--markdown"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and "not a summary written by lyap-rl report" in err


# -- 5. leftovers -----------------------------------------------------------------------------------------

def test_temporaries_are_cleaned_and_a_lost_figure_is_made_again(tmp_path):
    out = tmp_path / "s"
    run_sweep(SweepConfig.from_dict(ONE), out, backend="serial", echo=None)
    (out / "curves_point_mass.png.x1y2.tmp").write_bytes(b"partial")
    run_dir = out / "runs" / RUN
    (run_dir / "curves.png").unlink()
    (run_dir / "curves.png.k3j4.tmp").write_bytes(b"")
    res = run_sweep(SweepConfig.from_dict(ONE), out, backend="serial", echo=None)
    assert res.status == {RUN: "skipped"}
    assert (run_dir / "curves.png").stat().st_size > 0 and not list(run_dir.glob("*.tmp"))
    assert not list(out.glob("*.tmp"))
    (out / "boxes_point_mass.png.a.tmp").write_bytes(b"partial")
    write_report(build_report(out, limit=False), figures=False)
    assert not list(out.glob("*.tmp"))


# -- 6. validation at the edges ---------------------------------------------------------------------------

@pytest.mark.parametrize("seeds, message", [([2**70], "seeds must be integers in [0, 4294967295]"),
                                            ([-1], "seeds must be integers in [0, 4294967295]")])
def test_seeds_out_of_range_are_refused(seeds, message):
    with pytest.raises(ValueError, match=message.replace("[", r"\[").replace("]", r"\]")):
        SweepConfig.from_dict({**ONE, "seeds": seeds})


def test_a_huge_plan_is_refused_before_it_is_built_unless_forced(tmp_path, capsys):
    big = {**ONE, "seeds": list(range(700_000))}
    with pytest.raises(ValueError, match=f"700000 runs .* more than {MAX_RUNS}; pass --force"):
        SweepConfig.from_dict(big)
    assert main(["sweep", str(_write(tmp_path, big)), "--out", str(tmp_path / "o"), "--backend", "serial"]) == 2
    assert "--force" in capsys.readouterr().err and not (tmp_path / "o").exists()
    forced = SweepConfig.from_dict({**ONE, "seeds": list(range(MAX_RUNS + 1))}, force=True)
    assert len(forced.seeds) == MAX_RUNS + 1


def test_the_plan_is_shown_before_the_sweep_starts(tmp_path):
    lines = []
    run_sweep(SweepConfig.from_dict({**ONE, "seeds": [0, 1]}), tmp_path, backend="serial", echo=lines.append)
    assert lines[0].startswith("plan: 2 runs (new 2, partial 0, to evaluate 0, done 0, broken 0); 400 decisions "
                               "to train (no speed measured in this folder yet)")
    lines.clear()
    run_sweep(SweepConfig.from_dict({**ONE, "seeds": [0, 1, 2]}), tmp_path, backend="serial", echo=lines.append)
    assert lines[0].startswith("plan: 3 runs (new 1, partial 0, to evaluate 0, done 2, broken 0); 200 decisions "
                               "to train, about ") and "decisions/s measured in this folder" in lines[0]


def test_a_megabyte_bad_value_gives_a_short_error_line(tmp_path, capsys):
    bad = {**ONE, "algos": {"sac": {**NET, "hidden": "x" * 5_000_000}}}
    assert main(["sweep", str(_write(tmp_path, bad)), "--out", str(tmp_path / "o"), "--backend", "serial"]) == 2
    err = capsys.readouterr().err.strip()
    assert len(err.splitlines()) == 1 and len(err) < 1600 and "hidden" in err and "characters left out" in err
    assert error_line("short") == "short" and error_line("a\nb") == "a b"


def test_a_bad_train_field_is_named_as_such(tmp_path):
    with pytest.raises(ValueError, match=r"train\.steps must be"):
        SweepConfig.from_dict({**ONE, "train": {**ONE["train"], "steps": -5}})


def test_an_uppercase_toml_suffix_is_read_as_toml(tmp_path):
    p = tmp_path / "S.TOML"
    p.write_text('seeds = [0]\nenvs = ["point_mass"]\n[algos.sac]\nhidden = [16, 16]\n')
    assert SweepConfig.load(p).seeds == (0,)


def test_the_trainers_overwrite_advice_is_reworded_for_the_sweep(tmp_path, monkeypatch):
    import lyap_rl.sweep.worker as sw

    def stale(run_dir, rc, plan):
        raise ValueError("log lost (start it again with --overwrite)")

    monkeypatch.setattr(sw, "_run_one", stale)
    res = run_sweep(SweepConfig.from_dict(ONE), tmp_path, backend="serial", echo=None)
    assert res.status == {RUN: "failed"}
    log = res.logs[RUN].read_text()
    assert "--overwrite" not in log.splitlines()[-1] and "to train it anew" in log.splitlines()[-1]


def test_exported_records_report_the_same_figures(tmp_path):
    from lyap_rl.report import export_records

    out = tmp_path / "s"
    run_sweep(SweepConfig.from_dict({**ONE, "seeds": [0, 1]}), out, backend="serial", echo=None)
    files = export_records(out, tmp_path / "records")
    assert not [f for f in files if f.suffix == ".pt"] and (tmp_path / "records/sweep.json").is_file()
    a = build_report(out, limit=False).summary
    b = build_report(tmp_path / "records", limit=False).summary
    for d in (a, b):
        d.pop("sources")
    assert json.dumps(a, sort_keys=True) == json.dumps(b, sort_keys=True)
    # a run still training (no evaluation yet) is exported as a partial record, or left out if asked
    name1 = RUN.replace("-s0", "-s1")
    (out / "runs" / name1 / "sweep_eval.json").unlink()
    assert name1 in inventory(out).missing
    partial = export_records(out, tmp_path / "partial")
    assert any(f.parent.name == name1 for f in partial)
    done = export_records(out, tmp_path / "done", evaluated_only=True)
    assert {f.parent.name for f in done if f.parent.parent.name == "runs"} == {RUN}
    assert not (tmp_path / "done" / "runs" / name1).exists()


def test_a_sweep_continues_from_exported_records(tmp_path):
    """Records exported in one session and copied into a new sweep folder count as done: the sweep trains only
    the runs they lack, and refuses (for that run) an evaluation plan it could not carry out without checkpoints."""
    import shutil

    from lyap_rl.report import export_records

    first = tmp_path / "first"
    run_sweep(SweepConfig.from_dict(ONE), first, backend="serial", echo=None)
    export_records(first, tmp_path / "records")
    later = tmp_path / "later"
    shutil.copytree(tmp_path / "records/runs", later / "runs")
    res = run_sweep(SweepConfig.from_dict({**ONE, "seeds": [0, 1]}), later, backend="serial", echo=None)
    name1 = RUN.replace("-s0", "-s1")
    assert res.status == {RUN: "skipped", name1: "trained"}
    assert not (later / "runs" / RUN / "checkpoint.pt").exists()
    summary = build_report(later, limit=False).summary
    assert sorted(summary["runs"]["used"]) == sorted([RUN, name1])
    more = {**ONE, "seeds": [0, 1], "evaluation": {**ONE.get("evaluation", {}), "final_episodes": 3}}
    res = run_sweep(SweepConfig.from_dict(more), later, backend="serial", echo=None)
    assert res.status[RUN] == "failed" and res.status[name1] == "evaluated"  # the run with checkpoints: again
    assert "cannot be evaluated again for the plan's final_episodes" in res.logs[RUN].read_text()
