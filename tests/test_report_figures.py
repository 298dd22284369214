"""lyap_rl.report.figures: the Pareto figure's points against the records they come from."""

from types import SimpleNamespace

from lyap_rl.report import pareto_points, plot_pareto
from lyap_rl.report.records import RunRecord


def record(method, seed, energy, ret, env="gym:Pendulum-v1", final=True):
    summary = {"mean_energy": energy, "mean_return": ret}
    return RunRecord(f"{method}-x-s{seed}", method, method.split("@")[0], env, seed, [], [],
                     {"summary": summary, "episodes": []} if final else None, None)


RUNS = [record("sac", 1, 200.0, -130.0), record("sac", 0, 200.0, -120.0), record("moseac", 0, 150.0, -140.0),
        record("moseac", 1, 80.0, -150.0, final=False), record("seac", 0, 60.0, -1.0, env="point_mass")]


def test_one_point_per_seed_with_a_final_evaluation():
    pts = pareto_points(RUNS, "gym:Pendulum-v1")
    assert pts == {"moseac": [(0, 150.0, -140.0)], "sac": [(0, 200.0, -120.0), (1, 200.0, -130.0)]}
    assert pareto_points(RUNS, "racing") == {}


def test_the_figure_is_written_and_absent_without_points(tmp_path):
    report = SimpleNamespace(runs=RUNS)
    path = plot_pareto(report, "gym:Pendulum-v1", tmp_path / "p.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"
    assert plot_pareto(report, "racing", tmp_path / "q.png") is None and not (tmp_path / "q.png").exists()
