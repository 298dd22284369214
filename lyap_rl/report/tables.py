"""The report as markdown: the tables (:data:`TABLES`, also what ``lyap-rl report --readme`` writes into a
page), and :func:`write_report`, which writes ``report.md``, ``summary.json`` and the figures."""

from __future__ import annotations

import math
import re
from pathlib import Path
from typing import Any

import numpy as np

from ..diagnostics import plot_diagnostics
from ..environments import env_slug
from ..envs.registry import has_laps
from ..files import atomic_write_text, read_json, remove_stale_temporaries, write_json
from .budget import budget_table
from .learning import baseline_table
from .figures import plot_boxes, plot_duration_maps, plot_learning_curves, plot_pareto
from .metrics import FAILURE_AWARE, LABELS, METRICS_REPORTED, REFERENCE, has_goal
from .prose import _fixed_rate, overview_table, reading, verdict_table
from .records import UNRECORDED, Inventory, Report

# -- output -------------------------------------------------------------------------------------------------

def _fmt(v: Any, d: int = 2) -> str:
    if v is None or (isinstance(v, float) and not math.isfinite(v)):
        return "-"
    return f"{v:.{d}f}" if isinstance(v, float) else str(v)


def _cell(entry: dict | None, d: int) -> str:
    if not entry or entry.get("iqm") is None:
        return "-"
    lo, hi = entry["iqm_ci"]
    return f"{entry['iqm']:.{d}f} [{lo:.{d}f}, {hi:.{d}f}] (n={entry['n']})"


def headline_table(summary: dict, env: str = "racing") -> str:
    """Markdown: per method, IQM [95% CI] over seeds of the final- and best-policy figures."""
    e = summary["envs"].get(env)
    if e is None:
        return f"(no {env} runs)"
    # the failure-aware columns where the summary has them (summaries written before them do not)
    aware = any("time_to_finish" in m["final"] for m in e["methods"].values())
    lines = ["| method | seeds | policy | lap rate | energy per lap | lap time (s) | "
             + ("time to finish (s) | decisions per lap of progress | " if aware else "") + "first lap (train / eval) |",
             "|---|---|---|---|---|---|---|" + ("---|---|" if aware else "")]
    for algo, m in e["methods"].items():
        # a seed that never succeeded is NaN here, and null in a summary.json read back (strict JSON)
        fs_t = [x for x in m["first_success_train"] or [] if x is not None and math.isfinite(x)]
        fs_e = [x for x in m["first_success_eval"] or [] if x is not None and math.isfinite(x)]
        first = (f"{np.median(fs_t):,.0f} / {np.median(fs_e):,.0f} (median of {len(fs_t)}/{len(fs_e)})"
                 if fs_t and fs_e else "-")
        for which in ("final", "best"):
            t_cell = _cell(m[which]["time_per_success"], 2)
            ratio = e.get("lap_time_limit", {}).get("best_lap_over_t_star", {}).get(algo)
            if which == "best" and ratio is not None:
                t_cell += f" = {ratio:.2f} T*"
            lines.append(f"| {algo} | {len(m['seeds'])} | {which} | {_cell(m[which]['success_rate'], 2)} | "
                         f"{_cell(m[which]['energy_per_success'], 1)} | {t_cell} | "
                         + (f"{_cell(m[which].get('time_to_finish'), 2)} | "
                            f"{_cell(m[which].get('decisions_per_progress'), 1)} | " if aware else "")
                         + f"{first if which == 'final' else ''} |")
    if "lap_time_limit" in e:
        lines.append(f"| lap-time limit T* (car model, casadi) | - | standing start | - | - | "
                     f"{e['lap_time_limit']['t_star']:.2f} | " + ("- | - | " if aware else "") + "- |")
    return "\n".join(lines)


