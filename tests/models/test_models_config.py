"""FitConfig validation, the presets registry, and the learner's config contract."""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

import models
from models import FAST, PAPER, PRESETS, FitConfig, GPLearner, ModelInputError, preset
from models_testdata import batch, single_torch_thread  # noqa: F401


def test_paper_preset_is_the_papers_learner() -> None:
    assert PAPER == FitConfig()
    assert (PAPER.iterations, PAPER.lr, PAPER.optimizer, PAPER.dtype) == (100, 0.1, "adam", "float32")
    assert (PAPER.backend, PAPER.warm_start, PAPER.tolerance) == ("gpytorch", False, None)
    assert PAPER.torch_dtype is torch.float32


@pytest.mark.parametrize(
    ("field", "value", "message"),
    [
        ("iterations", 0, "FitConfig.iterations must be an int >= 1"),
        ("iterations", 2.5, "FitConfig.iterations must be an int >= 1"),
        ("iterations", True, "FitConfig.iterations must be an int >= 1"),
        ("lr", 0.0, "FitConfig.lr must be a finite number > 0"),
        ("lr", float("nan"), "FitConfig.lr must be a finite number > 0"),
        ("optimizer", "sgd", "FitConfig.optimizer must be one of ['adam', 'lbfgs', 'bfgs'], got 'sgd'"),
        ("dtype", "float16", "FitConfig.dtype must be one of ['float32', 'float64'], got 'float16'"),
        ("backend", "keops", "FitConfig.backend must be one of ['gpytorch', 'fast'], got 'keops'"),
        ("warm_start", 1, "FitConfig.warm_start must be True or False"),
        ("device", "tpu", "FitConfig.device must be a torch device string"),
        ("device", "meta", "FitConfig.device must be on one of ['cpu', 'cuda']"),
        ("tolerance", 0.0, "FitConfig.tolerance must be None (run every iteration) or a finite"),
        ("tolerance", -1e-4, "FitConfig.tolerance must be None"),
        ("max_jitter_tries", -1, "FitConfig.max_jitter_tries must be an int >= 0"),
    ],
)
def test_invalid_config_says_how_to_fix(field: str, value: object, message: str) -> None:
    with pytest.raises(ModelInputError) as excinfo:
        FitConfig(**{field: value})
    assert message in str(excinfo.value)
    assert repr(value) in str(excinfo.value)


def test_config_is_frozen_and_keyword_only() -> None:
    with pytest.raises(dataclasses.FrozenInstanceError):
        PAPER.iterations = 5  # type: ignore[misc]
    with pytest.raises(TypeError):
        FitConfig(100)  # type: ignore[misc]
    assert dataclasses.replace(PAPER, iterations=7).iterations == 7


def test_unknown_preset_lists_the_options() -> None:
    assert preset("fast") is FAST
    with pytest.raises(ModelInputError, match=r"Unknown fit preset 'papr'; choose one of \['faithful', 'fast', 'paper'\]"):
        preset("papr")


@pytest.mark.parametrize("name", sorted(PRESETS))
def test_every_preset_fits_and_predicts(name: str) -> None:
    """Contract over every registry entry: a valid config that fits a small batch."""
    config = PRESETS[name]
    assert isinstance(config, FitConfig)
    X, y = batch(np.random.default_rng(0), B=2, n=12)
    fit = GPLearner(dataclasses.replace(config, iterations=5)).fit(X, y)
    pred = fit.predict(X)
    assert pred.mean.shape == pred.var.shape == (2, 12)
    assert np.all(np.isfinite(fit.final_loss))


def test_cuda_device_without_cuda_says_use_cpu() -> None:
    if torch.cuda.is_available():
        pytest.skip("this machine has CUDA; the message is for machines without it")
    config = FitConfig(device="cuda")
    X, y = batch(np.random.default_rng(0), B=1, n=5)
    with pytest.raises(ModelInputError, match=r"torch.cuda.is_available\(\) is False .*use device='cpu'"):
        GPLearner(config).fit(X, y)


def test_learner_rejects_non_config() -> None:
    with pytest.raises(ModelInputError, match="GPLearner needs a FitConfig, got str"):
        GPLearner("paper")  # type: ignore[arg-type]


def test_gp_learner_satisfies_learner_protocol() -> None:
    assert isinstance(GPLearner(), models.Learner)
