"""`lyap_rl.verify.alpha_m`: the violation records of claim 1 and `check_alpha_m_schedule`, by hand and on planted faults."""

import math
import numpy as np
import pytest
from lyap_rl.schedules import AlphaMSchedule
from lyap_rl.verify.alpha_m import _violation, check_alpha_m_schedule


class Scripted:
    """A schedule that returns the given values, one per episode (then repeats the last)."""

    def __init__(self, values):
        self.values, self.t = list(values), 0

    def observe_episode(self, mean_reward):
        v = self.values[min(self.t, len(self.values) - 1)]
        self.t += 1
        return v


INC = "an increase is by psi, or to the cap when a_{t-1} + psi >= alpha_max"


WIN = "an increase needs a full window with a falling trend (exact slope)"


def _v(values, stream, *, alpha_m0=1.0, psi=0.5, alpha_max=2.0, window=2, rtol=1e-12):
    bound = max(0, math.ceil((alpha_max - alpha_m0) / psi))
    return _violation(lambda: Scripted(values), list(stream), alpha_m0=alpha_m0, psi=psi, alpha_max=alpha_max,
                      window=window, bound=bound, rtol=rtol)


def test_bounded_violation_record():
    over = math.nextafter(2.0, 3.0)
    assert _v([1.0, over], [0.0, -1.0]) == {"property": "bounded: alpha_m0 <= alpha_m <= alpha_max", "episode": 2,
                                            "alpha_m": over, "previous": 1.0}
    below = _v([0.5], [0.0])
    assert below == {"property": "bounded: alpha_m0 <= alpha_m <= alpha_max", "episode": 1, "alpha_m": 0.5,
                     "previous": 1.0}
    assert _v([math.nan], [0.0])["property"].startswith("bounded")  # NaN is out of bounds, not ignored
    assert _v([1.0, math.inf], [0.0, 0.0])["episode"] == 2


def test_monotone_violation_record():
    # a legitimate increase on a falling window, then a decrease
    assert _v([1.0, 1.5, 1.0], [1.0, 0.0, 0.0]) == {"property": "monotone: alpha_m never decreases", "episode": 3,
                                                    "alpha_m": 1.0, "previous": 1.5}


def test_increase_count_violation_record():
    # bound ceil((2 - 1) / 0.5) = 2; the steps are psi, psi (up to 1e-13) and a last one to the cap
    near = 2.0 - 1e-13
    rec = _v([1.0, 1.5, 1.5, near, near, 2.0], [1.0, 0.0, 1.0, 0.0, 1.0, 0.0])
    assert rec == {"property": "at most ceil((alpha_max - alpha_m0) / psi) = 2 increases", "increases": 3,
                   "episode": 6, "alpha_m": 2.0, "previous": near}


def test_increase_size_violation_record():
    assert _v([1.0, 1.25], [1.0, 0.0]) == {"property": INC, "step": 0.25, "episode": 2, "alpha_m": 1.25,
                                           "previous": 1.0}
    # a jump to the cap from further than psi below it (1.0 + 0.5 < 2.0)
    assert _v([1.0, 2.0], [1.0, 0.0])["property"] == INC


def test_window_violation_records():
    early = _v([1.5], [0.0])
    assert set(early) == {"property", "window_rewards", "slope", "slope_exact", "episode", "alpha_m", "previous"}
    assert early["property"] == WIN
    assert early["window_rewards"] == [0.0] and math.isnan(early["slope"]) and early["slope_exact"] is None
    assert (early["episode"], early["alpha_m"], early["previous"]) == (1, 1.5, 1.0)
    rising = _v([1.0, 1.5], [0.0, 0.5])
    assert rising == {"property": WIN, "window_rewards": [0.0, 0.5], "slope": 0.5, "slope_exact": "1/2",
                      "episode": 2, "alpha_m": 1.5, "previous": 1.0}
    flat = _v([1.0, 1.5], [1.0, 1.0])  # a zero slope is not a fall
    assert flat["property"] == WIN and flat["slope"] == 0.0 and flat["slope_exact"] == "0"
    # the window since the last increase only: a fall before it does not count
    rec = _v([1.0, 1.5, 2.0], [1.0, 0.0, -1.0], window=2)
    assert rec["window_rewards"] == [-1.0] and rec["episode"] == 3


