"""Small, seeded data sets and the thread fixture for the `models` tests.

Test modules import `single_torch_thread` by name so pytest applies it (autouse) without a
conftest. The problems here are tiny, and on a shared 2-core machine two MKL/OpenMP threads
per process made this suite about 8x slower (80 s against 9 s, measured under load), because
every small factorisation waits for a descheduled sibling thread.
"""

from __future__ import annotations

from collections.abc import Iterator

import numpy as np
import pytest

from models import configure_threads

GRID_SIDE = 21  # points per axis of the paper's prediction grid
HALF_WIDTH = 2.5  # domain half-width, native units


def grid(side: int = GRID_SIDE) -> np.ndarray:
    """`(side**2, 2)` regular grid on `[-2.5, 2.5]^2`."""
    axis = np.linspace(-HALF_WIDTH, HALF_WIDTH, side)
    return np.stack(np.meshgrid(axis, axis, indexing="ij"), axis=-1).reshape(-1, 2)


def townsend(X: np.ndarray, rng: np.random.Generator | None = None, noise: float = 0.14) -> np.ndarray:
    """Townsend-like surface at `(..., 2)` points, plus `noise * U(0, 1)` when `rng` is given."""
    x1, x2 = X[..., 0], X[..., 1]
    y = -np.cos((x1 - 0.1) * x2) ** 2 - x1 * np.sin(3 * x1 + x2)
    if rng is not None:
        y = y + noise * rng.uniform(size=y.shape)
    return y


def batch(rng: np.random.Generator, B: int, n: int) -> tuple[np.ndarray, np.ndarray]:
    """`B` data sets of `n` distinct grid points each: `(B, n, 2)` inputs and `(B, n)` targets."""
    G = grid()
    X = np.stack([G[rng.choice(len(G), n, replace=False)] for _ in range(B)])
    return X, townsend(X, rng)


def candidates(B: int) -> np.ndarray:
    """`(B, 441, 2)` the prediction grid repeated for every batch member."""
    return np.broadcast_to(grid(), (B, GRID_SIDE**2, 2))


@pytest.fixture(autouse=True)
def single_torch_thread() -> Iterator[None]:
    """Run the test with one torch thread, restoring the previous count afterwards."""
    previous = configure_threads(1)
    yield
    configure_threads(previous)
