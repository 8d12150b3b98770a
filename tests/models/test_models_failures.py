"""Numerical failure raises ModelFitError naming the failed batch members."""

from __future__ import annotations

import numpy as np
import pytest
import torch
from gpytorch.utils.warnings import NumericalWarning

from models import FitConfig, GPLearner, Hyperparameters, ModelFitError
from models.linalg import jittered_cholesky
from models_testdata import single_torch_thread  # noqa: F401


def _pathological_batch() -> tuple[np.ndarray, np.ndarray, Hyperparameters]:
    """Member 0 is ordinary; member 1 has 20 copies of one input, signal variance 1e8 and noise
    at the floor, so its float32 covariance `1e8 * ones + 2e-4 * I` is not positive definite
    in float32."""
    rng = np.random.default_rng(30)
    X = np.empty((2, 20, 2))
    X[0] = rng.uniform(-2, 2, size=(20, 2))
    X[1] = 1.0
    y = np.stack([np.sin(X[0, :, 0]), 1e4 * rng.normal(size=20)])
    init = Hyperparameters(
        mean=np.zeros(2),
        lengthscale=np.ones((2, 2)),
        outputscale=np.array([1.0, 1e8]),
        noise=np.array([0.1, 2e-4]),
    )
    return X, y, init


@pytest.mark.parametrize("backend", ["gpytorch", "fast"])
@pytest.mark.parametrize("tries", [0, 3])
@pytest.mark.filterwarnings("ignore::gpytorch.utils.warnings.NumericalWarning")
def test_cholesky_failure_names_the_failed_member(backend: str, tries: int) -> None:
    X, y, init = _pathological_batch()
    config = FitConfig(backend=backend, warm_start=True, max_jitter_tries=tries, iterations=5)
    with pytest.raises(ModelFitError) as excinfo:
        GPLearner(config).fit(X, y, init=init)
    assert excinfo.value.failed == [1]
    message = str(excinfo.value)
    assert f"not positive definite after {tries} jitter tries" in message
    assert "Drop or retry those runs, raise max_jitter_tries, or fit in float64" in message
    assert message.endswith("Failed batch members: [1].")


def test_healthy_member_alone_still_fits() -> None:
    """The caller's remedy: drop the failed member and refit the rest."""
    X, y, init = _pathological_batch()
    config = FitConfig(backend="fast", warm_start=True, iterations=5)
    fit = GPLearner(config).fit(X[:1], y[:1], init=init.take(0))
    assert np.isfinite(fit.final_loss[0])


def test_float64_rescues_what_float32_cannot() -> None:
    X, y, init = _pathological_batch()
    config = FitConfig(backend="fast", warm_start=True, iterations=5, dtype="float64", max_jitter_tries=0)
    fit = GPLearner(config).fit(X, y, init=init)
    assert np.all(np.isfinite(fit.final_loss))


def test_jitter_escalates_only_for_failing_members() -> None:
    """Like linear_operator's psd_safe_cholesky: 1e-6, then 1e-5 total, ... on failing members."""
    good = torch.eye(3, dtype=torch.float32)
    singular = torch.ones(3, 3, dtype=torch.float32)  # rank 1: needs jitter to factorise
    matrices = torch.stack([good, singular])
    chol, failed = jittered_cholesky(matrices.clone(), max_tries=3)
    assert failed.tolist() == [False, False]
    assert torch.equal(chol[0], good)
    reconstructed = chol[1] @ chol[1].mT
    assert 0 < float(reconstructed[0, 0] - 1.0) <= 1e-4
    _, failed_no_jitter = jittered_cholesky(matrices.clone(), max_tries=0)
    assert failed_no_jitter.tolist() == [False, True]


@pytest.mark.parametrize("backend", ["gpytorch", "fast"])
def test_nan_loss_is_a_fit_error(backend: str, monkeypatch: pytest.MonkeyPatch) -> None:
    """A non-finite loss, however it arises, is reported per member; simulated here by making
    member 0's Cholesky diagonal NaN."""
    original = torch.linalg.cholesky_ex

    def poisoned(matrix: torch.Tensor, *args, **kwargs):
        chol, info = original(matrix, *args, **kwargs)
        if chol.dim() == 3 and chol.shape[0] == 2:
            chol = chol.clone()
            chol[0, 0, 0] = float("nan")
        return chol, info

    monkeypatch.setattr(torch.linalg, "cholesky_ex", poisoned)
    rng = np.random.default_rng(31)
    X, y = rng.uniform(-2, 2, size=(2, 10, 2)), rng.normal(size=(2, 10))
    with pytest.raises(ModelFitError) as excinfo:
        GPLearner(FitConfig(backend=backend, iterations=3)).fit(X, y)
    assert excinfo.value.failed == [0]


def test_numerical_warning_class_is_gpytorchs() -> None:
    """The warning filter above names gpytorch's class; keep it importable."""
    assert issubclass(NumericalWarning, Warning)