def returns_table(summary: dict, env: str = "racing") -> str:
    """Markdown: per method, IQM [95% CI] over seeds of the return, the decisions and the simulated time per
    episode of the final and best policies: the figures of any task, one without a goal too."""
    e = summary["envs"].get(env)
    if e is None:
        return f"(no {env} runs)"
    lines = ["| method | seeds | policy | return | decisions per episode | simulated time per episode (s) |",
             "|---|---|---|---|---|---|"]
    for algo, m in e["methods"].items():
        for which in ("final", "best"):
            lines.append(f"| {algo} | {len(m['seeds'])} | {which} | {_cell(m[which].get('mean_return'), 1)} | "
                         f"{_cell(m[which].get('mean_energy'), 1)} | {_cell(m[which].get('mean_sim_time'), 2)} |")
    return "\n".join(lines)


def stability_table(summary: dict, env: str = "racing") -> str:
    """Markdown: per method, the final policy's lap rate and time, and the training-stability figures
    (with the seeds lapping at each shorter budget, where the runs kept policy snapshots)."""
    e = summary["envs"].get(env)
    if e is None:
        return f"(no {env} runs)"
    budgets = sorted({int(n) for m in e["methods"].values() for n in m.get("snapshots", {})})
    aware = any("lap_rate_after_first_lap" in m["stability"] for m in e["methods"].values())
    head = ("| method | seeds | final lap rate | final lap time (s) | final laps >= 90% | "
            + "".join(f"at {n:,}: laps >= 90% | " for n in budgets)
            + "stays lapped | " + ("lap rate after first lap | " if aware else "")
            + "".join(f"stays lapped from {n:,} | " for n in budgets)
            + "collapses | final / best lap time | Q(s0) / G |")
    lines = [head, "|" + "---|" * (9 + aware + 2 * len(budgets))]

    def count(t: dict) -> str:
        w = t.get("final_success_wilson")
        return f"{t['final_success_seeds']} of {t['seeds']}" + (f" [{w[0]:.2f}, {w[1]:.2f}]" if w else "")

    def stays(st_: dict) -> str:
        if "stays_lapped_seeds" not in st_:
            return _fmt(st_["stays_lapped"])
        return f"{_fmt(st_['stays_lapped'])} (n={st_['stays_lapped_seeds']})"

    def after(st_: dict) -> str:
        a = st_.get("lap_rate_after_first_lap")
        if not a or a.get("mean") is None:
            return "-"
        ci = f" [{a['ci'][0]:.2f}, {a['ci'][1]:.2f}]" if a.get("ci") else ""
        return f"{a['mean']:.2f}{ci} (n={a['n']})"

    for algo, m in e["methods"].items():
        st_ = m["stability"]
        snaps = "".join((f"{count(t)} | " if (t := m.get("snapshots", {}).get(str(n))) else "- | ") for n in budgets)
        late = "".join(f"{_fmt(t.get('stays_lapped_from'))} | " if (t := m.get("snapshots", {}).get(str(n)))
                       else "- | " for n in budgets)
        lines.append(f"| {algo} | {len(m['seeds'])} | {_cell(m['final']['success_rate'], 2)} | "
                     f"{_cell(m['final']['time_per_success'], 2)} | {count(st_)} | "
                     f"{snaps}{stays(st_)} | " + (f"{after(st_)} | " if aware else "")
                     + f"{late}{sum(m.get('collapses', []))} | "
                     f"{_fmt(st_.get('final_over_best_time'), 3)} | {_fmt(st_.get('value_ratio'))} |")
    return "\n".join(lines)


