"""Shape and value checks at the public boundary, and the Hyperparameters container."""

from __future__ import annotations

import numpy as np
import pytest

from models import FitConfig, GPLearner, Hyperparameters, ModelInputError
from models_testdata import batch, single_torch_thread  # noqa: F401

_CHEAP = FitConfig(backend="fast", iterations=2)
_CHEAP_WARM = FitConfig(backend="fast", iterations=2, warm_start=True)


@pytest.fixture(scope="module")
def data() -> tuple[np.ndarray, np.ndarray]:
    return batch(np.random.default_rng(1), B=2, n=8)


def _hp(B: int, d: int = 2) -> Hyperparameters:
    return Hyperparameters(
        mean=np.zeros(B), lengthscale=np.ones((B, d)), outputscale=np.ones(B), noise=np.full(B, 0.1)
    )


@pytest.mark.parametrize(
    ("X_shape", "y_shape", "message"),
    [
        ((8, 2), (2, 8), r"X must have shape \(B, n, d\) = \(data sets, points, input dims\), got shape \(8, 2\); for a single data set pass X\[None\]"),
        ((2, 8, 2), (8,), r"y must have shape \(B, n\) = \(data sets, points\), got shape \(8,\)"),
        ((2, 8, 2), (3, 8), r"y must have shape \(B, n\) = \(2, 8\) to match X \(2, 8, 2\), got shape \(3, 8\)"),
        ((2, 8, 2), (2, 7), r"y must have shape \(B, n\) = \(2, 8\) to match X \(2, 8, 2\), got shape \(2, 7\)"),
        ((2, 0, 2), (2, 0), r"X must have B >= 1 data sets, n >= 1 points and d >= 1 dims, got shape \(2, 0, 2\)"),
    ],
)
def test_bad_training_shapes_raise(X_shape: tuple, y_shape: tuple, message: str) -> None:
    with pytest.raises(ModelInputError, match=message):
        GPLearner(_CHEAP).fit(np.zeros(X_shape), np.zeros(y_shape))


def test_nan_target_is_an_input_error_naming_the_member(data: tuple[np.ndarray, np.ndarray]) -> None:
    X, y = data
    y = y.copy()
    y[1, 3] = np.nan
    with pytest.raises(ModelInputError, match=r"y must be finite; 1 NaN or infinite values in batch members \[1\]"):
        GPLearner(_CHEAP).fit(X, y)


def test_non_numeric_input_is_an_input_error() -> None:
    with pytest.raises(ModelInputError, match="X must be a numeric array, got str"):
        GPLearner(_CHEAP).fit("not an array", np.zeros((1, 1)))


@pytest.mark.parametrize(
    ("Xc_shape", "message"),
    [
        ((3, 5, 2), r"Xc must have shape \(B, m, d\) = \(2, m, 2\) to match the fitted models, got shape \(3, 5, 2\)"),
        ((2, 5, 3), r"got shape \(2, 5, 3\)"),
        ((5, 2), r"got shape \(5, 2\); to predict every member at the same points pass np.broadcast_to"),
        ((2, 0, 2), r"Xc must hold m >= 1 candidate points"),
    ],
)
def test_bad_candidate_shapes_raise(data: tuple[np.ndarray, np.ndarray], Xc_shape: tuple, message: str) -> None:
    fit = GPLearner(_CHEAP).fit(*data)
    with pytest.raises(ModelInputError, match=message):
        fit.predict(np.zeros(Xc_shape))


def test_init_without_warm_start_is_refused(data: tuple[np.ndarray, np.ndarray]) -> None:
    with pytest.raises(ModelInputError, match="init was given but FitConfig.warm_start is False"):
        GPLearner(_CHEAP).fit(*data, init=_hp(2))


def test_init_batch_must_match(data: tuple[np.ndarray, np.ndarray]) -> None:
    with pytest.raises(ModelInputError, match=r"init must hold \(B, d\) = \(2, 2\) to match X, got \(3, 2\)"):
        GPLearner(_CHEAP_WARM).fit(*data, init=_hp(3))


def test_init_noise_must_clear_the_constraint(data: tuple[np.ndarray, np.ndarray]) -> None:
    init = Hyperparameters(
        mean=np.zeros(2), lengthscale=np.ones((2, 2)), outputscale=np.ones(2), noise=np.array([0.1, 5e-5])
    )
    with pytest.raises(ModelInputError, match="Initial noise must exceed the noise constraint"):
        GPLearner(_CHEAP_WARM).fit(*data, init=init)


@pytest.mark.parametrize(
    ("kwargs", "message"),
    [
        ({"lengthscale": np.ones(2)}, r"Hyperparameters.lengthscale must have shape \(B, d\), got shape \(2,\)"),
        ({"mean": np.zeros(3)}, r"Hyperparameters.mean must have shape \(B,\) = \(2,\) to match lengthscale \(2, 2\), got shape \(3,\)"),
        ({"noise": np.array([0.1, -1.0])}, r"Hyperparameters.noise must be > 0"),
        ({"outputscale": np.array([1.0, np.inf])}, r"Hyperparameters.outputscale must be finite"),
    ],
)
def test_hyperparameters_validate(kwargs: dict, message: str) -> None:
    fields = {"mean": np.zeros(2), "lengthscale": np.ones((2, 2)), "outputscale": np.ones(2), "noise": np.ones(2)}
    fields.update(kwargs)
    with pytest.raises(ModelInputError, match=message):
        Hyperparameters(**fields)


def test_hyperparameters_take_and_stack_round_trip() -> None:
    hp = Hyperparameters(
        mean=np.arange(3.0),
        lengthscale=np.arange(1.0, 7.0).reshape(3, 2),
        outputscale=np.array([1.0, 2.0, 3.0]),
        noise=np.array([0.1, 0.2, 0.3]),
    )
    assert hp.take(1).batch_size == 1
    np.testing.assert_array_equal(hp.take(1).lengthscale, [[3.0, 4.0]])
    back = Hyperparameters.stack([hp.take(0), hp.take([1, 2])])
    for name in ("mean", "lengthscale", "outputscale", "noise"):
        np.testing.assert_array_equal(getattr(back, name), getattr(hp, name))
    with pytest.raises(ModelInputError, match="index 5 is out of range for B=3"):
        hp.take(5)
    with pytest.raises(ModelInputError, match="needs parts of one input dimension d"):
        Hyperparameters.stack([hp, _hp(1, d=3)])
    with pytest.raises(ValueError):
        hp.mean[0] = 9.0  # read-only: a Hyperparameters never changes
