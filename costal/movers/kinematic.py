"""Kinematic mover: straight lines between points at a nominal speed, nothing can go wrong.

A leg is the straight segment to the goal, or the polyline through planned waypoints. A goal or
waypoint off the surface's bounds is refused (`InputError` naming it), as the rover refuses one
off its terrain: the loop turns that into a failed run.

The path length is measured along the traversal surface: the straight planar segment is sampled
every `sample_m` metres (and at most `MAX_SAMPLES_PER_STEP` times per grid step, so a huge world
scale or a tiny `sample_m` cannot exhaust memory) and its 3-D polyline length summed, so climbing
over a bump costs more than the planar distance. Energy is not modelled here (NaN); the rover mover measures it.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from costal.errors import InputError
from costal.movers.base import Leg, MoverTraits, SequentialMoves
from costal.surfaces.base import Surface

MAX_SAMPLES_PER_STEP = 1024
"""Most elevation samples per grid step of a leg: finer than the grid resolves nothing (the lunar
window at its true scale, 250 m steps at 0.25 m, takes 1000)."""


@dataclass(frozen=True, kw_only=True)
class KinematicConfig:
    """Args:
    speed_mps: nominal ground speed, metres per second.
    sample_m: spacing of the elevation samples along a leg, metres.
    """

    speed_mps: float = 0.5
    sample_m: float = 0.25

    def __post_init__(self) -> None:
        for name in ("speed_mps", "sample_m"):
            value = getattr(self, name)
            if isinstance(value, bool) or not isinstance(value, (int, float)) or not (math.isfinite(value) and value > 0):
                raise InputError(f"kinematic {name} must be a finite number > 0, got {value!r}")


class KinematicMover(SequentialMoves):
    """Straight-line legs over `surface` (see module docstring)."""

    name = "kinematic"
    traits = MoverTraits(energy=False, trajectory=True, trajectory_frame="world_m", trajectory_z="ground",
                         physics=False, arrive_tolerance_m=None, climb_limit_deg=None, step_bytes=1_000)
    """No energy; ground-level trajectories in world metres; exact arrival, any slope. A stored step
    takes ~120 B of records + ~340 B of two-point trajectory (``step_bytes`` is about 2x that)."""

    def __init__(self, surface: Surface, config: KinematicConfig | None = None) -> None:
        self.surface = surface
        self.config = config or KinematicConfig()

    def move(self, slot: int, start_xy: np.ndarray, goal_xy: np.ndarray, waypoints: np.ndarray | None = None) -> Leg:
        scale = self.surface.world_scale
        start = np.asarray(start_xy, dtype=float)
        goal = np.asarray(goal_xy, dtype=float)
        corners = np.vstack([start, goal]) if waypoints is None else np.vstack([start, np.asarray(waypoints, dtype=float)])
        self._check_on_map(corners)
        xy = np.vstack([self._segment(a, b) for a, b in zip(corners[:-1], corners[1:])] + [corners[-1:]])
        world_xy = scale.to_world_xy(xy)
        z = scale.to_world_z(self.surface.elevation_at(xy))
        path = np.column_stack([world_xy, z])
        steps = np.linalg.norm(np.diff(path, axis=0), axis=1)
        path_length_m = float(np.sum(steps))
        time_s = np.concatenate([[0.0], np.cumsum(steps)]) / self.config.speed_mps
        trajectory = np.column_stack([time_s, path])
        return Leg(
            start_xy=start,
            goal_xy=goal,
            end_xy=corners[-1].copy(),
            planar_m=float(np.linalg.norm(scale.to_world_xy(corners[-1] - start))),
            path_length_m=path_length_m,
            energy_J=float("nan"),
            duration_s=float(time_s[-1]),
            trajectory=trajectory,
        )

    def _check_on_map(self, corners: np.ndarray) -> None:
        """Every corner of the leg is a finite point within the surface's bounds (native units)."""
        x0, x1, y0, y1 = self.surface.bounds
        slack = 1e-9 * max(x1 - x0, y1 - y0)  # rounding of grid coordinates, not a margin
        inside = (np.isfinite(corners).all(axis=1) & (corners[:, 0] >= x0 - slack) & (corners[:, 0] <= x1 + slack)
                  & (corners[:, 1] >= y0 - slack) & (corners[:, 1] <= y1 + slack))
        if corners.ndim != 2 or corners.shape[1] != 2 or not inside.all():
            bad = corners[~inside][0] if corners.ndim == 2 and corners.shape[1] == 2 else corners
            raise InputError(f"kinematic mover on {self.surface.name!r}: the point {np.round(bad, 4).tolist()} is off the "
                             f"surface (bounds {self.surface.bounds}); legs go between points of the surface")

    def _segment(self, a: np.ndarray, b: np.ndarray) -> np.ndarray:
        """Points from `a` (included) towards `b` (excluded) every `sample_m` metres or less, at most
        `MAX_SAMPLES_PER_STEP` per grid step."""
        length_m = float(np.linalg.norm(self.surface.world_scale.to_world_xy(b - a)))
        steps = float(np.linalg.norm(b - a)) / self.surface.dx
        count = max(1, int(min(np.ceil(length_m / self.config.sample_m), np.ceil(steps * MAX_SAMPLES_PER_STEP))))
        t = np.arange(count) / count
        return a + t[:, None] * (b - a)
