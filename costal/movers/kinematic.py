"""Kinematic mover: a straight line between points at a nominal speed, nothing can go wrong.

The path length is measured along the traversal surface: the straight planar segment is sampled
every `sample_m` metres and its 3-D polyline length summed, so climbing over a bump costs more
than the planar distance. Energy is not modelled here (NaN); the rover mover measures it.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from costal.errors import InputError
from costal.movers.base import Leg, SequentialMoves
from costal.surfaces.base import Surface


@dataclass(frozen=True, kw_only=True)
class KinematicConfig:
    """Args:
    speed_mps: nominal ground speed, metres per second.
    sample_m: spacing of the elevation samples along a leg, metres.
    """

    speed_mps: float = 0.5
    sample_m: float = 0.25

    def __post_init__(self) -> None:
        if not self.speed_mps > 0:
            raise InputError(f"kinematic speed_mps must be > 0, got {self.speed_mps}")
        if not self.sample_m > 0:
            raise InputError(f"kinematic sample_m must be > 0, got {self.sample_m}")


class KinematicMover(SequentialMoves):
    """Straight-line legs over `surface` (see module docstring)."""

    name = "kinematic"

    def __init__(self, surface: Surface, config: KinematicConfig | None = None) -> None:
        self.surface = surface
        self.config = config or KinematicConfig()

    def move(self, run_id: int, start_xy: np.ndarray, goal_xy: np.ndarray) -> Leg:
        scale = self.surface.world_scale
        start = np.asarray(start_xy, dtype=float)
        goal = np.asarray(goal_xy, dtype=float)
        planar_m = float(np.linalg.norm(scale.to_world_xy(goal - start)))
        count = max(2, int(np.ceil(planar_m / self.config.sample_m)) + 1)
        t = np.linspace(0.0, 1.0, count)
        xy = start + t[:, None] * (goal - start)
        world_xy = scale.to_world_xy(xy)
        z = scale.to_world_z(self.surface.elevation_at(xy))
        path = np.column_stack([world_xy, z])
        path_length_m = float(np.sum(np.linalg.norm(np.diff(path, axis=0), axis=1)))
        duration = path_length_m / self.config.speed_mps
        trajectory = np.column_stack([t * duration, path])
        return Leg(
            start_xy=start,
            goal_xy=goal,
            end_xy=goal.copy(),
            planar_m=planar_m,
            path_length_m=path_length_m,
            energy_J=float("nan"),
            duration_s=duration,
            trajectory=trajectory,
        )
