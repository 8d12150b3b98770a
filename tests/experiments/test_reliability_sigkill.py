"""SIGKILL of the campaign process at seeded-random moments: every resume ends bit-identical to an
uninterrupted campaign, and no partial or temporary file is ever left visible.

A moment is an event, not a time: the kill comes when the k-th file (k seeded-random, temporary
files included) has appeared under ``runs/``, so the test means the same on a loaded machine.
"""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np
import pytest

from tests.experiments.campaign_helpers import TINY_TOML, assert_same_results, run, tiny
from tests.experiments.test_campaign_resume import REPO, SLOWER, _visible_files_are_whole

_KILLS = 3
_SEED = 20240607
_FILES = 8 * 3  # 8 runs x (records, trajectories, sidecar) renamed into place
_POLL_S = 0.005  # how often the watcher looks for the event; not an assertion on time


def _command(toml: Path, out: Path) -> list[str]:
    return [sys.executable, "-m", "experiments", "campaign", str(toml), "--out", str(out), "--workers", "0",
            "--no-progress", "--no-report"]


def _files_seen(out: Path) -> int:
    runs = out / "runs"
    return sum(1 for p in runs.rglob("*") if p.is_file()) if runs.is_dir() else 0


def _run_and_kill_at(command: list[str], out: Path, files: int) -> int | None:
    """Start `command`; SIGKILL its process group once `files` files exist under ``out/runs``."""
    proc = subprocess.Popen(command, cwd=REPO, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        while proc.poll() is None and _files_seen(out) < files:
            time.sleep(_POLL_S)
    finally:
        if proc.poll() is None:
            os.killpg(proc.pid, signal.SIGKILL)
    return proc.wait()


@pytest.mark.multiprocess
def test_sigkill_at_random_moments_then_resume_is_identical(tmp_path: Path):
    toml = tmp_path / "c.toml"
    toml.write_text(TINY_TOML.replace("trials = 2", "trials = 4").replace("iterations = 10", "iterations = 40"))
    reference = tmp_path / "uninterrupted"
    subprocess.run(_command(toml, reference), cwd=REPO, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    rng = np.random.default_rng(_SEED)
    moments = sorted(int(k) for k in rng.integers(1, _FILES, size=_KILLS))
    for i, files in enumerate(moments):
        out = tmp_path / f"killed{i}"
        code = _run_and_kill_at(_command(toml, out), out, files)
        assert code == -signal.SIGKILL, f"the campaign ended before its {files}th file appeared"
        _visible_files_are_whole(out)
        summary = run(tiny(**SLOWER), out)
        assert summary.complete and summary.errors == 0, f"kill at file {files}"
        assert not list(out.rglob(".*.tmp")), f"kill at file {files} left temporary files"
        assert_same_results(reference, out)