def paired_table(summary: dict, env: str = "racing") -> str:
    """Markdown: per method with a policy average and its trained actor (:func:`paired_with_actor`), the mean
    and per-seed fractions of evaluations that lapped in every episode, both from the later first lap."""
    e = summary["envs"].get(env)
    pairs = {a: m["paired_with_actor"] for a, m in (e or {}).get("methods", {}).items() if m.get("paired_with_actor")}
    if not pairs:
        return f"(no {env} runs with a policy average and its trained actor)"
    lines = ["| method | seeds | stays lapped, average | stays lapped, actor | per seed (average / actor) |",
             "|---|---|---|---|---|"]
    lines += [f"| {a} | {len(p['seeds'])} | {p['mean_average']:.2f} | {p['mean_actor']:.2f} | "
              + ", ".join(f"{k}: {x:.2f} / {y:.2f}" for k, x, y in
                          zip(p["seeds"], p["stays_lapped_average"], p["stays_lapped_actor"])) + " |"
              for a, p in pairs.items()]
    return "\n".join(lines)


def seed_level_table(summary: dict, env: str = "racing") -> str:
    """Markdown: per pair (reference - method) and metric of the final policies, the difference of means
    over seeds with its 95% bootstrap interval, the permutation test's p, and the seeds used (and left out);
    on a task without a goal (:func:`~lyap_rl.report.metrics.has_goal`) no success rate."""
    e = summary["envs"].get(env)
    if not e or not e.get("seed_level"):
        return f"(no {env} comparison at the seed level)"
    goal = has_goal(e)
    lines = ["| pair | metric | difference of means [95% CI] | p (permutation) | seeds (left out: no value) |",
             "|---|---|---|---|---|"]
    for pair, tests in e["seed_level"].items():
        for metric, t in tests.items():
            if t["n_x"] == 0 and t["n_y"] == 0:  # a metric neither method has (energy per lap on a task without laps)
                continue
            if metric == "success_rate" and not goal:  # 0 against 0 on every seed: a task without successes
                continue
            ci = f" [{t['ci'][0]:.2f}, {t['ci'][1]:.2f}]" if t.get("ci") else ""
            kind = "" if t["exact"] else " (Monte Carlo)"
            left = (f" ({t['excluded_x']} / {t['excluded_y']})" if t["excluded_x"] or t["excluded_y"] else "")
            lines.append(f"| {pair} | {LABELS.get(metric, metric)} | {_fmt(t['difference'])}{ci} | "
                         f"{_fmt(t['p_value'], 3)}{kind} | {t['n_x']} / {t['n_y']}{left} |")
    return "\n".join(lines)


TABLES = {"headline": headline_table, "stability": stability_table, "paired": paired_table,
          "seed-level": seed_level_table, "returns": returns_table, "reading": reading, "budget": budget_table,
          "verdict": verdict_table, "overview": overview_table, "baseline": baseline_table}


def episodes_table(summary: dict, env: str = "racing") -> str:
    e = summary["envs"].get(env)
    if e is None:
        return ""
    ref = summary.get("reference", REFERENCE)
    lines = ["| method | laps | energy N / mean / SD / SE / COV | lap time N / mean / SD / SE / COV | "
             f"energy vs {ref}: t (df), p, Shapiro-Wilk p | time vs {ref}: t (df), p, Shapiro-Wilk p |",
             "|---|---|---|---|---|---|"]

    def desc(d):
        return "-" if not d else f"{d['n']} / {d['mean']:.2f} / {d['sd']:.2f} / {d['se']:.2f} / {d['cov']:.3f}"

    def test(t):
        return "-" if not t else f"{_fmt(t['t'])} ({t['df']}), {t['p_value']:.2g}, {_fmt(t['shapiro_p'], 3)}"

    for algo, ep in e["episodes"].items():
        lines.append(f"| {algo} | {ep['successes']}/{ep['episodes']} | {desc(ep.get('energy'))} | "
                     f"{desc(ep.get('time'))} | {test(ep.get(f'energy_vs_{ref}'))} | "
                     f"{test(ep.get(f'time_vs_{ref}'))} |")
    return "\n".join(lines)


