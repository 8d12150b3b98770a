"""Input checks at the public boundary: shapes, batch sizes and finiteness.

Arrays are never padded, truncated or clamped to make shapes agree; a mismatch raises
`ModelInputError` naming what was expected and what arrived.
"""

from __future__ import annotations

import numpy as np
import torch

from .errors import ModelInputError
from .hyperparameters import Hyperparameters


def _as_float_array(name: str, value: object) -> np.ndarray:
    try:
        array = np.asarray(value, dtype=np.float64)
    except (TypeError, ValueError) as exc:
        raise ModelInputError(
            f"{name} must be a numeric array, got {type(value).__name__}."
        ) from exc
    return array


def _check_finite(name: str, array: np.ndarray) -> None:
    bad = ~np.isfinite(array)
    if bad.any():
        members = sorted({int(i) for i in np.nonzero(bad)[0]})
        raise ModelInputError(
            f"{name} must be finite; {int(bad.sum())} NaN or infinite values in batch members "
            f"{members}. Drop or repair those samples before fitting."
        )


def training_data(
    X: object, y: object, *, dtype: torch.dtype, device: torch.device
) -> tuple[torch.Tensor, torch.Tensor]:
    """Check and convert training data.

    Args:
        X: `(B, n, d)` training inputs of `B` independent data sets.
        y: `(B, n)` training targets.
        dtype: torch dtype to convert to.
        device: torch device to move to.

    Returns:
        `X` and `y` as tensors.

    Raises:
        ModelInputError: wrong number of dimensions, disagreeing `B` or `n`, an empty axis, or a
            non-finite value.
    """
    x_arr = _as_float_array("X", X)
    y_arr = _as_float_array("y", y)
    if x_arr.ndim != 3:
        raise ModelInputError(
            f"X must have shape (B, n, d) = (data sets, points, input dims), got shape "
            f"{x_arr.shape}; for a single data set pass X[None]."
        )
    if y_arr.ndim != 2:
        raise ModelInputError(
            f"y must have shape (B, n) = (data sets, points), got shape {y_arr.shape}; "
            f"for a single data set pass y[None]."
        )
    if y_arr.shape != x_arr.shape[:2]:
        raise ModelInputError(
            f"y must have shape (B, n) = {x_arr.shape[:2]} to match X {x_arr.shape}, "
            f"got shape {y_arr.shape}."
        )
    if min(x_arr.shape) < 1:
        raise ModelInputError(
            f"X must have B >= 1 data sets, n >= 1 points and d >= 1 dims, got shape {x_arr.shape}."
        )
    _check_finite("X", x_arr)
    _check_finite("y", y_arr)
    return (
        torch.tensor(x_arr, device=device).to(dtype),
        torch.tensor(y_arr, device=device).to(dtype),
    )


def candidates(
    Xc: object, *, batch_size: int, dim: int, dtype: torch.dtype, device: torch.device
) -> torch.Tensor:
    """Check and convert prediction inputs.

    Args:
        Xc: `(B, m, d)` candidate points, one set per batch member.
        batch_size: `B` of the fitted models.
        dim: `d` of the training inputs.
        dtype: torch dtype to convert to.
        device: torch device to move to.

    Raises:
        ModelInputError: wrong shape, `m == 0`, or a non-finite value.
    """
    arr = _as_float_array("Xc", Xc)
    if arr.ndim != 3 or arr.shape[0] != batch_size or arr.shape[2] != dim:
        raise ModelInputError(
            f"Xc must have shape (B, m, d) = ({batch_size}, m, {dim}) to match the fitted "
            f"models, got shape {arr.shape}; to predict every member at the same points pass "
            f"np.broadcast_to(grid, ({batch_size}, m, {dim}))."
        )
    if arr.shape[1] < 1:
        raise ModelInputError(f"Xc must hold m >= 1 candidate points, got shape {arr.shape}.")
    _check_finite("Xc", arr)
    return torch.tensor(arr, device=device).to(dtype)


def initial_hyperparameters(
    init: Hyperparameters | None, *, warm_start: bool, batch_size: int, dim: int
) -> Hyperparameters | None:
    """Check `init` against the data and the configuration.

    Returns:
        `init` when the fit should start from it, `None` for gpytorch's defaults.

    Raises:
        ModelInputError: `init` given without `warm_start`, or with the wrong `B` or `d`.
    """
    if init is None:
        return None
    if not warm_start:
        raise ModelInputError(
            "init was given but FitConfig.warm_start is False, so it would be ignored; "
            "use a config with warm_start=True or pass init=None."
        )
    if not isinstance(init, Hyperparameters):
        raise ModelInputError(f"init must be Hyperparameters or None, got {type(init).__name__}.")
    if (init.batch_size, init.dim) != (batch_size, dim):
        raise ModelInputError(
            f"init must hold (B, d) = ({batch_size}, {dim}) to match X, got "
            f"({init.batch_size}, {init.dim}); use init.take(...) or Hyperparameters.stack(...)."
        )
    return init
