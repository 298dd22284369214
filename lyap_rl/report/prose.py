"""The reading of a comparison, generated from its summary: every figure a page's prose states comes from here.

:func:`reading` writes, from a ``summary.json`` (:func:`~lyap_rl.report.build_report`), the paragraph a results
page puts under its tables: each method's final policies with their n, the decisions per success relative to the
fixed-rate method, and for each pair the seed-level differences with their intervals and permutation p-values,
each turned into words by one rule (an interval that excludes 0 names the better method; one that includes 0 says
no difference was shown at that n). The tests of one task are a family: their p-values are adjusted by
Benjamini and Hochberg's step-up rule (:func:`adjusted_p`, ``scipy.stats.false_discovery_control``), and a verdict
rests on the adjusted ``q``, so that a task read through 15 tests does not call a difference at its nominal 5%. ``lyap-rl report --readme PAGE --block B --table reading`` fills a page's
block with it, and the test that binds every generated block to its summary keeps the prose current.
"""

from __future__ import annotations

import math
from collections.abc import Sequence
from typing import Any

from scipy.stats import false_discovery_control

from ..envs.registry import success_noun
from ..methods import Method
from .learning import learned
from .metrics import ALPHA, LOWER_IS_BETTER, has_goal

# the pairwise figures the reading states, in this order, with the unit each difference is in
PAIR_METRICS = {"energy_per_success": "decisions per {success}", "time_per_success": "s per {success}",
                "time_to_finish": "s to finish (a failure at the time limit)",
                "success_rate": "in the {success} rate", "mean_return": "in return",
                "mean_energy": "decisions per episode"}
# differences stated by their direction, not as better or worse: an episode that ends early (a fall) also has
# fewer decisions
DIRECTION_ONLY = {"mean_energy"}
# a verdict's return, by the direction shown (the method against the fixed rate)
RETURN_WORDS = {1: "higher return", 0: "return not shown to differ", -1: "lower return"}
# the tests behind each method's verdict against the fixed rate (:func:`verdict_table`)
VERDICT_METRICS = ("mean_return", "mean_energy", "mean_sim_time")


def _num(v: float, d: int) -> str:
    return f"{v:.{d}f}"


def _ci(ci: Any, d: int) -> str:
    return f" [{ci[0]:.{d}f}, {ci[1]:.{d}f}]" if ci else ""


def _p(p: float | None) -> str:
    return "p = -" if p is None or not math.isfinite(p) else f"p = {p:.2g}"


def smallest_exact_p(n_x: int, n_y: int) -> float:
    """The smallest two-sided p an exact permutation test of ``n_x`` against ``n_y`` values can give:
    ``2 / C(n_x + n_y, n_x)`` (only the two most extreme relabellings are as extreme as the data)."""
    return min(1.0, 2.0 / math.comb(n_x + n_y, n_x))


def _fixed_rate(methods: list[str]) -> str | None:
    fixed = [m for m in methods if Method.parse(m).algo == "sac"]
    return fixed[0] if len(fixed) == 1 else None


def _tested(t: dict | None) -> bool:
    """Whether a seed-level difference was tested: it has an interval and a finite permutation p."""
    return bool(t and t.get("ci") and t.get("p_value") is not None and math.isfinite(t["p_value"]))


def adjusted_p(pairs: dict[str, dict[str, dict]], metrics: Sequence[str]) -> dict[tuple[str, str], float]:
    """Benjamini-Hochberg adjusted p-values (``q``) of one task's family: every tested seed-level difference of
    ``pairs`` (``summary["envs"][env]["seed_level"]``) in ``metrics``, keyed by ``(pair, metric)``.

    With the ``m`` p-values sorted, ``p_(1) <= ... <= p_(m)``, ``q_(i) = min_{j >= i} min(1, m p_(j) / j)``;
    rejecting where ``q <= alpha`` controls the false discovery rate of the family at ``alpha`` (Benjamini and
    Hochberg 1995; for tests that are independent or positively dependent)."""
    keys = [(pair, m) for pair, tests in pairs.items() for m in metrics if _tested(tests.get(m))]
    if not keys:
        return {}
    q = false_discovery_control([pairs[pair][m]["p_value"] for pair, m in keys], method="bh")
    return {k: float(v) for k, v in zip(keys, q)}


