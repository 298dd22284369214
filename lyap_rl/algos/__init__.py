"""Algorithms: MOSEAC, SEAC and SAC on one shared soft actor-critic update; CTCO with options."""

from .agent import Agent
from .ctco import CTCO
from .moseac import MOSEAC
from .sac import SAC
from .sac_core import NonFiniteLossError, SoftActorCritic
from .seac import SEAC

ALGORITHMS = {"moseac": MOSEAC, "seac": SEAC, "ctco": CTCO, "sac": SAC}

__all__ = ["ALGORITHMS", "CTCO", "MOSEAC", "SAC", "SEAC", "Agent", "NonFiniteLossError", "SoftActorCritic"]
