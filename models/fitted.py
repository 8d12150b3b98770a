"""A fitted batch of GPs: its hyperparameters, fit record, and posterior predictions."""

from __future__ import annotations

from typing import Protocol

import numpy as np
import torch

from . import validation
from .hyperparameters import Hyperparameters
from .prediction import Prediction


class Posterior(Protocol):
    """What a backend leaves behind after fitting: a way to predict."""

    batch_size: int
    dim: int
    dtype: torch.dtype
    device: torch.device

    def predict(self, Xc: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        """`(B, m, d)` candidates -> `(B, m)` latent posterior mean and variance."""
        ...


class FittedGP:
    """`B` independent GPs after fitting.

    Args:
        hyperparameters: the fitted hyperparameters, `B` first.
        fit_seconds: wall-clock seconds the fit took, seconds.
        final_loss: `(B,)` negative exact marginal log likelihood divided by `n` (the loss
            gpytorch's `ExactMarginalLogLikelihood` optimises) at the fitted hyperparameters.
        iterations: `(B,)` optimizer iterations each member ran (fewer than configured when
            an early stop applied).
        posterior: the backend's predictor.
    """

    def __init__(
        self,
        *,
        hyperparameters: Hyperparameters,
        fit_seconds: float,
        final_loss: np.ndarray,
        iterations: np.ndarray,
        posterior: Posterior,
    ) -> None:
        assert final_loss.shape == (hyperparameters.batch_size,), final_loss.shape
        assert iterations.shape == (hyperparameters.batch_size,), iterations.shape
        self._hyperparameters = hyperparameters
        self._fit_seconds = float(fit_seconds)
        self._final_loss = np.array(final_loss, copy=True)
        self._final_loss.flags.writeable = False
        self._iterations = np.array(iterations, dtype=np.int64, copy=True)
        self._iterations.flags.writeable = False
        self._posterior = posterior

    @property
    def hyperparameters(self) -> Hyperparameters:
        """The fitted hyperparameters."""
        return self._hyperparameters

    @property
    def fit_seconds(self) -> float:
        """Wall-clock seconds the fit took."""
        return self._fit_seconds

    @property
    def final_loss(self) -> np.ndarray:
        """`(B,)` negative marginal log likelihood per training point at the fitted values."""
        return self._final_loss

    @property
    def iterations(self) -> np.ndarray:
        """`(B,)` optimizer iterations each batch member ran."""
        return self._iterations

    @property
    def posterior(self) -> Posterior:
        """The backend's predictor, on tensors; `predict` is the checked numpy interface."""
        return self._posterior

    def predict(self, Xc: np.ndarray) -> Prediction:
        """Posterior mean and latent variance at candidate points.

        Args:
            Xc: `(B, m, d)` candidate points, one set per batch member, input units.

        Returns:
            The `(B, m)` posterior marginals, in the fit's dtype.

        Raises:
            ModelInputError: `Xc` has the wrong shape or non-finite values.
            ModelFitError: the training covariance could not be factorised.
        """
        post = self._posterior
        x = validation.candidates(
            Xc, batch_size=post.batch_size, dim=post.dim, dtype=post.dtype, device=post.device
        )
        mean, var = post.predict(x)
        return Prediction(
            mean=mean.detach().cpu().numpy(),
            var=var.detach().cpu().numpy(),
            noise=self._hyperparameters.noise,
        )

    def __repr__(self) -> str:
        hp = self._hyperparameters
        return (
            f"FittedGP(B={hp.batch_size}, d={hp.dim}, fit_seconds={self._fit_seconds:.3f}, "
            f"mean_final_loss={float(np.mean(self._final_loss)):.4f})"
        )