def _verdict(metric: str, t: dict, ref: str, other: str, q: float | None = None, alpha: float = ALPHA) -> str:
    """Words for one seed-level difference (reference minus other): a method is called better only where the
    interval excludes 0 *and* the test rejects at ``alpha``, on the family-adjusted ``q`` where given (else the
    raw p); where the two disagree, it says so."""
    if not _tested(t):
        return "not tested"
    ci, p = t["ci"], (t["p_value"] if q is None else q)
    lower = metric in LOWER_IS_BETTER
    if ci[0] > 0 or ci[1] < 0:
        ref_higher = ci[0] > 0
        if metric in DIRECTION_ONLY:  # fewer decisions per episode is a saving only where episodes last alike
            words = f"{other if ref_higher else ref} fewer"
        else:
            words = f"{(other if ref_higher else ref) if lower else (ref if ref_higher else other)} better"
        if p < alpha:
            return words
        return f"the interval excludes 0 ({words.replace(' better', ' ahead')}) but the test does not reject"
    return "no difference shown" if p >= alpha else "the test rejects but the interval includes 0"


def reading(summary: dict, env: str = "racing") -> str:
    """Markdown: the reading of the final policies of ``env`` in ``summary`` (see the module's docstring).

    Parameters
    ----------
    summary
        A report's summary (``summary.json``).
    env
        The environment whose methods are read.
    """
    e = summary["envs"].get(env)
    if e is None:
        return f"(no {env} runs)"
    success = success_noun(env)
    ref = summary.get("reference")
    methods = list(e["methods"])
    goal = has_goal(e)  # a task without one is read by its return and decisions only
    lines = ["Final policies, IQM [95% CI] over the training seeds, n = seeds with a value:", ""]
    for algo, m in e["methods"].items():
        f, st = m["final"], m["stability"]
        parts = []
        if goal:
            parts.append(f"{_num(f['success_rate']['iqm'], 2)}{_ci(f['success_rate']['iqm_ci'], 2)} {success} rate "
                         f"(n={f['success_rate']['n']})")
            w = st.get("final_success_wilson")
            parts.append(f"{st['final_success_seeds']} of {st['seeds']} seeds at >= {st['threshold']:.0%} of their "
                         f"episodes" + (f" (Wilson 95% {w[0]:.2f}-{w[1]:.2f})" if w else ""))
        for metric, d, unit in (("mean_return", 1, "return"), ("mean_energy", 1, "decisions per episode"),
                                ("energy_per_success", 1, f"decisions per {success}"),
                                ("time_per_success", 2, f"s per {success}")):
            c = f.get(metric)
            if c and c.get("iqm") is not None:
                parts.append(f"{_num(c['iqm'], d)}{_ci(c['iqm_ci'], d)} {unit} (n={c['n']})")
        lines.append(f"- **{algo}**: " + "; ".join(parts) + ".")
    fixed = _fixed_rate(methods)
    if fixed is not None:  # per success where the task has one, else per episode
        metric, what = ("energy_per_success", f"Decisions per {success}") if goal else ("mean_energy",
                                                                                     "Decisions per episode")
        base = (e["methods"][fixed]["final"].get(metric) or {}).get("iqm")
        ratios = [f"{a} {m['final'][metric]['iqm'] / base:.2f}x" for a, m in e["methods"].items()
                  if a != fixed and base and (m["final"].get(metric) or {}).get("iqm") is not None]
        if ratios:
            lines += ["", f"{what} relative to {fixed} (ratio of the IQMs): " + ", ".join(ratios) + "."]
    failed = False
    if ref in e["methods"] and "learning" in e["methods"][ref]:
        verdict = learned(e["methods"][ref]["learning"], e.get("anchor"))
        failed = verdict.ok is False
        lines += ["", f"Did {ref} learn the task? " + verdict.answer.capitalize()
                  + f" ({verdict.evidence})." + (f" The comparisons with {ref} below draw no verdict from it."
                                                       if failed else "")]
    pairs = e.get("seed_level") or {}
    if pairs:
        shown = [m for m in PAIR_METRICS if goal or m != "success_rate"]
        # against a fixed rate the family also holds the verdict table's simulated-time tests, so that a test
        # read here and there gets one q
        extra = [m for m in VERDICT_METRICS if m not in shown] if _fixed_rate([ref]) is not None else []
        qs = adjusted_p(pairs, [*shown, *extra])
        family = (f"the task's {len(qs)} tests (those below and each method's simulated time per episode, as in "
                  "the verdict table)") if extra and any(k[1] in extra for k in qs) else f"the {len(qs)} tests below"
        lines += ["", f"Seed level ({ref} minus each method: the difference of the means over seeds, its 95% "
                      f"bootstrap interval over seeds and the permutation test over seeds, its p adjusted by "
                      f"Benjamini-Hochberg over {family} (q); a method is called better where the "
                      f"interval excludes 0 and q < {ALPHA:g}, and decisions per episode are read by direction, "
                      f"fewer or more, since an episode that ends early has fewer):", ""]
        for pair, tests in pairs.items():
            other = pair[len(ref) + 1:] if ref and pair.startswith(f"{ref}-") else pair
            parts = []
            for metric, unit in PAIR_METRICS.items():
                t = tests.get(metric)
                if not t or t["n_x"] == 0 or t["n_y"] == 0 or t.get("difference") is None:
                    continue
                if metric == "success_rate" and not goal:
                    continue
                d = 2
                q = qs.get((pair, metric))
                parts.append(f"{t['difference']:+.{d}f}{_ci(t.get('ci'), d)} {unit.format(success=success)}, "
                             f"{_p(t.get('p_value'))}" + ("" if q is None else f", q = {q:.2g}") +
                             f" ({t['n_x']} vs {t['n_y']} seeds): "
                             + (f"no verdict ({ref} did not learn)" if failed else _verdict(metric, t, ref, other, q)))
            if parts:
                lines.append(f"- {ref} vs **{other}**: " + "; ".join(parts) + ".")
        sizes = {(t["n_x"], t["n_y"]) for tests in pairs.values() for t in tests.values()
                 if t.get("exact") and t["n_x"] and t["n_y"]}
        if sizes:
            floor = ", ".join(f"{smallest_exact_p(a, b):.2g} for {a} vs {b}" for a, b in sorted(sizes))
            lines += ["", f"An exact two-sided permutation test cannot go below p = {floor} seeds; an interval that "
                          f"includes 0 shows no difference at these n, which is not evidence of equality."]
    return "\n".join(lines)


