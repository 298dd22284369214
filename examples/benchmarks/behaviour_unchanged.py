"""Does a refactor change what the library computes? Train the same short runs with an earlier commit and with the
working tree, and compare them.

Run: ``python examples/benchmarks/behaviour_unchanged.py REV`` (about two minutes). ``REV`` is checked out with
``git worktree`` into a temporary folder; each of MOSEAC, SEAC, SAC and CTCO trains 600 decisions on the point
mass (seed 3, evaluations every 300) once with that commit's library and once with the working tree's, each in a
fresh process. Prints, per algorithm, whether ``metrics.csv`` and ``eval_metrics.csv`` are equal (every column
but the wall-clock ones) and whether the final checkpoint's agent tensors are bit-equal. On one machine the same
seed gives the same run, so any difference is the code's.
"""

from __future__ import annotations

import argparse
import csv
import subprocess
import sys
import tempfile
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]
ALGOS = ("moseac", "seac", "sac", "ctco")
CLOCK = ("decisions_per_s", "wall_time", "seconds")  # columns that measure the machine, not the computation

TRAIN = """
import sys, warnings
warnings.simplefilter("ignore")
sys.path.insert(0, sys.argv[1])
import lyap_rl.train
assert lyap_rl.train.__file__.startswith(sys.argv[1]), lyap_rl.train.__file__
from lyap_rl import TrainConfig, Trainer
from lyap_rl.config import default_algo_config  # in every version: the task's preset plus these settings
for algo in {algos!r}:
    tc = TrainConfig(steps=600, eval_every=300, eval_episodes=2, progress=False, seed=3)
    cfg = default_algo_config(algo, "point_mass", k_init=100, batch_size=32, hidden=(32, 32))
    Trainer(algo, "point_mass", f"{{sys.argv[2]}}/{{algo}}", cfg, tc).run(overwrite=True)
"""


def checkout(rev: str, where: Path) -> Path:
    """``rev`` as a worktree at ``where``, its ``envs/`` and ``proofs/`` reachable as ``lyap_rl.envs`` and
    ``lyap_rl.proofs`` from its own folder (as the installed package lays them out)."""
    subprocess.run(["git", "-C", str(ROOT), "worktree", "add", "--detach", "-q", str(where), rev], check=True)
    for sub in ("envs", "proofs"):
        (where / "lyap_rl" / sub).symlink_to(f"../{sub}", target_is_directory=True)
    return where


def train(code_root: Path, out: Path) -> None:
    subprocess.run([sys.executable, "-c", TRAIN.format(algos=ALGOS), str(code_root), str(out)], check=True)


def _rows(path: Path) -> list[dict[str, str]]:
    with open(path, newline="") as f:
        return list(csv.DictReader(f))


def _tensors(state, prefix: str = "") -> dict:
    import torch

    if isinstance(state, dict):
        return {k2: v2 for k, v in state.items() for k2, v2 in _tensors(v, f"{prefix}{k}.").items()}
    if isinstance(state, (list, tuple)):
        return {k2: v2 for i, v in enumerate(state) for k2, v2 in _tensors(v, f"{prefix}{i}.").items()}
    return {prefix: state} if torch.is_tensor(state) else {}


def compare(a: Path, b: Path) -> dict[str, dict[str, bool]]:
    """Per algorithm: ``metrics``, ``evaluations`` (equal but for the clock columns), ``checkpoint`` (bit-equal)."""
    import torch

    out = {}
    for algo in ALGOS:
        same = {}
        for key, name in (("metrics", "metrics.csv"), ("evaluations", "eval_metrics.csv")):
            ra, rb = _rows(a / algo / name), _rows(b / algo / name)
            cols = [c for c in (ra[0] if ra else {}) if not any(t in c for t in CLOCK)]
            same[key] = len(ra) == len(rb) and all(x[c] == y[c] for x, y in zip(ra, rb) for c in cols)
        ta = _tensors(torch.load(a / algo / "checkpoint.pt", weights_only=True)["agent"])
        tb = _tensors(torch.load(b / algo / "checkpoint.pt", weights_only=True)["agent"])
        same["checkpoint"] = ta.keys() == tb.keys() and all(torch.equal(ta[k], tb[k]) for k in ta)
        out[algo] = same
    return out


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("rev", help="the earlier commit (e.g. a tag, a hash, HEAD~3)")
    args = ap.parse_args()
    with tempfile.TemporaryDirectory() as tmp:
        tmp = Path(tmp)
        before = checkout(args.rev, tmp / "before")
        after = tmp / "after"  # the working tree, laid out the same way
        after.mkdir()
        (after / "lyap_rl").symlink_to(ROOT / "lyap_rl", target_is_directory=True)
        try:
            train(before, tmp / "runs-before")
            train(after, tmp / "runs-after")
            for algo, same in compare(tmp / "runs-before", tmp / "runs-after").items():
                print(f"{algo:7s} " + "  ".join(f"{k} {'equal' if v else 'DIFFER'}" for k, v in same.items()))
        finally:
            subprocess.run(["git", "-C", str(ROOT), "worktree", "remove", "--force", str(before)], check=False)


if __name__ == "__main__":
    main()
