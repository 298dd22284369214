import dataclasses

import pytest

from lyap_rl.config import FixedSACConfig, MOSEACConfig, SACConfig, SEACConfig, TrainConfig
from lyap_rl.envs import DurationSpec, RacingConfig


@pytest.mark.parametrize(
    "cls, kwargs, name",
    [
        (MOSEACConfig, {"psi": 0.0}, "psi"),
        (MOSEACConfig, {"psi": -0.1}, "psi"),
        (MOSEACConfig, {"alpha_max": 0.5}, "alpha_max"),
        (MOSEACConfig, {"window": 1}, "window"),
        (SACConfig, {"actor_lr": 0.0}, "actor_lr"),
        (SACConfig, {"critic_lr": -1e-3}, "critic_lr"),
        (SACConfig, {"batch_size": 0}, "batch_size"),
        (SACConfig, {"gamma": 1.0}, "gamma"),
        (SACConfig, {"discount": "weird"}, "discount"),
        (SACConfig, {"tau": 0.0}, "tau"),
        (SACConfig, {"huber_delta": 0.0}, "huber_delta"),
        (SEACConfig, {"w_time": -1.0}, "w_time"),
        (FixedSACConfig, {"fixed_rate_hz": 0.0}, "fixed_rate_hz"),
        (TrainConfig, {"steps": 0}, "steps"),
        (RacingConfig, {"d_min": 0.2, "d_max": 0.1}, "d_min"),
        (RacingConfig, {"d_min": 0.011}, "d_min"),  # not a whole multiple of 1/300 s
    ],
)
def test_bad_values_raise_naming_the_parameter(cls, kwargs, name):
    with pytest.raises(ValueError, match=name):
        cls(**kwargs)


def test_duration_bounds_must_be_multiples_of_physics_dt():
    with pytest.raises(ValueError, match="d_max"):
        DurationSpec(0.02, 0.205, 0.01)


def test_round_trip_and_unknown_keys():
    c = MOSEACConfig(psi=0.5, hidden=(32, 32))
    assert MOSEACConfig.from_dict(c.to_dict()) == c
    with pytest.raises(ValueError, match="unknown"):
        MOSEACConfig.from_dict({"psy": 0.1})


def test_paper_preset_is_the_reference_codes_settings():
    from lyap_rl.config import RunConfig, default_algo_config

    m = default_algo_config("moseac", "racing", "paper")
    assert (m.hidden, m.actor_lr, m.critic_lr, m.gamma, m.temperature, m.k_init, m.psi, m.alpha_max, m.eps_coef,
            m.critic_loss) == ((256, 256), 2e-4, 3e-4, 0.95, 0.01, 5000, 1e-4, 10.0, 0.02, "mse")
    s = default_algo_config("seac", "racing", "paper")
    assert (s.w_task, s.w_energy, s.w_time) == (3.0, 0.001, 0.01)
    c = default_algo_config("ctco", "racing", "paper")
    assert (c.rho, c.duration_penalty, c.tau, c.batch_size) == (0.4, 0.02, 0.01, 100)  # over the racing env preset
    assert default_algo_config("sac", "racing", "paper").fixed_rate_hz == 20.0
    # the racing defaults' critic LayerNorm (SEAC, SAC-20Hz) and step-size decay (SEAC, CTCO) are not the
    # reference code's: the paper preset pins a plain critic and constant rates over them
    algos = ("moseac", "seac", "sac", "ctco")
    racing = {a: default_algo_config(a, "racing") for a in algos}
    paper = {a: default_algo_config(a, "racing", "paper") for a in algos}
    decay = lambda c: (c.lr_decay_power_actor, c.lr_decay_power_critic, c.lr_decay_k0)  # noqa: E731
    assert {a: c.critic_layer_norm for a, c in racing.items()} == {"moseac": False, "seac": True, "sac": True,
                                                                    "ctco": False}
    assert {a: decay(c) for a, c in racing.items()} == {"moseac": (0.0, 0.0, 1000.0), "seac": (1.0, 0.6, 10000.0),
                                                        "sac": (0.0, 0.0, 1000.0), "ctco": (1.0, 0.6, 10000.0)}
    assert all(not c.critic_layer_norm and decay(c) == (0.0, 0.0, 1000.0) for c in paper.values())
    # MOSEAC's racing default deploys a policy average; the reference code deploys its actor
    assert {a: c.policy_average_rate for a, c in racing.items()} == {"moseac": 5e-4, "seac": 0.0, "sac": 0.0,
                                                                      "ctco": 0.0}
    assert all(c.policy_average_rate == 0.0 and c.policy_reg == 0.0 for c in paper.values())
    assert not default_algo_config("sac", "point_mass").critic_layer_norm
    assert decay(default_algo_config("seac", "point_mass")) == (0.0, 0.0, 1000.0)
    # explicit settings go on top of the preset; an unknown preset is one line naming it
    assert RunConfig.build("moseac", "racing", {"algo": {"gamma": 0.9}}, preset="paper").algo.gamma == 0.9
    with pytest.raises(ValueError, match="preset must be one of"):
        default_algo_config("moseac", "racing", "papr")


def test_cli_train_preset(tmp_path):
    import json

    from lyap_rl.cli import main

    out = tmp_path / "run"
    assert main(["train", "--env", "point_mass", "--preset", "paper", "--steps", "60", "--out", str(out),
                 "--eval-episodes", "0", "--no-progress"]) == 0
    cfg = json.loads((out / "config.json").read_text())
    assert cfg["algo"]["gamma"] == 0.95 and cfg["algo"]["hidden"] == [256, 256]
    assert main(["train", "--resume", str(out), "--preset", "paper"]) == 2