def test_legal_increases_pass():
    assert _v([1.0, 1.5, 1.5, 2.0], [1.0, 0.0, 1.0, 0.0]) is None
    assert _v([1.0, 1.2], [1.0, 0.0], alpha_max=1.2) is None  # a step short of psi that lands on the cap
    assert _v([1.0, 1.2], [1.0, 0.0], alpha_max=1.2, rtol=0.0) is None  # exactly on the cap, zero tolerance
    assert _v([1.0, 1.0 + 0.5 * (1 + 1e-7)], [1.0, 0.0], rtol=1e-6) is None  # psi up to the relative rtol
    assert _v([1.0, 1.0 + 0.5 * (1 + 1e-7)], [1.0, 0.0])["property"] == INC  # ... and the default is 1e-12
    assert _v([1.0, 1.0 + 0.5 * 1.9], [1.0, 0.0], alpha_max=3.0)["step"] == pytest.approx(0.95)
    # psi = 1e-8: a step 5e-13 off is 5e-5 relative (over 1e-6) but within the absolute 1e-12
    assert _v([1.0, 1.0 + 1e-8 + 5e-13], [1.0, 0.0], psi=1e-8) is None
    # the absolute tolerance scales with alpha_max: 1e-12 * 1000 = 1e-9 (601 + 600 passes the cap)
    assert _v([1.0, 601.0, 601.0, 1000.0 - 5e-10], [1.0, 0.0, 1.0, 0.0], psi=600.0, alpha_max=1000.0) is None
    # ... and is 1e-12 (not more) for alpha_max <= 1: a step short of the cap by 1.5e-12 is no step to the cap
    rec = _v([0.5, 1.0 - 1.5e-12], [1.0, 0.0], alpha_m0=0.5, psi=0.6, alpha_max=1.0)
    assert rec["property"] == INC


def test_check_alpha_m_schedule_result_fields():
    r = check_alpha_m_schedule(lambda: AlphaMSchedule(1.0, 0.5, 2.0, 2), alpha_m0=1.0, psi=0.5, alpha_max=2.0,
                               window=2, max_examples=5, seed=3, name="lib")
    assert r.claim_id == "alpha_m:lib" and r.status == "inconclusive" and math.isnan(r.margin) and r.seed == 3
    assert r.statement == ("alpha_m in [alpha_m0, alpha_max], monotone, at most 2 increases of psi, only on a falling "
                           "window (alpha_m0=1.0, psi=0.5, alpha_max=2.0, window=2)")
    assert r.method == ("hypothesis-driven adversarial search over reward streams (shrunk counterexample, re-checked "
                        "on a fresh schedule) + a falling probe stream reaching the cap")
    assert r.evidence == {"note": "no violation found; a black-box schedule can be tested, not proved",
                         "cap_probe": True, "cap_probe_episodes": 208,  # (2 bound + 100) * window
                         "cap_probe_windows": 104, "cap_probe_past_cap": True}
    assert r.counterexample is None and 1 < r.n_checked <= 6  # the probe plus at most max_examples streams


def test_check_alpha_m_schedule_without_the_probe():
    r = check_alpha_m_schedule(lambda: AlphaMSchedule(1.0, 0.5, 2.0, 2), alpha_m0=1.0, psi=0.5, alpha_max=2.0,
                               window=2, max_examples=3, probe_limit=1)  # shorter than a window: no probe
    assert not r.method.endswith("cap") and r.evidence["cap_probe"] is False and r.n_checked <= 3
    cut = check_alpha_m_schedule(lambda: AlphaMSchedule(1.0, 0.5, 2.0, 2), alpha_m0=1.0, psi=0.5, alpha_max=2.0,
                                 window=2, max_examples=3, probe_limit=5)  # cut before the cap (2 increases)
    assert cut.evidence["cap_probe"] and cut.evidence["cap_probe_episodes"] == 5
    assert cut.evidence["cap_probe_past_cap"] is False


def test_check_alpha_m_schedule_refutes_with_the_probe_stream():
    # steps by 2 psi on the probe's first full falling window
    r = check_alpha_m_schedule(lambda: Scripted([1.0, 1.5]), alpha_m0=1.0, psi=0.25, alpha_max=2.0, window=2)
    assert r.status == "refuted" and r.margin == -1.0 and r.n_checked == 1
    # the probe's prefix up to the violation (the probe is (2 bound + 100) windows long)
    assert r.counterexample["stream"] == [float(x) for x in np.linspace(1.0, -1.0, (2 * 4 + 100) * 2)][:2]
    assert {k: r.counterexample[k] for k in ("property", "episode", "alpha_m")} == {
        "property": INC, "episode": 2, "alpha_m": 1.5}


def test_check_alpha_m_schedule_refutes_by_search():
    r = check_alpha_m_schedule(lambda: Scripted([1.5]), alpha_m0=1.0, psi=0.5, alpha_max=2.0, window=2,
                               probe_limit=1, max_examples=20)
    assert r.status == "refuted" and r.counterexample["property"].startswith("an increase needs")
    assert r.counterexample["episode"] == 1 and 1 <= len(r.counterexample["stream"]) <= 2  # shrunk
    assert r.n_checked >= 1 and not r.method.endswith("cap")


