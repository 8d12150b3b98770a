"""The fast backend's second-order pieces: the Fisher information and the per-member BFGS.

The Fisher information is checked against the trace formula built from an autograd Jacobian of
the covariance; the optimiser against what a minimiser must do (reach a stationary point, never
end above where it started, stop at once from a converged fit), against the paper's Adam fit
of the same data, and against itself run one member at a time.
"""

from __future__ import annotations

import dataclasses

import numpy as np
import pytest
import torch

from models import FAITHFUL, FAST, FitConfig, GPLearner, Hyperparameters, ModelFitError, ModelInputError, fit_sequential
from models.fast_gp import evaluate
from models.parametrisation import NOISE_LOWER_BOUND, constrained, theta_from_hyperparameters
from models_testdata import batch, candidates, grid, single_torch_thread  # noqa: F401

BFGS64 = FitConfig(backend="fast", optimizer="bfgs", dtype="float64", iterations=200, tolerance=1e-12)
_FIELDS = ("mean", "lengthscale", "outputscale", "noise")


def _torch(X: np.ndarray, y: np.ndarray) -> tuple[torch.Tensor, torch.Tensor]:
    return torch.as_tensor(X, dtype=torch.float64), torch.as_tensor(y, dtype=torch.float64)


def _raw(fit) -> torch.Tensor:
    return theta_from_hyperparameters(fit.hyperparameters, dtype=torch.float64, device=torch.device("cpu"))


def test_fisher_information_matches_trace_formula_from_autograd() -> None:
    """F_ij = tr(K^-1 dK_i K^-1 dK_j) / 2n with dK from autograd, and F_cc = 1^T K^-1 1 / n."""
    X, y = _torch(*batch(np.random.default_rng(30), B=3, n=18))
    theta = torch.tensor(np.random.default_rng(31).normal(scale=0.7, size=(3, 5)))
    ev = evaluate(theta, X, y, max_jitter_tries=0, with_grad=True, with_fisher=True)
    assert ev.fisher is not None
    n = X.shape[1]
    for b in range(3):

        def covariance(raw: torch.Tensor, b: int = b) -> torch.Tensor:
            _, lengthscale, outputscale, noise = constrained(raw[None])
            z = X[b] / lengthscale
            sq = (z[:, None, :] - z[None, :, :]).square().sum(-1)
            return outputscale * torch.exp(-0.5 * sq) + noise * torch.eye(n, dtype=raw.dtype)

        jac = torch.autograd.functional.jacobian(covariance, theta[b])  # (n, n, p)
        inv = torch.linalg.inv(covariance(theta[b]))
        products = torch.einsum("ik,kjp->ijp", inv, jac)
        expected = 0.5 * torch.einsum("ijp,jiq->pq", products, products) / n
        expected[0, 0] = inv.sum() / n
        torch.testing.assert_close(ev.fisher[b], expected, rtol=1e-10, atol=1e-12)
    # Positive definite: the optimiser's first inverse-Hessian estimate relies on it.
    assert bool((torch.linalg.eigvalsh(ev.fisher) > 0).all())


def _max_gradient(fit, X: np.ndarray, y: np.ndarray) -> float:
    Xt, yt = _torch(X, y)
    ev = evaluate(_raw(fit), Xt, yt, max_jitter_tries=3, with_grad=True)
    assert ev.grad is not None
    return float(ev.grad.abs().max())


def test_bfgs_reaches_a_stationary_point_cold_and_improves_on_the_paper_fit_warm() -> None:
    """Cold, it ends where the gradient vanishes (the optimum it finds may be another local one
    than Adam's); warm from the paper's 100 Adam steps, it never ends above them."""
    X, y = batch(np.random.default_rng(32), B=4, n=40)
    cold = GPLearner(BFGS64).fit(X, y)
    assert _max_gradient(cold, X, y) < 1e-5
    assert np.all(cold.iterations < BFGS64.iterations)
    paper = GPLearner(dataclasses.replace(FAITHFUL, dtype="float64")).fit(X, y)
    assert _max_gradient(paper, X, y) > 1e-4  # the premise: 100 Adam steps stop short
    warm = GPLearner(dataclasses.replace(BFGS64, warm_start=True)).fit(X, y, init=paper.hyperparameters)
    assert _max_gradient(warm, X, y) < 1e-5
    assert np.all(warm.final_loss <= paper.final_loss)
    assert np.all(warm.final_loss < paper.final_loss - 1e-6)


