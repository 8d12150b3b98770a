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


@pytest.mark.benchmark
def test_benchmark_profile_smoke(tmp_path: Path) -> None:
    out = tmp_path / "profile.json"
    cmd = [sys.executable, str(BENCH), "--profile", "--surfaces", "townsend", "--legs", "1", "--json", str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    row = json.loads(out.read_text())["profile"]["townsend"]
    assert row["steps"] > 0 and row["leg_cpu_us"] > 0
    shares = [row[f"{stage}_share"] for stage in ("collision", "make constraints", "constraint solve")]
    assert all(0 < share < 1 for share in shares) and sum(shares) < 1
    assert "of mj_step's time: collision" in done.stdout


def _benchmarks(monkeypatch: pytest.MonkeyPatch):
    """`bench_rover` and `rover_bounds`, imported as the scripts import each other (their folder on the path)."""
    import importlib

    monkeypatch.syspath_prepend(str(BENCH.parent))
    return importlib.import_module("bench_rover"), importlib.import_module("rover_bounds")


def test_the_bounds_plane_model_touches_each_wheel_where_the_heightfield_does(monkeypatch: pytest.MonkeyPatch) -> None:
    """`--bounds` times the wheels on planes laid on the heightfield triangle under each wheel:
    for a rover at rest, each wheel's plane contact is as deep as its deepest heightfield contact."""
    import mujoco
    import numpy as np

    from costal.movers.rover import RoverMover
    from costal.surfaces import get_surface
    from rover_sim.spawn import spawn
    from rover_sim.vehicle import WHEELS
    from rover_sim.world import build_world

    _, bench = _benchmarks(monkeypatch)
    surface = get_surface("townsend")
    world = RoverMover(surface).world
    planes = build_world(world.terrain, world.params, world.physics, world.environment, bench._ground_planes)
    mocap = [int(planes.model.body(f"ground_{w}").mocapid[0]) for w in WHEELS]
    geoms = [int(planes.model.geom(f"wheel_{w}").id) for w in WHEELS]
    rng = np.random.default_rng(1)
    for _ in range(4):
        data = world.new_data()
        spawn(world, data, world.terrain.centre_m + rng.uniform(-5, 5, size=2), float(rng.uniform(-3, 3)))
        other = planes.new_data()
        other.qpos[:] = data.qpos
        mujoco.mj_forward(planes.model, other)
        bench._place_planes(planes, other, mocap, geoms)
        mujoco.mj_forward(planes.model, other)
        for geom in geoms:
            deepest = min(c.dist for c in data.contact[: data.ncon] if geom in (c.geom1, c.geom2))
            on_plane = [c.dist for c in other.contact[: other.ncon] if geom in (c.geom1, c.geom2)]
            assert len(on_plane) == 1 and on_plane[0] == pytest.approx(deepest, abs=1e-6)
            assert -2e-3 < deepest < 0  # resting: a fraction of a millimetre deep


@pytest.mark.benchmark
def test_benchmark_bounds_smoke(tmp_path: Path) -> None:
    out = tmp_path / "bounds.json"
    cmd = [sys.executable, str(BENCH), "--bounds", "--surfaces", "townsend", "--legs", "1", "--json", str(out)]
    done = subprocess.run(cmd, capture_output=True, text=True, timeout=300, check=False)
    assert done.returncode == 0, done.stderr
    row = json.loads(out.read_text())["bounds"]["townsend"]
    models = ["reference", "fast", "fast, wheels on facet planes", "fast, no ground contact", "fast, no constraints"]
    assert all(row[name] > 0 for name in models) and row["steps"] > 100
    assert row["2x of reference legs"] == pytest.approx(row["reference legs, all costs"] / 2)
    assert "wheels on facet planes" in done.stdout


def test_the_bounds_replay_of_recorded_commands_is_the_leg_itself(monkeypatch: pytest.MonkeyPatch) -> None:
    """`--bounds` times models by replaying a fast leg's per-step commands: under ``fast`` the
    replay ends where the leg did, bit for bit, after as many steps."""
    import mujoco
    import numpy as np

    from costal.movers.rover import RoverMover
    from costal.surfaces import get_surface
    from rover_sim.drive import drive_leg
    from rover_sim.spawn import spawn

    rover, bench = _benchmarks(monkeypatch)
    surface = get_surface("townsend")
    mover = RoverMover(surface)
    world, drive = mover.world, mover.drive
    task = rover.leg_tasks(surface, 1, 0, 0)[0]
    commands = bench._leg_controls(world, task, drive)
    data = world.new_data()
    spawn(world, data, task.start_m, task.heading_rad, drive.spawn_settle_s)
    leg = drive_leg(world, data, task.goal_m, drive.controller, drive.limits)
    assert len(commands) == round(leg.duration_s / world.timestep_s) > 100
    replay = world.new_data()
    bench._spawn(world, replay, task, drive.spawn_settle_s, [], [], 10)
    for at in range(0, len(commands), 10):
        replay.ctrl[:] = commands[at]
        mujoco.mj_step(world.model, replay, nstep=min(10, len(commands) - at))
    np.testing.assert_array_equal(replay.qpos, data.qpos)
