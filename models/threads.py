"""Explicit control of torch's CPU thread pool.

`models` never changes torch's global thread settings on its own, at import or during a fit:
the process owner decides. Measured on a 2-core machine (see `benchmarks/bench_fit.py`), one
interactive fit (`B = 1`, `n` near 150) is dominated by per-operation overhead and runs
slightly faster on one thread, while a batch (`B = 80`) gains from two threads in the
triangular solves and matrix products; torch's default (all cores) suits the batch case.
"""

from __future__ import annotations

import torch

from models.errors import ModelInputError


def configure_threads(n: int) -> int:
    """Set torch's intra-op CPU thread count.

    Args:
        n: threads to use, >= 1.

    Returns:
        The previous thread count, so the caller can restore it.

    Raises:
        ModelInputError: `n` is not a positive int.
    """
    if isinstance(n, bool) or not isinstance(n, int) or n < 1:
        raise ModelInputError(f"configure_threads needs an int >= 1, got {n!r}.")
    previous = torch.get_num_threads()
    torch.set_num_threads(n)
    return previous
