"""The project's exception hierarchy.

Every error raised at a public boundary says what was expected, what arrived, and how to fix it.
The CLI turns any `CostalError` into a one-line message and a non-zero exit status.
"""

from __future__ import annotations


class CostalError(Exception):
    """Base class of every error this project raises on purpose."""


class InputError(CostalError, ValueError):
    """A user-supplied name, number, file or option is invalid."""


class DataError(InputError):
    """A data file is missing, unreadable, or holds values that cannot be used."""


class FitError(CostalError, RuntimeError):
    """A learner could not be fitted (numerical failure after all recovery attempts)."""


class SimulationError(CostalError, RuntimeError):
    """The physics simulation failed in a way that is not an ordinary stuck leg."""
