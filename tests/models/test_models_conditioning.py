"""Posterior variance after hypothetical samples at fixed hyperparameters: rank-one updates
against refits, the variance-reduction utility against its definition, and agreement with the
learner's own predictions."""

from __future__ import annotations

import numpy as np
import pytest
import torch

from models import FitConfig, GPLearner, Hyperparameters, ModelInputError
from models.conditioning import FixedPosterior, GridPosterior


def _setup(batch: int = 3, n: int = 12, seed: int = 0) -> tuple[np.ndarray, np.ndarray, Hyperparameters]:
    rng = np.random.default_rng(seed)
    X = rng.uniform(-1, 1, (batch, n, 2))
    g = np.stack(np.meshgrid(np.linspace(-1, 1, 9), np.linspace(-1, 1, 9)), -1).reshape(-1, 2)
    hyper = Hyperparameters(mean=rng.normal(size=batch), lengthscale=rng.uniform(0.2, 0.8, (batch, 2)),
                            outputscale=rng.uniform(0.5, 2.0, batch), noise=rng.uniform(1e-3, 5e-2, batch))
    return X, g, hyper


def test_rank_one_updates_equal_refits_with_fixed_hyperparameters() -> None:
    X, grid, hyper = _setup()
    post = FixedPosterior(X, hyper)
    grid_post = GridPosterior(post, grid)
    rng = np.random.default_rng(1)
    chosen: list[np.ndarray] = []
    for _ in range(4):
        idx = rng.integers(len(grid), size=X.shape[0])
        grid_post.sample(idx)
        chosen.append(grid[idx])
        refit = post.conditioned_on(np.stack(chosen, axis=1))
        expected = refit.covariance(np.broadcast_to(grid, (X.shape[0], *grid.shape)),
                                    np.broadcast_to(grid, (X.shape[0], *grid.shape)))
        np.testing.assert_allclose(grid_post.cov.numpy(), expected.numpy(), atol=1e-9, rtol=0)
        np.testing.assert_allclose(grid_post.variance.numpy(),
                                   refit.variance(np.broadcast_to(grid, (X.shape[0], *grid.shape))).numpy(),
                                   atol=1e-9, rtol=0)


def test_reduction_is_the_total_variance_a_sample_removes() -> None:
    X, grid, hyper = _setup(batch=2)
    post = FixedPosterior(X, hyper)
    grid_post = GridPosterior(post, grid)
    before = grid_post.variance.sum(-1)
    reduction = grid_post.reduction()
    for j in (0, 17, 40, 80):
        trial = grid_post.copy()
        trial.sample(np.array([j, j]))
        np.testing.assert_allclose(reduction[:, j].numpy(), (before - trial.variance.sum(-1)).numpy(), atol=1e-9)
    subset = torch.tensor([[3, 40], [80, 0]])
    np.testing.assert_allclose(grid_post.reduction(subset).numpy(),
                               torch.gather(reduction, 1, subset).numpy(), atol=1e-12)
    # A copy is independent: sampling it leaves the original untouched.
    assert torch.equal(grid_post.variance.sum(-1), before)


def test_sampling_an_existing_training_point_removes_little() -> None:
    X, grid, hyper = _setup(batch=1, n=30)
    grid_post = GridPosterior(FixedPosterior(X, hyper), np.concatenate([X[0], grid]))
    reduction = grid_post.reduction()[0]
    # Training points already carry their information: their reduction is at most the far points'.
    assert float(reduction[:30].mean()) < float(reduction[30:].max())
    assert bool((reduction >= 0).all())


def test_fixed_posterior_variance_equals_the_learners_own_prediction() -> None:
    rng = np.random.default_rng(4)
    X = rng.uniform(-1, 1, (2, 25, 2))
    y = np.sin(3 * X[..., 0]) * np.cos(2 * X[..., 1]) + 0.05 * rng.standard_normal((2, 25))
    fitted = GPLearner(FitConfig(backend="fast", dtype="float64")).fit(X, y)
    candidates = rng.uniform(-1, 1, (2, 40, 2))
    expected = fitted.predict(candidates).var
    got = FixedPosterior(X, fitted.hyperparameters).variance(candidates).numpy()
    np.testing.assert_allclose(got, expected, rtol=1e-6, atol=1e-9)


def test_shape_mismatch_is_an_input_error() -> None:
    X, _, hyper = _setup(batch=3)
    with pytest.raises(ModelInputError, match=r"X of shape \(B, n, d\) = \(3, n, 2\)"):
        FixedPosterior(X[:2], hyper)


def test_grid_columns_agree_with_the_whole_grid_posterior() -> None:
    from models.conditioning import GridColumns

    X, grid, hyper = _setup(batch=3)
    post = FixedPosterior(X, hyper)
    whole = GridPosterior(post, grid)
    blocks = GridColumns(post, grid, chunk=7)  # off-grid inputs: blocks that do not divide the candidates
    assert blocks._axes is None
    rng = np.random.default_rng(4)
    candidates = torch.as_tensor(np.stack([rng.permutation(len(grid))[:30] for _ in range(3)]))
    np.testing.assert_allclose(blocks.reduction(candidates).numpy(), whole.reduction(candidates).numpy(),
                               atol=1e-12, rtol=1e-10)
    columns = blocks.columns(candidates[:, :5])
    expected = torch.gather(whole.cov, 2, candidates[:, None, :5].expand(-1, len(grid), -1))
    np.testing.assert_allclose(columns.numpy(), expected.numpy(), atol=1e-12)


def test_grid_reduction_on_a_product_grid_uses_tables_and_agrees() -> None:
    from models.conditioning import GridColumns

    _, grid, hyper = _setup(batch=3)
    rng = np.random.default_rng(5)
    X = np.stack([grid[rng.choice(len(grid), 20, replace=False)] for _ in range(3)])  # samples on the grid
    post = FixedPosterior(X, hyper)
    blocks = GridColumns(post, grid)
    assert blocks._axes is not None  # the product-form path is the one under test
    whole = GridPosterior(post, grid)
    candidates = torch.as_tensor(np.stack([rng.permutation(len(grid))[:40] for _ in range(3)]))
    np.testing.assert_allclose(blocks.reduction(candidates).numpy(), whole.reduction(candidates).numpy(),
                               rtol=1e-8, atol=1e-12)
    index = candidates[:, :6]
    columns = torch.gather(whole.cov, 2, index[:, None, :].expand(-1, len(grid), -1))
    Q, C = blocks.pool_moments(index)
    np.testing.assert_allclose(Q.numpy(), (columns.mT @ columns).numpy(), rtol=1e-8, atol=1e-12)
    np.testing.assert_allclose(C.numpy(), torch.gather(columns, 1, index[:, :, None].expand(-1, -1, 6)).numpy(),
                               atol=1e-12)
    off_grid = GridColumns(FixedPosterior(X + 1e-3, hyper), grid)
    assert off_grid._axes is None
    Q_off, C_off = off_grid.pool_moments(index)  # the blockwise path, against its own columns
    cols_off = off_grid.columns(index)
    np.testing.assert_allclose(Q_off.numpy(), (cols_off.mT @ cols_off).numpy(), atol=1e-12)
