"""The waypoint controller: pure-pursuit geometry, and waypoints reached on flat ground."""

from __future__ import annotations

import math

import numpy as np
import pytest

from rover_sim.controller import ControllerConfig, PurePursuit
from rover_sim.drive import drive_leg
from rover_sim.params import RoverParams
from rover_sim.route import Route
from rover_sim.spawn import spawn

from .conftest import flat, ramp


@pytest.fixture
def pilot() -> PurePursuit:
    return PurePursuit(ControllerConfig(), RoverParams())


def test_aligned_rover_drives_straight_at_cruise_speed(pilot: PurePursuit) -> None:
    command = pilot.command(np.zeros(2), 0.0, Route(np.array([[0.0, 0.0], [5.0, 0.0]])), turning=False)
    assert not command.turning and command.remaining_m == pytest.approx(5.0)
    assert command.speed_mps == pytest.approx(0.5) and command.yaw_rate_radps == pytest.approx(0.0)
    left, right = pilot.wheel_speeds(command)
    assert left == pytest.approx(right) == pytest.approx(0.5 / 0.165)


def test_large_heading_error_turns_in_place_with_hysteresis(pilot: PurePursuit) -> None:
    route = Route(np.array([[0.0, 0.0], [0.0, 5.0]]))  # 90 deg to the left
    command = pilot.command(np.zeros(2), 0.0, route, turning=False)
    assert command.turning and command.speed_mps == 0.0 and command.yaw_rate_radps > 0
    left, right = pilot.wheel_speeds(command)
    assert left == pytest.approx(-right) and right > 0
    # 0.3 rad off: too little to start a turn in place, enough to keep one going.
    yaw = math.pi / 2 - 0.3
    assert not pilot.command(np.zeros(2), yaw, route, turning=False).turning
    assert pilot.command(np.zeros(2), yaw, route, turning=True).turning


def test_final_approach_stays_straight(pilot: PurePursuit) -> None:
    """Near the goal the lookahead runs on past it, so the arc does not tighten."""
    command = pilot.command(np.array([4.9, 0.05]), 0.0, Route(np.array([[0.0, 0.0], [5.0, 0.0]])), turning=False)
    assert not command.turning
    assert abs(command.yaw_rate_radps / command.speed_mps) < 1.0 / ControllerConfig().min_turn_radius_m


def test_wheel_speeds_respect_the_limit(pilot: PurePursuit) -> None:
    command = pilot.command(np.zeros(2), 0.0, Route(np.array([[0.0, 0.0], [0.0, -5.0]])), turning=False)
    left, right = pilot.wheel_speeds(command)
    assert max(abs(left), abs(right)) <= RoverParams().max_wheel_speed_radps + 1e-12


@pytest.mark.parametrize("goal", [(6.0, 0.0), (3.0, 4.0), (-4.0, 1.0), (0.5, -5.0), (-3.0, -3.0)])
def test_waypoints_reached_on_flat_ground(make_world, physics: str, goal: tuple[float, float]) -> None:
    flat_world = make_world(flat, physics)
    data = flat_world.new_data()
    spawn(flat_world, data, np.zeros(2), 0.0)
    leg = drive_leg(flat_world, data, np.array(goal))
    tolerance = ControllerConfig().arrive_tolerance_m
    assert leg.ok and leg.reason == "arrived"
    assert leg.final_distance_m <= tolerance
    # Within its time limit, at a plausible speed, on a path not much longer than the line.
    assert leg.duration_s < 20.0 + 6.0 * np.hypot(*goal)
    assert leg.path_length_m < np.hypot(*goal) + 1.0
    assert np.all(np.diff(leg.times_s) > 0)


def test_consecutive_waypoints_continue_from_where_the_rover_stopped(make_world) -> None:
    world = make_world(ramp(8.0))
    data = world.new_data()
    spawn(world, data, np.array([-6.0, -3.0]), 0.0)
    previous_end = None
    for goal in ([-2.0, -3.0], [-2.0, 1.0], [3.0, 2.0], [-6.0, -3.0]):
        leg = drive_leg(world, data, np.array(goal))
        assert leg.ok, leg.reason
        if previous_end is not None:
            assert np.array_equal(leg.start_m, previous_end)
        previous_end = leg.end_m


def test_route_projection_moves_forward_and_runs_on_past_the_goal() -> None:
    route = Route(np.array([[0.0, 0.0], [4.0, 0.0], [4.0, 4.0], [0.5, 0.0001]]))  # doubles back near its start
    assert route.length == pytest.approx(4 + 4 + np.hypot(3.5, 4.0), rel=1e-4)
    assert route.project(2.0, 0.3) == (pytest.approx(2.0), False)
    assert route.project(4.2, 2.0) == (pytest.approx(6.0), False)
    # Back near the start, the projection continues along the route rather than jumping back.
    s, _ = route.project(0.6, 0.1)
    assert s > 12.0
    assert route.point_at(1.0) == pytest.approx((1.0, 0.0))
    last = route.points[-1] - route.points[-2]
    beyond = route.points[-1] + last / np.linalg.norm(last)
    assert route.point_at(route.length + 1.0) == pytest.approx(tuple(beyond))
    assert route.project(*(route.points[-1] + 0.5 * last / np.linalg.norm(last)))[1]  # passed the goal


def test_planned_route_is_followed(flat_world) -> None:
    data = flat_world.new_data()
    spawn(flat_world, data, np.zeros(2), 0.0)
    waypoints = np.array([[4.0, 0.0], [4.0, 4.0], [0.0, 4.0]])
    leg = drive_leg(flat_world, data, waypoints[-1], waypoints_m=waypoints)
    assert leg.ok, leg.reason
    # It went round by the corner (4, 4) instead of straight up the y axis.
    assert leg.path_length_m > 10.0
    assert np.min(np.hypot(*(leg.positions_m[:, :2] - [4.0, 4.0]).T)) < 0.6
    with pytest.raises(ValueError, match="must be the goal"):
        drive_leg(flat_world, data, np.array([1.0, 1.0]), waypoints_m=waypoints)
