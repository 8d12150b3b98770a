"""The paper's GP model in gpytorch's `ExactGP` pattern, batched over independent data sets.

Akins et al. fit `ConstantMean`, `ScaleKernel(RBFKernel(ard_num_dims=2))` and a
`GaussianLikelihood` to raw inputs and outputs. Here every module carries
`batch_shape=torch.Size([B])`, so one model holds `B` independent GPs that share nothing but
tensor storage. Fitting lives in `models/gpytorch_fit.py`.
"""

from __future__ import annotations

from typing import Any

import gpytorch
import numpy as np
import torch

from .hyperparameters import Hyperparameters


class PaperExactGP(gpytorch.models.ExactGP):
    """`B` independent exact GPs with constant mean, scaled ARD RBF kernel and Gaussian noise.

    Parameters start at gpytorch's defaults and live in the dtype and device of `train_x`.

    Args:
        train_x: `(B, n, d)` training inputs.
        train_y: `(B, n)` training targets.
    """

    def __init__(self, train_x: torch.Tensor, train_y: torch.Tensor) -> None:
        batch_shape = torch.Size([train_x.shape[0]])
        likelihood = gpytorch.likelihoods.GaussianLikelihood(batch_shape=batch_shape)
        super().__init__(train_x, train_y, likelihood)
        self.mean_module = gpytorch.means.ConstantMean(batch_shape=batch_shape)
        self.covar_module = gpytorch.kernels.ScaleKernel(
            gpytorch.kernels.RBFKernel(ard_num_dims=train_x.shape[-1], batch_shape=batch_shape),
            batch_shape=batch_shape,
        )
        self.to(device=train_x.device, dtype=train_x.dtype)

    def forward(self, x: torch.Tensor) -> gpytorch.distributions.MultivariateNormal:
        """Prior at `(B, n, d)` inputs."""
        return gpytorch.distributions.MultivariateNormal(self.mean_module(x), self.covar_module(x))

    def get_hyperparameters(self) -> Hyperparameters:
        """The current hyperparameters, as numpy in the model's dtype."""

        def np_(t: torch.Tensor) -> np.ndarray:
            return t.detach().cpu().numpy()

        kernel = self.covar_module
        return Hyperparameters(
            mean=np_(self.mean_module.constant),
            lengthscale=np_(kernel.base_kernel.lengthscale).reshape(self.batch_size, -1),
            outputscale=np_(kernel.outputscale).reshape(self.batch_size),
            noise=np_(self.likelihood.noise).reshape(self.batch_size),
        )

    def set_hyperparameters(self, hp: Hyperparameters) -> None:
        """Set every hyperparameter through gpytorch's own constraint inverse transforms."""
        like = self.raw_like()

        def t_(array: np.ndarray) -> torch.Tensor:
            return torch.tensor(np.asarray(array, dtype=np.float64)).to(**like)

        kernel = self.covar_module
        self.mean_module.constant = t_(hp.mean)
        kernel.base_kernel.lengthscale = t_(hp.lengthscale)[:, None, :]
        kernel.outputscale = t_(hp.outputscale)
        self.likelihood.noise = t_(hp.noise)[:, None]

    @property
    def batch_size(self) -> int:
        """`B`, the number of independent GPs."""
        return int(self.train_inputs[0].shape[0])

    def raw_like(self) -> dict[str, Any]:
        """`dtype` and `device` of the model's parameters, for building matching tensors."""
        raw = self.mean_module.raw_constant
        return {"dtype": raw.dtype, "device": raw.device}
