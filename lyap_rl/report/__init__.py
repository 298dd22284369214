"""A sweep's report (``lyap-rl report DIR``, also written at the end of ``lyap-rl sweep``) and the comparison of
fixed policies on shared episodes (``lyap-rl compare``).

The report's unit of replication is the training seed. Per (env, method): the interquartile mean (IQM) and
median over seeds of each run's final- and best-policy figures with 95% stratified-bootstrap intervals
(``rliable``, Agarwal et al. 2021); the probability that the reference method (``--reference``) improves on
each other one, a seed that never succeeded counted as the worst outcome; per pair, the difference of per-seed
means with a bootstrap interval and a permutation test over seeds. Figures defined only for successes (energy
and time per success) state their n; two that a failure does not remove (time to finish with a failure at the
time limit, decisions per unit of progress) count every seed. The paper's episode-level paired t-tests are
reported as its protocol, with Shapiro-Wilk beside them and a line on what they assume. Stability: final
policies succeeding in >= 90% of episodes as a count with its Wilson interval, and the success rate of the
periodic evaluations after the first success with a bootstrap interval over seeds.

Writes ``report.md``, ``summary.json`` (strict JSON) and the PNGs into the sweep folder.

The package by job: :mod:`~lyap_rl.report.metrics` (what is reported, its labels and directions),
:mod:`~lyap_rl.report.records` (loading sweep folders), :mod:`~lyap_rl.report.aggregate` (statistics over seeds,
:func:`build_report`), :mod:`~lyap_rl.report.figures`, :mod:`~lyap_rl.report.tables` (markdown,
:func:`write_report`), :mod:`~lyap_rl.report.readme` (filling a page's generated blocks) and
:mod:`~lyap_rl.report.compare` (policies on shared episodes), :mod:`~lyap_rl.report.prose` (a comparison's
reading, generated from its summary), :mod:`~lyap_rl.report.learning` (whether each method, the baseline first,
learned the task: no verdict is drawn against a baseline that did not) and :mod:`~lyap_rl.report.budget`
(whether the curves had settled: the rule a pilot's budget is chosen by). Their public names are importable from
``lyap_rl.report``.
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
from .budget import BudgetChoice, budget_table, choose_budget, mean_curve, rise_point, settle_point, trailing_mean
from .figures import plot_learning_curves, plot_boxes, plot_duration_maps, plot_pareto, pareto_points
from .tables import (
    headline_table, returns_table, stability_table, paired_table, seed_level_table, TABLES, episodes_table,
    runs_section, provenance_section, write_report,
)
from .readme import fill_block, read_summary, update_readme
from .compare import PolicyComparison, compare_policies, wilcoxon_p
from .prose import overview_table, reading, smallest_exact_p, verdict_changes, verdict_table
from .learning import Learned, baseline_table, learned, learning_gain, read_anchor, read_parity, sign_flip_p

__all__ = [
    'METRICS_REPORTED', 'FAILURE_AWARE', 'EPISODE_METRICS', 'LOWER_IS_BETTER', 'REFERENCE', 'BOOTSTRAP_REPS',
    'LABELS', 'RunRecord', 'Inventory', 'Report', 'ACTOR', 'inventory', 'export_records', 'load_runs',
    'time_limit_of', 'gather', 'gather_runs', 'iqm', 'interval_estimates', 'probability_of_improvement',
    'first_success', 'stays_lapped', 'lap_rate_after_first_lap', 'stability', 'paired_with_actor',
    'failure_points', 'snapshot_table', 'best_episodes', 'build_report', 'plot_learning_curves', 'plot_boxes',
    'plot_duration_maps', 'plot_pareto', 'pareto_points', 'headline_table', 'returns_table', 'stability_table', 'paired_table', 'seed_level_table',
    'TABLES', 'episodes_table', 'runs_section', 'provenance_section', 'write_report', 'fill_block', 'read_summary', 'update_readme',
    'PolicyComparison', 'compare_policies', 'wilcoxon_p', 'reading', 'smallest_exact_p', 'verdict_table', 'overview_table', 'BudgetChoice',
    'budget_table', 'choose_budget', 'mean_curve', 'rise_point', 'settle_point', 'trailing_mean',
    'verdict_changes', 'baseline_table', 'Learned', 'learned', 'learning_gain', 'read_anchor', 'read_parity', 'sign_flip_p',
]
