"""GP posteriors at fixed hyperparameters, and what hypothetical samples would leave behind.

With the hyperparameters held fixed, an exact GP's posterior covariance after more samples does
not depend on the values observed there (Rasmussen & Williams 2006, eq. 2.24: only the inputs
enter). So the variance a plan of future samples would leave can be computed exactly before
driving anywhere, which is what non-myopic query policies need. For one hypothetical noisy
sample at `h`, the rank-one update of the posterior covariance is

    cov'(a, b) = cov(a, b) - cov(a, h) cov(h, b) / (var(h) + sigma^2),

so the total variance it removes over a set of points `c` is
`sum_c cov(c, h)^2 / (var(h) + sigma^2)`. `GridPosterior` keeps the `(N, N)` posterior
covariance of a whole grid and applies such updates, for all `B` runs of a batch at once.

Everything here is float64 torch on the CPU (or the given device), batch dimension first; the
model is the learners' own (constant mean, scaled ARD RBF, Gaussian noise,
`models.hyperparameters.Hyperparameters`).
"""

from __future__ import annotations

import numpy as np
import torch

from .errors import ModelInputError
from .hyperparameters import Hyperparameters

_JITTER = 1e-10  # relative diagonal jitter of the training covariance; far below any fitted noise


def _tensor(array: np.ndarray | torch.Tensor, device: torch.device) -> torch.Tensor:
    if isinstance(array, torch.Tensor):
        return array.to(dtype=torch.float64, device=device)
    return torch.tensor(np.array(array, dtype=np.float64), device=device)  # a copy: inputs may be read-only


