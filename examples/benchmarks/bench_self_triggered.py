"""Self-triggered control against fixed-rate and learned timing: decisions and outcome on two tasks.

Run: ``python examples/benchmarks/bench_self_triggered.py [--learners runs/point-mass]`` (about 2 minutes).

- **Racing car** (seeds 0-4, the car's start noise): the reference driver at 20 Hz, with the hand rule (0.2 s on
  straights, 0.05 s in corners), with the speed-scheduled self-triggered hold
  (:class:`lyap_rl.envs.driver.SelfTriggeredDriver`, decay fractions 0.5 and 0.8) and with the speed-scheduled
  periodic hold of the same guarantee (``periodic=True``: the longest hold certified for every error state at
  the car's speed, the baseline of state-dependent triggering) and with the input-to-state-stable rule
  (``robust=True``, the curvature mismatch bounded from the track): lap time, decisions per lap,
  the share of holds the Lyapunov condition shortened below ``d_max``, and how often the measured lateral error
  rose above the model's envelope over a hold (the guarantee's assumptions checked on the simulated car) and
  above the robust (ISS) envelope with the track's curvature-mismatch bound.
- **Point mass** (20 evaluation episodes from seed 12345, by :func:`lyap_rl.evaluate.evaluate`, as a trained
  policy is evaluated): the LQR with the self-triggered hold, the same LQR at its periodic hold (the same
  guarantee at a constant period) and at a fixed 20 Hz, and, with
  ``--learners SWEEP_FOLDER`` (``lyap-rl sweep examples/sweeps/point-mass.json``), the four learners' final
  policies, per seed, on the same episodes.

- **Tabuada's example** (:func:`tabuada`): the certified holds over 720 directions against each direction's
  exact crossing, computed apart from the controller, and the tangency direction.

Writes ``examples/results/self-triggered/results.json`` and prints the tables (:func:`tables`); ``--fill`` also
writes them and the sentences that carry their figures (:func:`prose`) into the README and docs pages
(:data:`PAGES`; a test checks that they are still these tables). ``--reuse-learners`` keeps the learners' rows of
the committed results when no sweep folder is given.
"""

from __future__ import annotations

import argparse
import json
import math
from pathlib import Path

import numpy as np

RESULTS = Path(__file__).resolve().parents[1] / "results" / "self-triggered"
SEEDS = (0, 1, 2, 3, 4)
DECAYS = (0.5, 0.8)


class _Recording:
    """Wraps a self-triggered driver's ``_duration`` to keep ``(e, v, hold)`` of every decision."""

    def __init__(self, driver) -> None:
        self.rows: list[tuple[np.ndarray, float, float]] = []
        inner = driver._duration

        def record(e, v, window):
            d = inner(e, v, window)
            self.rows.append((np.array(e, dtype=float), float(v), float(d)))
            return d

        driver._duration = record


def _envelope_exceedances(driver, rows) -> float:
    """Share of holds after which ``V_1(e_next) > exp(-lambda_1 v D) V_1(e)`` on the simulated car, with
    ``P_1 = v_0 P(v_0)`` and ``lambda_1 = lambda(v_0) / v_0`` from the controller at the grid's first speed."""
    t, v0 = driver.triggers[0], float(driver.speed_grid[0])
    P1, lam1 = t.P * v0, t.decay / v0
    over = [(e1 @ P1 @ e1) > math.exp(-lam1 * v * d) * (e0 @ P1 @ e0) * (1 + 1e-9)
            for (e0, v, d), (e1, _, _) in zip(rows[:-1], rows[1:])]
    return float(np.mean(over)) if over else float("nan")


