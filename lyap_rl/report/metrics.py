"""The report's vocabulary: which metrics it reports, their labels, and which direction is better."""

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
