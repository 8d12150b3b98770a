"""SIGKILL of the campaign process at seeded-random moments: every resume ends bit-identical to an
uninterrupted campaign, and no partial or temporary file is ever left visible."""

from __future__ import annotations

import os
import signal
import subprocess
import sys
import time
from pathlib import Path

import numpy as np

from tests.experiments.campaign_helpers import TINY_TOML, assert_same_results, run, tiny
from tests.experiments.test_campaign_resume import REPO, SLOWER, _visible_files_are_whole

_KILLS = 3
_SEED = 20240607


def _command(toml: Path, out: Path) -> list[str]:
    return [sys.executable, "-m", "experiments", "campaign", str(toml), "--out", str(out), "--workers", "0",
            "--no-progress"]


def _run_and_kill(command: list[str], delay_s: float) -> int | None:
    """Start `command`, SIGKILL its process group after `delay_s`; its return code."""
    proc = subprocess.Popen(command, cwd=REPO, start_new_session=True, stdout=subprocess.DEVNULL,
                            stderr=subprocess.DEVNULL)
    try:
        proc.wait(timeout=delay_s)
    except subprocess.TimeoutExpired:
        os.killpg(proc.pid, signal.SIGKILL)
    return proc.wait()


def test_sigkill_at_random_moments_then_resume_is_identical(tmp_path: Path):
    toml = tmp_path / "c.toml"
    toml.write_text(TINY_TOML.replace("trials = 2", "trials = 4").replace("iterations = 10", "iterations = 40"))
    reference = tmp_path / "uninterrupted"
    start = time.monotonic()
    subprocess.run(_command(toml, reference), cwd=REPO, check=True, stdout=subprocess.DEVNULL, stderr=subprocess.PIPE)
    whole_s = time.monotonic() - start  # interpreter start + imports + 4 units + writes
    rng = np.random.default_rng(_SEED)
    delays = sorted(rng.uniform(0.35, 0.95, size=_KILLS) * whole_s)
    killed = 0
    for i, delay in enumerate(delays):
        out = tmp_path / f"killed{i}"
        code = _run_and_kill(_command(toml, out), delay)
        killed += code == -signal.SIGKILL
        if out.exists():
            _visible_files_are_whole(out)
        summary = run(tiny(**SLOWER), out)
        assert summary.complete and summary.errors == 0, f"kill at {delay:.2f} s"
        assert not list(out.rglob(".*.tmp")), f"kill at {delay:.2f} s left temporary files"
        assert_same_results(reference, out)
    assert killed >= 2, f"only {killed} of {_KILLS} runs were still going when killed (delays {delays}, whole {whole_s:.1f} s)"
