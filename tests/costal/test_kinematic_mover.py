"""The kinematic mover's sampling of a leg: fine enough to follow the ground, bounded by the grid."""

from __future__ import annotations

import numpy as np

from costal.movers import MoveRequest, make_mover
from costal.movers.kinematic import MAX_SAMPLES_PER_STEP
from costal.surfaces import get_surface


def _leg_samples(surface_name: str, **options: object) -> tuple[int, float]:
    surface = get_surface(surface_name, **options)
    start, goal = surface.points[0], surface.points[-1]
    [leg] = make_mover("kinematic", surface).move_many([MoveRequest(0, start, goal)])
    assert leg.trajectory is not None
    return len(leg.trajectory), leg.path_length_m


def test_a_leg_is_sampled_every_sample_m_at_ordinary_scales() -> None:
    count, length = _leg_samples("parabola")  # the diagonal, 20 steps of 1 m each way
    assert count == int(np.ceil(20 * np.sqrt(2) / 0.25)) + 1 and length >= 20 * np.sqrt(2)


def test_a_huge_world_scale_is_sampled_at_most_so_often_per_grid_step() -> None:
    # 1e9 m per unit: 0.25 m samples would be 1e11 points per leg; the grid bounds them instead.
    count, length = _leg_samples("parabola", world_scale=1e9)
    assert count <= int(np.ceil(20 * np.sqrt(2) * MAX_SAMPLES_PER_STEP)) + 1
    assert np.isfinite(length) and length >= 2e9 * np.sqrt(2)
