"""Runs across legs: same inputs give the same trajectory bit for bit, wherever they run."""

from __future__ import annotations

import numpy as np
import pytest

from rover_sim.parallel import LegPool
from rover_sim.runs import DriveConfig, LegJob, run_job

from .conftest import ramp

GOALS = np.array([[3.0, 2.0], [-2.0, 3.0], [0.0, -2.0]])


def _same(a, b) -> bool:
    return (
        a.reason == b.reason
        and np.array_equal(a.positions_m, b.positions_m)
        and np.array_equal(a.times_s, b.times_s)
        and a.energy == b.energy
    )


def test_same_inputs_same_trajectory(make_world) -> None:
    world = make_world(ramp(6.0))
    job = LegJob(goals_m=GOALS, spawn_xy_m=np.array([-4.0, 0.0]))
    first = run_job(world, world.new_data(), job)
    second = run_job(world, world.new_data(), job)
    assert all(_same(a, b) for a, b in zip(first.legs, second.legs))
    assert np.array_equal(first.state, second.state)


def test_resuming_from_a_saved_state_is_bit_exact(make_world) -> None:
    """Stopping between legs (state saved, restored into another MjData) changes nothing."""
    world = make_world(ramp(6.0))
    whole = run_job(world, world.new_data(), LegJob(goals_m=GOALS, spawn_xy_m=np.array([-4.0, 0.0])))
    state = None
    pieces = []
    for goal in GOALS:
        job = LegJob(goals_m=goal[None], state=state, spawn_xy_m=np.array([-4.0, 0.0]))
        result = run_job(world, world.new_data(), job)
        pieces.append(result.legs[0])
        state = result.state
    assert all(_same(a, b) for a, b in zip(whole.legs, pieces))


@pytest.mark.multiprocess
def test_pool_workers_match_this_process(make_world) -> None:
    world = make_world(ramp(6.0))
    drive = DriveConfig()
    jobs = [LegJob(goals_m=GOALS[i:i + 2], spawn_xy_m=np.array([-4.0, -1.0 + i])) for i in range(3)]
    local = [run_job(world, world.new_data(), job, drive) for job in jobs]
    with LegPool(world.terrain, world.params, world.physics, workers=2) as pool:
        remote = pool.run(jobs, drive)
    for here, there in zip(local, remote):
        assert all(_same(a, b) for a, b in zip(here.legs, there.legs))
        assert np.array_equal(here.state, there.state)


def test_a_tilted_rover_is_rescued_before_its_next_leg(make_world) -> None:
    world = make_world(ramp(45.0, foot_x_m=1.0))
    first = run_job(world, world.new_data(), LegJob(goals_m=np.array([[6.0, 0.0]]), spawn_xy_m=np.array([-3.0, 0.0])))
    assert first.legs[0].reason == "tilt" and first.rescue_next
    again = LegJob(goals_m=np.array([[-3.0, 0.0]]), state=first.state, spawn_xy_m=np.zeros(2), rescue=True)
    second = run_job(world, world.new_data(), again)
    assert second.legs[0].ok, second.legs[0].reason
    # Respawned upright where it stood, then driven back.
    assert np.hypot(*(second.legs[0].start_m[:2] - first.legs[0].end_m[:2])) < 0.3
