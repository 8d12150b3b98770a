"""Batched dense linear algebra shared by both backends: distances and a jittered Cholesky."""

from __future__ import annotations

import torch

from .parametrisation import CHOLESKY_JITTER


def scaled_sq_dist(
    x1: torch.Tensor, x2: torch.Tensor, lengthscale: torch.Tensor
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor]:
    """Squared distances between lengthscale-scaled inputs, as gpytorch's `sq_dist` forms them.

    Both sets are centred on the mean of `x1` and the distance is expanded as
    `|a|^2 + |b|^2 - 2 a.b`, one batched matrix product: on CPU that is several times faster
    than broadcasting differences over a trailing dimension of 2, and the centring keeps the
    cancellation error at the level of the direct difference. Negative rounding is clamped to
    zero, and when `x2 is x1` the diagonal is exactly zero.

    Args:
        x1: `(B, n1, d)` inputs.
        x2: `(B, n2, d)` inputs.
        lengthscale: `(B, d)` lengthscales, input units.

    Returns:
        `(B, n1, n2)` squared scaled distances, and the centred scaled inputs `(B, n1, d)`
        and `(B, n2, d)` (the lengthscale gradient needs them).
    """
    scale = lengthscale[:, None, :]
    z1 = x1 / scale
    shift = z1.mean(-2, keepdim=True)
    z1 = z1 - shift
    same = x2 is x1
    z2 = z1 if same else x2 / scale - shift
    norm1 = z1.square().sum(-1)
    norm2 = norm1 if same else z2.square().sum(-1)
    dist = torch.baddbmm(norm1[:, :, None] + norm2[:, None, :], z1, z2.mT, alpha=-2.0)
    dist.clamp_min_(0)
    if same:
        dist.diagonal(dim1=-2, dim2=-1).zero_()
    return dist, z1, z2


def jittered_cholesky(matrix: torch.Tensor, *, max_tries: int) -> tuple[torch.Tensor, torch.Tensor]:
    """Batched Cholesky with linear_operator's `psd_safe_cholesky` jitter escalation.

    Members whose factorisation fails get `jitter * 10**i` (total) added to their diagonal on
    try `i`, where `jitter` is 1e-6 in float32 and 1e-8 in float64; members that already
    succeeded are left alone, as linear_operator does.

    Args:
        matrix: `(B, n, n)` symmetric matrices; modified in place when jitter is needed.
        max_tries: retries with jitter before a member counts as failed (0 disables jitter).

    Returns:
        `(B, n, n)` lower Cholesky factors (garbage for failed members) and a `(B,)` bool mask
        of failed members.
    """
    chol, info = torch.linalg.cholesky_ex(matrix)
    failed = info > 0
    if not bool(failed.any()):
        return chol, failed
    jitter = CHOLESKY_JITTER[matrix.dtype]
    previous = 0.0
    for i in range(max_tries):
        current = jitter * 10**i
        matrix.diagonal(dim1=-2, dim2=-1).add_((failed * (current - previous)).unsqueeze(-1))
        previous = current
        chol, info = torch.linalg.cholesky_ex(matrix)
        failed = info > 0
        if not bool(failed.any()):
            break
    return chol, failed
