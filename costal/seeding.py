"""Seeds: every random draw of a campaign derives from one campaign seed.

A trial's generator depends only on (campaign seed, surface name, trial number), through
`numpy.random.SeedSequence`, so a trial's start point, noise field and initial walk are the same
for every policy (paired comparison), whatever else runs in the same batch or on which worker.
"""

from __future__ import annotations

import zlib

import numpy as np


def trial_generator(seed: int, surface: str, trial: int) -> np.random.Generator:
    """The generator of trial `trial` of surface `surface` in a campaign seeded with `seed`."""
    if seed < 0 or trial < 0:
        raise ValueError(f"seed and trial must be >= 0, got seed={seed}, trial={trial}")
    key = (zlib.crc32(surface.encode("utf-8")), int(trial))
    return np.random.default_rng(np.random.SeedSequence(entropy=int(seed), spawn_key=key))
