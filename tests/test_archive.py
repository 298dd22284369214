"""Study records as data: a packed study (runs.jsonl.gz) reads as its run folders did, round trips byte for
byte, is reproducible, refuses what it would lose, and the committed studies rebuild their summaries from it."""

from __future__ import annotations

import gzip
import json
import subprocess
from pathlib import Path

import pytest

from lyap_rl.cli import main
from lyap_rl.files import dumps_json
from lyap_rl.report import build_report, export_records, inventory
from lyap_rl.report.archive import ARCHIVE, pack, read_archive, unpack
from lyap_rl.sweep import SweepConfig, run_sweep

NET = {"hidden": [16, 16], "batch_size": 32, "k_init": 50}
TWO = {"algos": {"sac": NET, "seac": NET}, "envs": ["point_mass"], "seeds": [0, 1],
       "train": {"steps": 200, "eval_every": 100, "eval_episodes": 1},
       "evaluation": {"final_episodes": 2, "best_episodes": 2, "seed": 7}}
RESULTS = Path(__file__).resolve().parents[1] / "examples" / "results"


@pytest.fixture(scope="module")
def records(tmp_path_factory):
    """A finished sweep's records (exported: no checkpoints), and the summary its folders give."""
    tmp = tmp_path_factory.mktemp("archive")
    run_sweep(SweepConfig.from_dict(TWO), tmp / "sweep", backend="serial", echo=None)
    export_records(tmp / "sweep", tmp / "records")
    summary = build_report(tmp / "records", limit=False).summary
    return tmp / "records", summary


def _copy(src: Path, dest: Path) -> Path:
    subprocess.run(["cp", "-a", str(src), str(dest)], check=True)
    return dest


def _comparable(summary: dict) -> str:
    return json.dumps({k: v for k, v in summary.items() if k != "sources"}, sort_keys=True)


def test_a_packed_study_reports_what_its_folders_did_and_unpacks_byte_for_byte(records, tmp_path):
    folder, summary = records
    study = _copy(folder, tmp_path / "s")
    path = pack(study)
    assert path == study / ARCHIVE and not (study / "runs").exists()
    assert sorted(read_archive(path)) == sorted(p.name for p in (folder / "runs").iterdir())
    assert _comparable(build_report(study, limit=False).summary) == _comparable(summary)
    assert all(r.folder is None for r in inventory(study).runs)  # no checkpoints come with the records
    first = path.read_bytes()
    assert gzip.decompress(first).count(b"\n") == 4  # one line per run
    unpack(study)
    assert not path.exists()
    assert subprocess.run(["diff", "-r", str(folder / "runs"), str(study / "runs")]).returncode == 0
    assert pack(study).read_bytes() == first  # the same records give the same bytes


def test_a_packed_study_joins_a_report_through_include(records, tmp_path):
    folder, summary = records
    study = _copy(folder, tmp_path / "s")
    pack(study)
    report = build_report(tmp_path / "report", include=[study], limit=False)
    assert sorted(report.summary["runs"]["used"]) == sorted(summary["runs"]["used"])


def test_packing_refuses_what_it_would_lose_and_a_second_source(records, tmp_path):
    folder, _ = records
    study = _copy(folder, tmp_path / "s")
    run = next((study / "runs").iterdir())
    (run / "checkpoint.pt").write_bytes(b"weights")
    with pytest.raises(ValueError, match=r"holds more than run records \(.*checkpoint.pt\)"):
        pack(study)
    assert not (study / ARCHIVE).exists() and (run / "checkpoint.pt").is_file()  # nothing changed
    (run / "checkpoint.pt").unlink()
    pack(study)
    with pytest.raises(ValueError, match="already packed"):
        pack(study)
    (study / "runs").mkdir()
    with pytest.raises(ValueError, match="holds both runs/ and runs.jsonl.gz"):
        inventory(study)
    with pytest.raises(ValueError, match="runs/ exists beside"):
        unpack(study)


