"""The report's figures: learning curves (mean and 95% t-interval over seeds), box plots of the per-seed
figures, return against decisions per episode with one point per seed, and for the racing task a map of each method's best lap coloured by the chosen duration. Each is drawn
on a :class:`matplotlib.figure.Figure` of its own (the caller's pyplot backend is left alone) and written
atomically."""

from __future__ import annotations

from pathlib import Path
from typing import TYPE_CHECKING

import numpy as np

from ..files import atomic_write
from .aggregate import best_episodes
from .records import Report

if TYPE_CHECKING:
    from matplotlib.figure import Figure

# -- figures ------------------------------------------------------------------------------------------------

def _t_band(y: np.ndarray) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    from scipy import stats

    import warnings

    with warnings.catch_warnings():  # a column without a finite value (no run evaluated there) is NaN, drawn as a gap
        warnings.simplefilter("ignore", RuntimeWarning)
        mean = np.nanmean(y, axis=0)
        sd = np.nanstd(y, axis=0, ddof=1) if y.shape[0] > 1 else np.zeros_like(mean)
    n = np.sum(np.isfinite(y), axis=0)
    half = np.where(n > 1, stats.t.ppf(0.975, np.maximum(n - 1, 1)) * sd / np.sqrt(np.maximum(n, 1)), 0.0)
    return mean, mean - half, mean + half


def curve_panels(report: Report, env: str) -> list[str]:
    """The panels of :func:`plot_learning_curves` for ``env``: the evaluations' return, their success rate where
    some evaluation succeeded (a task without a goal never does), their decisions per episode, and MOSEAC's
    ``alpha_m`` where a MOSEAC run logged training episodes."""
    runs = [r for r in report.runs if r.env == env]
    panels = ["mean_return"]
    if any(float(row.get("success_rate", 0.0) or 0.0) > 0 for r in runs for row in r.evals):
        panels.append("success_rate")
    panels.append("mean_energy")
    if any(r.algo == "moseac" and r.metrics for r in runs):
        panels.append("alpha_m")
    return panels


_PANEL_LABELS = {"mean_return": "evaluation return", "success_rate": "evaluation success rate",
                 "mean_energy": "evaluation decisions per episode", "alpha_m": "alpha_m (MOSEAC, training)"}


def _eval_curve(rs: list, key: str) -> tuple[list[int], np.ndarray]:
    """Per run, ``key`` of its periodic evaluations on the union of their decision counts (NaN where a run has
    no evaluation there, or an older record no such column)."""
    grid = sorted({int(row["decision"]) for r in rs for row in r.evals})
    y = np.full((len(rs), len(grid)), np.nan)
    for i, r in enumerate(rs):
        d = {int(row["decision"]): float(row.get(key, np.nan)) for row in r.evals}
        y[i] = [d.get(g, np.nan) for g in grid]
    return grid, y


def method_colours(runs: list, env: str) -> dict[str, str]:
    """One colour per method of ``env`` (matplotlib's default cycle, ``C0``-``C9``, in the methods' sorted order),
    the same in every panel and figure: each panel's own colour cycle would give a method drawn in only some
    panels (MOSEAC's ``alpha_m``) another method's colour there."""
    return {m: f"C{i % 10}" for i, m in enumerate(sorted({r.method for r in runs if r.env == env}))}


def learning_curves_figure(report: Report, env: str) -> Figure:
    """The figure :func:`plot_learning_curves` writes."""
    # a Figure of its own, not pyplot: the caller's backend (a notebook's inline one) is left alone
    from matplotlib.figure import Figure

    panels = curve_panels(report, env)
    colours = method_colours(report.runs, env)
    fig = Figure(figsize=(4.7 * len(panels), 3.8))
    axes = dict(zip(panels, np.atleast_1d(fig.subplots(1, len(panels)))))
    for algo, colour in colours.items():  # every method of env, sorted
        rs = [r for r in report.runs if r.env == env and r.method == algo and r.evals]
        for key in (k for k in panels if k != "alpha_m" and rs):
            grid, y = _eval_curve(rs, key)
            mean, lo, hi = _t_band(y)
            if key == "success_rate":  # a rate: the band is clipped to [0, 1]
                lo, hi = np.clip(lo, 0.0, 1.0), np.clip(hi, 0.0, 1.0)
            axes[key].plot(grid, mean, label=f"{algo} ({len(rs)} seeds)", color=colour)
            axes[key].fill_between(grid, lo, hi, alpha=0.2, color=colour)
        logged = [r for r in report.runs if r.env == env and r.method == algo and r.algo == "moseac" and r.metrics]
        if logged and "alpha_m" in axes:
            xs = np.linspace(0, max(float(r.metrics[-1]["decision"]) for r in logged), 200)
            y = np.array([np.interp(xs, [float(m["decision"]) for m in r.metrics],
                                    [float(m["alpha_m"]) for m in r.metrics]) for r in logged])
            mean, lo, hi = _t_band(y)
            axes["alpha_m"].plot(xs, mean, label=algo, color=colour)
            axes["alpha_m"].fill_between(xs, lo, hi, alpha=0.2, color=colour)
    for key, ax in axes.items():
        ax.set_xlabel("decisions")
        ax.set_ylabel(_PANEL_LABELS[key])
    axes["mean_return"].legend(fontsize=8)
    if "alpha_m" in axes:  # the panel is there only where some MOSEAC run logged, so it has a line
        axes["alpha_m"].legend(fontsize=8)
    fig.suptitle(f"{env}: mean and 95% t-interval over seeds")
    fig.tight_layout()
    return fig


