"""Explicit control of torch's CPU thread pool.

`models` never changes torch's thread settings on its own, at import or during a fit: the
thread pool is process-global, so the process owner decides. Measured on a shared 2-core
machine under load (`benchmarks/bench_fit.py`, `benchmarks/bench_decision.py`): with torch's
default of two threads, every small MKL factorisation can wait for a descheduled sibling, and
one paper fit (n = 110) took 1343 ms against 303 ms on one thread; one paper decision at
n = 155 took 8.8 s against 0.29 s. Only the large batched fit gained from two threads
(B = 80 on the fast backend: 2.1 s against 2.4 s). So: call `configure_threads(1)` for
interactive (`B = 1`) and sequential work, keep torch's default for large batches on an
otherwise idle machine.
"""

from __future__ import annotations

import torch

from .errors import ModelInputError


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