def runs_section(inv: Inventory) -> list[str]:
    """The report's account of its runs: how many it used, and each one left out or used in part, with why."""
    used = inv.to_dict()["used"]
    lines = [f"**Runs used**: {len(used)} evaluated runs; missing {len(inv.missing)}, broken {len(inv.broken)}, "
             f"outside the plan {len(inv.unplanned)}, used in part {len(inv.incomplete)}.", ""]
    for title, part in (("Missing (training logs in the curves only)", inv.missing), ("Broken (left out)", inv.broken),
                        ("Outside the plan (left out)", inv.unplanned), ("Used in part", inv.incomplete)):
        if part:
            lines += [f"{title}:", ""] + [f"- `{n}`: {why}" for n, why in part.items()] + [""]
    return lines


def provenance_section(summary: dict) -> list[str]:
    """Which code and which machines trained the report's runs (``summary`` ``code`` and ``machines``, from each
    run's ``provenance.json``), with a warning where they are more than one."""
    lines: list[str] = []
    for key, title, what in (("code", "Trained by", "versions of the code"), ("machines", "On", "machines")):
        seen = summary.get(key) or {}
        if not seen:
            continue
        lines += [f"**{title}**: " + "; ".join(f"{label} ({len(names)} run{'s' * (len(names) != 1)})"
                                              for label, names in seen.items()) + "."]
        known = [label for label in seen if label != UNRECORDED]
        if len(known) > 1:
            lines += ["", f"These runs were trained by {len(known)} {what} (a run stopped and resumed across a "
                      f"change counts under both; `summary.json` `{key}` lists them): a difference between "
                      "methods or seeds may be theirs. Retrain on one to compare."]
        lines.append("")
    return lines


def _success_sections(s: dict, env: str) -> list[str]:
    """The parts of an environment's report that count successes: the lap-time limit, training stability,
    snapshots, a policy average against its actor, where failures ended, and the paper's protocol."""
    e = s["envs"][env]
    lines: list[str] = []
    if "lap_time_limit" in e:
        lt = e["lap_time_limit"]
        lines += [f"Lap-time limit T* = {lt['t_star']:.2f} s (standing start, the point-mass car model of "
                  "`lyap_rl.envs.min_time`); best-policy lap time (IQM) / T*: "
                  + ", ".join(f"{a} {_fmt(r)}" for a, r in lt["best_lap_over_t_star"].items()), ""]
    lines += ["Training stability: seeds whose final policy lapped in >= 90% of its evaluation episodes, the "
              "fraction of periodic evaluations after the first lap in which every episode lapped (mean over "
              "seeds), collapses (stretches of evaluations without a lap after the first all-lap one, summed over "
              "seeds; `lyap_rl.diagnostics`), the final policy's lap time over the best checkpoint's, and "
              "Q(s0) / G: the critic's value of the start over the realised discounted return of the same training "
              "episodes, last 10k decisions, median over seeds (about 1 for a critic that knows its returns):",
              "",
              stability_table(s, env), ""]
    budgets = sorted({int(n) for m in e["methods"].values() for n in m.get("snapshots", {})})
    if budgets:
        lines += ["Final policies at shorter budgets (policy snapshots of the same runs, which equal the final "
                  "policies of runs of that length):", "",
                  "| budget | method | lap rate | energy per lap | lap time (s) | seeds lapping >= 90% |",
                  "|---|---|---|---|---|---|"]
        for n in budgets:
            for algo, m in e["methods"].items():
                t = m.get("snapshots", {}).get(str(n))
                if t is not None:
                    lines.append(f"| {n:,} | {algo} | {_cell(t['success_rate'], 2)} | "
                                 f"{_cell(t['energy_per_success'], 1)} | {_cell(t['time_per_success'], 2)} | "
                                 f"{t['final_success_seeds']} of {t['seeds']} |")
        lines.append("")
    if any(m.get("paired_with_actor") for m in e["methods"].values()):
        lines += ["A policy average against its own trained actor (`~actor`, the same training runs): the fraction "
                  "of periodic evaluations in which every episode lapped, both counted from the later of their "
                  "first laps:", "", paired_table(s, env), ""]
    fails = {a: m["final_failures_at"] for a, m in e["methods"].items() if m.get("final_failures_at")}
    if fails:
        lines += ["Where the final policies' failed evaluation episodes ended (lap progress, bins of 0.05: "
                  "count over seeds):", "", "| method | failed episodes | ended at progress |", "|---|---|---|"]
        lines += [f"| {a} | {sum(f.values())} | " + ", ".join(f"{k}: {n}" for k, n in f.items()) + " |"
                  for a, f in fails.items()]
        lines.append("")
    lines += ["The paper's protocol, for comparison only: best policies on the shared evaluation episodes, "
              "pooled over seeds and paired on episodes both methods lapped. These t-tests treat the repeated "
              "starts and the episodes of one training run as independent, so their p-values overstate the "
              "evidence; the Shapiro-Wilk p beside each is the normality test of the paired differences that "
              "the t-test assumes. Use the seed-level table above for inference.", "",
              episodes_table(s, env), ""]
    return lines