class _Kernel:
    """The scaled ARD RBF kernel of `B` models, `k(a, b) = s exp(-|(a - b) / l|^2 / 2)`."""

    def __init__(self, hyper: Hyperparameters, device: torch.device) -> None:
        self.lengthscale = _tensor(hyper.lengthscale, device)  # (B, d)
        self.outputscale = _tensor(hyper.outputscale, device)  # (B,)
        self.noise = _tensor(hyper.noise, device)  # (B,)

    def __call__(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        """`(B, m, d)`, `(B, k, d)` -> `(B, m, k)`."""
        za = a / self.lengthscale[:, None, :]
        zb = b / self.lengthscale[:, None, :]
        sq = (za.square().sum(-1)[:, :, None] + zb.square().sum(-1)[:, None, :] - 2 * za @ zb.mT).clamp_min_(0.0)
        return self.outputscale[:, None, None] * torch.exp(-0.5 * sq)


class FixedPosterior:
    """The posterior of `B` GPs given training inputs `X`, at fixed hyperparameters.

    Args:
        X: `(B, n, d)` training inputs (the observed values are not needed for covariances).
        hyper: the `B` models' hyperparameters.
        device: where to compute (default CPU).

    Raises:
        ModelInputError: shapes disagree with `hyper`.
    """

    def __init__(self, X: np.ndarray | torch.Tensor, hyper: Hyperparameters,
                 device: torch.device | None = None) -> None:
        device = device or torch.device("cpu")
        self.X = _tensor(X, device)
        if self.X.ndim != 3 or self.X.shape[0] != hyper.batch_size or self.X.shape[2] != hyper.lengthscale.shape[1]:
            raise ModelInputError(
                f"FixedPosterior needs X of shape (B, n, d) = ({hyper.batch_size}, n, "
                f"{hyper.lengthscale.shape[1]}) to match the hyperparameters, got {tuple(self.X.shape)}"
            )
        self.hyper = hyper
        self.kernel = _Kernel(hyper, device)
        n = self.X.shape[1]
        eye = torch.eye(n, dtype=torch.float64, device=device)
        cov = self.kernel(self.X, self.X) + (self.kernel.noise[:, None, None] + _JITTER * self.kernel.outputscale[:, None, None]) * eye
        self._chol = torch.linalg.cholesky(cov)

    @property
    def noise(self) -> torch.Tensor:
        """`(B,)` observation noise variance."""
        return self.kernel.noise

    def covariance(self, a: np.ndarray | torch.Tensor, b: np.ndarray | torch.Tensor) -> torch.Tensor:
        """`(B, m, d)`, `(B, k, d)` -> `(B, m, k)` posterior covariance of the latent function."""
        a, b = _tensor(a, self.X.device), _tensor(b, self.X.device)
        half_a = torch.linalg.solve_triangular(self._chol, self.kernel(self.X, a), upper=False)
        half_b = half_a if a is b else torch.linalg.solve_triangular(self._chol, self.kernel(self.X, b), upper=False)
        return self.kernel(a, b) - half_a.mT @ half_b

    def variance(self, points: np.ndarray | torch.Tensor) -> torch.Tensor:
        """`(B, m, d)` -> `(B, m)` posterior variance of the latent function."""
        points = _tensor(points, self.X.device)
        half = torch.linalg.solve_triangular(self._chol, self.kernel(self.X, points), upper=False)
        return (self.kernel.outputscale[:, None] - half.square().sum(-2)).clamp_min(0.0)

    def conditioned_on(self, points: np.ndarray | torch.Tensor) -> FixedPosterior:
        """The posterior after also sampling `(B, k, d)` `points` (values irrelevant, see module)."""
        return FixedPosterior(torch.cat([self.X, _tensor(points, self.X.device)], dim=1), self.hyper,
                              device=self.X.device)


class GridPosterior:
    """The `(B, N, N)` posterior covariance over a fixed set of `N` points, updated in place by
    hypothetical samples at some of them (rank-one updates, module docstring).

    Args:
        posterior: the current posterior (training inputs and hyperparameters).
        points: `(N, d)` or `(B, N, d)` points, e.g. the whole grid.
    """

    def __init__(self, posterior: FixedPosterior, points: np.ndarray | torch.Tensor) -> None:
        pts = _tensor(points, posterior.X.device)
        if pts.ndim == 2:
            pts = pts.expand(posterior.X.shape[0], *pts.shape)
        self.points = pts
        self.noise = posterior.noise.clone()
        self.cov = posterior.covariance(pts, pts)

    def copy(self) -> GridPosterior:
        """An independent copy (for trying out alternative plans)."""
        other = object.__new__(GridPosterior)
        other.points, other.noise, other.cov = self.points, self.noise, self.cov.clone()
        return other

    @property
    def variance(self) -> torch.Tensor:
        """`(B, N)` current posterior variance at the points."""
        return self.cov.diagonal(dim1=-2, dim2=-1).clamp_min(0.0)

    def reduction(self, candidates: torch.Tensor | None = None) -> torch.Tensor:
        """Total variance over all `N` points removed by one noisy sample at each candidate.

        Args:
            candidates: `(B, m)` point indices, or None for every point.

        Returns:
            `(B, m)` (or `(B, N)`) summed variance reduction, output units squared.
        """
        cov = self.cov if candidates is None else torch.gather(
            self.cov, 1, candidates[:, :, None].expand(-1, -1, self.cov.shape[-1]))
        own = cov.gather(2, (torch.arange(self.cov.shape[-1], device=cov.device).expand(cov.shape[:2])
                             if candidates is None else candidates)[:, :, None])[..., 0]
        return cov.square().sum(-1) / (own.clamp_min(0.0) + self.noise[:, None])

    def sample(self, index: torch.Tensor | np.ndarray) -> None:
        """Condition every member `b` on one hypothetical noisy sample at point `index[b]`."""
        idx = torch.as_tensor(np.asarray(index), dtype=torch.int64, device=self.cov.device)
        column = self.cov[torch.arange(self.cov.shape[0], device=self.cov.device), :, idx]  # (B, N)
        own = column.gather(1, idx[:, None])[:, 0].clamp_min(0.0) + self.noise
        self.cov -= column[:, :, None] * column[:, None, :] / own[:, None, None]


class GridColumns:
    """The posterior covariance over `N` points, never formed whole: columns on demand, and the
    total variance a sample removes (`GridPosterior.reduction`) for many candidates.

    For batches where the `(B, N, N)` matrix of `GridPosterior` would be hundreds of megabytes
    (40 runs on a 625-point grid: 125 MB float64, each elementwise pass over it slower than a
    whole decision should take).

    `reduction` is exact either way. When the points form a regular product grid and the training
    inputs lie on it (the loop's case: samples are grid points), it uses the kernel's product
    form: for the ARD RBF, `sum_g k(g, a) k(g, b) = s^2 prod_d T_d[a_d, b_d]` with `T_d = E_d E_d`
    and `E_d` the 1-D kernel matrix of axis `d`, so with `alpha_c = K^-1 k(X, c)`

        sum_g cov(g, c)^2 = P(c, c) - 2 P(c, X) alpha_c + alpha_c' P(X, X) alpha_c,

    `P(a, b) = sum_g k(g, a) k(g, b)` read from the tables: `O(n^2 m)` per member instead of
    `O(N n m)`. Otherwise it sums blocks of `chunk` covariance columns.

    Args:
        posterior: the current posterior (training inputs and hyperparameters).
        points: `(N, d)` points shared by the batch, e.g. the whole grid.
        chunk: candidates per column block (general points only).
    """

    def __init__(self, posterior: FixedPosterior, points: np.ndarray | torch.Tensor, chunk: int = 128) -> None:
        self.posterior, self.chunk = posterior, chunk
        pts = _tensor(points, posterior.X.device)
        self.points = pts.expand(posterior.X.shape[0], *pts.shape)
        self.noise = posterior.noise.clone()
        self._cross: torch.Tensor | None = None
        self._pxx: torch.Tensor | None = None
        self._axes = _product_axes(pts, posterior.X, posterior.kernel.lengthscale)

    def _k_points_train(self) -> torch.Tensor:
        """`(B, N, n)` prior covariance between the points and the training inputs (cached)."""
        if self._cross is None:
            self._cross = self.posterior.kernel(self.points, self.posterior.X)
        return self._cross

    def _alpha(self, at: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """`K^-1 k(X, at)` and `k(X, at)`, `(B, n, k)` each."""
        k_train = self.posterior.kernel(self.posterior.X, at)
        return torch.cholesky_solve(k_train, self.posterior._chol), k_train

    def _at(self, index: torch.Tensor) -> torch.Tensor:
        return self.points.gather(1, index[:, :, None].expand(-1, -1, self.points.shape[-1]))

    def columns(self, index: torch.Tensor) -> torch.Tensor:
        """`(B, k)` point indices -> `(B, N, k)` posterior covariance between all points and those."""
        at = self._at(index.to(torch.int64))
        alpha, _ = self._alpha(at)
        return self.posterior.kernel(self.points, at) - self._k_points_train() @ alpha

    def _sums(self, a: torch.Tensor, b: torch.Tensor) -> torch.Tensor:
        """`P(a, b) = sum_g k(g, a) k(g, b)`, `(B, i, j)`, from `(B, i, d)`, `(B, j, d)` axis indices."""
        assert self._axes is not None
        out = (self.posterior.kernel.outputscale ** 2)[:, None, None]
        for d, table in enumerate(self._axes[0]):
            rows = table.gather(1, a[:, :, d, None].expand(-1, -1, table.shape[2]))  # (B, i, n_d)
            out = out * rows.gather(2, b[:, None, :, d].expand(-1, a.shape[1], -1))
        return out

    def _train_sums(self) -> torch.Tensor:
        """`P(X, X)`, `(B, n, n)` (cached)."""
        if self._pxx is None:
            assert self._axes is not None
            self._pxx = self._sums(self._axes[2], self._axes[2])
        return self._pxx

    def reduction(self, candidates: torch.Tensor) -> torch.Tensor:
        """`(B, m)` point indices -> `(B, m)` total variance over all `N` points removed by one
        noisy sample at each (the definition of `GridPosterior.reduction`)."""
        candidates = candidates.to(torch.int64)
        if self._axes is None:
            return self._reduction_blocks(candidates)
        tables, point_axes, train_axes = self._axes
        member = torch.arange(candidates.shape[0], device=candidates.device)
        cand_axes = point_axes[candidates]  # (B, m, d)
        alpha, k_train = self._alpha(self._at(candidates))  # (B, n, m)
        own = (self.posterior.kernel.outputscale ** 2)[:, None]
        for d, table in enumerate(tables):
            own = own * table[member[:, None], cand_axes[:, :, d], cand_axes[:, :, d]]
        cross = (self._sums(cand_axes, train_axes) * alpha.mT).sum(-1)
        quad = (alpha * (self._train_sums() @ alpha)).sum(-2)
        numerator = (own - 2 * cross + quad).clamp_min(0.0)
        var = (self.posterior.kernel.outputscale[:, None] - (k_train * alpha).sum(-2)).clamp_min(0.0)
        return numerator / (var + self.noise[:, None])

    def pool_moments(self, index: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """What a planner over a pool of `k` points needs, without `N`-sized arrays.

        Args:
            index: `(B, k)` point indices.

        Returns:
            `Q = G' G` and `C = G[index]`, `(B, k, k)` each, for `G` the `(B, N, k)` posterior
            covariance between all points and the pool (`columns`): grid sums of column products
            and the pool-to-pool covariance.
        """
        index = index.to(torch.int64)
        if self._axes is None:
            cols = self.columns(index)
            return cols.mT @ cols, cols.gather(1, index[:, :, None].expand(-1, -1, index.shape[1]))
        at = self._at(index)
        alpha, k_train = self._alpha(at)  # (B, n, k)
        axes = self._axes[1][index]
        cross = self._sums(axes, self._axes[2]) @ alpha  # (B, k, k): sum_g k(g, a) (k(g, X) alpha_b)
        Q = self._sums(axes, axes) - cross - cross.mT + alpha.mT @ self._train_sums() @ alpha
        return Q, self.posterior.kernel(at, at) - k_train.mT @ alpha

    def _reduction_blocks(self, candidates: torch.Tensor) -> torch.Tensor:
        out = []
        for start in range(0, candidates.shape[1], self.chunk):
            index = candidates[:, start:start + self.chunk]
            cov = self.columns(index)
            own = cov.gather(1, index[:, None, :])[:, 0, :]
            out.append(cov.square().sum(1) / (own.clamp_min(0.0) + self.noise[:, None]))
        return torch.cat(out, dim=1)


def _axis_index(values: torch.Tensor, axis: torch.Tensor) -> torch.Tensor | None:
    """Positions of `values` on the sorted `axis`, or None when one is not on it."""
    values = values.contiguous()
    pos = torch.searchsorted(axis, values).clamp_max(axis.numel() - 1)
    lower = (pos - 1).clamp_min(0)
    pos = torch.where((axis[lower] - values).abs() < (axis[pos] - values).abs(), lower, pos)
    tol = 1e-9 * max(1.0, float(axis.abs().max()))
    return pos if bool(((axis[pos] - values).abs() <= tol).all()) else None


def _product_axes(points: torch.Tensor, X: torch.Tensor, lengthscale: torch.Tensor,
                  ) -> tuple[list[torch.Tensor], torch.Tensor, torch.Tensor] | None:
    """When `points` are a full product grid holding every training input: per dimension the
    `(B, n_d, n_d)` tables `T_d = E_d E_d` (unit outputscale; see `GridColumns`), and the axis
    indices of the points `(N, d)` and of the training inputs `(B, n, d)`. Else None."""
    axes = [torch.unique(points[:, d]) for d in range(points.shape[1])]
    if int(np.prod([a.numel() for a in axes])) != points.shape[0]:
        return None
    point_idx = [_axis_index(points[:, d], axes[d]) for d in range(len(axes))]
    train_idx = [_axis_index(X[..., d].reshape(-1), axes[d]) for d in range(len(axes))]
    if any(i is None for i in point_idx + train_idx):
        return None
    point_axes = torch.stack(point_idx, dim=1)  # type: ignore[arg-type]
    if torch.unique(point_axes, dim=0).shape[0] != points.shape[0]:
        return None  # as many points as the product, but some repeated: not the full grid
    train_axes = torch.stack(train_idx, dim=1).reshape(*X.shape[:2], len(axes))  # type: ignore[arg-type]
    tables = []
    for d, axis in enumerate(axes):
        step = (axis[:, None] - axis[None, :])[None] / lengthscale[:, d, None, None]
        E = torch.exp(-0.5 * step.square())  # (B, n_d, n_d), symmetric
        tables.append(E @ E)
    return tables, point_axes, train_axes
