"""Verification machinery: verdict objects, margin functions, falsifiers and exact testbeds.

* :class:`VerificationResult` and the status rules (``holds`` only when exact,
  analytic or exhaustive; ``refuted`` only with a re-verified counterexample).
* :mod:`~lyap_rl.verify.margins`: conditions as margins (>= 0 exactly when they hold).
* :func:`falsify`: seeded sampling + casadi/IPOPT multi-start minimisation of a margin.
* :class:`FiniteSMDP`, :func:`soft_q_star`: finite semi-MDPs with exact soft Q*.
* :class:`ElasticLQ`: the held double integrator with Riccati Q* (python-control).
* :func:`check_robbins_monro`, :func:`check_two_timescale`: step-size conditions.
* :func:`check_alpha_m_schedule`: claim 1's properties for any object with ``observe_episode``.
* :class:`LyapunovMonitor`: the paper's V along real MOSEAC training on the finite-SMDP env
  (:mod:`~lyap_rl.verify.smdp_env`), a Trainer callback.
"""

from .alpha_m import check_alpha_m_schedule
from .candidates import funnel_at_cap, funnel_smdp, learning_run, lyapunov
from .falsify import FalsifyResult, falsify
from .lq import ElasticLQ, closed_loop, zoh
from .result import STATUSES, VerificationResult, verdict_from_margins
from .smdp import FiniteSMDP, SoftQStar, soft_bellman, soft_policy_evaluation, soft_q_star, soft_value
from .stepsizes import check_robbins_monro, check_two_timescale

__all__ = ["STATUSES", "ElasticLQ", "FalsifyResult", "FiniteSMDP", "SoftQStar", "VerificationResult",
           "LyapunovMonitor", "check_alpha_m_schedule", "check_robbins_monro",
           "check_two_timescale", "closed_loop", "falsify", "funnel_at_cap", "funnel_smdp", "learning_run", "lyapunov",
           "soft_bellman", "soft_policy_evaluation", "soft_q_star",
           "soft_value", "verdict_from_margins", "zoh"]


def __getattr__(name: str):
    # imported on use: the monitor needs the trainer, which the rest of verify does not
    if name == "LyapunovMonitor":
        from .monitor import LyapunovMonitor

        return LyapunovMonitor
    raise AttributeError(f"module {__name__!r} has no attribute {name!r}")
