"""Legs that cannot succeed end, with ok=False, a reason, and the rover where it really stopped."""

from __future__ import annotations

import numpy as np
import pytest

from rover_sim.drive import LegLimits, drive_leg
from rover_sim.spawn import spawn

from .conftest import ramp, step

LIMITS = LegLimits()


def _drive(world, start, goal, limits=LIMITS):
    data = world.new_data()
    spawn(world, data, np.array(start), 0.0)
    return drive_leg(world, data, np.array(goal), limits=limits)


@pytest.mark.parametrize(
    ("elevation", "reasons"),
    [
        (step(0.3, at_x_m=2.0), {"stuck"}),  # a kerb twice the wheel radius
        (step(1.2, at_x_m=2.0), {"stuck", "tilt"}),  # a wall: the front climbs it and the rover rears up
        (ramp(45.0, foot_x_m=1.0), {"stuck", "tilt"}),  # steeper than the friction angle (atan 0.8 = 39 deg)
    ],
)
def test_wall_or_too_steep_slope_ends_the_leg_within_its_time_limit(make_world, physics, elevation, reasons) -> None:
    world = make_world(elevation, physics)
    leg = _drive(world, (-3.0, 0.0), (6.0, 0.0))
    assert not leg.ok
    assert leg.reason in reasons
    assert leg.duration_s <= LIMITS.time_limit_s(9.0) + LIMITS.settle_s + 0.1
    assert leg.end_m[0] < 2.5  # it never got past the obstacle
    assert leg.final_distance_m > 3.0


def test_no_progress_is_detected_within_the_window(make_world) -> None:
    world = make_world(step(0.3, at_x_m=2.0))
    leg = _drive(world, (-3.0, 0.0), (6.0, 0.0))
    assert leg.reason == "stuck"
    # Driving to the kerb takes ~10 s; it then gives up after the progress window, long before the limit.
    assert leg.duration_s < 10.0 + LIMITS.progress_window_s + LIMITS.settle_s + 2.0


def test_time_limit(flat_world) -> None:
    limits = LegLimits(base_time_s=3.0, time_per_m_s=0.0)
    leg = _drive(flat_world, (-5.0, 0.0), (5.0, 0.0), limits)
    assert (leg.ok, leg.reason) == (False, "timeout")
    assert 3.0 <= leg.duration_s <= 3.0 + limits.settle_s + 0.1
    assert leg.planar_m == pytest.approx(leg.duration_s * 0.5, abs=0.8)  # it drove, then stopped


def test_leaving_the_map(flat_world) -> None:
    x1 = flat_world.terrain.extent_m[1]
    leg = _drive(flat_world, (x1 - 3.0, 0.0), (x1 + 5.0, 0.0))
    assert (leg.ok, leg.reason) == (False, "off_map")
    assert leg.end_m[0] > x1 - LIMITS.map_guard_m - 0.3


def test_failed_leg_reports_where_the_rover_stopped(make_world) -> None:
    world = make_world(step(0.3, at_x_m=2.0))
    data = world.new_data()
    spawn(world, data, np.array([-3.0, 0.0]), 0.0)
    leg = drive_leg(world, data, np.array([6.0, 0.0]))
    qpos = data.qpos[world.root_qpos]
    assert np.array_equal(leg.end_m, qpos[:3])
    assert np.linalg.norm(data.qvel[world.root_qvel][:3]) < 0.05  # braked to (near) rest