def write_report(report: Report, out: str | Path | None = None, figures: bool | str = True) -> Path:
    """Write report.md, summary.json and the figures; returns the report.md path.

    ``figures``: True draws them, False draws none, ``"keep"`` draws none and lists the figures the folder's
    previous ``summary.json`` named that are still there (a committed study's summary re-derived from its packed
    records, whose racing duration maps needed checkpoints that were not kept)."""
    if figures not in (True, False, "keep"):
        raise ValueError(f"figures must be True, False or 'keep', got {figures!r}")
    out = Path(out or report.out)
    out.mkdir(parents=True, exist_ok=True)
    remove_stale_temporaries(out)  # a report killed while writing its figures leaves NAME.*.tmp behind
    s = report.summary
    figs: dict[str, list[str]] = {}
    if figures == "keep":
        before = read_json(out / "summary.json", "report summary").get("figures", {}) \
            if (out / "summary.json").is_file() else {}
        figs = {env: [f for f in names if (out / f).is_file()] for env, names in before.items() if env in s["envs"]}
    elif figures:
        for env in s["envs"]:
            slug = env_slug(env)  # gym:ID, a factory path: no ':' or '/' in a file name
            figs[env] = [p.name for p in (plot_learning_curves(report, env, out / f"curves_{slug}.png"),
                                          plot_boxes(report, env, out / f"boxes_{slug}.png"),
                                          plot_pareto(report, env, out / f"pareto_{slug}.png")) if p is not None]
            for method in s["envs"][env]["methods"]:
                rs = sorted((r for r in report.runs if r.env == env and r.method == method), key=lambda r: r.seed)
                safe = re.sub(r"[^A-Za-z0-9_.-]", "_", method)
                p = plot_diagnostics([(f"seed {r.seed}", r.metrics, r.evals) for r in rs],
                                     out / f"diagnostics_{slug}_{safe}.png")
                if p is not None:
                    figs[env].append(p.name)
        for env in [e for e in s["envs"] if has_laps(e)]:  # the task declares its track (EnvEntry.laps)
            m = plot_duration_maps(report, out / f"duration_map_{env_slug(env)}.png", env=env)
            if m is not None:
                figs[env].append(m.name)
    s["figures"] = figs
    write_json(out / "summary.json", s)
    lines = ["# Sweep report", "",
             "IQM [95% stratified-bootstrap CI] over training seeds (rliable). On a task with a goal: energy = "
             "control decisions per success (racing: per lap; CTCO: option starts); energy and time per success "
             "only over seeds whose policy succeeded (n); the racing lap time at the moment the car crosses the "
             "line (interpolated between physics steps; the episode ends with that hold); time to finish counts a "
             "failed episode at the time limit and decisions per lap of progress count every episode, so both "
             "cover every seed. A task where no episode ever succeeded (one without a goal) is reported by its "
             "return and decisions per episode only.", ""]
    if len(s.get("sources", [])) > 1:
        lines += ["Runs from the sweep folders " + ", ".join(f"`{p}`" for p in s["sources"]) + "; training seeds "
                  + ", ".join(map(str, s["seeds"])) + ".", ""]
    lines += runs_section(report.inventory) + provenance_section(s)
    if len(s["envs"]) > 1 and _fixed_rate([s.get("reference") or ""]) is not None:
        lines += [f"## Every task against the fixed rate ({s['reference']})", "",
                  "Each task's verdict (its section below; `lyap_rl.report.prose.overview_table`): decisions per "
                  f"episode over {s['reference']}'s, the verdict on decisions and return, the seeds compared.", "",
                  overview_table(s, "all"), ""]
    for env, e in s["envs"].items():
        goal = has_goal(e)
        lines += [f"## {env}", ""] + ([headline_table(s, env), ""] if goal else
                                      ["No episode succeeded on this task (no goal, or none reached): the methods "
                                       "are compared by return and decisions per episode.", ""])
        lines += ["Return, decisions and simulated time per episode (IQM [95% CI] over seeds, every evaluated seed):",
                  "", returns_table(s, env), ""]
        if e["probability_of_improvement"]:
            keys = (*METRICS_REPORTED, *FAILURE_AWARE) if goal else ("mean_return",)
            lines += [f"Probability that {s.get('reference', REFERENCE)}'s final policy improves on the other method, "
                      + ("over seeds, every seed counted (a seed that never succeeded is the worst outcome of energy "
                         "and time per success; lower is better for energy and times):" if goal else
                         "over seeds, in return (higher is better):"), "",
                      "| pair | " + " | ".join(LABELS[m] for m in keys) + " |", "|---" * (len(keys) + 1) + "|"]
            for pair, poi in e["probability_of_improvement"].items():
                lines.append(f"| {pair} | " + " | ".join(_fmt(poi.get(m)) for m in keys) + " |")
            lines.append("")
        if e.get("seed_level"):
            lines += ["Seed-level inference (the training seed is the unit of replication): difference of the "
                      "methods' means over seeds of each final-policy figure, 95% percentile interval of a bootstrap "
                      "that resamples each method's seeds, and a two-sided permutation test over seeds (exact when "
                      "the relabellings can be enumerated); energy and time per success leave out the seeds without "
                      "a success, the time to finish and decisions per lap of progress count every seed:", "",
                      seed_level_table(s, env), "", "Reading (generated from these figures, "
                      "`lyap_rl.report.prose`):", "", reading(s, env), ""]
        if any("learning" in m for m in e["methods"].values()):
            lines += ["Did each method learn the task? Its gain in return from its first periodic evaluation to its "
                      "final policy over seeds (bootstrap interval, one-sided sign-flip test), and the reference "
                      "against its anchor where the report has one (`lyap_rl.report.learning`):", "",
                      baseline_table(s, env), ""]
        if e.get("seed_level") and _fixed_rate([s.get("reference") or ""]) is not None:
            lines += [f"Against the fixed rate ({s['reference']}): the verdict on decisions and return per episode "
                      "(`lyap_rl.report.prose.verdict_table`):", "", verdict_table(s, env), ""]
        if goal:  # stability, snapshots, failures and the paper's protocol count successes
            lines += _success_sections(s, env)
        if e.get("budget"):
            lines += ["Were the runs long enough? Where each method's mean evaluation curve rose (return) and settled "
                      "(decisions per episode), by the rule a pilot's budget is chosen with (`lyap_rl.report.budget`):",
                      "", budget_table(s, env), ""]
        lines += [f"![{f}]({f})" for f in figs.get(env, [])] + [""]
    atomic_write_text(out / "report.md", "\n".join(lines))
    return out / "report.md"
