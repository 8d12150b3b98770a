"""The fast backend reproduces the gpytorch backend (the reference path).

In float64 the two follow the same Adam trajectory to rounding, so predictions agree to 1e-6
and the max-variance choice is identical.
"""

from __future__ import annotations

import dataclasses

import gpytorch
import numpy as np
import pytest
import torch

from models import FitConfig, GPLearner, Hyperparameters
from models.fast_gp import evaluate
from models.optim import PackedAdam
from models.parametrisation import (
    CHOLESKY_JITTER,
    MIN_VARIANCE,
    NOISE_LOWER_BOUND,
    default_theta,
    hyperparameters_from_theta,
    theta_from_hyperparameters,
)
from models_testdata import batch, candidates, single_torch_thread  # noqa: F401

_FIELDS = ("mean", "lengthscale", "outputscale", "noise")


def _compare(config: FitConfig, X: np.ndarray, y: np.ndarray, init: Hyperparameters | None = None) -> None:
    ref = GPLearner(config).fit(X, y, init=init)
    fast = GPLearner(dataclasses.replace(config, backend="fast")).fit(X, y, init=init)
    for name in _FIELDS:
        np.testing.assert_allclose(
            getattr(fast.hyperparameters, name), getattr(ref.hyperparameters, name), rtol=1e-7, atol=1e-9
        )
    np.testing.assert_allclose(fast.final_loss, ref.final_loss, rtol=1e-8, atol=1e-9)
    np.testing.assert_array_equal(fast.iterations, ref.iterations)
    Xc = candidates(X.shape[0])
    pr, pf = ref.predict(Xc), fast.predict(Xc)
    np.testing.assert_allclose(pf.mean, pr.mean, rtol=0, atol=1e-6)
    np.testing.assert_allclose(pf.var, pr.var, rtol=0, atol=1e-6)
    np.testing.assert_array_equal(pf.var.argmax(axis=1), pr.var.argmax(axis=1))


def test_fast_matches_gpytorch_paper_schedule_float64() -> None:
    X, y = batch(np.random.default_rng(20), B=2, n=30)
    _compare(FitConfig(dtype="float64"), X, y)


def test_fast_matches_gpytorch_warm_start_float64() -> None:
    X, y = batch(np.random.default_rng(21), B=2, n=20)
    init = Hyperparameters(
        mean=np.array([-0.3, 0.2]),
        lengthscale=np.array([[0.8, 1.5], [0.4, 0.9]]),
        outputscale=np.array([1.2, 0.7]),
        noise=np.array([0.05, 0.01]),
    )
    _compare(FitConfig(dtype="float64", warm_start=True, iterations=30), X, y, init=init)


def test_fast_matches_gpytorch_with_tolerance_float64() -> None:
    X, y = batch(np.random.default_rng(22), B=2, n=20)
    _compare(FitConfig(dtype="float64", tolerance=1e-4, iterations=60), X, y)


def test_fast_matches_gpytorch_lbfgs_float64() -> None:
    X, y = batch(np.random.default_rng(23), B=1, n=30)
    _compare(FitConfig(dtype="float64", optimizer="lbfgs", lr=1.0, iterations=15), X, y)


def test_closed_form_gradient_matches_autograd() -> None:
    X, y = batch(np.random.default_rng(24), B=3, n=20)
    X_t, y_t = torch.tensor(X), torch.tensor(y)
    theta = torch.tensor(np.random.default_rng(0).normal(scale=0.7, size=(3, 5)))
    ev = evaluate(theta, X_t, y_t, max_jitter_tries=3, with_grad=True)

    leaf = theta.clone().requires_grad_(True)
    c, ls, s, noise = leaf[:, 0], *(torch.nn.functional.softplus(leaf[:, 1:]).split([2, 1, 1], dim=1))
    z = X_t / ls[:, None, :]
    cov = s[:, :, None] * torch.exp(-0.5 * (z[:, :, None] - z[:, None]).square().sum(-1))
    cov = cov + (noise + NOISE_LOWER_BOUND)[:, :, None] * torch.eye(20, dtype=torch.float64)
    mvn = torch.distributions.MultivariateNormal(c[:, None].expand(3, 20), covariance_matrix=cov)
    (-mvn.log_prob(y_t) / 20).sum().backward()

    np.testing.assert_allclose(ev.loss.numpy(), (-mvn.log_prob(y_t) / 20).detach().numpy(), rtol=1e-12)
    np.testing.assert_allclose(ev.grad.numpy(), leaf.grad.numpy(), rtol=1e-9, atol=1e-12)


def test_packed_adam_is_torch_adam_bit_for_bit() -> None:
    rng = np.random.default_rng(25)
    target = torch.tensor(rng.normal(size=(4, 5)))
    theta = torch.zeros(4, 5, dtype=torch.float64)
    leaf = theta.clone().requires_grad_(True)
    torch_adam = torch.optim.Adam([leaf], lr=0.1)
    ours = PackedAdam(theta, lr=0.1)
    active = torch.ones(4, dtype=torch.bool)
    for _ in range(50):
        torch_adam.zero_grad()
        ((leaf - target) ** 4).sum().backward()
        torch_adam.step()
        theta = ours.step(theta, 4 * (theta - target) ** 3, active)
    assert torch.equal(theta, leaf.detach())


def test_parametrisation_matches_gpytorch_defaults() -> None:
    """The constants copied from gpytorch are still gpytorch's."""
    assert gpytorch.settings.min_variance.value(torch.float32) == MIN_VARIANCE[torch.float32]
    assert gpytorch.settings.min_variance.value(torch.float64) == MIN_VARIANCE[torch.float64]
    assert gpytorch.settings.cholesky_jitter.value(torch.float32) == CHOLESKY_JITTER[torch.float32]
    assert gpytorch.settings.cholesky_jitter.value(torch.float64) == CHOLESKY_JITTER[torch.float64]
    likelihood = gpytorch.likelihoods.GaussianLikelihood().double()
    assert likelihood.noise_covar.raw_noise_constraint.lower_bound.item() == NOISE_LOWER_BOUND

    X, y = batch(np.random.default_rng(26), B=2, n=5)
    from models.exact_gp import PaperExactGP

    model = PaperExactGP(torch.tensor(X), torch.tensor(y))
    ours = hyperparameters_from_theta(default_theta(2, 2, dtype=torch.float64, device=torch.device("cpu")))
    theirs = model.get_hyperparameters()
    for name in _FIELDS:
        np.testing.assert_array_equal(getattr(ours, name), getattr(theirs, name))
    round_trip = hyperparameters_from_theta(
        theta_from_hyperparameters(theirs, dtype=torch.float64, device=torch.device("cpu"))
    )
    for name in _FIELDS:
        np.testing.assert_allclose(getattr(round_trip, name), getattr(theirs, name), rtol=1e-12)


def test_float32_backends_agree_loosely() -> None:
    """In float32 rounding differs (gpytorch's lazy tensors vs. plain torch), so the two only
    agree to optimisation noise; float64 is where they are held to 1e-6."""
    X, y = batch(np.random.default_rng(27), B=2, n=20)
    ref = GPLearner(FitConfig()).fit(X, y)
    fast = GPLearner(FitConfig(backend="fast")).fit(X, y)
    Xc = candidates(2)
    np.testing.assert_allclose(fast.predict(Xc).mean, ref.predict(Xc).mean, atol=5e-3)
