"""The learner interface and the GP learner that dispatches to a backend.

A learner fits `B` independent data sets at once and returns a `FittedGP`; `B = 1` is the
interactive case, larger `B` runs replications side by side.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Protocol, runtime_checkable

import numpy as np
import torch

from . import validation
from .config import PAPER, FitConfig
from .errors import ModelInputError
from .fast_fit import fit_fast
from .fast_gp import evaluate
from .fitted import FittedGP, Posterior
from .gpytorch_fit import fit_gpytorch
from .hyperparameters import Hyperparameters
from .parametrisation import default_theta, hyperparameters_from_theta, theta_from_hyperparameters

BackendFit = Callable[..., FittedGP]
_BACKENDS: dict[str, BackendFit] = {"gpytorch": fit_gpytorch, "fast": fit_fast}


@runtime_checkable
class Learner(Protocol):
    """Anything that fits batches of regression data sets."""

    def fit(self, X: np.ndarray, y: np.ndarray, *, init: Hyperparameters | None = None) -> FittedGP:
        """Fit `(B, n, d)` inputs and `(B, n)` targets, optionally warm-started from `init`."""
        ...


class GPLearner:
    """The paper's GP learner, configured by a `FitConfig`.

    Args:
        config: how to fit; `PAPER` reproduces the paper, `FAST` is the interactive preset.
    """

    def __init__(self, config: FitConfig = PAPER) -> None:
        if not isinstance(config, FitConfig):
            raise ModelInputError(
                f"GPLearner needs a FitConfig, got {type(config).__name__}; "
                f"use models.PRESETS['paper'] or FitConfig(...)."
            )
        self._config = config

    @property
    def config(self) -> FitConfig:
        """The fit configuration."""
        return self._config

    def fit(self, X: np.ndarray, y: np.ndarray, *, init: Hyperparameters | None = None) -> FittedGP:
        """Fit `B` independent GPs.

        Args:
            X: `(B, n, d)` training inputs, input units.
            y: `(B, n)` training targets, output units.
            init: `(B, ...)` starting hyperparameters; only with `config.warm_start`.

        Returns:
            The fitted GPs.

        Raises:
            ModelInputError: bad shapes, non-finite values, or `init` that does not fit.
            ModelFitError: numerical failure; `.failed` lists the batch members.
        """
        cfg = self._config
        device = cfg.torch_device()
        x_t, y_t = validation.training_data(X, y, dtype=cfg.torch_dtype, device=device)
        start = validation.initial_hyperparameters(
            init, warm_start=cfg.warm_start, batch_size=x_t.shape[0], dim=x_t.shape[2]
        )
        if start is not None and cfg.cold_restart:
            start = _restart_unusable(start, x_t, y_t, cfg)
        return _BACKENDS[cfg.backend](x_t, y_t, config=cfg, init=start)

    def __repr__(self) -> str:
        return f"GPLearner({self._config!r})"


def _restart_unusable(
    init: Hyperparameters, X: torch.Tensor, y: torch.Tensor, config: FitConfig
) -> Hyperparameters:
    """`init` with the members whose covariance cannot be factorised on `(X, y)` replaced by
    gpytorch's defaults (both backends share the model, so the fast evaluation decides)."""
    theta = theta_from_hyperparameters(init, dtype=X.dtype, device=X.device)
    probe = evaluate(theta, X, y, max_jitter_tries=config.max_jitter_tries, with_grad=False)
    if not bool(probe.failed.any()):
        return init
    defaults = hyperparameters_from_theta(default_theta(X.shape[0], X.shape[2], dtype=X.dtype, device=X.device))
    failed = probe.failed.cpu().numpy()

    def pick(name: str) -> np.ndarray:
        mine, default = getattr(init, name), getattr(defaults, name)
        return np.where(failed.reshape((-1,) + (1,) * (mine.ndim - 1)), default, mine)

    return Hyperparameters(**{name: pick(name) for name in ("mean", "lengthscale", "outputscale", "noise")})


class _StackedPosterior:
    """Predicts with one posterior per batch member and stacks the results."""

    def __init__(self, parts: list[Posterior]) -> None:
        self._parts = parts
        self.batch_size = len(parts)
        self.dim = parts[0].dim
        self.dtype = parts[0].dtype
        self.device = parts[0].device

    def predict(self, Xc: torch.Tensor) -> tuple[torch.Tensor, torch.Tensor]:
        outs = [part.predict(Xc[i : i + 1]) for i, part in enumerate(self._parts)]
        return torch.cat([m for m, _ in outs]), torch.cat([v for _, v in outs])


def fit_sequential(
    X: np.ndarray,
    y: np.ndarray,
    *,
    config: FitConfig = PAPER,
    init: Hyperparameters | None = None,
) -> FittedGP:
    """Reference fit: each data set alone as `B = 1`, one after another, with the same model.

    What the paper did; tests and `benchmarks/bench_fit.py` compare the batched fit to it.

    Args:
        X: `(B, n, d)` training inputs.
        y: `(B, n)` training targets.
        config: the fit configuration.
        init: `(B, ...)` starting hyperparameters; only with `config.warm_start`.

    Returns:
        The `B` fits stacked; `fit_seconds` is their sum.
    """
    learner = GPLearner(config)
    # Check the whole batch first, so messages describe what the caller passed.
    x_t, y_t = validation.training_data(X, y, dtype=torch.float64, device=torch.device("cpu"))
    validation.initial_hyperparameters(
        init, warm_start=config.warm_start, batch_size=x_t.shape[0], dim=x_t.shape[2]
    )
    X_arr, y_arr = np.asarray(X), np.asarray(y)
    fits = [
        learner.fit(X_arr[i : i + 1], y_arr[i : i + 1], init=None if init is None else init.take(i))
        for i in range(X_arr.shape[0])
    ]
    return FittedGP(
        hyperparameters=Hyperparameters.stack([f.hyperparameters for f in fits]),
        fit_seconds=sum(f.fit_seconds for f in fits),
        final_loss=np.concatenate([f.final_loss for f in fits]),
        iterations=np.concatenate([f.iterations for f in fits]),
        posterior=_StackedPosterior([f.posterior for f in fits]),
    )
