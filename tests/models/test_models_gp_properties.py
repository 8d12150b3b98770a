"""GP properties of the fitted model, on both backends.

After gpytorch's `test/examples/test_simple_gp_regression.py`: near-interpolation with small
noise, the mean reverting to the constant mean and the variance rising to the outputscale far
from data, non-negative variances, and noise above its constraint.
"""

from __future__ import annotations

import numpy as np
import pytest

from models import FitConfig, GPLearner, Hyperparameters
from models.parametrisation import NOISE_LOWER_BOUND
from models_testdata import batch, candidates, grid, single_torch_thread  # noqa: F401

BACKENDS = ["gpytorch", "fast"]


def _smooth(X: np.ndarray) -> np.ndarray:
    return np.sin(X[..., 0]) * np.cos(0.5 * X[..., 1])


@pytest.mark.parametrize("backend", BACKENDS)
def test_learned_fit_nearly_interpolates_a_smooth_function(backend: str) -> None:
    X = grid(6)[None]  # 36 noiseless points
    y = _smooth(X)
    fit = GPLearner(FitConfig(backend=backend, dtype="float64")).fit(X, y)
    assert fit.hyperparameters.noise[0] < 1e-2  # the MLL drives the noise down...
    pred = fit.predict(X)
    assert np.max(np.abs(pred.mean - y)) < 0.05 * np.std(y)  # ...and the mean through the data
    assert np.max(pred.var) < 0.05 * fit.hyperparameters.outputscale[0]


@pytest.mark.parametrize("backend", BACKENDS)
def test_fixed_small_noise_interpolates(backend: str) -> None:
    """With hyperparameters held at tiny noise (one Adam step of lr 1e-12), the mean passes
    through the data and the latent variance at the data is near zero."""
    X = grid(5)[None]
    y = _smooth(X)
    init = Hyperparameters(
        mean=np.zeros(1), lengthscale=np.ones((1, 2)), outputscale=np.ones(1), noise=np.full(1, 1.1e-4)
    )
    config = FitConfig(backend=backend, dtype="float64", warm_start=True, iterations=1, lr=1e-12)
    pred = GPLearner(config).fit(X, y, init=init).predict(X)
    np.testing.assert_allclose(pred.mean, y, atol=1e-3)
    assert np.max(pred.var) < 1e-3


@pytest.mark.parametrize("backend", BACKENDS)
def test_far_from_data_mean_reverts_and_variance_rises(backend: str) -> None:
    X, y = batch(np.random.default_rng(3), B=2, n=20)
    fit = GPLearner(FitConfig(backend=backend)).fit(X, y)
    hp = fit.hyperparameters
    far = np.full((2, 1, 2), 50.0)  # 20 domain widths away, many lengthscales
    near = X[:, :1, :]
    pred_far, pred_near = fit.predict(far), fit.predict(near)
    np.testing.assert_allclose(pred_far.mean[:, 0], hp.mean, atol=1e-4)
    np.testing.assert_allclose(pred_far.var[:, 0], hp.outputscale, rtol=1e-4)
    assert np.all(pred_far.var[:, 0] > pred_near.var[:, 0])


@pytest.mark.parametrize("backend", BACKENDS)
def test_variances_non_negative_and_noise_above_constraint(backend: str) -> None:
    X, y = batch(np.random.default_rng(4), B=2, n=30)
    fit = GPLearner(FitConfig(backend=backend)).fit(X, y)
    pred = fit.predict(candidates(2))
    assert np.all(pred.var >= 0)
    assert np.all(fit.hyperparameters.noise > NOISE_LOWER_BOUND)
    np.testing.assert_array_equal(pred.noise, fit.hyperparameters.noise)
    np.testing.assert_allclose(pred.predictive_var, pred.var + pred.noise[:, None])
