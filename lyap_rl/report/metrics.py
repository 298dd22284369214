"""The report's vocabulary: which metrics it reports, their labels, and which direction is better."""

import math

METRICS_REPORTED = ("success_rate", "energy_per_success", "time_per_success", "mean_return")
# defined for every episode, so a seed whose policy never succeeded is counted, not dropped
FAILURE_AWARE = ("time_to_finish", "decisions_per_progress")
# per-episode figures of any task (one without a goal too): their IQMs over seeds, in the returns table
EPISODE_METRICS = ("mean_energy", "mean_sim_time")
LOWER_IS_BETTER = {"energy_per_success", "time_per_success", *FAILURE_AWARE}
# figures in seconds, compared at TIME_DECIMALS decimals (a microsecond): in older records (and the racing task's
# lap time) an episode's simulated time is a running sum of its holds, so a 10 s episode of 1,000 holds of 0.01 s
# sums to 9.999999999999831 and one of 100 holds of 0.1 s to 10.000000000000009; a test over seeds would "show"
# that rounding as a difference. A microsecond is far
# below any control period and far above the rounding error of a sum of up to millions of holds (about
# holds x episode length x 1.1e-16: 1e-7 s for 1e6 holds in a 1,000 s episode).
SECONDS = ("time_per_success", "time_to_finish", "mean_sim_time")
TIME_DECIMALS = 6
REFERENCE = "moseac"
ALPHA = 0.05  # the level of the report's tests: the false discovery rate of a task's family, an anchor's test
BOOTSTRAP_REPS = 5_000
LABELS = {"success_rate": "success (lap) rate", "energy_per_success": "energy per lap (decisions)",
          "time_per_success": "lap time (s)", "mean_return": "return",
          "time_to_finish": "time to finish (s; failure = time limit)",
          "decisions_per_progress": "decisions per lap of progress", "mean_energy": "decisions per episode",
          "mean_sim_time": "simulated time per episode (s)"}


def at_resolution(metric: str, value: float) -> float:
    """``value`` as the report compares it: a figure in seconds (:data:`SECONDS`) rounded to
    :data:`TIME_DECIMALS` decimals, any other figure (and a non-finite one) unchanged.

    Values within float rounding of the same decimal round to the same double, so two methods whose
    episodes last the same simulated time have equal values, and their difference is exactly 0.
    """
    if metric in SECONDS and math.isfinite(value):
        return round(value, TIME_DECIMALS)
    return value


def has_goal(env_summary: dict) -> bool:
    """Whether an environment's summary has successes to report: some training episode, periodic evaluation,
    or final or best policy of some method succeeded.

    A task without a goal (a Gymnasium or suite task scored by its return) never succeeds, so its success
    columns would hold only zeros and dashes; it is reported by its return and decisions per episode instead.
    A task with a goal that no method ever reached is reported the same way (its returns table says so).
    """
    def seen(xs: list | None) -> bool:
        return any(x is not None and math.isfinite(x) for x in xs or [])

    for m in env_summary["methods"].values():
        if seen(m.get("first_success_train")) or seen(m.get("first_success_eval")):
            return True
        for which in ("final", "best"):
            rate = m.get(which, {}).get("success_rate", {})
            # per seed where the summary has them (older ones hold the IQM alone)
            if any(v > 0 for v in rate.get("per_seed", [rate.get("iqm") or 0])):
                return True
    return False
