"""Picklable tasks for executor tests: one that kills its own worker process once."""

from __future__ import annotations

import os
from pathlib import Path


def noop() -> None:
    """A worker initializer that imports nothing heavy."""


def die_once(marker: str) -> str:
    """Kill this process the first time (no exception, no cleanup: like an OOM kill)."""
    path = Path(marker)
    if not path.exists():
        path.write_text("died")
        os._exit(1)
    return "survived"