def _robust_exceedances(driver, rows, w_bar: float) -> tuple[float, float]:
    """Share of holds after which ``N_1(e_next) > e^{-lambda_1 l / 2} N_1(e) + w_bar beta_1(l)`` (the robust
    envelope over the ``l = v D`` metres of the hold, distance-domain quantities as in
    :func:`_envelope_exceedances`), and the smallest ``w_bar`` with no exceedance over these holds."""
    from lyap_rl.robust_hold import disturbance_gain

    t, v0 = driver.triggers[0], float(driver.speed_grid[0])
    P1, lam1 = t.P * v0, t.decay / v0
    span = max(v * d for _, v, d in rows) * 1.01
    beta1 = disturbance_gain([[0.0, 1.0], [0.0, 0.0]], P1, [[0.0], [1.0]], span, span / 4000)
    norm = lambda e: math.sqrt(max(float(e @ P1 @ e), 0.0))  # noqa: E731
    over, needed = [], 0.0
    for (e0, v, d), (e1, _, _) in zip(rows[:-1], rows[1:]):
        ell = v * d
        gap = norm(e1) - math.exp(-lam1 * ell / 2) * norm(e0)
        over.append(gap > w_bar * beta1(ell) * (1 + 1e-9))
        needed = max(needed, gap / beta1(ell))
    return (float(np.mean(over)) if over else float("nan")), needed


def racing(seeds=SEEDS, decays=DECAYS) -> dict:
    from lyap_rl.envs import RacingConfig, make_racing
    from lyap_rl.envs.driver import ReferenceDriver, SelfTriggeredDriver, drive_lap

    out: dict[str, dict] = {}

    def add(name, seed, lap, extra=None):
        row = out.setdefault(name, {"seeds": [], "lap_completed": [], "lap_time": [], "decisions": []})
        row["seeds"].append(seed)
        row["lap_completed"].append(bool(lap.lap_completed))
        row["lap_time"].append(lap.lap_time)
        row["decisions"].append(lap.decisions)
        for k, v in (extra or {}).items():
            row.setdefault(k, []).append(v)

    for seed in seeds:
        add("20 Hz", seed, drive_lap(make_racing(RacingConfig(fixed_rate_hz=20.0), seed=seed)))
        env = make_racing(seed=seed)
        add("hand rule", seed, drive_lap(env, ReferenceDriver(env, elastic=True)))
        for rule in ("self-triggered", "periodic", "robust"):
            for frac in decays:
                env = make_racing(seed=seed)
                drv = SelfTriggeredDriver(env, decay_fraction=frac, periodic=rule == "periodic",
                                          robust=rule == "robust")
                rec = _Recording(drv)
                lap = drive_lap(env, drv)
                holds = np.array([d for _, _, d in rec.rows])
                above_robust, needed = _robust_exceedances(drv, rec.rows, drv.disturbance_bound)
                add(f"{rule} ({frac})", seed, lap,
                    {"shortened": float(np.mean(holds < env.durations.d_max - 1e-9)),
                     "above_envelope": _envelope_exceedances(drv, rec.rows),
                     "above_robust_envelope": above_robust, "disturbance_needed": needed,
                     "disturbance_bound": drv.disturbance_bound, "uncertified": drv.uncertified_holds,
                     "saturated_steering": drv.saturated_steering})
    return out


def point_mass(episodes: int = 20, seed: int = 12345) -> dict:
    from lyap_rl.environments import make_env
    from lyap_rl.evaluate import evaluate
    from lyap_rl.triggering import SelfTriggeredLQR

    env = make_env("point_mass")
    ctrl = SelfTriggeredLQR([[0, 1], [0, 0]], [[0], [1]], Q=np.eye(2), R=[[0.1]], decay_fraction=0.5,
                            d_min=0.05, d_max=0.25, dt=0.05, u_max=1.0)

    class Periodic:  # the same LQR at a fixed 20 Hz on the fixed-rate env (action: the control only)
        def act(self, obs, deterministic=True):
            return ctrl.control(np.asarray(obs)[:2])

    out = {}
    hold = ctrl.periodic_hold()
    for name, agent, e in (("self-triggered LQR (0.5)", ctrl, env),
                           (f"LQR at its periodic hold ({hold:g} s)", Periodic(),
                            make_env("point_mass", fixed_rate_hz=1.0 / hold)),
                           ("LQR at 20 Hz", Periodic(), make_env("point_mass", fixed_rate_hz=20.0))):
        s = evaluate(agent, e, episodes, seed).summary()
        out[name] = {k: s[k] for k in ("episodes", "success_rate", "mean_energy", "mean_return", "mean_sim_time")}
    # the true bound (found past d_max) and the admissible period it gives (cut at d_max), reported apart
    out["periodic_bound"] = ctrl.periodic_bound()
    out["periodic_hold"] = hold
    return out


