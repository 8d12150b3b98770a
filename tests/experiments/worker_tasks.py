"""Picklable tasks and initializers for the local-worker tests (nothing heavy is imported)."""

from __future__ import annotations

import os
import threading
from pathlib import Path


def noop() -> None:
    """A worker initializer that imports nothing heavy."""


def failing_initializer() -> None:
    raise RuntimeError("this initializer always fails")


def _note_start(folder: Path, name: str) -> None:
    with open(folder / f"{name}.starts", "a", encoding="utf-8") as handle:
        handle.write(f"{os.getpid()}\n")


def starts(folder: Path, name: str) -> list[int]:
    """Pids of every process that started task `name`, in order."""
    path = folder / f"{name}.starts"
    return [int(line) for line in path.read_text().split()] if path.exists() else []


def behave(task: tuple[str, str, str]) -> str:
    """Run one test task `(folder, name, kind)`; every start is noted in ``folder/name.starts``.

    Kinds: ``ok`` returns `name`; ``die-once`` kills its process on the first start (no cleanup,
    like an out-of-memory kill) and returns `name` on the next; ``die-always`` always kills its
    process; ``raise`` raises ValueError; ``wait`` blocks until ``folder/release`` exists, then
    returns `name`; ``block`` blocks forever (until its process is killed).
    """
    folder, name, kind = Path(task[0]), task[1], task[2]
    _note_start(folder, name)
    if kind == "die-once" and len(starts(folder, name)) == 1 or kind == "die-always":
        os._exit(1)
    if kind == "raise":
        raise ValueError(f"task {name} raised")
    if kind == "wait":
        release = folder / "release"
        while not release.exists():
            threading.Event().wait(0.02)
    if kind == "block":
        threading.Event().wait()
    return name
