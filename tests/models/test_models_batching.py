"""A batched fit is B independent fits: batched == sequential, members do not interact.

Adam is elementwise and no parameter is shared between batch members, so minimising the summed
loss with one Adam is B separate Adam runs; these tests check that claim numerically.
"""

from __future__ import annotations

import numpy as np
import pytest

from models import FitConfig, GPLearner, fit_sequential
from models_testdata import batch, candidates, single_torch_thread  # noqa: F401

_FIELDS = ("mean", "lengthscale", "outputscale", "noise")


def _assert_same_fit(a, b, Xc: np.ndarray, *, rtol: float, atol: float) -> None:
    for name in _FIELDS:
        np.testing.assert_allclose(getattr(a.hyperparameters, name), getattr(b.hyperparameters, name), rtol=rtol, atol=atol)
    np.testing.assert_allclose(a.final_loss, b.final_loss, rtol=rtol, atol=atol)
    pa, pb = a.predict(Xc), b.predict(Xc)
    np.testing.assert_allclose(pa.mean, pb.mean, rtol=0, atol=atol)
    np.testing.assert_allclose(pa.var, pb.var, rtol=0, atol=atol)
    np.testing.assert_array_equal(pa.var.argmax(axis=1), pb.var.argmax(axis=1))


@pytest.mark.parametrize(
    "config",
    [
        FitConfig(dtype="float64"),
        FitConfig(dtype="float64", backend="fast"),
        FitConfig(dtype="float64", backend="fast", tolerance=1e-4),
        FitConfig(dtype="float64", tolerance=1e-4, iterations=40),
    ],
    ids=["gpytorch", "fast", "fast-tolerance", "gpytorch-tolerance"],
)
def test_batched_fit_equals_sequential_fit(config: FitConfig) -> None:
    X, y = batch(np.random.default_rng(10), B=2, n=20)
    batched = GPLearner(config).fit(X, y)
    sequential = fit_sequential(X, y, config=config)
    np.testing.assert_array_equal(batched.iterations, sequential.iterations)
    _assert_same_fit(batched, sequential, candidates(2), rtol=1e-8, atol=1e-8)


def test_batched_gpytorch_float32_matches_sequential_closely() -> None:
    """The paper's own precision: same Adam runs, differing only by batched rounding."""
    X, y = batch(np.random.default_rng(11), B=2, n=20)
    batched = GPLearner().fit(X, y)
    sequential = fit_sequential(X, y)
    _assert_same_fit(batched, sequential, candidates(2), rtol=1e-3, atol=1e-3)


def test_members_do_not_interact() -> None:
    """Changing one member's data leaves the other members' fits bit-for-bit unchanged."""
    X, y = batch(np.random.default_rng(12), B=3, n=20)
    config = FitConfig(dtype="float64", backend="fast")
    base = GPLearner(config).fit(X, y)
    y2 = y.copy()
    y2[1] = 10.0 * y2[1] + 3.0
    changed = GPLearner(config).fit(X, y2)
    for name in _FIELDS:
        kept = getattr(base.hyperparameters, name)[[0, 2]]
        np.testing.assert_array_equal(getattr(changed.hyperparameters, name)[[0, 2]], kept)
    assert not np.allclose(changed.hyperparameters.outputscale[1], base.hyperparameters.outputscale[1])


def test_tolerance_stops_members_separately() -> None:
    X, y = batch(np.random.default_rng(13), B=4, n=30)
    fit = GPLearner(FitConfig(backend="fast", tolerance=1e-3)).fit(X, y)
    assert np.all(fit.iterations < 100)
    assert len(set(fit.iterations.tolist())) > 1
