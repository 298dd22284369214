"""lyap_rl.report.figures: the Pareto figure's points against the records they come from; the learning curves'
panels against what the records hold."""

from types import SimpleNamespace

from lyap_rl.report import pareto_points, plot_learning_curves, plot_pareto
from lyap_rl.report.figures import curve_panels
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


def curves_record(method, seed, successes, metrics=(), env="gym:Hopper-v5"):
    # evaluations as the run folder's CSV gives them: strings, one older record without mean_energy
    evals = [{"decision": str(500 * (i + 1)), "mean_return": str(10.0 * i), "success_rate": str(s),
              **({"mean_energy": str(100 - i)} if seed else {})} for i, s in enumerate(successes)]
    return RunRecord(f"{method}-x-s{seed}", method, method.split("@")[0], env, seed, list(metrics), evals, None, None)


def test_curve_panels_follow_what_the_records_hold():
    goalless = [curves_record("sac", 0, [0.0, 0.0]), curves_record("moseac", 1, [0.0, 0.0])]
    # a MOSEAC run whose first episode never ended (a long episode, a short run) has no alpha_m to draw
    assert curve_panels(SimpleNamespace(runs=goalless), "gym:Hopper-v5") == ["mean_return", "mean_energy"]
    logged = [*goalless, curves_record("moseac", 2, [0.0, 1 / 3], metrics=[{"decision": "40", "alpha_m": "1.0"}])]
    assert curve_panels(SimpleNamespace(runs=logged), "gym:Hopper-v5") == ["mean_return", "success_rate",
                                                                           "mean_energy", "alpha_m"]
    assert curve_panels(SimpleNamespace(runs=logged), "racing") == ["mean_return", "mean_energy"]


def test_learning_curves_are_written_without_a_logged_episode(tmp_path):
    report = SimpleNamespace(runs=[curves_record("sac", 0, [0.0, 0.0]), curves_record("moseac", 1, [0.0, 0.0]),
                                   curves_record("seac", 0, [])])
    path = plot_learning_curves(report, "gym:Hopper-v5", tmp_path / "c.png")
    assert path.read_bytes()[:8] == b"\x89PNG\r\n\x1a\n"


def test_a_method_has_one_colour_in_every_panel():
    from lyap_rl.report.figures import learning_curves_figure, method_colours

    alpha = [{"decision": "40", "alpha_m": "1.0"}, {"decision": "900", "alpha_m": "1.1"}]
    # ctco sorts first and has no alpha_m line: a per-panel colour cycle would give moseac ctco's colour there
    runs = [curves_record("ctco", 1, [0.0, 0.0]), curves_record("moseac", 1, [0.0, 0.0], metrics=alpha),
            curves_record("moseac@per-second", 1, [0.0, 0.0], metrics=alpha)]
    colours = method_colours(runs, "gym:Hopper-v5")
    assert colours == {"ctco": "C0", "moseac": "C1", "moseac@per-second": "C2"}
    fig = learning_curves_figure(SimpleNamespace(runs=runs), "gym:Hopper-v5")
    ret, _, alpha_m = fig.axes[:3]
    by_label = lambda ax: {ln.get_label().split(" (")[0]: ln.get_color() for ln in ax.lines}  # noqa: E731
    assert by_label(ret) == colours
    assert by_label(alpha_m) == {"moseac": "C1", "moseac@per-second": "C2"}
