"""The report's vocabulary: which metrics it reports, their labels, and which direction is better."""

import math

METRICS_REPORTED = ("success_rate", "energy_per_success", "time_per_success", "mean_return")
# defined for every episode, so a seed whose policy never succeeded is counted, not dropped
FAILURE_AWARE = ("time_to_finish", "decisions_per_progress")
# per-episode figures of any task (one without a goal too): their IQMs over seeds, in the returns table
EPISODE_METRICS = ("mean_energy", "mean_sim_time")
LOWER_IS_BETTER = {"energy_per_success", "time_per_success", *FAILURE_AWARE}
REFERENCE = "moseac"
BOOTSTRAP_REPS = 5_000
LABELS = {"success_rate": "success (lap) rate", "energy_per_success": "energy per lap (decisions)",
          "time_per_success": "lap time (s)", "mean_return": "return",
          "time_to_finish": "time to finish (s; failure = time limit)",
          "decisions_per_progress": "decisions per lap of progress", "mean_energy": "decisions per episode",
          "mean_sim_time": "simulated time per episode (s)"}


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
