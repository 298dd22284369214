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

from lyap_rl.io import atomic_write_text, write_json
from lyap_rl.verify import VerificationResult

CLAIMS = [
    "claim1_alpha_m_bounded",
    "claim2_paper_lyapunov",
    "claim3_contraction",
    "claim4_qstar_alpha",
    "claim5_gradient_direction",
    "claim6_robbins_monro",
    "claim7_closed_loop_lq",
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
            d["paper_statement"] = mod.PAPER
            results.append(d)
        results[-1]["module_runtime"] = time.perf_counter() - t0
    return results, errors


def _short(x, n: int = 160) -> str:
    s = json.dumps(x) if not isinstance(x, str) else x
    return s if len(s) <= n else s[: n - 3] + "..."


def write_report(results: list[dict], errors: list[dict], out: Path, quick: bool, runtime: float) -> None:
    out.mkdir(parents=True, exist_ok=True)
    write_json(out / "report.json", {"quick": quick, "runtime": runtime, "results": results, "errors": errors})
    lines = [f"# lyap_rl verification report ({'quick' if quick else 'full'} run, {runtime:.1f} s)", "",
             "Verdicts: **holds** = exact computation, encoded analytic argument or exhausted finite domain; "
             "**refuted** = re-verified counterexample; **inconclusive** = no counterexample found.", "",
             "| claim | paper's statement | checked statement | verdict | evidence | counterexample |",
             "|---|---|---|---|---|---|"]
    for r in results:
        ev = f"{r['method']}; n={r['n_checked']}; margin={r['margin']}"
        lines.append("| {} | {} | {} | **{}** | {} | {} |".format(
            r["claim_id"], r["paper_statement"].replace("|", "/"), r["statement"].replace("|", "/"), r["status"],
            _short(ev, 220).replace("|", "/"), _short(r["counterexample"]).replace("|", "/") if r["counterexample"] else ""))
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
