"""One seed drives everything: derived seeds for episodes and streams."""

from __future__ import annotations

import zlib

import numpy as np


def episode_seed(seed: int, stream: str, index: int) -> int:
    """Deterministic 31-bit seed for episode ``index`` of ``stream`` ("train", "eval") under ``seed``."""
    ss = np.random.SeedSequence([int(seed), zlib.crc32(stream.encode()), int(index)])
    return int(ss.generate_state(1)[0] & 0x7FFFFFFF)