def test_a_damaged_or_hostile_archive_is_refused_with_its_name(tmp_path):
    bad = tmp_path / "a"
    bad.mkdir()
    (bad / ARCHIVE).write_bytes(b"not gzip")
    with pytest.raises(ValueError, match=r"packed study .*runs.jsonl.gz: cannot be read"):
        inventory(bad)

    def write(lines):
        (bad / ARCHIVE).write_bytes(gzip.compress("".join(json.dumps(x) + "\n" for x in lines).encode()))

    write([{"run": "x", "files": {"config.json": "{}"}}, {"run": "x", "files": {}}])
    with pytest.raises(ValueError, match="line 2: run 'x' appears twice"):
        read_archive(bad / ARCHIVE)
    write([{"run": "x"}])
    with pytest.raises(ValueError, match="line 1: not a run record"):
        read_archive(bad / ARCHIVE)
    write([{"run": "../escape", "files": {"config.json": "{}"}}])
    with pytest.raises(ValueError, match="is not a folder name"):
        unpack(bad)
    write([{"run": "x", "files": {"checkpoint.pt": "..."}}])
    with pytest.raises(ValueError, match="'checkpoint.pt' is not a record file"):
        unpack(bad)
    assert not (bad / "runs").exists() and not (tmp_path / "escape").exists()  # checked before writing
    write([{"run": "x", "files": {"config.json": "{not json"}}])
    inv = inventory(bad)
    assert "x" in inv.broken and "runs.jsonl.gz:x/config.json: not valid JSON" in inv.broken["x"]


def test_a_sweep_refuses_a_packed_folder_and_the_cli_packs_and_unpacks(records, tmp_path, capsys):
    folder, _ = records
    study = _copy(folder, tmp_path / "s")
    assert main(["pack", str(study)]) == 0 and "runs packed ->" in capsys.readouterr().out
    with pytest.raises(ValueError, match=r"is a packed study .*lyap-rl pack .* --unpack"):
        run_sweep(SweepConfig.from_dict(TWO), study, backend="serial", echo=None)
    assert main(["pack", str(study)]) == 2 and "already packed" in capsys.readouterr().err
    assert main(["pack", str(study), "--unpack"]) == 0 and "20 record files" in capsys.readouterr().out


def _summaries_of_packed_studies() -> list[str]:
    """The committed summaries built from committed records only (their sources all hold runs.jsonl.gz, or the
    run folders of a study still under way)."""
    from lyap_rl.report.archive import has_records

    out = []
    for path in sorted(RESULTS.glob("*/summary.json")):
        sources = json.loads(path.read_text()).get("sources") or []
        if sources and all(has_records(RESULTS.parents[1] / s) for s in sources):
            out.append(path.parent.name)
    return out


@pytest.mark.parametrize("name", _summaries_of_packed_studies())
def test_a_committed_summary_rebuilds_from_the_packed_records(name):
    """Every committed summary whose runs are packed comes back from them, figure for figure (the figure files
    and the lap-time solver's wall time aside): the generated tables and pages that read it rebuild too."""
    import os

    root = RESULTS.parents[1]
    committed = json.loads((RESULTS / name / "summary.json").read_text())
    methods = sorted({m for env in committed["envs"].values() for m in env["methods"]})
    cwd = os.getcwd()
    os.chdir(root)  # the sources are recorded relative to the repository
    try:
        out = Path("examples/results") / name
        rebuilt = build_report(out, include=[s for s in committed["sources"] if Path(s) != out],
                               seeds=committed["seeds"], methods=methods, reference=committed["reference"],
                               anchor=committed.get("anchor")).summary
    finally:
        os.chdir(cwd)

    def strip(d):
        d = json.loads(dumps_json(d))  # as summary.json holds it: NaN as null
        d.pop("figures", None)
        for env in d["envs"].values():
            env.get("lap_time_limit", {}).pop("solve_time", None)
        return d

    assert strip(rebuilt) == strip(committed)