@pytest.mark.parametrize("kwargs, names", [({"alpha_m0": 11.0}, ("alpha_max", "alpha_m0")),
                                           ({"batch_size": 512, "buffer_size": 100}, ("buffer_size", "batch_size"))])
def test_a_bound_set_by_another_parameter_names_both(kwargs, names):
    # found by the config fuzz test: alpha_m0 = 11 above the default cap named only alpha_max
    from lyap_rl import MOSEACConfig

    with pytest.raises(ValueError) as err:
        MOSEACConfig(**kwargs)
    assert all(n in str(err.value) for n in names), str(err.value)


def test_defaults_table_reads_each_layer():
    from lyap_rl.default_tables import defaults_table

    def cells(algo):
        lines = defaults_table(algo).splitlines()
        header = [c.strip() for c in lines[0].strip("|").split("|")]
        return {r[0].strip("` ").split("`")[0]: dict(zip(header[1:], r[1:])) for r in
                ([c.strip() for c in line.strip("|").split("|")] for line in lines[2:])}

    rows = cells("moseac")
    # default, racing preset, wrapped-task presets, paper preset: each from its own place in the code
    assert rows["eps_coef"] == {"default": str(MOSEACConfig().eps_coef), "`racing` preset": "0.01",
                                "`elastic_time_step` preset": "", "`dm_control` preset": "",
                                "`--preset paper`": "0.02"}
    assert rows["hidden"]["default"] == "(64, 64)" and rows["hidden"]["`--preset paper`"] == "(256, 256)"
    assert rows["critic_loss"] == {"default": "huber", "`racing` preset": "", "`elastic_time_step` preset": "mse",
                                   "`dm_control` preset": "mse", "`--preset paper`": "mse"}
    ctco = cells("ctco")
    assert not {"gamma", "discount", "dt_ref"} & set(ctco)  # CTCO discounts by exp(-rho D): it has no gamma
    assert ctco["option_substep"] == {"default": "5", "`racing` preset": "", "`point_mass` preset": "1",
                                      "`elastic_time_step` preset": "1", "`dm_control` preset": "",
                                      "`--preset paper`": ""}
    with pytest.raises(ValueError, match="algo must be one of"):
        defaults_table("ppo")


@pytest.mark.parametrize("algo", ["ppo", "MOSEAC", 3, None])
def test_one_check_of_the_algorithm_name(algo):
    from lyap_rl.config import check_algo, default_algo_config
    from lyap_rl.train import Trainer

    for call in (lambda: check_algo(algo), lambda: default_algo_config(algo, "point_mass"),
                 lambda: Trainer(algo, "point_mass", "unused")):
        with pytest.raises(ValueError, match=r"algo must be one of \['ctco', 'moseac', 'sac', 'seac'\]"):
            call()


def test_one_algorithm_registry():
    """Each name's configuration class and agent class agree, and every place that lists the algorithms reads
    the registry (the CLI's choices, the sweep's algos, the docs' tables)."""
    from lyap_rl.algos import Agent
    from lyap_rl.config import ALGORITHMS, algorithm
    from lyap_rl.default_tables import blocks

    assert list(ALGORITHMS) == ["moseac", "seac", "ctco", "sac"]
    for name, entry in ALGORITHMS.items():
        assert entry.name == name and issubclass(entry.agent_cls, Agent)
        assert entry.agent_cls.config_cls is entry.config_cls
        assert algorithm(name) is entry
    assert {k[1] for k in blocks()} >= {f"defaults-{a}" for a in ALGORITHMS}
    assert cli_algos() == sorted(ALGORITHMS)


def cli_algos() -> list[str]:
    from lyap_rl.cli import build_parser

    train = next(a for a in build_parser()._actions if a.dest == "command").choices["train"]
    return list(next(a for a in train._actions if a.dest == "algo").choices)


def test_ctco_has_no_gamma_and_an_older_run_folders_gamma_is_dropped():
    """CTCO discounts by exp(-rho D): its configuration has no gamma, discount or dt_ref. Setting one is refused
    naming rho; a run folder written while CTCOConfig inherited them (they were never read) still loads, and
    gives the same configuration as one without them."""
    from lyap_rl.config import CTCOConfig, LearnerConfig, RunConfig, SACConfig

    assert issubclass(CTCOConfig, LearnerConfig) and not issubclass(CTCOConfig, SACConfig)
    assert not {"gamma", "discount", "dt_ref"} & {f.name for f in dataclasses.fields(CTCOConfig)}
    with pytest.raises(ValueError, match=r"ctco has no gamma: .*exp\(-rho D\); set rho"):
        RunConfig.build("ctco", "point_mass", {"algo": {"gamma": 0.9}})
    new = RunConfig.build("ctco", "point_mass", {"algo": {"rho": 0.3}})
    old = new.to_dict()
    old["algo"] = {**old["algo"], "gamma": 0.99, "discount": "per-decision", "dt_ref": 0.05}
    assert RunConfig.from_dict(old).to_dict() == new.to_dict()
    # MOSEAC, SEAC and SAC keep theirs
    assert RunConfig.build("sac", "point_mass", {"algo": {"gamma": 0.9}}).algo.gamma == 0.9
