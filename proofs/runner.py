"""Run every claim module and write report.md + report.json.

``lyap-rl verify [--quick] [--out DIR]``. A refuted claim is a result, not a
failure: the exit code is non-zero only when a check itself raised.
"""

from __future__ import annotations

import importlib
import json
import time
import traceback
from pathlib import Path

from lyap_rl.files import atomic_write_text, write_json
from lyap_rl.verify import VerificationResult

CLAIMS = [
    "claim1_alpha_m_bounded",
    "claim2_paper_lyapunov",
    "claim3_contraction",
    "claim4_qstar_alpha",
    "claim5_gradient_direction",
    "claim6_robbins_monro",
    "claim7_closed_loop_lq",
    "claim8_self_triggered",
]


def run_all(quick: bool = False, seed: int = 0, only: list[str] | None = None) -> tuple[list[dict], list[dict]]:
    """Run the claim modules; returns (results, errors) as JSON-ready dicts."""
    unmatched = [o for o in only or [] if not any(name.startswith(o) for name in CLAIMS)]
    if unmatched:
        raise ValueError(f"only: {unmatched} match no claim module; choose prefixes of {CLAIMS}")
    results, errors = [], []
    for name in CLAIMS:
        if only and not any(name.startswith(o) for o in only):
            continue
        mod = importlib.import_module(f"{__package__}.{name}")
        t0 = time.perf_counter()
        try:
            out: list[VerificationResult] = mod.run(quick=quick, seed=seed)
        except Exception as exc:  # a check that errors is reported, and makes the exit code non-zero
            errors.append({"module": name, "error": repr(exc), "traceback": traceback.format_exc()})
            continue
        for r in out:
            d = r.to_dict()
            d["module"] = name
            # a module states the paper's claim once, or per check where its checks test different sentences
            d["paper_statement"] = mod.PAPER.get(r.claim_id, "") if isinstance(mod.PAPER, dict) else mod.PAPER
            results.append(d)
        results[-1]["module_runtime"] = time.perf_counter() - t0
    return results, errors


SYMBOLS = """\
Symbols, defined once:

| symbol | meaning |
|---|---|
| `alpha_m` | MOSEAC's task-reward multiplier, starting at `alpha_m0`, raised by `psi` when the reward trend falls, capped at `alpha_max` |
| `alpha_eps(alpha_m)` | the per-decision penalty `c (1 - sigmoid(alpha_m - 1))` |
| `R_t`, `R_tau` | task reward of a decision; time term `D_min / D` |
| `R` | MOSEAC's reward `alpha_m R_t R_tau - alpha_eps(alpha_m)` |
| `D`, `D_min`, `D_max` | the hold duration of a decision and its bounds |
| `Q`, `Q*` | the learner's soft Q-function and the exact soft optimum (of a finite semi-MDP or the LQ testbed) |
| `V` | the paper's Lyapunov candidate `1/2 alpha_m^2 + sum (Q - Q*)^2` |
| `gamma`, `g_max` | discount per decision; the largest per-decision discount (`gamma^D_min` per second) |
| `a_k`, `b_k` | critic and actor step sizes at update `k` |
| margin | the checked condition as a number that is `>= 0` exactly where it holds, at the worst case found; `n/a` where a verdict rests on a certificate instead (series) |
"""


def _margin(m) -> str:
    if m is None or (isinstance(m, str) and m in ("nan", "inf", "-inf")) or (isinstance(m, float) and m != m):
        return "n/a (certificate in the evidence)" if m is None or m == "nan" or m != m else str(m)
    return f"{m:.6g}" if isinstance(m, (int, float)) else str(m)


def _block(x) -> list[str]:
    return ["```json", json.dumps(x, indent=2), "```"]


def write_report(results: list[dict], errors: list[dict], out: Path, quick: bool, runtime: float) -> None:
    """report.json (everything) and report.md: per claim, the paper's statement, our reading (the checked
    statement), method, verdict, margin and the full counterexample; nothing truncated."""
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "report.json", {"quick": quick, "runtime": runtime, "results": results, "errors": errors})
    counts = {st: sum(r["status"] == st for r in results) for st in ("holds", "refuted", "inconclusive")}
    lines = [f"# lyap_rl verification report ({'quick' if quick else 'full'} run, {runtime:.1f} s)", "",
             f"{len(results)} checks: {counts['holds']} hold, {counts['refuted']} refuted, "
             f"{counts['inconclusive']} inconclusive.", "",
             "Verdicts: **holds** = exact computation, encoded analytic argument or exhausted finite domain; "
             "**refuted** = a concrete counterexample, re-verified; **inconclusive** = no counterexample found, "
             "no proof either.", "", SYMBOLS,
             "## Summary", "", "| check | verdict | margin | checked statement |", "|---|---|---|---|"]
    for r in results:
        lines.append(f"| [{r['claim_id']}](#check-{r['claim_id']}) | **{r['status']}** | {_margin(r['margin'])} | "
                     f"{r['statement'].replace('|', chr(92) + '|')} |")
    module = None
    for r in results:
        if r["module"] != module:
            module = r["module"]
            lines += ["", f"## {module}"]
        lines += ["", f"### check {r['claim_id']}", "", f"- **The paper:** {r['paper_statement']}",
                  f"- **Our reading (checked statement):** {r['statement']}",
                  f"- **Method:** {r['method']}", f"- **Checked:** {r['n_checked']} cases (seed {r['seed']})",
                  f"- **Verdict:** **{r['status']}**, margin {_margin(r['margin'])}"]
        if r.get("counterexample"):
            lines += ["- **Counterexample:**", ""] + _block(r["counterexample"])
        if r.get("evidence"):
            lines += ["", "- **Evidence:**", ""] + _block(r["evidence"])
    if errors:
        lines += ["", "## Checks that errored", ""] + [f"- {e['module']}: {e['error']}" for e in errors]
    atomic_write_text(out / "report.md", "\n".join(lines) + "\n")


def main(quick: bool = False, out: str | Path = "verify_report", seed: int = 0, only: list[str] | None = None) -> int:
    t0 = time.perf_counter()
    results, errors = run_all(quick, seed, only)
    runtime = time.perf_counter() - t0
    write_report(results, errors, Path(out), quick, runtime)
    width = max(len(r["claim_id"]) for r in results) if results else 5
    for r in results:
        print(f"{r['claim_id']:<{width}}  {r['status']:<12}  {r['statement'][:100]}")
    print(f"{len(results)} checks in {runtime:.1f} s: "
          + ", ".join(f"{s} {sum(r['status'] == s for r in results)}" for s in ("holds", "refuted", "inconclusive"))
          + (f"; {len(errors)} ERRORED" if errors else "") + f" -> {Path(out) / 'report.md'}")
    return 1 if errors else 0
