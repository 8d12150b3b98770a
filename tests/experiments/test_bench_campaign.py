"""Smoke run of `benchmarks/bench_campaign.py --quick`: every preset runs the campaign and the
side-by-side tables name them all."""

from __future__ import annotations

import re
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_campaign.py"


@pytest.mark.benchmark
@pytest.mark.slow
def test_bench_campaign_quick_compares_presets_side_by_side(tmp_path: Path) -> None:
    result = subprocess.run(
        [sys.executable, str(BENCH), "--quick", "--presets", "faithful", "fast", "--surfaces", "parabola", "townsend",
         "--out", str(tmp_path)],
        capture_output=True, text=True, timeout=600,
    )
    assert result.returncode == 0, result.stdout + result.stderr
    out = result.stdout
    assert "campaign: 2 surfaces x 8 policies x 1 trials, budget 10" in out
    assert re.search(r"faithful +[\d.]+ s  \(16 ok, 0 failed\)  \[fast backend, adam, float32, device: cpu\]", out)
    assert re.search(r"fast +[\d.]+ s  \(16 ok, 0 failed\)  \[fast backend, bfgs, float32, device: cpu\]", out)
    ratios = re.search(r"wall time ratios \(slowest / preset\): faithful ([\d.]+)x, fast ([\d.]+)x", out)
    assert ratios and min(float(ratios.group(1)), float(ratios.group(2))) == 1.0  # the slowest, against itself
    for metric in ("e_c", "e_n", "i_c", "d_c", "e_dc", "e_ic"):
        block = out.split(f"\n{metric} (mean over trials)\n")[1]
        header = block.splitlines()[0].split()
        assert header == ["faithful", "fast"]
    assert (tmp_path / "faithful" / "manifest.json").exists() or any((tmp_path / "faithful").iterdir())
