"""Claim 8 (the library's own, not the paper's): the self-triggered hold of :mod:`lyap_rl.triggering` keeps
``V(x(t)) <= exp(-lambda t) V(x_0)`` along the sampled-data loop.

Checked on Tabuada's example (``A = [[0, 1], [-2, 3]]``, ``B = [[0], [1]]``, gain ``[1, -4]`` in his sign
convention), on the double integrator of the elastic point mass (LQR gain, holds in [0.05, 0.25] s) and on a
lightly damped oscillator (natural frequency 4 rad/s, damping ratio 0.02, LQR gain, holds in [0.01, 4] s: the
plant on which a norm-based curvature bound certified no direction), by
:func:`lyap_rl.verify.holds.check_sampled_data_decay`: an independent simulation of the loop, decided
by the controller's certified curvature bound. Claim 8d checks that the hold is a function of the state's
direction alone at every scale, tiny and huge norms included (a naive norm underflows below about 1e-154 and
once took such a state for x = 0, certifying ``d_max``), by
:func:`lyap_rl.verify.holds.check_scale_invariance`.
"""

from __future__ import annotations

import numpy as np

from lyap_rl.robust_hold import RobustHold
from lyap_rl.triggering import SelfTriggeredLQR
from lyap_rl.verify import VerificationResult
from lyap_rl.verify.holds import check_robust_envelope, check_sampled_data_decay, check_scale_invariance

PAPER = "(not in the paper) a certified self-triggered hold keeps the Lyapunov function under its exponential envelope"


def tabuada() -> SelfTriggeredLQR:
    return SelfTriggeredLQR([[0.0, 1.0], [-2.0, 3.0]], [[0.0], [1.0]], K=[[-1.0, 4.0]], decay_fraction=0.5,
                            d_min=0.01, d_max=2.0, dt=0.01)


def point_mass() -> SelfTriggeredLQR:
    return SelfTriggeredLQR([[0.0, 1.0], [0.0, 0.0]], [[0.0], [1.0]], Q=np.eye(2), R=[[0.1]], decay_fraction=0.5,
                            d_min=0.05, d_max=0.25, dt=0.05, u_max=1.0)


def oscillator() -> SelfTriggeredLQR:
    w, zeta = 4.0, 0.02
    return SelfTriggeredLQR([[0.0, 1.0], [-w * w, -2 * zeta * w]], [[0.0], [1.0]], decay_fraction=0.5, d_min=0.01,
                            d_max=4.0, dt=0.01)


def run(quick: bool = False, seed: int = 0) -> list[VerificationResult]:
    n = 20 if quick else 200
    out = []
    for cid, name, ctrl in (("8a", "Tabuada's example", tabuada()), ("8b", "point-mass double integrator", point_mass()),
                            ("8c", "lightly damped oscillator", oscillator())):
        r = check_sampled_data_decay(ctrl, n_states=n, horizon=3.0, seed=seed, name=name)
        r.claim_id = cid
        out.append(r)
    r = check_scale_invariance(tabuada(), n_states=5 if quick else 40, seed=seed, name="Tabuada's example")
    r.claim_id = "8d"
    out.append(r)
    ctrl = tabuada()
    robust = RobustHold(ctrl, ctrl.B, 0.1)
    for cid, kind, scale in (("8e", "worst", 5.0), ("8f", "random", 5.0)):
        r = check_robust_envelope(robust, n_states=3 if quick else 10, horizon=3.0, seed=seed, disturbance=kind,
                                  scale=scale, name="Tabuada's example, |w| <= 0.1 on the input")
        r.claim_id = cid
        out.append(r)
    return out
