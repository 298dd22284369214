"""Algorithms: one shared soft actor-critic update, three reward/duration schemes."""

from .agent import Agent
from .moseac import MOSEAC
from .sac import SAC
from .sac_core import NonFiniteLossError, SoftActorCritic
from .seac import SEAC

ALGORITHMS = {"moseac": MOSEAC, "seac": SEAC, "sac": SAC}

__all__ = ["ALGORITHMS", "MOSEAC", "SAC", "SEAC", "Agent", "NonFiniteLossError", "SoftActorCritic"]
