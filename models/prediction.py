"""GP posterior marginals at candidate points, batch dimension first."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True)
class Prediction:
    """Posterior marginals of `B` GPs at `m` candidate points each.

    Args:
        mean: `(B, m)` posterior mean of the latent function, output units.
        var: `(B, m)` posterior variance of the latent function (no observation noise), output
            units squared, >= 0. Like gpytorch, values below its `min_variance` floor
            (1e-6 in float32, 1e-10 in float64) are raised to that floor.
        noise: `(B,)` likelihood noise variance, output units squared.
    """

    mean: np.ndarray
    var: np.ndarray
    noise: np.ndarray

    def __post_init__(self) -> None:
        for name in ("mean", "var", "noise"):
            array = np.array(getattr(self, name), copy=True)
            array.flags.writeable = False
            object.__setattr__(self, name, array)
        assert self.mean.shape == self.var.shape, (self.mean.shape, self.var.shape)
        assert self.noise.shape == self.mean.shape[:1], (self.noise.shape, self.mean.shape)

    @property
    def predictive_var(self) -> np.ndarray:
        """`(B, m)` variance of a new noisy observation: `var + noise[:, None]`."""
        return self.var + self.noise[:, None]