def plot_learning_curves(report: Report, env: str, path: Path) -> Path:
    """Learning curves of every method on ``env`` (panels: :func:`curve_panels`), the mean over seeds with a 95%
    t-interval, one colour per method in every panel (:func:`method_colours`); a method without periodic
    evaluations is left out."""
    fig = learning_curves_figure(report, env)
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=90))
    return path


def plot_boxes(report: Report, env: str, path: Path) -> Path | None:
    # a Figure of its own, not pyplot: the caller's backend (a notebook's inline one) is left alone
    from matplotlib.figure import Figure

    algos = sorted({r.method for r in report.runs if r.env == env})
    data = {a: [e for e in best_episodes([r for r in report.runs if r.env == env and r.method == a]).values()
                if e["success"]] for a in algos}
    algos = [a for a in algos if data[a]]
    if not algos:
        return None
    fig = Figure(figsize=(10, 3.8))
    axes = fig.subplots(1, 2)
    for ax, key, lab in ((axes[0], "energy", "energy per lap (decisions)"), (axes[1], "lap_time", "lap time (s)")):
        ax.boxplot([[e[key] for e in data[a]] for a in algos], tick_labels=algos)
        ax.set_ylabel(lab)
    fig.suptitle(f"{env}: best policies, successful evaluation episodes pooled over seeds")
    fig.tight_layout()
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=90))
    return path


def pareto_points(runs: list, env: str) -> dict[str, list[tuple[int, float, float]]]:
    """Per method, one point per training seed of ``env``: ``(seed, decisions per episode, return)`` of the final
    policy's evaluation episodes (their means), seeds without a final evaluation left out."""
    out: dict[str, list[tuple[int, float, float]]] = {}
    for r in sorted((r for r in runs if r.env == env and r.final is not None), key=lambda r: (r.method, r.seed)):
        s = r.final["summary"]
        out.setdefault(r.method, []).append((r.seed, float(s["mean_energy"]), float(s["mean_return"])))
    return out


def plot_pareto(report: Report, env: str, path: Path) -> Path | None:
    """Return against decisions per episode of the final policies, one point per seed, one colour per method
    (:func:`pareto_points`): where a method sits between saving decisions and losing return."""
    # a Figure of its own, not pyplot: the caller's backend (a notebook's inline one) is left alone
    from matplotlib.figure import Figure

    points = pareto_points(report.runs, env)
    if not points:
        return None
    colours = method_colours(report.runs, env)
    fig = Figure(figsize=(6.5, 4.2))
    ax = fig.subplots()
    for method, pts in points.items():
        ax.scatter([p[1] for p in pts], [p[2] for p in pts], label=f"{method} (n={len(pts)})", alpha=0.8,
                   color=colours[method])
    ax.set_xlabel("decisions per episode (final policy)")
    ax.set_ylabel("return per episode (final policy)")
    ax.legend(fontsize=8)
    ax.set_title(f"{env}: one point per training seed")
    fig.tight_layout()
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=90))
    return path


def plot_duration_maps(report: Report, path: Path, env: str = "racing") -> Path | None:
    """A task whose success is a lap (racing): each method's best policy, one evaluation lap, the driven line
    coloured by D."""
    # a Figure of its own, not pyplot: the caller's backend (a notebook's inline one) is left alone
    from matplotlib.figure import Figure

    from ..checkpoint import BEST
    from ..train import load_agent

    # runs whose checkpoints were not kept (a committed record of config, logs and evaluations) are left out
    rs = [r for r in report.runs if r.env == env and r.best is not None
          and ((r.folder or report.out / "runs" / r.name) / BEST).is_file()]
    algos = sorted({r.method for r in rs})
    if not algos:
        return None
    fig = Figure(figsize=(4.2 * len(algos), 4))
    axes = fig.subplots(1, len(algos), squeeze=False)
    for ax, algo in zip(axes[0], algos):
        # the seed whose best policy has the highest evaluation return
        best = max((r for r in rs if r.method == algo), key=lambda r: r.best["summary"]["mean_return"])
        agent, env, _ = load_agent(best.folder or report.out / "runs" / best.name, best=True)
        try:
            inner = env.unwrapped.env
            track = inner.track
            obs, info = env.reset(seed=0)
            xy, ds, done = [inner.physics.car_xy()], [], False
            while not done:
                obs, _, term, trunc, info = env.step(agent.act(obs, True))
                xy.append(inner.physics.car_xy())
                ds.append(info["duration"])
                done = term or trunc
        finally:
            env.close()
        for side in (-1, 1):
            wall = track.points + side * track.width / 2 * track.normals()
            ax.plot(*np.vstack([wall, wall[:1]]).T, color="0.6", lw=0.8)
        xy = np.array(xy)
        sc = ax.scatter(xy[1:, 0], xy[1:, 1], c=ds, cmap="viridis", s=6, vmin=1 / 30, vmax=0.2)
        ax.set_title(f"{algo} (seed {best.seed}): {len(ds)} decisions, "
                     f"{info['lap_time'] if info.get('success') else info['sim_time']:.1f} s"
                     + ("" if info.get("success") else ", no lap"), fontsize=9)
        ax.set_aspect("equal")
        ax.axis("off")
    fig.colorbar(sc, ax=axes[0].tolist(), label="D (s)", shrink=0.8)
    atomic_write(path, lambda f: fig.savefig(f, format="png", dpi=90))
    return path