def test_bfgs_batched_equals_one_member_at_a_time() -> None:
    """Members keep their own estimates, step lengths and stopping, so batching changes nothing:
    the same iterations, the same loss and the same predictions.

    Hyperparameters are compared only where the loss pins them: on some CPUs (an AVX-512 x86-64
    here) a batch and a single member differ in the last bits, and BFGS carries that along flat
    directions of the loss (measured there: a lengthscale 1.7 % apart at a loss 4e-9 apart, the
    tolerance's scale; on the machine before, the two were bit-identical).
    """
    X, y = batch(np.random.default_rng(33), B=3, n=25)
    config = dataclasses.replace(BFGS64, tolerance=1e-9)
    batched = GPLearner(config).fit(X, y)
    sequential = fit_sequential(X, y, config=config)
    np.testing.assert_array_equal(batched.iterations, sequential.iterations)
    np.testing.assert_allclose(batched.final_loss, sequential.final_loss, rtol=0, atol=1e-7)
    for name in ("mean", "outputscale"):
        np.testing.assert_allclose(getattr(batched.hyperparameters, name), getattr(sequential.hyperparameters, name),
                                   rtol=1e-4, atol=1e-12)
    a, b = batched.predict(candidates(3)), sequential.predict(candidates(3))
    np.testing.assert_allclose(a.var, b.var, rtol=0, atol=1e-5)
    np.testing.assert_array_equal(a.var.argmax(axis=1), b.var.argmax(axis=1))


def test_bfgs_warm_start_from_a_converged_fit_stops_at_once() -> None:
    X, y = batch(np.random.default_rng(34), B=3, n=30)
    config = dataclasses.replace(BFGS64, warm_start=True, tolerance=1e-9)
    first = GPLearner(config).fit(X, y)
    again = GPLearner(config).fit(X, y, init=first.hyperparameters)
    assert np.all(again.iterations <= 1)
    np.testing.assert_allclose(again.final_loss, first.final_loss, rtol=0, atol=1e-9)


def test_fast_preset_one_step_warm_fit_matches_the_paper_fit() -> None:
    """One active-learning step: warm from n - 1 points, FAST ends within 1e-3 of the paper's
    100 cold Adam steps (or below them) and needs far fewer loss evaluations."""
    X, y = batch(np.random.default_rng(35), B=6, n=60)
    previous = GPLearner(FAITHFUL).fit(X[:, :-1], y[:, :-1])
    fast = GPLearner(FAST).fit(X, y, init=previous.hyperparameters)
    paper = GPLearner(FAITHFUL).fit(X, y)
    assert np.all(fast.final_loss <= paper.final_loss + 1e-3)
    assert float(np.mean(fast.iterations)) < 10


