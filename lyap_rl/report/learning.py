"""Did a method learn the task? The check a comparison's baseline must pass before any verdict is drawn from it.

Two pieces of evidence, per method of one task, over its training seeds:

* **Its own gain.** Per seed, the final policy's mean return minus the first periodic evaluation's (taken after
  ``eval_every`` decisions, the warm-up's random actions among them). Over the ``n`` seeds: the mean gain with its
  95% percentile bootstrap interval, the number of seeds that improved, and the exact one-sided sign-flip test of
  "the mean gain is > 0" (the ``2^n`` sign patterns of the gains; :func:`sign_flip_p`), stated beside it. A gain is
  *shown* where the interval's lower end is above 0. The test is not part of the rule: its smallest p is ``2^-n``,
  so below 5 seeds it cannot reject at 0.05 however large the gain, and the rule must read a 3-seed change too.
* **An anchor**, where one is given: a maintained implementation's final returns on the same task at the same
  settings and budget (the parity study's Stable-Baselines3 runs, ``examples/results/parity``;
  :func:`read_anchor`). The seed-level difference (the method minus the anchor,
  :func:`lyap_rl.seed_level.seed_difference`) is *shown below* the anchor where its interval lies below 0 and its
  permutation p is below 0.05.

The rule (:func:`learned`): a method learned the task where its gain is shown and it is not shown below its
anchor; it did not where its gain is not shown or it is shown below the anchor. A comparison whose fixed-rate
reference did not learn draws no verdict from it (:func:`lyap_rl.report.verdict_table` says so in every row).
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
from scipy import stats

from .. import seed_level
from ..files import read_json
from .metrics import ALPHA
from .records import RunRecord

EXACT_SEEDS = 16  # sign patterns enumerated exactly up to 2^16; a Monte Carlo draw of them beyond


def sign_flip_p(gains: Sequence[float], *, seed: int = 0, resamples: int = 20_000) -> tuple[float, bool]:
    """One-sided p of the sign-flip (randomisation) test of "the mean of ``gains`` is > 0", and whether it is exact.

    Under the null each gain is as likely to carry either sign, so ``p = #{s in {-1, 1}^n : mean(s g) >= mean(g)}
    / 2^n`` (Fisher's randomisation test of paired differences): ``scipy.stats.permutation_test`` of one sample
    with ``permutation_type="samples"``, over the ``2^n`` patterns for ``n <= EXACT_SEEDS`` and a Monte Carlo draw
    of ``resamples`` patterns beyond.
    """
    g = np.asarray(gains, dtype=np.float64)
    if g.ndim != 1 or len(g) == 0 or not np.all(np.isfinite(g)):
        raise ValueError(f"gains must be a non-empty 1-D sequence of finite numbers, got {gains!r}")
    exact = len(g) <= EXACT_SEEDS
    res = stats.permutation_test((g,), np.mean, permutation_type="samples", alternative="greater", vectorized=True,
                                 n_resamples=np.inf if exact else resamples, random_state=np.random.default_rng(seed))
    return float(res.pvalue), exact


def first_evaluation(run: RunRecord, key: str = "mean_return") -> float:
    """The first periodic evaluation's ``key`` of ``run`` (NaN where it has none)."""
    for row in run.evals:
        try:
            v = float(row[key])
        except (KeyError, TypeError, ValueError):
            continue
        if math.isfinite(v):
            return v
    return math.nan


def learning_gain(runs: Sequence[RunRecord], *, seed: int = 0) -> dict[str, Any]:
    """The gain of ``runs`` (one method on one task, the evaluated runs) from their first periodic evaluation to
    their final policy, in mean return (see the module's docstring)."""
    first, final = [], []
    for r in runs:
        if r.final is None:
            continue
        first.append(first_evaluation(r))
        v = r.final["summary"].get("mean_return")
        final.append(math.nan if v is None else float(v))
    f0, f1 = np.array(first, dtype=np.float64), np.array(final, dtype=np.float64)
    ok = np.isfinite(f0) & np.isfinite(f1)
    gains = f1[ok] - f0[ok]
    out: dict[str, Any] = {"first_per_seed": [None if not math.isfinite(v) else float(v) for v in f0],
                           "final_per_seed": [None if not math.isfinite(v) else float(v) for v in f1],
                           "n": int(ok.sum()), "improved": int(np.sum(gains > 0)),
                           **{k: v for k, v in seed_level.mean_ci(gains, seed=seed).items() if k != "n"},
                           "p_one_sided": None, "exact": None}
    if len(gains) >= 2:
        out["p_one_sided"], out["exact"] = sign_flip_p(gains, seed=seed)
    return out


def gain_shown(gain: dict | None) -> bool | None:
    """Whether a :func:`learning_gain` shows the gain positive (its bootstrap interval above 0); None where it
    has no interval (fewer than two seeds)."""
    if not gain or gain.get("ci") is None:
        return None
    return bool(gain["ci"][0] > 0)


# env settings that shape only the elastic timing, which a fixed-rate method does not use
TIMING_ONLY = frozenset({"d_min", "d_max"})


def _same_task(c: dict, runs: Sequence[RunRecord]) -> bool:
    """Whether every run trained what the parity cell ``c`` did: its env with the task's own settings (none but
    the elastic timing's), square hidden layers of the cell's width, and the cell's budget of decisions."""
    budget = ((c.get("curves") or {}).get("sb3") or {}).get("decisions") or [None]
    for r in runs:
        algo, train, env = (r.config.get(k) or {} for k in ("algo", "train", "env"))
        hidden = list(algo.get("hidden") or [])
        if (set(env) - TIMING_ONLY or not hidden or set(hidden) != {c.get("width")}
                or (budget[-1] is not None and train.get("steps") != budget[-1])):
            return False
    return bool(runs)


def read_parity(path: str | Path) -> dict[str, Any]:
    """A parity study's ``summary.json`` (``examples/benchmarks/parity_sb3.py``) as :func:`read_anchor` reads it:
    its ``source``, ``hyper`` and ``cells``; ValueError (one line) for a file that is not one."""
    summary = read_json(path, "parity summary")
    cells = summary.get("cells") if isinstance(summary, dict) else None
    if not isinstance(cells, list) or not all(isinstance(c, dict) and "env" in c for c in cells):
        raise ValueError(f"anchor {path}: not a parity study's summary.json (no cells with an env)")
    return {"source": str(path), "hyper": summary.get("hyper"), "cells": cells}


def read_anchor(parity: dict[str, Any], env: str, runs: Sequence[RunRecord]) -> dict[str, Any] | None:
    """The anchor of ``runs`` (one method on ``env``) from a parity study (:func:`read_parity`): Stable-Baselines3's
    final returns per seed on the same task at the same width and budget (:func:`_same_task`); None where the study
    has no such cell."""
    for c in parity["cells"]:
        if c["env"] == env and _same_task(c, runs):
            values = [float(v) for v in (c.get("final_returns") or {}).get("sb3", [])]
            if values:
                return {"source": parity["source"], "label": "sb3", "width": c.get("width"),
                        "seeds": list((c.get("seeds") or {}).get("sb3", [])), "per_seed": values,
                        "hyper": parity["hyper"]}
    return None


def anchor_entry(anchor: dict, reference_finals: Sequence[float], *, seed: int = 0) -> dict[str, Any]:
    """``anchor`` (:func:`read_anchor`) with the seed-level test of the reference's final returns minus its own."""
    test = seed_level.seed_difference(reference_finals, anchor["per_seed"], seed=seed).to_dict()
    return {**anchor, "mean": float(np.mean(anchor["per_seed"])), "test": test}


def below_anchor(anchor: dict | None, alpha: float = ALPHA) -> bool | None:
    """Whether the reference is shown below its anchor (the difference's interval below 0, p < ``alpha``); None
    without an anchor or a test."""
    t = (anchor or {}).get("test")
    if not t or t.get("ci") is None or t.get("p_value") is None or not math.isfinite(t["p_value"]):
        return None
    return bool(t["ci"][1] < 0 and t["p_value"] < alpha)


def _signed(value: float, ci: Sequence[float] | None) -> str:
    """``value`` with its interval, signed to one decimal (``+53.4 [-66.6, +172.0]``)."""
    return f"{value:+.1f}" + (f" [{ci[0]:+.1f}, {ci[1]:+.1f}]" if ci else "")


@dataclass(frozen=True)
class Learned:
    """The verdict of :func:`learned`.

    Attributes
    ----------
    ok : bool or None
        Whether the method learned the task; None where neither piece of evidence could be tested.
    reason : str
        Why, in a few words: ``"learned"``, ``"no gain shown"``, ``"below <anchor label>"`` or ``"not tested"``.
    evidence : str
        The figures the reason rests on (the gain, the anchor's comparison), in words.
    below_anchor : bool
        Whether the method is shown below its anchor (then ``ok`` is False whatever its gain).
    """

    ok: bool | None
    reason: str
    evidence: str
    below_anchor: bool = False

    @property
    def answer(self) -> str:
        """``ok`` in one word, as the tables and readings answer "did it learn?": yes, no or not tested."""
        return {True: "yes", False: "no", None: "not tested"}[self.ok]

    @property
    def why(self) -> str:
        """The reason with its evidence (``"learned: return +498.3 [...] ..."``)."""
        return f"{self.reason}: {self.evidence}"


def learned(gain: dict | None, anchor: dict | None = None, alpha: float = ALPHA) -> Learned:
    """Whether a method learned the task by the module's rule, and why in words (:class:`Learned`; ``ok`` None
    where neither piece of evidence could be tested)."""
    shown, below = gain_shown(gain), below_anchor(anchor, alpha)
    parts = []
    if gain and gain.get("mean") is not None:
        parts.append(f"return {_signed(gain['mean'], gain.get('ci'))} from its first evaluation to its final policy, {gain['improved']} of {gain['n']} seeds "
                     f"improved" + ("" if gain.get("p_one_sided") is None else f", one-sided p = {gain['p_one_sided']:.2g}"))
    if anchor and anchor.get("test"):
        t = anchor["test"]
        parts.append(f"final return {_signed(t['difference'], t.get('ci'))} against {anchor['label']}'s (the anchor), p = {t['p_value']:.2g} "
                     f"({t['n_x']} vs {t['n_y']} seeds)")
    evidence = "; ".join(parts) if parts else "no evaluations to read"
    if below:
        return Learned(False, f"below {anchor['label']}", evidence, below_anchor=True)
    if shown is None:
        return Learned(None, "not tested", evidence)
    return Learned(True, "learned", evidence) if shown else Learned(False, "no gain shown", evidence)


def baseline_table(summary: dict, env: str = "racing") -> str:
    """Markdown: per method of ``env``, its first periodic evaluation's and its final policy's return (means over
    seeds), the gain with its interval, the seeds that improved and the one-sided p, the anchor's comparison
    where the summary has one (the fixed-rate reference against a maintained implementation), and the verdict of
    :func:`learned`."""
    e = summary["envs"].get(env)
    if e is None:
        return f"(no {env} runs)"
    ref = summary.get("reference")
    anchor = e.get("anchor")
    lines = ["| method | seeds | first evaluation's return (mean) | final return (mean) | gain [95% CI] | seeds improved | "
             "p (one-sided) | against the anchor | learned |", "|---|---|---|---|---|---|---|---|---|"]
    for algo, m in e["methods"].items():
        g = m.get("learning")
        if not g:
            continue
        first = [v for v in g["first_per_seed"] if v is not None]
        final = [v for v in g["final_per_seed"] if v is not None]
        mine = anchor if algo == ref else None
        verdict = learned(g, mine)
        against = "-"
        if mine and mine.get("test"):
            t = mine["test"]
            against = (f"{mine['label']} {mine['mean']:.1f} (n={t['n_y']}): {_signed(t['difference'], t.get('ci'))}"
                       f", p = {t['p_value']:.2g}")
        gain = "-" if g.get("mean") is None else _signed(g["mean"], g.get("ci"))
        p = "-" if g.get("p_one_sided") is None else f"{g['p_one_sided']:.2g}"
        words = f"no: {verdict.reason}" if verdict.below_anchor else verdict.answer
        lines.append(f"| {algo} | {g['n']} | {np.mean(first):.1f} | {np.mean(final):.1f} | {gain} | "
                     f"{g['improved']} of {g['n']} | {p} | {against} | {words} |" if first and final else
                     f"| {algo} | {g['n']} | - | - | - | - | - | - | not tested |")
    return "\n".join(lines)