def _shown(t: dict | None, q: float | None, alpha: float = ALPHA) -> int:
    """+1 where the seed-level difference (reference minus other) is shown positive (interval above 0 and the
    family-adjusted ``q`` < alpha), -1 where shown negative, 0 where not shown or not tested."""
    if not _tested(t) or q is None or q >= alpha:
        return 0
    lo, hi = t["ci"]
    return 1 if lo > 0 else -1 if hi < 0 else 0


def _share(test: dict, reference_per_seed: Sequence[float] | None) -> str:
    """A seed-level difference of decisions per episode (the reference's mean minus the method's) as a share of
    the reference's mean over its seeds, ``|difference| / mean * 100`` ("24%", "0.34%"); empty where the
    reference's per-seed values are not in the summary."""
    values = [v for v in (reference_per_seed or []) if v is not None and math.isfinite(v)]
    mean = sum(values) / len(values) if values else 0.0
    if mean <= 0:
        return ""
    pct = 100.0 * abs(test["difference"]) / mean
    return f"{pct:.0f}%" if pct >= 10 else f"{pct:.2g}%"


def _baseline_failed(e: dict, ref: str) -> bool:
    """Whether one task's reference ``ref`` did not learn it (:func:`~lyap_rl.report.learning.learned`; a summary
    written before the check has no entry and is not judged)."""
    return "learning" in e["methods"][ref] and learned(e["methods"][ref]["learning"], e.get("anchor")).ok is False


