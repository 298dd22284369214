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