@pytest.mark.parametrize("backend", ["gpytorch", "fast"])
@pytest.mark.filterwarnings("ignore::gpytorch.utils.warnings.NumericalWarning")
def test_cold_restart_refits_a_warm_start_that_no_longer_factorises(backend: str) -> None:
    """Near-zero noise and a huge outputscale, then a point added beside an existing one: the
    warm start's float32 covariance is singular. With `cold_restart` that member alone refits
    from the defaults; without it the fit reports the member as failed."""
    X, y = batch(np.random.default_rng(36), B=2, n=20)
    X[1, -1] = X[1, 0] + 1e-4
    y[1, -1] = y[1, 0]
    good = GPLearner(FitConfig(backend=backend)).fit(X[:1], y[:1]).hyperparameters
    bad = Hyperparameters(mean=np.zeros(1), lengthscale=np.full((1, 2), 50.0), outputscale=np.array([1e4]),
                          noise=np.array([NOISE_LOWER_BOUND * 1.001]))
    init = Hyperparameters.stack([good, bad])
    config = FitConfig(backend=backend, warm_start=True, cold_restart=True, iterations=20)
    with pytest.raises(ModelFitError) as excinfo:
        GPLearner(dataclasses.replace(config, cold_restart=False)).fit(X, y, init=init)
    assert excinfo.value.failed == [1]
    restarted = GPLearner(config).fit(X, y, init=init)
    warm_only = GPLearner(config).fit(X[:1], y[:1], init=good)
    cold_only = GPLearner(FitConfig(backend=backend, iterations=20)).fit(X[1:], y[1:])
    for name in _FIELDS:
        got = getattr(restarted.hyperparameters, name)
        np.testing.assert_allclose(got[:1], getattr(warm_only.hyperparameters, name), rtol=1e-5, atol=1e-6)
        np.testing.assert_allclose(got[1:], getattr(cold_only.hyperparameters, name), rtol=1e-5, atol=1e-6)


def test_fit_on_the_noise_constraint_stays_warm_startable() -> None:
    """Noise-free smooth data drive the noise onto its lower bound; the float32 result must
    still lie strictly above it, so the next step can warm-start from it."""
    G = grid(15)
    X = np.stack([G[::2][:100], G[1::2][:100]])
    y = np.sin(X[..., 0]) * np.cos(0.5 * X[..., 1])
    fit = GPLearner(dataclasses.replace(FAST, iterations=200)).fit(X, y)
    assert np.all(fit.hyperparameters.noise > NOISE_LOWER_BOUND)
    assert np.all(fit.hyperparameters.noise < 2 * NOISE_LOWER_BOUND)  # it did reach the bound
    again = GPLearner(FAST).fit(X, y, init=fit.hyperparameters)
    assert np.all(np.isfinite(again.final_loss))


def test_bfgs_needs_the_fast_backend() -> None:
    with pytest.raises(ModelInputError, match="optimizer 'bfgs' needs backend='fast'"):
        FitConfig(optimizer="bfgs")


def test_raw_bound_holds_the_box_and_ends_at_a_box_constrained_stationary_point() -> None:
    """A quadratic bowl: its marginal likelihood keeps growing with the outputscale, so the
    unboxed optimum runs far past what the paper's Adam reaches. Boxed, every raw value stays
    within +-raw_bound, and at the end each coordinate is either stationary or on the box with
    its gradient pointing out of it (the box-constrained first-order conditions)."""
    G = grid(15)
    rng = np.random.default_rng(37)
    X = np.stack([G[rng.choice(len(G), 60, replace=False)] for _ in range(3)])
    y = X[..., 0] ** 2 + X[..., 1] ** 2 + 0.01 * rng.normal(size=X.shape[:2])
    free = GPLearner(BFGS64).fit(X, y)
    assert float(_raw(free).abs().max()) > 12
    bound = 10.0
    boxed = GPLearner(dataclasses.replace(BFGS64, raw_bound=bound)).fit(X, y)
    raw = _raw(boxed)
    assert float(raw.abs().max()) <= bound + 1e-9
    Xt, yt = _torch(X, y)
    ev = evaluate(raw, Xt, yt, max_jitter_tries=3, with_grad=True)
    assert ev.grad is not None
    at_upper, at_lower = raw >= bound - 1e-9, raw <= -bound + 1e-9
    assert bool((at_upper | at_lower).any())
    assert bool((ev.grad[at_upper] < 0).all()) and bool((ev.grad[at_lower] > 0).all())
    assert float(ev.grad[~(at_upper | at_lower)].abs().max()) < 1e-5
    assert np.all(boxed.final_loss >= free.final_loss - 1e-12)
