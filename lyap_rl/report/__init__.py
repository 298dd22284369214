"""A sweep's report: ``lyap-rl report DIR`` (also written at the end of ``lyap-rl sweep``).

Across seeds, per (env, method): the interquartile mean (IQM) and median of each run's final- and
best-policy figures with 95% stratified-bootstrap confidence intervals, and the probability that
MOSEAC improves on each baseline (``rliable``, Agarwal et al. 2021). Energy and time per success
are undefined on a seed whose policy never succeeded: such seeds are left out of those two
metrics and the count used is reported. On the evaluation episodes of the best policies (shared
episode seeds, pooled over training seeds): N, mean, SD, SE, COV of energy and time per success,
Shapiro-Wilk of the paired differences and paired t-tests (df) against MOSEAC on the episodes both
succeeded in (:mod:`lyap_rl.stats`), as the paper reports them. Figures: learning curves (mean and
95% t-interval over seeds), box plots of energy and time per success, and for the racing task a
map of each method's best lap coloured by the chosen duration D.

Writes ``report.md``, ``summary.json`` (strict JSON) and the PNGs into the sweep folder.

The package by job: :mod:`~lyap_rl.report.metrics` (what is reported, its labels and directions),
:mod:`~lyap_rl.report.records` (loading sweep folders), :mod:`~lyap_rl.report.aggregate` (statistics over seeds,
:func:`build_report`), :mod:`~lyap_rl.report.figures`, :mod:`~lyap_rl.report.tables` (markdown,
:func:`write_report`) and :mod:`~lyap_rl.report.readme` (filling a page's generated blocks). Their public names
are importable from ``lyap_rl.report``.
"""

from __future__ import annotations

from .metrics import (
    METRICS_REPORTED, FAILURE_AWARE, EPISODE_METRICS, LOWER_IS_BETTER, REFERENCE, BOOTSTRAP_REPS, LABELS,
)
from .records import (
    RunRecord, Inventory, Report, ACTOR, inventory, export_records, load_runs, time_limit_of, gather, gather_runs,
)
from .aggregate import (
    iqm, interval_estimates, probability_of_improvement, first_success, stays_lapped, lap_rate_after_first_lap,
    stability, paired_with_actor, failure_points, snapshot_table, best_episodes, build_report,
)
from .figures import plot_learning_curves, plot_boxes, plot_duration_maps
from .tables import (
    headline_table, returns_table, stability_table, paired_table, seed_level_table, TABLES, episodes_table,
    runs_section, write_report,
)
from .readme import fill_block, read_summary, update_readme

__all__ = [
    'METRICS_REPORTED', 'FAILURE_AWARE', 'EPISODE_METRICS', 'LOWER_IS_BETTER', 'REFERENCE', 'BOOTSTRAP_REPS',
    'LABELS', 'RunRecord', 'Inventory', 'Report', 'ACTOR', 'inventory', 'export_records', 'load_runs',
    'time_limit_of', 'gather', 'gather_runs', 'iqm', 'interval_estimates', 'probability_of_improvement',
    'first_success', 'stays_lapped', 'lap_rate_after_first_lap', 'stability', 'paired_with_actor',
    'failure_points', 'snapshot_table', 'best_episodes', 'build_report', 'plot_learning_curves', 'plot_boxes',
    'plot_duration_maps', 'headline_table', 'returns_table', 'stability_table', 'paired_table', 'seed_level_table',
    'TABLES', 'episodes_table', 'runs_section', 'write_report', 'fill_block', 'read_summary', 'update_readme',
]
