"""costal's fitted GP at a run's candidates as a BoTorch `Model` (imports BoTorch: load it only
when a ``botorch:`` policy runs, `costal.botorch_policy`)."""

from __future__ import annotations

from typing import Any

import numpy as np
import torch
from botorch.models.model import Model
from botorch.posteriors.gpytorch import GPyTorchPosterior
from gpytorch.distributions import MultivariateNormal
from linear_operator.operators import DiagLinearOperator

from costal.errors import InputError


class CandidateModel(Model):
    """A single-output BoTorch model that knows the posterior marginals at `m` candidate points.

    ``posterior(X)`` looks each row of `X` up among the candidates (exact coordinates) and
    returns independent normals with the learner's mean and latent variance there (plus the
    noise variance with ``observation_noise=True``): what analytic acquisition functions
    (``q = 1``) read. Rows that are no candidate are refused.

    Args:
        xy: `(m, d)` candidate points.
        mean: `(m,)` predictive mean.
        var: `(m,)` latent predictive variance.
        noise: the likelihood's noise variance.
    """

    def __init__(self, xy: np.ndarray, mean: np.ndarray, var: np.ndarray, noise: float) -> None:
        super().__init__()
        # copies: a caller's read-only arrays (the learner's frozen predictions) never back a tensor
        self._xy = torch.tensor(np.asarray(xy, dtype=np.float64))
        self._mean = torch.tensor(np.asarray(mean, dtype=np.float64))
        self._var = torch.as_tensor(np.maximum(np.asarray(var, dtype=np.float64), 0.0))
        self._noise = float(noise)

    @property
    def num_outputs(self) -> int:
        return 1

    @property
    def batch_shape(self) -> torch.Size:
        return torch.Size([])

    def _rows(self, X: torch.Tensor) -> torch.Tensor:
        flat = X.reshape(-1, X.shape[-1]).to(torch.float64)
        match = (flat[:, None, :] == self._xy[None, :, :]).all(-1)
        if not bool(match.any(-1).all()):
            raise InputError("CandidateModel: BoTorch asked for the posterior at a point that is no candidate; only "
                             "analytic acquisitions evaluated at the candidates are supported")
        return match.to(torch.int8).argmax(-1).reshape(X.shape[:-1])

    def posterior(self, X: torch.Tensor, output_indices: list[int] | None = None, observation_noise: Any = False,
                  posterior_transform: Any = None, **kwargs: Any) -> Any:
        rows = self._rows(X)
        var = self._var[rows] + (self._noise if observation_noise is True else 0.0)
        posterior = GPyTorchPosterior(MultivariateNormal(self._mean[rows], DiagLinearOperator(var)))
        return posterior if posterior_transform is None else posterior_transform(posterior)
