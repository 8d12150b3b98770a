"""Shared fixtures of the rover_sim tests: worlds on analytic terrains in metres (1 m per unit).

`make_world(elevation, physics)` builds a world with a `PHYSICS_PRESETS` entry (default
``fast``); the `physics` fixture runs a test once per preset.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import TYPE_CHECKING

import numpy as np
import pytest

from rover_sim.scale import WorldScale
from rover_sim.terrain import sample_terrain
from rover_sim.world import PHYSICS_PRESETS, RoverWorld, build_world, physics_preset

if TYPE_CHECKING:
    from rover_sim.runs import LegJob

METRES = WorldScale(horizontal_m=1.0, vertical_m=1.0)
BOUNDS = (-10.0, 10.0, -6.0, 6.0)  # the sample grid of the test terrains, metres
ElevationFn = Callable[[np.ndarray], np.ndarray]


def short_townsend_jobs(count: int, seed: int) -> list[LegJob]:
    """New rovers at random points of Townsend's middle, each with one 1-2 m leg (the short,
    smooth legs the Warp and 32-bit-rounding comparisons drive)."""
    from rover_sim.runs import LegJob

    rng = np.random.default_rng(seed)
    jobs = []
    for _ in range(count):
        start, heading = rng.uniform(-12.0, 12.0, 2), rng.uniform(-np.pi, np.pi)
        length, bearing = rng.uniform(1.0, 2.0), heading + rng.uniform(-1.2, 1.2)
        goal = start + length * np.array([np.cos(bearing), np.sin(bearing)])
        jobs.append(LegJob(goals_m=goal[None], spawn_xy_m=start, spawn_heading_rad=heading))
    return jobs


def flat(xy: np.ndarray) -> np.ndarray:
    return np.zeros(len(xy))


def ramp(angle_deg: float, foot_x_m: float = -100.0) -> ElevationFn:
    """A ramp rising along +x at `angle_deg`, flat below `foot_x_m`."""
    rise = math.tan(math.radians(angle_deg))
    return lambda xy: rise * np.maximum(xy[:, 0] - foot_x_m, 0.0)


def step(height_m: float, at_x_m: float) -> ElevationFn:
    """A wall of `height_m` across the field at `at_x_m` (a 3 cm tanh edge)."""
    return lambda xy: height_m / 2 * (1 + np.tanh((xy[:, 0] - at_x_m) / 0.03))


@pytest.fixture(scope="session")
def make_world() -> Callable[..., RoverWorld]:
    """Builds (and caches by elevation callable and preset) a world over `BOUNDS`."""
    cache: dict[tuple[ElevationFn, str], RoverWorld] = {}

    def make(elevation: ElevationFn, physics: str = "fast") -> RoverWorld:
        if (elevation, physics) not in cache:
            terrain = sample_terrain(elevation, BOUNDS, METRES)
            cache[elevation, physics] = build_world(terrain, physics=physics_preset(physics))
        return cache[elevation, physics]

    return make


@pytest.fixture(params=sorted(PHYSICS_PRESETS))
def physics(request: pytest.FixtureRequest) -> str:
    """Each physics preset name in turn."""
    return request.param


@pytest.fixture(scope="session")
def flat_world(make_world) -> RoverWorld:
    return make_world(flat)