def tabuada(directions: int = 720) -> dict:
    """Tabuada's example (``A = [[0, 1], [-2, 3]]``, gain ``[1, -4]`` in his convention, decay fraction 0.5, holds in
    [0.01, 2] s): the certified holds over ``directions`` angles against the exact crossing of each, and the
    tangency direction where ``f`` touches 0 before it crosses (found by bisection on the exact crossing)."""
    from lyap_rl.triggering import SelfTriggeredLQR
    from lyap_rl.verify.holds import exact_crossing

    def _exact_crossing(ctrl, x, horizon, step=1e-3):  # the scan's step, as the benchmark chose it
        return exact_crossing(ctrl, x, horizon, points=int(round(horizon / step)))

    ctrl = SelfTriggeredLQR([[0.0, 1.0], [-2.0, 3.0]], [[0.0], [1.0]], K=[[-1.0, 4.0]], decay_fraction=0.5,
                            d_min=0.01, d_max=2.0, dt=0.01)
    unit = lambda deg: np.array([math.cos(math.radians(deg)), math.sin(math.radians(deg))])  # noqa: E731
    holds, gaps = [], []
    for deg in np.linspace(0.0, 180.0, directions, endpoint=False):
        cert = ctrl.certify(unit(deg))
        exact, _ = _exact_crossing(ctrl, unit(deg), ctrl.d_max)
        holds.append(cert.hold)
        gaps.append(min(exact, ctrl.d_max) - min(cert.certified_to, ctrl.d_max))
    # the tangency: the exact crossing jumps from the late crossing to the touch between these two angles
    lo, hi = 150.79, 150.80
    late, _ = _exact_crossing(ctrl, unit(lo), ctrl.d_max)
    for _ in range(40):
        mid = (lo + hi) / 2
        if abs(_exact_crossing(ctrl, unit(mid), ctrl.d_max, step=2e-4)[0] - late) < 0.1:
            lo = mid
        else:
            hi = mid
    cross, touch = _exact_crossing(ctrl, unit(lo), ctrl.d_max, step=2e-4)
    near = {f"{k:g}": {"certificate": ctrl.certify(unit(lo - k)).certified_to,
                       "exact": _exact_crossing(ctrl, unit(lo - k), ctrl.d_max, step=2e-4)[0]} for k in (1e-4, 1e-6)}
    return {"directions": directions, "hold_min": float(min(holds)), "hold_max": float(max(holds)),
            "max_gap_s": float(max(gaps)), "past_exact": int(sum(g < -1e-9 for g in gaps)),
            "periodic_bound": ctrl.periodic_bound(), "tangency_deg": lo, "cross_s": cross, "touch_s": touch,
            "near_tangency": near}


def learners(folder: Path) -> dict:
    """The final policies' evaluation summaries per method and seed, from a point-mass sweep folder."""
    from lyap_rl.report import inventory

    out: dict[str, dict] = {}
    keys = ("success_rate", "mean_energy", "mean_return", "mean_sim_time")
    for r in sorted((r for r in inventory(folder).runs if r.final is not None), key=lambda r: (r.method, r.seed)):
        row = out.setdefault(r.method, {"seeds": [], **{k: [] for k in keys}})
        row["seeds"].append(r.seed)
        for k in keys:
            row[k].append(r.final["summary"][k])
    return out


