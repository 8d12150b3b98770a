"""Process-tree checks for the signal and worker-death tests, read from ``/proc`` (Linux), and a
way to wait for an event with a deadline that only ever turns into a failure message."""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from pathlib import Path
from typing import TypeVar

import pytest

T = TypeVar("T")
PROC = Path("/proc")
needs_proc = pytest.mark.skipif(not (PROC / "self" / "stat").is_file(), reason="needs Linux /proc")
_POLL_S = 0.05  # how often a condition is looked at; never part of what a test asserts


def _stat(pid: int) -> tuple[str, int, int] | None:
    """`(state, ppid, session)` of a process, or None when it is gone."""
    try:
        text = (PROC / str(pid) / "stat").read_text()
    except OSError:
        return None
    fields = text[text.rindex(")") + 2:].split()  # the name in parentheses may hold spaces
    return fields[0], int(fields[1]), int(fields[3])


def cmdline(pid: int) -> str:
    try:
        return (PROC / str(pid) / "cmdline").read_bytes().replace(b"\0", b" ").decode(errors="replace").strip()
    except OSError:
        return ""


def alive(pid: int) -> bool:
    """Running or sleeping, not gone and not a zombie waiting to be reaped."""
    stat = _stat(pid)
    return stat is not None and stat[0] not in ("Z", "X")


def session_members(session: int) -> dict[int, str]:
    """Live processes of `session` (a process started with ``start_new_session=True`` leads one)."""
    members = {}
    for entry in PROC.iterdir():
        if entry.name.isdigit():
            stat = _stat(int(entry.name))
            if stat is not None and stat[2] == session and stat[0] not in ("Z", "X"):
                members[int(entry.name)] = cmdline(int(entry.name))
    return members


def children(pid: int) -> dict[int, str]:
    """Live direct children of `pid`."""
    found = {}
    for entry in PROC.iterdir():
        if entry.name.isdigit():
            stat = _stat(int(entry.name))
            if stat is not None and stat[1] == pid and stat[0] not in ("Z", "X"):
                found[int(entry.name)] = cmdline(int(entry.name))
    return found


def is_worker(command: str) -> bool:
    return "multiprocessing.spawn" in command


def is_tracker(command: str) -> bool:
    return "multiprocessing.resource_tracker" in command


def wait_for(condition: Callable[[], T], *, what: str, timeout_s: float = 300.0) -> T:
    """Wait until `condition()` is truthy and return it; fail with `what` after `timeout_s`.

    The deadline only bounds a test that would otherwise hang; no outcome depends on timing.
    """
    deadline = time.monotonic() + timeout_s
    while True:
        value = condition()
        if value:
            return value
        if time.monotonic() > deadline:
            pytest.fail(f"gave up after {timeout_s:g} s waiting for {what}")
        time.sleep(_POLL_S)


def stored_sidecars(out: Path) -> int:
    """Runs of a campaign directory whose sidecar is written (the store's per-run commit point)."""
    runs = out / "runs"
    return len(list(runs.rglob("trial*.json"))) if runs.is_dir() else 0


def kill_quietly(pid: int, signum: int) -> None:
    try:
        os.kill(pid, signum)
    except ProcessLookupError:
        pass
