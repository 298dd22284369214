"""A method's name has one parser: ALGO[@LABEL][~actor], round-tripping through str."""

import pytest
from hypothesis import given, strategies as st

from lyap_rl.methods import ACTOR, Method

algos = st.from_regex(r"[a-z][a-z0-9_]{0,8}", fullmatch=True)
labels = st.none() | st.from_regex(r"[A-Za-z0-9_.=+-]{1,12}", fullmatch=True)


@given(algos, labels, st.booleans())
def test_parse_and_str_round_trip(algo, label, actor):
    m = Method(algo, label, actor)
    text = str(m)
    assert Method.parse(text) == m and str(Method.parse(text)) == text
    assert m.deployed == Method(algo, label) and m.deployed.trained_actor == Method(algo, label, True)
    assert text.endswith(ACTOR) == actor and text.split("@")[0].removesuffix(ACTOR) == algo


def test_hand_examples():
    assert Method.parse("moseac@actor_lr=1e-4") == Method("moseac", "actor_lr=1e-4")
    assert Method.parse("sac@target_entropy=-6~actor") == Method("sac", "target_entropy=-6", True)
    assert Method.parse("ctco~actor").deployed == Method("ctco")
    assert str(Method("moseac", "hidden=256").trained_actor) == "moseac@hidden=256~actor"


@pytest.mark.parametrize("text", ["", "MOSEAC", "moseac@", "moseac@a b", "moseac@x~act", "moseac~actor@x", "@x", 3,
                                  "moseac@x@y"])
def test_a_bad_name_is_one_line_naming_it(text):
    with pytest.raises(ValueError, match="method") as e:
        Method.parse(text)
    assert "\n" not in str(e.value)


def test_a_sweep_refuses_a_bad_variant_label_and_an_actor_record():
    from lyap_rl.sweep import SweepConfig

    base = {"envs": ["point_mass"], "seeds": [0]}
    with pytest.raises(ValueError, match=r"algos: .*label"):
        SweepConfig.from_dict({**base, "algos": ["moseac@a b"]})
    with pytest.raises(ValueError, match=r"algos: 'moseac~actor': ~actor names a report's record"):
        SweepConfig.from_dict({**base, "algos": ["moseac~actor"]})
    assert [r.algo for r in SweepConfig.from_dict({**base, "algos": ["moseac@lr=1e-4"]}).runs()] == ["moseac"]
