"""Algorithms: MOSEAC, SEAC and SAC on one shared soft actor-critic update; CTCO with options.

The registry of their names is :data:`lyap_rl.config.ALGORITHMS`."""

from .agent import Agent
from .ctco import CTCO
from .moseac import MOSEAC
from .sac import SAC
from .sac_core import NonFiniteLossError, SoftActorCritic
from .seac import SEAC

__all__ = ["CTCO", "MOSEAC", "SAC", "SEAC", "Agent", "NonFiniteLossError", "SoftActorCritic"]