def _ms(x) -> str:
    x = np.asarray(x, dtype=float)
    return f"{x.mean():.2f}" if len(x) == 1 else f"{x.mean():.2f} +- {x.std(ddof=1):.2f}"


def tables(res: dict, part: str = "all") -> str:
    """Markdown tables of ``res`` (the dict this script writes): mean +- standard deviation over seeds;
    ``part``: ``"racing"``, ``"point_mass"`` or ``"all"``."""
    if part not in ("all", "racing", "point_mass"):
        raise ValueError(f"part must be 'all', 'racing' or 'point_mass', got {part!r}")
    racing_lines = ["| racing driver | laps | lap time (s) | decisions per lap | holds shortened | above envelope "
                    "| above robust envelope |", "|---|---|---|---|---|---|---|"]
    for name, r in res["racing"].items():
        n, k = len(r["seeds"]), sum(r["lap_completed"])
        sh, ab, rb = (_ms(r[key]) if key in r else "-" for key in ("shortened", "above_envelope",
                                                                    "above_robust_envelope"))
        racing_lines.append(f"| {name} | {k}/{n} | {_ms(r['lap_time'])} | {_ms(r['decisions'])} | {sh} | {ab} "
                            f"| {rb} |")
    lines = ["| point mass | n | success | decisions per episode | return | time (s) |", "|---|---|---|---|---|---|"]
    for name, r in res["point_mass"].items():
        if name in ("periodic_bound", "periodic_hold"):
            continue
        lines.append(f"| {name} | 1 ({r['episodes']} episodes) | {r['success_rate']:.2f} | {r['mean_energy']:.2f} "
                     f"| {r['mean_return']:.2f} | {r['mean_sim_time']:.2f} |")
    for name, r in res.get("learners", {}).items():
        lines.append(f"| {name} (final policy) | {len(r['seeds'])} seeds | {_ms(r['success_rate'])} | "
                     f"{_ms(r['mean_energy'])} | {_ms(r['mean_return'])} | {_ms(r['mean_sim_time'])} |")
    if part == "racing":
        return "\n".join(racing_lines)
    if part == "point_mass":
        return "\n".join(lines)
    return "\n".join(racing_lines + [""] + lines)


def _mean(res: dict, name: str, key: str) -> float:
    return float(np.mean(res["racing"][name][key]))


def _sat(res: dict) -> str:
    rows = [r for r in res["racing"].values() if "saturated_steering" in r]
    sat, dec = sum(sum(r["saturated_steering"]) for r in rows), sum(sum(r["decisions"]) for r in rows)
    return f"{sat} of {dec:,}"


def _robust_prose(res: dict) -> str:
    st, per, rb = (res["racing"][k] for k in ("self-triggered (0.5)", "periodic (0.5)", "robust (0.5)"))
    w_bar = float(np.max(st["disturbance_bound"]))
    needed = max(float(np.max(r["disturbance_needed"])) for r in (st, per))
    return (f"With the curvature mismatch bounded from the track (`w_bar = {w_bar:.3f}` 1/m: the held preview "
            "feed-forward against the track's curvature over any hold, "
            "`SelfTriggeredDriver.curvature_disturbance_bound`), the input-to-state-stable envelope "
            "`N(e) <= e^{-lambda l/2} N(e_k) + w_bar beta(l)` is exceeded after "
            f"{float(np.mean(st['above_robust_envelope'])):.0%} of the self-triggered holds and "
            f"{float(np.mean(per['above_robust_envelope'])):.0%} of the periodic ones. The envelope is the "
            "linear model's, with the curvature mismatch as its disturbance, and it holds for the certified hold as "
            "it is; tyre slip, the nonlinear kinematics and the speed changing within a hold stay outside its "
            "assumptions, and the largest mismatch any observed hold needed to stay inside, "
            f"{needed:.3f} 1/m, is the slack that absorbed them. "
            "The robust rule, which shortens a hold until the disturbance takes at most half of its decrease "
            f"(`robust=True`, sigma = 0.5), shortened {float(np.mean(rb['shortened'])):.0%} of its holds below "
            f"`d_max` and needs {float(np.mean(rb['decisions'])):.1f} decisions per lap (a mean hold of "
            f"{float(np.mean(np.array(rb['lap_time']) / np.array(rb['decisions']))):.3f} s, more decisions than at "
            f"20 Hz; lap {float(np.mean(rb['lap_time'])):.2f} s): the car's lateral error stays inside the rule's "
            "ball, where no hold contracts and `d_min` is held, so on this car it buys nothing over the nominal rule.")