def _verdicts(e: dict, ref: str, check_baseline: bool = True) -> dict[str, dict[str, Any]]:
    """Each method of one task's summary against ``ref`` (the fixed-rate method): its seeds (``"5 vs 5"``), the
    ratio of its decisions per episode to ``ref``'s, its return minus ``ref``'s with the interval, the probability
    that its return beats ``ref``'s, whether both were tested, and the verdict in words (:func:`verdict_table`);
    ``check_baseline=False`` gives the verdicts as read without the baseline check (an earlier study's own)."""
    base = (e["methods"][ref]["final"].get("mean_energy") or {}).get("iqm")
    failed = check_baseline and _baseline_failed(e, ref)  # a baseline that did not learn the task decides nothing
    out: dict[str, dict[str, Any]] = {}
    pairs = {pair: tests for pair, tests in (e.get("seed_level") or {}).items() if pair.startswith(f"{ref}-")}
    qs = adjusted_p(pairs, VERDICT_METRICS)  # the family: every method's three tests against the fixed rate
    for pair, tests in pairs.items():
        other = pair[len(ref) + 1:]
        ret, dec, time = (tests.get(k) for k in ("mean_return", "mean_energy", "mean_sim_time"))
        if not ret or ret.get("difference") is None:
            continue
        m = e["methods"][other]["final"]
        ratio = (m.get("mean_energy") or {}).get("iqm")
        ratio_txt = f"{ratio / base:.2f}x" if ratio is not None and base else "-"
        poi = (e.get("probability_of_improvement", {}).get(f"{ref}>{other}") or {}).get("mean_return")
        # the tests are the reference minus the method: flip them to read as the method against the reference
        fewer = _shown(dec, qs.get((pair, "mean_energy")))
        higher = -_shown(ret, qs.get((pair, "mean_return")))
        shorter = _shown(time, qs.get((pair, "mean_sim_time")))
        returns = RETURN_WORDS[higher]
        # the size of a shown difference, so that a significant 0.3% is not read as a saving like 60%
        share = _share(dec, (e["methods"][ref]["final"].get("mean_energy") or {}).get("per_seed")) if fewer else ""
        size = f"{share} " if share else ""
        tested = _tested(ret) and _tested(dec)
        if not tested:
            words = f"not tested ({ret['n_y']} vs {ret['n_x']} seeds)"
        elif failed:
            words = f"no verdict: {ref} did not learn the task"
        elif shorter == 0:  # episodes alike: fewer decisions are a saving
            words = {1: f"saves {share} of decisions" if share else "saves decisions", 0: "no saving shown",
                     -1: f"{size}more decisions"}[fewer] + f", {returns}"
        else:  # an episode that ends on a failure has fewer decisions: the length is stated first
            length = "shorter episodes (it fails earlier)" if shorter > 0 else f"longer episodes ({ref} fails earlier)"
            words = (f"{length}: " + {1: f"{size}fewer decisions", 0: "decisions not shown to differ",
                                      -1: f"{size}more decisions"}[fewer] + f", {returns}")
        ci = ret.get("ci")
        flip = lambda v: f"{0.0 - v:+.1f}"  # noqa: E731 - the method minus the reference, without a -0.0
        out[other] = {"seeds": f"{ret['n_y']} vs {ret['n_x']}", "tested": tested,
                      "ratio": ratio_txt,
                      "return": flip(ret["difference"]) + (f" [{flip(ci[1])}, {flip(ci[0])}]" if ci else ""),
                      "poi": "-" if poi is None else f"{1 - poi:.2f}", "words": words,
                      # what the verdict says, without its sizes: what a change of verdict compares
                      "category": ("untested" if not tested else "no verdict" if failed
                                   else (fewer, higher, shorter))}
    return out


def _fixed_rate_reference(summary: dict) -> str | None:
    """The summary's reference where it is the fixed-rate method, else None."""
    ref = summary.get("reference")
    return ref if ref is not None and _fixed_rate([ref]) is not None else None


def verdict_table(summary: dict, env: str = "racing") -> str:
    """Markdown: each method against the fixed-rate one (the report's reference, ``--reference sac``), the
    verdict on decisions and return per episode by the rule of :func:`reading` (a difference is shown where its
    seed-level interval excludes 0 and the permutation test rejects at 0.05 after the Benjamini-Hochberg
    adjustment over the task's family: every method's return, decisions and simulated time against the fixed
    rate, :data:`VERDICT_METRICS`).

    Per method: the ratio of its decisions per episode to the fixed rate's (of the IQMs over seeds), whether it
    took fewer or more, its return's difference (its mean minus the fixed rate's, over seeds), the probability
    that its final policy's return beats the fixed rate's (over seeds: ``1 - P(fixed > method)``, ties
    counted half), and the verdict, with the size of a shown difference in decisions per episode as a share of
    the fixed rate's mean over its seeds (:func:`_share`: a significant 0.3% is not a saving like 60%). Where the
    episodes' simulated time is shown to differ (one method fails earlier), fewer decisions are not a saving: the
    verdict states the lengths first.
    """
    e = summary["envs"].get(env)
    if e is None:
        return f"(no {env} runs)"
    ref = _fixed_rate_reference(summary)
    if ref is None:
        return ("(the verdicts compare with the fixed-rate method: build the report with --reference sac, not "
                f"{summary.get('reference')})")
    if ref not in e["methods"]:
        return f"(no {ref} runs on {env}: nothing to compare with)"
    lines = [f"| method | seeds | decisions per episode / {ref}'s | return minus {ref}'s [95% CI] | "
             f"P(return > {ref}'s) | verdict |", "|---|---|---|---|---|---|"]
    for other, v in _verdicts(e, ref).items():
        lines.append(f"| {other} | {v['seeds']} | {v['ratio']} | {v['return']} | {v['poi']} | {v['words']} |")
    return "\n".join(lines)


