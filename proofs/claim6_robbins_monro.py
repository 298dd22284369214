"""Claim 6: Robbins-Monro step sizes for actor and critic (sum a_k = inf, sum a_k^2 < inf).

Checked for the step sizes the trainer actually uses with its default
configuration (constant Adam learning rates: refuted), and for the decaying
schedules lyap_rl offers (``lr_decay_power_*``), including the two-timescale
ratio. Adam rescales each coordinate by 1/(sqrt(v_k) + eps); the conditions are
checked on the nominal rate lr_k, as is usual.
"""

from __future__ import annotations

from lyap_rl.config import MOSEACConfig
from lyap_rl.schedules import Cosine, Exponential, LinearDecay, PowerDecay, trainer_step_sizes
from lyap_rl.verify import VerificationResult, check_robbins_monro, check_two_timescale

PAPER = "actor and critic step sizes satisfy the Robbins-Monro conditions"
RM_CONFIG = dict(lr_decay_power_critic=0.6, lr_decay_power_actor=0.9, lr_decay_k0=1000.0)


def run(quick: bool = False, seed: int = 0) -> list[VerificationResult]:
    out = []
    default = trainer_step_sizes(MOSEACConfig())
    for role, s in default.items():
        r = check_robbins_monro(s, name=f"default {role} (constant Adam lr {s(0):g})")
        r.claim_id = f"6-default-{role}"
        out.append(r)
    rm = trainer_step_sizes(MOSEACConfig(**RM_CONFIG))
    for role, s in rm.items():
        r = check_robbins_monro(s, name=f"lr_decay {role} p={s.p}")
        r.claim_id = f"6-decay-{role}"
        out.append(r)
    tt = check_two_timescale(rm["actor"], rm["critic"], name="lr_decay actor vs critic")
    tt.claim_id = "6-two-timescale"
    out.append(tt)
    tt0 = check_two_timescale(default["actor"], default["critic"], name="default actor vs critic")
    tt0.claim_id = "6-two-timescale-default"
    out.append(tt0)
    for name, s in {"cosine annealing to 0": Cosine(3e-4, 100_000), "SB3 linear schedule": LinearDecay(3e-4, 100_000),
                    "exponential 0.9999": Exponential(3e-4, 0.9999), "1/k": PowerDecay(1.0, 1.0)}.items():
        r = check_robbins_monro(s, name=name)
        r.claim_id = f"6-common-{name}"
        out.append(r)
    return out
