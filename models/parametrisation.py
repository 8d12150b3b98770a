"""The paper model's parametrisation, copied from gpytorch's defaults so both backends share it.

Every hyperparameter is an unconstrained "raw" value mapped through softplus, as gpytorch's
`Positive` and `GreaterThan` constraints do, and every raw value starts at zero, as gpytorch's
`ConstantMean`, `RBFKernel`, `ScaleKernel` and `GaussianLikelihood` initialise them. So the
default hyperparameters are mean 0, lengthscale = outputscale = softplus(0) = log 2, and
noise = log 2 + 1e-4.

The fast backend packs the raw values of `B` models into one `(B, d + 3)` tensor `theta`,
columns `[mean, raw_lengthscale_1..d, raw_outputscale, raw_noise]`.
`tests/models/test_models_parametrisation.py` checks these constants against gpytorch.
"""

from __future__ import annotations

import numpy as np
import torch
import torch.nn.functional as F

from .errors import ModelInputError
from .hyperparameters import Hyperparameters

NOISE_LOWER_BOUND = float(np.float32(1e-4))
"""Output units squared. gpytorch's `GreaterThan(1e-4)` stores its bound in torch's default
dtype (float32) and casts it with the model, so a float64 model's bound is float32(1e-4)."""

CHOLESKY_JITTER: dict[torch.dtype, float] = {torch.float32: 1e-6, torch.float64: 1e-8}
"""First diagonal jitter tried after a failed Cholesky (linear_operator `cholesky_jitter`)."""

MIN_VARIANCE: dict[torch.dtype, float] = {torch.float32: 1e-6, torch.float64: 1e-10}
"""Floor gpytorch applies to posterior variances (gpytorch `settings.min_variance`)."""


def softplus(raw: torch.Tensor) -> torch.Tensor:
    """gpytorch's constraint transform: `torch.nn.Softplus()` with beta 1, threshold 20."""
    return F.softplus(raw)


def inv_softplus(value: torch.Tensor) -> torch.Tensor:
    """gpytorch's `inv_softplus`, the inverse of `softplus` for `value > 0`."""
    return value + torch.log(-torch.expm1(-value))


def n_params(dim: int) -> int:
    """Columns of `theta` for input dimension `dim`."""
    return dim + 3


def default_theta(
    batch: int, dim: int, *, dtype: torch.dtype, device: torch.device
) -> torch.Tensor:
    """`(B, d + 3)` raw parameters at gpytorch's default initialisation (all zeros)."""
    return torch.zeros(batch, n_params(dim), dtype=dtype, device=device)


def theta_from_hyperparameters(
    hp: Hyperparameters, *, dtype: torch.dtype, device: torch.device
) -> torch.Tensor:
    """`(B, d + 3)` raw parameters that map back to `hp`.

    Raises:
        ModelInputError: a noise variance is not above the noise constraint's lower bound.
    """
    if not np.all(hp.noise > NOISE_LOWER_BOUND):
        raise ModelInputError(
            f"Initial noise must exceed the noise constraint {NOISE_LOWER_BOUND:.6g} "
            f"(gpytorch GreaterThan(1e-4)), got {hp.noise}; raise those entries or pass init=None."
        )

    def as_t(array: np.ndarray) -> torch.Tensor:
        return torch.tensor(np.asarray(array, dtype=np.float64), device=device).to(dtype)

    lower = torch.tensor(NOISE_LOWER_BOUND, dtype=dtype, device=device)
    columns = [
        as_t(hp.mean)[:, None],
        inv_softplus(as_t(hp.lengthscale)),
        inv_softplus(as_t(hp.outputscale))[:, None],
        inv_softplus(as_t(hp.noise) - lower)[:, None],
    ]
    return torch.cat(columns, dim=1)


def constrained(
    theta: torch.Tensor,
) -> tuple[torch.Tensor, torch.Tensor, torch.Tensor, torch.Tensor]:
    """Map raw `(B, d + 3)` parameters to `(mean (B,), lengthscale (B, d), outputscale (B,),
    noise (B,))`."""
    dim = theta.shape[1] - 3
    positive = softplus(theta[:, 1:])
    noise = positive[:, dim + 1] + NOISE_LOWER_BOUND
    return theta[:, 0], positive[:, :dim], positive[:, dim], noise


def hyperparameters_from_theta(theta: torch.Tensor) -> Hyperparameters:
    """The `Hyperparameters` (numpy, in `theta`'s dtype) of raw parameters `theta`."""
    mean, lengthscale, outputscale, noise = (t.detach().cpu().numpy() for t in constrained(theta))
    return Hyperparameters(mean=mean, lengthscale=lengthscale, outputscale=outputscale, noise=noise)
