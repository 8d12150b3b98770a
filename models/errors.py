"""Exceptions raised by `models`.

`models` knows nothing of robots or of `costal`; callers wrap these in their own hierarchy.
Every message says what was expected, what arrived, and how to fix it.
"""

from __future__ import annotations

from collections.abc import Sequence


class ModelError(Exception):
    """Base class of every error `models` raises on purpose."""


class ModelInputError(ModelError, ValueError):
    """An array, configuration value or initial hyperparameter is invalid."""


class ModelFitError(ModelError, RuntimeError):
    """Fitting or prediction failed numerically for some batch members.

    Args:
        message: what went wrong and what the caller can do about it.
        failed: indices into the batch dimension of the members that failed, so the caller can
            drop or retry exactly those runs.
    """

    def __init__(self, message: str, *, failed: Sequence[int]) -> None:
        self.failed: list[int] = sorted(int(i) for i in failed)
        super().__init__(f"{message} Failed batch members: {self.failed}.")