def prose(res: dict, part: str = "racing") -> str:
    """The sentences that carry the tables' figures (``part``: ``"racing"`` or ``"point_mass"``), written from
    ``res`` so that no figure is copied by hand."""
    if part == "racing":
        st, per, hz = "self-triggered (0.5)", "periodic (0.5)", "20 Hz"
        d = {k: _mean(res, k, "decisions") for k in (st, per, hz, "hand rule", "self-triggered (0.8)")}
        lap = {k: _mean(res, k, "lap_time") for k in (st, per, hz)}
        n = len(res["racing"][st]["seeds"])
        unc = sum(sum(r.get("uncertified", [0])) for r in res["racing"].values())
        return (f"On the car (seeds 0-{n - 1}), the certified self-triggered hold needs {d[st]:.1f} decisions per "
                f"lap against the 20 Hz driver's {d[hz]:.0f} and the hand rule's {d['hand rule']:.1f}, for a lap "
                f"{lap[st] - lap[hz]:.2f} s slower than at 20 Hz ({lap[st]:.2f} s against {lap[hz]:.2f} s). Against "
                f"20 Hz the saving ({1 - d[st] / d[hz]:.0%}) is capped by the task's `d_max = 0.2 s` (no driver can "
                "save more than 75%), so it measures the duration bound more than the triggering. The fair "
                f"baseline, the speed-scheduled periodic hold with the same guarantee, needs {d[per]:.1f} decisions "
                f"per lap ({lap[per]:.2f} s): state-dependent triggering saves {1 - d[st] / d[per]:.0%} of the "
                f"decisions on top of it. The condition shortened {_mean(res, st, 'shortened'):.0%} of the "
                f"self-triggered holds below `d_max`, at high speed; decay fractions 0.5 and 0.8 give {d[st]:.1f} and "
                f"{d['self-triggered (0.8)']:.1f} decisions because `d_max` binds most of the time. The linear "
                f"model's envelope is exceeded on the simulated car after {_mean(res, st, 'above_envelope'):.0%} of "
                f"the self-triggered holds and {_mean(res, per, 'above_envelope'):.0%} of the periodic ones "
                f"(uncertified holds over every driver and seed: {unc}; decisions whose steering saturated, which "
                f"the guarantee does not cover: {_sat(res)}).") + (" " + _robust_prose(res) if
                                                                             "robust (0.5)" in res["racing"] else "")
    if part == "point_mass":
        pm = res["point_mass"]
        rows = {k: v for k, v in pm.items() if isinstance(v, dict)}
        st = rows["self-triggered LQR (0.5)"]
        per = next(v for k, v in rows.items() if k.startswith("LQR at its periodic hold"))
        hz = rows["LQR at 20 Hz"]
        return (f"On the point mass the periodic bound is {pm['periodic_bound']:.3f} s (`periodic_bound()`, "
                f"found past the cap), above `d_max = {pm['periodic_hold']:g} s` (`periodic_hold()`), so the "
                f"certified hold is `d_max` in every direction and the self-triggered controller "
                f"({st['mean_energy']:.2f} decisions per episode) and the periodic one with the same guarantee "
                f"({per['mean_energy']:.2f}) coincide; the same gain at 20 Hz needs {hz['mean_energy']:.2f}, of "
                f"which the certified hold saves {1 - st['mean_energy'] / hz['mean_energy']:.0%}.")
    if part == "tabuada":
        t = res["tabuada"]
        return (f"Over {t['directions']} directions the certified holds range from {t['hold_min']:.2f} to "
                f"{t['hold_max']:.2f} s, and each certificate ends within {t['max_gap_s'] * 1e6:.2g} microseconds of "
                "the exact crossing of `x' M(s) x = 0` (computed apart from the controller by the benchmark's "
                f"`lyap_rl.verify.holds.exact_crossing`: scipy's Lyapunov solver, `expm` and `brentq`), never past it "
                f"({t['past_exact']} of {t['directions']} past); the periodic bound is {t['periodic_bound']:.3f} s. "
                f"Where `f` touches 0 before it crosses (about {t['tangency_deg']:.3f} degrees, touching at "
                f"{t['touch_s']:.2f} s and crossing at {t['cross_s']:.2f} s), the certificate 1e-4 degrees from the "
                f"touching direction ends at {t['near_tangency']['0.0001']['certificate']:.4f} s (its exact crossing "
                f"{t['near_tangency']['0.0001']['exact']:.4f} s) and 1e-6 degrees from it at "
                f"{t['near_tangency']['1e-06']['certificate']:.4f} s (exact "
                f"{t['near_tangency']['1e-06']['exact']:.4f} s), never past it.")
    raise ValueError(f"part must be 'racing', 'point_mass' or 'tabuada', got {part!r}")


