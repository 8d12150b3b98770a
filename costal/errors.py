"""The project's exception hierarchy.

Every error raised at a public boundary says what was expected, what arrived, and how to fix it.
The CLI turns any `CostalError` into a one-line message and its class's `exit_status`: 2 for
bad input, a distinct status for each kind of environment fault (storage, a busy directory).
"""

from __future__ import annotations


class CostalError(Exception):
    """Base class of every error this project raises on purpose."""

    exit_status = 2


class InputError(CostalError, ValueError):
    """A user-supplied name, number, file or option is invalid."""


class DataError(InputError):
    """A data file is missing, unreadable, or holds values that cannot be used."""


class FitError(CostalError, RuntimeError):
    """A learner could not be fitted (numerical failure after all recovery attempts)."""


class SimulationError(CostalError, RuntimeError):
    """The physics simulation failed in a way that is not an ordinary stuck leg."""


class StorageError(CostalError, OSError):
    """The file system refused a write or read (full disk, read-only, permission): an environment
    fault, not bad input. Whatever was stored before stays intact (writes are atomic)."""

    exit_status = 74  # EX_IOERR (sysexits.h)


class StoreBusy(CostalError, RuntimeError):
    """Another process holds a store's lock: one writer per directory at a time."""

    exit_status = 75  # EX_TEMPFAIL (sysexits.h): retry when the other process is done