@pytest.mark.parametrize("kw, message", [
    ({"alpha_m0": 0.0}, "alpha_m0 must be a finite number > 0, got 0.0"),
    ({"psi": -1.0}, "psi must be a finite number > 0, got -1.0"),
    ({"alpha_max": math.inf}, "alpha_max must be a finite number > 0, got inf"),
    ({"psi": "1"}, "psi must be a finite number > 0, got '1'"),
    ({"alpha_max": 0.5}, "alpha_max must be >= alpha_m0 = 1.0, got 0.5"),
    ({"window": 1}, "window must be an integer >= 2, got 1"),
    ({"window": True}, "window must be an integer >= 2, got True"),
    ({"window": 2.0}, "window must be an integer >= 2, got 2.0"),
])
def test_check_alpha_m_schedule_argument_errors(kw, message):
    args = {"alpha_m0": 1.0, "psi": 0.5, "alpha_max": 2.0, "window": 2, **kw}
    with pytest.raises(ValueError) as err:
        check_alpha_m_schedule(lambda: AlphaMSchedule(), **args)
    assert str(err.value) == message


def test_alpha_max_equal_to_alpha_m0_is_accepted():
    r = check_alpha_m_schedule(lambda: AlphaMSchedule(1.0, 0.5, 1.0, 2), alpha_m0=1.0, psi=0.5, alpha_max=1.0,
                               window=2, max_examples=3)
    assert r.status == "inconclusive" and "at most 0 increases" in r.statement


class Counting:
    """A factory of library schedules that counts the schedules made and the longest stream one saw."""

    def __init__(self, make):
        self.make, self.made, self.longest = make, 0, 0

    def __call__(self):
        self.made += 1
        inner, box = self.make(), self

        class Seen:
            n = 0

            def observe_episode(self, r):
                Seen.n += 1
                box.longest = max(box.longest, Seen.n)
                return inner.observe_episode(r)

        return Seen()


def test_alpha_m_checker_counts_what_it_ran_and_respects_its_budget():
    f = Counting(lambda: AlphaMSchedule(1.0, 0.5, 2.0, 2))
    r = check_alpha_m_schedule(f, alpha_m0=1.0, psi=0.5, alpha_max=2.0, window=2, max_examples=20, probe_limit=8)
    assert r.evidence["cap_probe"] is True and r.evidence["cap_probe_episodes"] == 8  # probe_len <= probe_limit
    assert r.n_checked == f.made  # the probe plus every searched stream
    assert 0 < r.runtime < 60
    f = Counting(lambda: AlphaMSchedule(1.0, 0.5, 2.0, 2))
    r = check_alpha_m_schedule(f, alpha_m0=1.0, psi=0.5, alpha_max=2.0, window=2, max_examples=50, max_length=5,
                               probe_limit=1)
    assert r.n_checked == f.made and f.longest <= 5
    f = Counting(lambda: AlphaMSchedule(1.0, 0.5, 2.0, 2))
    check_alpha_m_schedule(f, alpha_m0=1.0, psi=0.5, alpha_max=2.0, window=2, probe_limit=1)
    assert f.made <= 300 and f.longest <= 200  # the default budget


def test_alpha_m_checker_refutation_fields_and_seeding():
    def run(seed):
        f = Counting(lambda: Scripted([1.0, 1.0, 1.5]))
        return check_alpha_m_schedule(f, alpha_m0=1.0, psi=0.5, alpha_max=2.0, window=3, probe_limit=1, seed=seed), f

    r, f = run(0)
    assert (r.claim_id, r.status, r.seed) == ("alpha_m:schedule", "refuted", 0)
    assert r.statement == ("alpha_m in [alpha_m0, alpha_max], monotone, at most 2 increases of psi, only on a falling "
                           "window (alpha_m0=1.0, psi=0.5, alpha_max=2.0, window=3)")
    assert r.method == ("hypothesis-driven adversarial search over reward streams (shrunk counterexample, re-checked "
                        "on a fresh schedule)")
    assert r.n_checked == f.made - 1 and 0 < r.runtime < 60  # the re-check on a fresh schedule is not counted
    assert run(0)[0].n_checked == r.n_checked and run(0)[0].counterexample == r.counterexample  # seeded
    assert len({run(s)[0].n_checked for s in range(5)}) > 1  # and the seed matters
    # an increase at episode 3 of a window of 3 that is not falling
    assert r.counterexample["episode"] == 3 and r.counterexample["property"].startswith("an increase needs")


def test_a_partial_window_has_no_slope():
    rec = _v([1.0, 1.5], [1.0, 0.0], window=3)  # increase at episode 2, before the window of 3 is full
    assert rec["window_rewards"] == [1.0, 0.0] and math.isnan(rec["slope"])


def test_alpha_m_checker_default_seed():
    r = check_alpha_m_schedule(lambda: Scripted([1.5]), alpha_m0=1.0, psi=0.5, alpha_max=2.0, window=2, probe_limit=1,
                               max_examples=5)
    assert r.seed == 0 and r.claim_id == "alpha_m:schedule"
