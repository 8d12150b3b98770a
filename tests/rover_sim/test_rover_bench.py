"""Smoke run of `benchmarks/bench_rover.py`: it runs, and reports what it promises."""

from __future__ import annotations

import json
import subprocess
import sys
from pathlib import Path

import pytest

BENCH = Path(__file__).resolve().parents[2] / "benchmarks" / "bench_rover.py"


@pytest.mark.benchmark
def test_benchmark_smoke(tmp_path: Path) -> None:
    out = tmp_path / "bench.json"
    cmd = [sys.executable, str(BENCH), "--surfaces", "townsend", "--legs", "3", "--long", "0", "--json", str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    row = json.loads(out.read_text())["trials"][0]
    assert row["surface"] == "townsend" and row["legs"] == 3
    assert row["rtf_cpu"] > 0 and row["sim_s"] > 0
    assert "slope deg: p50" in row["slopes"] and "1 unit = 6 m horizontal" in row["slopes"]
    assert "RTF" in done.stdout


@pytest.mark.benchmark
def test_benchmark_compare_smoke(tmp_path: Path) -> None:
    out = tmp_path / "compare.json"
    cmd = [sys.executable, str(BENCH), "--compare", "--quick", "--json", str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    rows = json.loads(out.read_text())["compare"]
    assert set(rows) == {"townsend", "all"} and rows["all"]["legs"] == 6
    for key in ("speed_ratio", "energy_median", "energy_p95", "energy_worst", "outcome_agreement"):
        assert rows["all"][key] >= 0
    assert "physics reference" in done.stdout and "physics fast" in done.stdout
    assert "ratio x" in done.stdout and "same outcome" in done.stdout