ROOT = Path(__file__).resolve().parents[2]
# where the tables go: (page, block, part)
PAGES = (("README.md", "self-triggered-table", "racing"), ("docs/triggering.md", "self-triggered-table", "all"),
         ("docs/racing.md", "racing-drivers-table", "racing"))
# where the sentences go: (page, block, part)
PROSE_PAGES = (("docs/triggering.md", "self-triggered-car", "racing"),
               ("docs/triggering.md", "self-triggered-point-mass", "point_mass"),
               ("docs/triggering.md", "self-triggered-tabuada", "tabuada"))


def fill_pages(res: dict, root: Path = ROOT) -> None:
    """Write :func:`tables` and :func:`prose` of ``res`` into the blocks of :data:`PAGES` and
    :data:`PROSE_PAGES` (:func:`lyap_rl.report.fill_block`)."""
    from lyap_rl.report import fill_block

    for page, block, part in PAGES:
        fill_block(root / page, block, tables(res, part))
    for page, block, part in PROSE_PAGES:
        fill_block(root / page, block, prose(res, part))


def main() -> None:
    ap = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    ap.add_argument("--learners", type=Path, default=None, help="a point-mass sweep folder (its final policies)")
    ap.add_argument("--out", type=Path, default=RESULTS)
    ap.add_argument("--fill", action="store_true", help="write the tables into the README and docs pages")
    ap.add_argument("--reuse-learners", action="store_true",
                    help="keep the learners' rows of the committed results.json (no sweep folder needed)")
    args = ap.parse_args()
    res = {"racing": racing(), "point_mass": point_mass(), "tabuada": tabuada()}
    if args.learners is not None:
        res["learners"] = learners(args.learners)
    elif args.reuse_learners and (args.out / "results.json").is_file():
        res["learners"] = json.loads((args.out / "results.json").read_text()).get("learners", {})
    from lyap_rl.files import atomic_write_text

    args.out.mkdir(parents=True, exist_ok=True)
    atomic_write_text(args.out / "results.json", json.dumps(res, indent=1))
    if args.fill:
        fill_pages(res)
    print(tables(res))


if __name__ == "__main__":
    main()
