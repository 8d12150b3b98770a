"""The paper's GP in plain batched torch: exact marginal likelihood, its gradient, predictions.

Same model and parametrisation as `PaperExactGP` (see `models/parametrisation.py`), without
gpytorch's lazy-tensor machinery and autograd graph. With `K = s R + sigma^2 I`,
`R_ik = exp(-|(x_i - x_k) / l|^2 / 2)`, `r = y - c` and `alpha = K^-1 r`, the loss is the
negative exact marginal log likelihood per training point, as gpytorch's
`ExactMarginalLogLikelihood` normalises it (Rasmussen & Williams 2006, eq. 2.30, divided by n):

    loss = (r^T alpha + log|K| + n log 2 pi) / (2 n)

and its gradient is closed-form (R&W eq. 5.9), with `W = alpha alpha^T - K^-1`:

    d loss / d theta = -tr(W dK/d theta) / (2 n),    d loss / d c = -sum(alpha) / n,

chained through the softplus constraints (`d softplus(x) / dx = sigmoid(x)`). One Cholesky
factorisation, one triangular inverse and a handful of elementwise passes per iteration replace
gpytorch's graph of several hundred small operations, which is where a 110-point fit spends
its time.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import torch

from models.linalg import jittered_cholesky, scaled_sq_dist
from models.parametrisation import MIN_VARIANCE, constrained

_LOG_2PI = math.log(2 * math.pi)


@dataclass(frozen=True)
class Evaluation:
    """The loss of `B` models at one parameter value, and what prediction needs from it.

    Args:
        loss: `(B,)` negative marginal log likelihood per point; NaN for failed members.
        grad: `(B, d + 3)` gradient of `loss` w.r.t. raw parameters, or `None` if not asked.
        chol: `(B, n, n)` lower Cholesky factor of the (jittered) training covariance.
        alpha: `(B, n)` `K^-1 (y - c)`.
        failed: `(B,)` bool, members whose covariance was non-finite or not factorisable.
    """

    loss: torch.Tensor
    grad: torch.Tensor | None
    chol: torch.Tensor
    alpha: torch.Tensor
    failed: torch.Tensor


def _replace_failed(matrix: torch.Tensor, failed: torch.Tensor) -> torch.Tensor:
    """Swap failed members' matrices for the identity, so a member that failed once costs no
    further jitter retries; the caller discards their results."""
    eye = torch.eye(matrix.shape[-1], dtype=matrix.dtype, device=matrix.device)
    return torch.where(failed[:, None, None], eye, matrix)


def evaluate(
    theta: torch.Tensor,
    X: torch.Tensor,
    y: torch.Tensor,
    *,
    max_jitter_tries: int,
    with_grad: bool,
    skip: torch.Tensor | None = None,
) -> Evaluation:
    """Loss (and optionally gradient) of `B` independent GPs.

    Every operation is batched per member, so a member's NaN or failed factorisation never
    reaches another member's numbers. Written for few operations per call: at `B = 1` the
    cost is per-operation overhead, not arithmetic.

    Args:
        theta: `(B, d + 3)` raw parameters.
        X: `(B, n, d)` training inputs.
        y: `(B, n)` training targets.
        max_jitter_tries: Cholesky retries with growing jitter before a member fails.
        with_grad: also compute the gradient.
        skip: `(B,)` bool, members already known to have failed; they are not factorised.

    Returns:
        The evaluation; nothing raises on numerical failure, it is reported in `failed`.
    """
    batch, n, dim = X.shape
    mean, lengthscale, outputscale, noise = constrained(theta)
    sq_dist, z, _ = scaled_sq_dist(X, X, lengthscale)
    corr = sq_dist.mul_(-0.5).exp_()
    cov = corr * outputscale[:, None, None]
    cov.diagonal(dim1=-2, dim2=-1).add_(noise[:, None])
    skipping = skip is not None and bool(skip.any())
    if skipping:
        cov = _replace_failed(cov, skip)
    chol, failed = jittered_cholesky(cov, max_tries=max_jitter_tries)
    if skipping:
        failed = failed | skip
    if bool(failed.any()):
        chol = _replace_failed(chol, failed)

    resid = (y - mean[:, None]).unsqueeze(-1)
    alpha = torch.cholesky_solve(resid, chol)
    logdet = chol.diagonal(dim1=-2, dim2=-1).log().sum(-1)
    quad = (resid.mT @ alpha).view(batch)
    loss = (quad + 2 * logdet + n * _LOG_2PI) * (0.5 / n)
    failed = failed | ~torch.isfinite(loss)
    loss = loss.masked_fill(failed, math.nan)
    if not with_grad:
        return Evaluation(
            loss=loss, grad=None, chol=chol, alpha=alpha.view(batch, n), failed=failed
        )

    eye = torch.eye(n, dtype=X.dtype, device=X.device).expand(batch, n, n)
    chol_inv = torch.linalg.solve_triangular(chol, eye, upper=False)
    cov_inv = chol_inv.mT @ chol_inv
    weighted = torch.baddbmm(cov_inv, alpha, alpha.mT, beta=-1.0).mul_(corr)  # W * R
    d_outputscale = weighted.sum(dim=(-2, -1))
    d_noise = (alpha.mT @ alpha).view(batch) - cov_inv.diagonal(dim1=-2, dim2=-1).sum(-1)
    # dR/dl_j = R * D_j / l_j with D_j,ik = (z_ij - z_kj)^2 the scaled squared distance along
    # dimension j. As W R is symmetric, sum_ik (W R)_ik D_j,ik
    # = 2 (sum_i z_ij^2 rowsum_i - z_j^T (W R) z_j): matrix-vector work, no (B, n, n, d) tensor.
    rowsum = weighted.sum(-1, keepdim=True)
    d_lengthscale = (z.square() * rowsum - z * (weighted @ z)).sum(-2)
    d_lengthscale = d_lengthscale * (2 * outputscale[:, None] / lengthscale)
    d_mean = alpha.view(batch, n).sum(-1)
    # Kernel terms carry the 1/2 of tr(W dK)/2 and the mean term 1^T alpha does not, so the
    # mean term is doubled before the common factor -1/(2n) turns d MLL into d loss.
    d_mll = torch.cat(
        [2 * d_mean[:, None], d_lengthscale, d_outputscale[:, None], d_noise[:, None]], dim=1
    )
    d_mll[:, 1:] *= torch.sigmoid(theta[:, 1:])
    grad = d_mll.mul_(-0.5 / n)
    return Evaluation(loss=loss, grad=grad, chol=chol, alpha=alpha.view(batch, n), failed=failed)


class FastPosterior:
    """Closed-form GP posterior from a fast-backend fit (R&W eqs. 2.25-2.26).

    Args:
        X: `(B, n, d)` training inputs.
        theta: `(B, d + 3)` fitted raw parameters.
        chol: `(B, n, n)` Cholesky factor of the training covariance at `theta`.
        alpha: `(B, n)` `K^-1 (y - c)` at `theta`.
    """

    def __init__(
        self, X: torch.Tensor, theta: torch.Tensor, chol: torch.Tensor, alpha: torch.Tensor
    ) -> None:
        self._X = X
        self._theta = theta
        self._chol = chol
        self._alpha = alpha
        self.batch_size, _, self.dim = X.shape
        self.dtype = X.dtype
        self.device = X.device

    def predict(self, Xc: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """`(B, m, d)` candidates -> `(B, m)` latent posterior mean and variance."""
        mean, lengthscale, outputscale, _ = constrained(self._theta)
        sq_dist, _, _ = scaled_sq_dist(Xc, self._X, lengthscale)
        cross = sq_dist.mul_(-0.5).exp_().mul_(outputscale[:, None, None])
        post_mean = mean[:, None] + (cross @ self._alpha.unsqueeze(-1)).squeeze(-1)
        half = torch.linalg.solve_triangular(self._chol, cross.mT, upper=False)
        post_var = outputscale[:, None] - half.square().sum(-2)
        # gpytorch floors variances at `min_variance`; do the same so both backends agree.
        return post_mean, post_var.clamp_min(MIN_VARIANCE[self.dtype])