def overview_table(summary: dict, env: str = "all") -> str:
    """Markdown: :func:`verdict_table`'s verdict of every method on several tasks at once, one row per method
    and one column per task, each cell the ratio of its decisions per episode to the fixed rate's, the verdict
    in words and the seeds compared (``"0.11x: saves 89% of decisions, higher return (5 vs 5)"``).

    ``env`` is ``"all"`` (every task of the summary, in its order) or a comma-separated list of tasks; a cell
    is ``-`` where the method has no verdict on that task (not run there, or no fixed-rate runs to compare
    with).
    """
    names = list(summary["envs"]) if env == "all" else [x.strip() for x in env.split(",") if x.strip()]
    unknown = [x for x in names if x not in summary["envs"]]
    if not names or unknown:
        raise ValueError(f"env must be 'all' or a comma-separated list of the summary's tasks "
                         f"{sorted(summary['envs'])}, got {env!r}")
    ref = _fixed_rate_reference(summary)
    if ref is None:
        return ("(the verdicts compare with the fixed-rate method: build the report with --reference sac, not "
                f"{summary.get('reference')})")
    cells = {x: _verdicts(summary["envs"][x], ref) if ref in summary["envs"][x]["methods"] else {} for x in names}
    methods = list(dict.fromkeys(m for x in names for m in cells[x]))
    lines = [f"| method (against {ref}) | " + " | ".join(f"`{x}`" for x in names) + " |",
             "|---" * (len(names) + 1) + "|"]
    for m in methods:
        # an untested verdict names its seeds already ("not tested (1 vs 1 seeds)")
        row = [f"{v['ratio']}: {v['words']}" + (f" ({v['seeds']})" if v["tested"] else "") if (v := cells[x].get(m))
               else "-" for x in names]
        lines.append(f"| {m} | " + " | ".join(row) + " |")
    return "\n".join(lines)


def _category_words(c: Any, ref: str) -> str:
    if c in ("untested", "no verdict"):
        return {"untested": "not tested", "no verdict": f"no verdict ({ref} did not learn)"}[c]
    fewer, higher, shorter = c
    words = [{1: "fewer decisions", 0: "decisions not shown to differ", -1: "more decisions"}[fewer],
             RETURN_WORDS[higher]]
    if shorter:
        words.insert(0, "shorter episodes" if shorter > 0 else "longer episodes")
    return ", ".join(words)


def verdict_changes(new: dict, old: dict, env: str) -> str:
    """Markdown: each method's verdict against the fixed rate on ``env`` in an earlier study (``old``, a summary)
    and in its redo (``new``), and what changed: the verdicts compared by what they say (decisions fewer, alike or
    more; return higher, alike or lower; episodes' lengths; a baseline that did not learn), not by the sizes of the
    differences (:func:`verdict_table` gives those).

    The earlier study's verdicts are given as it read them, and marked *withdrawn* where its baseline did not learn
    the task by the check of :mod:`~lyap_rl.report.learning`: what the redo changes is what that study said."""
    for name, s in (("new", new), ("old", old)):
        if env not in s["envs"]:
            raise ValueError(f"env must be a task of the {name} summary {sorted(s['envs'])}, got {env!r}")
    refs = [_fixed_rate_reference(s) for s in (new, old)]
    if None in refs or refs[0] != refs[1]:
        return f"(both summaries need the same fixed-rate reference, --reference sac: they have {refs})"
    ref = refs[0]
    e_old, e_new = old["envs"][env], new["envs"][env]
    before = _verdicts(e_old, ref, check_baseline=False) if ref in e_old["methods"] else {}
    after = _verdicts(e_new, ref) if ref in e_new["methods"] else {}
    withdrawn = ref in e_old["methods"] and _baseline_failed(e_old, ref)
    lines = [f"| method (against {ref}) | earlier study | redo | changed |", "|---|---|---|---|"]
    for m in dict.fromkeys([*after, *before]):
        a, b = after.get(m), before.get(m)
        cell = lambda v: "-" if v is None else f"{v['ratio']}: {v['words']} ({v['seeds']})"  # noqa: E731
        if a is None or b is None:
            changed = "not in both"
        elif a["category"] == b["category"]:
            changed = "no"
        else:
            changed = f"{_category_words(b['category'], ref)} -> {_category_words(a['category'], ref)}"
        old_cell = cell(b) + (f"; withdrawn: {ref} did not learn" if withdrawn and b is not None else "")
        lines.append(f"| {m} | {old_cell} | {cell(a)} | {changed} |")
    return "\n".join(lines)
