"""Same inputs give bit-identical outputs; dtype and device are honoured."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from models import FitConfig, GPLearner, configure_threads, ModelInputError
from models_testdata import batch, candidates, single_torch_thread  # noqa: F401


@pytest.mark.parametrize("backend", ["gpytorch", "fast"])
def test_same_inputs_give_bit_identical_outputs(backend: str) -> None:
    X, y = batch(np.random.default_rng(40), B=2, n=20)
    config = FitConfig(backend=backend, iterations=30)
    a, b = GPLearner(config).fit(X, y), GPLearner(config).fit(X, y)
    for name in ("mean", "lengthscale", "outputscale", "noise"):
        np.testing.assert_array_equal(getattr(a.hyperparameters, name), getattr(b.hyperparameters, name))
    np.testing.assert_array_equal(a.final_loss, b.final_loss)
    pa, pb = a.predict(candidates(2)), b.predict(candidates(2))
    np.testing.assert_array_equal(pa.mean, pb.mean)
    np.testing.assert_array_equal(pa.var, pb.var)


@pytest.mark.parametrize("backend", ["gpytorch", "fast"])
@pytest.mark.parametrize(("dtype", "np_dtype"), [("float32", np.float32), ("float64", np.float64)])
def test_dtype_is_honoured(backend: str, dtype: str, np_dtype: type) -> None:
    X, y = batch(np.random.default_rng(41), B=1, n=10)
    fit = GPLearner(FitConfig(backend=backend, dtype=dtype, iterations=3)).fit(X, y)
    pred = fit.predict(candidates(1))
    for array in (pred.mean, pred.var, fit.hyperparameters.lengthscale, fit.hyperparameters.noise, fit.final_loss):
        assert array.dtype == np_dtype
    assert fit.posterior.dtype == getattr(torch, dtype)


@pytest.mark.skipif(not torch.cuda.is_available(), reason="torch.cuda.is_available() is False: no CUDA device")
@pytest.mark.parametrize("backend", ["gpytorch", "fast"])
def test_cuda_matches_cpu(backend: str) -> None:
    X, y = batch(np.random.default_rng(42), B=2, n=20)
    cpu = GPLearner(FitConfig(backend=backend, dtype="float64")).fit(X, y)
    gpu = GPLearner(FitConfig(backend=backend, dtype="float64", device="cuda")).fit(X, y)
    assert gpu.posterior.device.type == "cuda"
    np.testing.assert_allclose(gpu.predict(candidates(2)).mean, cpu.predict(candidates(2)).mean, atol=1e-6)


def test_configure_threads_returns_previous_and_validates() -> None:
    previous = configure_threads(1)
    try:
        assert torch.get_num_threads() == 1
    finally:
        configure_threads(previous)
    assert torch.get_num_threads() == previous
    with pytest.raises(ModelInputError, match="configure_threads needs an int >= 1, got 0"):
        configure_threads(0)


def test_import_changes_no_global_torch_state() -> None:
    import subprocess
    import sys

    code = (
        "import torch; before = (torch.get_num_threads(), torch.get_default_dtype());"
        "import models; after = (torch.get_num_threads(), torch.get_default_dtype());"
        "assert before == after, (before, after)"
    )
    subprocess.run([sys.executable, "-c", code], check=True)
