"""The bounds of every count and seed a user can give, and one way to check them.

Each limit is far above any real use and low enough that a typo (``--trials 1e20``) is refused
at once instead of exhausting memory or time:

| quantity | domain | why |
|---|---|---|
| seed | `0 <= seed < 2^63` | stored as int64 in records and Parquet files, so never negative |
| trial index | `0 <= trial < 2^63` | the same |
| trials of a campaign | `1 .. 10_000` | the paper uses 10; units and manifest entries grow with it |
| runs of a campaign | `<= 100_000` | surfaces x policies x trials; each run stores ~30 kB and a manifest entry |
| runs of ``costal run`` | `<= 1_024` | trials x policies, all in one lockstep batch in one process |
| threads | `1 .. 256` | torch's thread count is a C int; more threads than cores only slow the small fits |
| local workers | `0 .. 256` | each worker process holds ~0.5 GB |
| budget | `1 .. 1_000_000` | also bounded by the grid (`costal.loop.LoopConfig.budget_for`) |
"""

from __future__ import annotations

import argparse
import math
import numbers
from collections.abc import Callable

from costal.errors import InputError

SEED_MAX = 2**63 - 1
TRIAL_MAX = 2**63 - 1
TRIALS_MAX = 10_000
CAMPAIGN_RUNS_MAX = 100_000
RUN_BATCH_MAX = 1_024
THREADS_MAX = 256
WORKERS_MAX = 256
BUDGET_MAX = 1_000_000


def is_whole(value: object) -> bool:
    """True for Python and numpy integers, False for bools and everything else."""
    return isinstance(value, numbers.Integral) and not isinstance(value, bool)


def whole_problem(value: object, *, name: str, low: int, high: int) -> str | None:
    """Why `value` is not a whole number in `[low, high]`, or None.

    Args:
        value: an already-typed value (from TOML or the Python API).
        name: how the user names the quantity, e.g. ``"--trials"`` or ``"trials"``.
        low, high: inclusive bounds.
    """
    span = f"from {low} to {_bound(high)}"
    if not is_whole(value):
        return f"{name} must be a whole number {span}, got {type(value).__name__} {value!r}"
    if not low <= int(value) <= high:  # type: ignore[call-overload]
        return f"{name} must be a whole number {span}, got {value}"
    return None


def check_whole(value: object, *, name: str, low: int, high: int) -> int:
    """`value` as an int, checked to lie in `[low, high]`.

    Raises:
        InputError: not a whole number, or out of range.
    """
    problem = whole_problem(value, name=name, low=low, high=high)
    if problem:
        raise InputError(problem)
    return int(value)  # type: ignore[call-overload]


def to_int(text: str, *, name: str, hint: str = "") -> int:
    """Parse a command-line whole number: ``12``, `` 12 ``, ``1_000`` or ``1e3`` (integral only).

    Raises:
        InputError: not a whole number (`hint`, e.g. the allowed range, is added to the message).
    """
    cleaned = str(text).strip()
    try:
        return int(cleaned)
    except ValueError:
        pass
    try:
        number = float(cleaned)  # "1e3": scientific notation of a whole number
    except ValueError:
        number = math.nan
    if not (math.isfinite(number) and number.is_integer()):
        raise InputError(f"{name} must be a whole number{hint}, got {text!r}")
    return int(number)


def parse_whole(text: str, *, name: str, low: int, high: int) -> int:
    """`to_int`, then checked to lie in `[low, high]`.

    Raises:
        InputError: not a whole number, or out of range (the message gives both bounds).
    """
    value = to_int(text, name=name, hint=f" from {low} to {_bound(high)}")
    return check_whole(value, name=name, low=low, high=high)


def _bound(high: int) -> str:
    return "2^63 - 1" if high == 2**63 - 1 else str(high)


def whole_arg(name: str, low: int, high: int) -> Callable[[str], int]:
    """An argparse ``type=`` that parses with `parse_whole` (its message becomes the one line)."""

    def parse(text: str) -> int:
        try:
            return parse_whole(text, name=name, low=low, high=high)
        except InputError as exc:
            raise argparse.ArgumentTypeError(str(exc)) from None

    parse.__name__ = name.lstrip("-")  # argparse names the type in its fallback message
    return parse
