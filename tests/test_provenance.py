"""lyap_rl.provenance: which code trained a run, recorded per start and resume, and reported."""

import json
import subprocess
from pathlib import Path

import numpy as np
import torch

from lyap_rl.cli import main
from lyap_rl.provenance import code_label, code_provenance, machine_label, source_commit
from lyap_rl.report.records import UNRECORDED, RunRecord, code_versions
from lyap_rl.report.tables import provenance_section
from cli_helpers import cfg_file

ROOT = Path(__file__).resolve().parents[1]


def git(repo, *args):
    return subprocess.run(["git", "-C", str(repo), *args], capture_output=True, text=True, check=True).stdout.strip()


def test_the_commit_of_a_project_tree_and_its_dirty_flag(tmp_path):
    repo = tmp_path / "proj"
    repo.mkdir()
    (repo / "pyproject.toml").write_text("[project]\nname = 'x'\n")
    git(repo, "init", "-q")
    git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "add", "pyproject.toml")
    git(repo, "-c", "user.name=t", "-c", "user.email=t@t", "commit", "-qm", "one")
    head = git(repo, "log", "-1", "--format=%H")
    assert source_commit(repo) == head
    (repo / "pyproject.toml").write_text("[project]\nname = 'y'\n")  # a tracked file changed
    source_commit.cache_clear()
    assert source_commit(repo) == head + "-dirty"
    assert source_commit(tmp_path) is None  # not a git work tree of a project
    source_commit.cache_clear()


def test_this_process_s_provenance():
    p = code_provenance()
    assert p["packages"]["torch"] == torch.__version__ and p["packages"]["numpy"] == np.__version__
    import lyap_rl

    # imported from this checkout (an editable install, as CI's clean clone has), not from an installed wheel
    if Path(lyap_rl.__file__).resolve().parents[1] == ROOT and (ROOT / ".git").exists():
        assert p["commit"].removesuffix("-dirty") == git(ROOT, "log", "-1", "--format=%H")
    assert p["cpu"]["torch_capability"] == torch.backends.cpu.get_cpu_capability()
    if Path("/proc/cpuinfo").is_file():
        names = [ln.split(":", 1)[1].strip() for ln in Path("/proc/cpuinfo").read_text().splitlines()
                 if ln.startswith("model name")]
        assert p["cpu"]["model"] == (names[0] if names else p["cpu"]["model"])
    assert machine_label({"cpu": {"model": "AMD EPYC", "torch_capability": "AVX2", "cores": 2}}) == \
        "AMD EPYC, torch AVX2, 2 cores"
    assert code_label({"lyap_rl": "0.1.0", "commit": "0123456789abcdef-dirty"}) == "lyap_rl 0.1.0 @ 0123456789-dirty"
    assert code_label({"lyap_rl": "0.1.0", "commit": None}) == "lyap_rl 0.1.0 (commit unknown)"


def test_a_run_records_its_code_at_each_start_and_resume(tmp_path):
    out = tmp_path / "run"
    cfg = cfg_file(tmp_path)
    assert main(["train", "--env", "point_mass", "--steps", "150", "--out", str(out), "--config", str(cfg),
                 "--eval-episodes", "0", "--no-progress"]) == 0
    assert main(["train", "--resume", str(out), "--steps", "300", "--eval-episodes", "0", "--no-progress"]) == 0
    history = json.loads((out / "provenance.json").read_text())
    assert [e["decision"] for e in history] == [0, 150]
    assert all(e["lyap_rl"] == code_provenance()["lyap_rl"] and e["packages"]["torch"] == torch.__version__
               for e in history)
    # --overwrite starts a new history
    assert main(["train", "--env", "point_mass", "--steps", "100", "--out", str(out), "--config", str(cfg),
                 "--eval-episodes", "0", "--no-progress", "--overwrite"]) == 0
    assert [e["decision"] for e in json.loads((out / "provenance.json").read_text())] == [0]


def section(runs):
    # as build_report puts them in the summary
    return "\n".join(provenance_section({"code": code_versions(runs), "machines": code_versions(runs, "machine")}))


def record(name, code, machine=()):
    return RunRecord(name, "sac", "sac", "racing", 0, [], [], {"summary": {}, "episodes": []}, None, code=code,
                     machine=list(machine))


def test_the_report_says_which_code_trained_its_runs():
    runs = [record("a", ["lyap_rl 0.1.0 @ aaaa"]), record("b", ["lyap_rl 0.1.0 @ aaaa", "lyap_rl 0.1.0 @ bbbb"]),
            record("c", []), record("a~actor", ["lyap_rl 0.1.0 @ aaaa"])]
    assert code_versions(runs) == {"lyap_rl 0.1.0 @ aaaa": ["a", "b"], "lyap_rl 0.1.0 @ bbbb": ["b"],
                                   UNRECORDED: ["c"]}
    text = section(runs)
    assert "**Trained by**: lyap_rl 0.1.0 @ aaaa (2 runs); lyap_rl 0.1.0 @ bbbb (1 run)" in text
    assert "trained by 2 versions of the code" in text
    assert "**On**: not recorded (trained before runs kept provenance.json) (3 runs)." in text
    two = [record("a", ["x"], ["AMD EPYC, torch AVX2, 2 cores"]), record("b", ["x"], ["Xeon, torch AVX512, 2 cores"])]
    assert "trained by 2 machines" in section(two)
    one = section(runs[:1])
    assert "**Trained by**: lyap_rl 0.1.0 @ aaaa (1 run)." in one and "versions of the code" not in one
