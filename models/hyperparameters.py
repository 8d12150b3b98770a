"""GP hyperparameters of a batch of independent models, batch dimension first."""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .errors import ModelInputError

Index = int | slice | Sequence[int] | np.ndarray


def _frozen(array: np.ndarray) -> np.ndarray:
    out = np.array(array, copy=True)
    out.flags.writeable = False
    return out


@dataclass(frozen=True)
class Hyperparameters:
    """Hyperparameters of `B` independent constant-mean, scaled-RBF GPs with Gaussian noise.

    Values are in the units of the data: `mean` and `sqrt(outputscale)` in output units,
    `lengthscale` in input units, `noise` in output units squared. Arrays are copied and made
    read-only, so an instance never changes after construction.

    Args:
        mean: `(B,)` constant prior mean.
        lengthscale: `(B, d)` ARD lengthscales, > 0.
        outputscale: `(B,)` kernel signal variance, > 0.
        noise: `(B,)` Gaussian likelihood noise variance, > 0.

    Raises:
        ModelInputError: shapes disagree, or a value is non-finite or not positive.
    """

    mean: np.ndarray
    lengthscale: np.ndarray
    outputscale: np.ndarray
    noise: np.ndarray

    def __post_init__(self) -> None:
        arrays = {name: np.asarray(getattr(self, name)) for name in self.__dataclass_fields__}
        if arrays["lengthscale"].ndim != 2:
            raise ModelInputError(
                f"Hyperparameters.lengthscale must have shape (B, d), "
                f"got shape {arrays['lengthscale'].shape}."
            )
        batch = arrays["lengthscale"].shape[0]
        if batch < 1:
            raise ModelInputError(
                "Hyperparameters need at least one batch member (B >= 1), got B=0."
            )
        for name in ("mean", "outputscale", "noise"):
            if arrays[name].shape != (batch,):
                raise ModelInputError(
                    f"Hyperparameters.{name} must have shape (B,) = ({batch},) to match "
                    f"lengthscale {arrays['lengthscale'].shape}, got shape {arrays[name].shape}."
                )
        for name, array in arrays.items():
            if not np.issubdtype(array.dtype, np.floating):
                array = array.astype(np.float64)
            if not np.all(np.isfinite(array)):
                raise ModelInputError(f"Hyperparameters.{name} must be finite, got {array}.")
            if name != "mean" and not np.all(array > 0):
                raise ModelInputError(f"Hyperparameters.{name} must be > 0, got {array}.")
            object.__setattr__(self, name, _frozen(array))

    @property
    def batch_size(self) -> int:
        """`B`, the number of independent models."""
        return int(self.lengthscale.shape[0])

    @property
    def dim(self) -> int:
        """`d`, the input dimension."""
        return int(self.lengthscale.shape[1])

    def take(self, idx: Index) -> Hyperparameters:
        """The batch members at `idx`, keeping the batch dimension (an int gives `B=1`).

        Raises:
            ModelInputError: an index is out of range.
        """
        try:
            rows = np.atleast_1d(np.arange(self.batch_size)[idx])
        except IndexError as exc:
            raise ModelInputError(
                f"Hyperparameters.take: index {idx!r} is out of range for B={self.batch_size}."
            ) from exc
        return Hyperparameters(
            mean=self.mean[rows],
            lengthscale=self.lengthscale[rows],
            outputscale=self.outputscale[rows],
            noise=self.noise[rows],
        )

    @classmethod
    def stack(cls, parts: Sequence[Hyperparameters]) -> Hyperparameters:
        """Concatenate batches along the batch dimension, in order.

        Raises:
            ModelInputError: no parts, or parts with different input dimensions.
        """
        if len(parts) == 0:
            raise ModelInputError("Hyperparameters.stack needs at least one part, got none.")
        dims = sorted({p.dim for p in parts})
        if len(dims) != 1:
            raise ModelInputError(
                f"Hyperparameters.stack needs parts of one input dimension d, got d in {dims}."
            )
        return cls(
            mean=np.concatenate([p.mean for p in parts]),
            lengthscale=np.concatenate([p.lengthscale for p in parts]),
            outputscale=np.concatenate([p.outputscale for p in parts]),
            noise=np.concatenate([p.noise for p in parts]),
        )
