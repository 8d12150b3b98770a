"""Seeds: every random draw of a campaign derives from one campaign seed.

A trial's generator depends only on (campaign seed, surface name, trial number), through
`numpy.random.SeedSequence`, so a trial's start point, noise field and initial walk are the same
for every policy (paired comparison), whatever else runs in the same batch or on which worker.

Domain: `0 <= seed < 2^63` and `0 <= trial < 2^63` (`costal.limits`): both are stored as int64
in records and Parquet files, so a stored value is never negative or wrapped.
"""

from __future__ import annotations

import zlib

import numpy as np

from costal.limits import SEED_MAX, TRIAL_MAX, check_whole


def check_seed(seed: object) -> int:
    """`seed` as an int in `[0, 2^63)`.

    Raises:
        InputError: not a whole number (bools and floats included), or out of range.
    """
    return check_whole(seed, name="seed", low=0, high=SEED_MAX)


def trial_generator(seed: int, surface: str, trial: int) -> np.random.Generator:
    """The generator of trial `trial` of surface `surface` in a campaign seeded with `seed`.

    Raises:
        InputError: `seed` or `trial` outside `[0, 2^63)` or not whole numbers.
    """
    seed = check_seed(seed)
    trial = check_whole(trial, name="trial", low=0, high=TRIAL_MAX)
    key = (zlib.crc32(surface.encode("utf-8")), trial)
    return np.random.default_rng(np.random.SeedSequence(entropy=seed, spawn_key=key))
