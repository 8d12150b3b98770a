"""Route features of candidate moves, computed over the known traversal elevation.

For a move from the current pose to each candidate along a straight planar segment (or a
planned route), the features an energy model needs: 3-D path length, total ascent and descent,
and the heading change at the start of the move (skid-steer rovers turn in place first). The
per-segment positive work `max(0, C_rr m g ds + m g dz)` is accumulated by
`costal.costs.energy.TerrainEnergyCost.estimate` from `tractive_force_N` and `segment_m`
(rolling resistance is charged on the 3-D segment length, as the simulated wheels pay it):
climbing is paid, descent is not returned (no regeneration) and cannot pay for rolling beyond
what it supplies segment by segment.

All lengths are world metres through a `WorldScale` (the mover's; by default the surface's).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from costal.surfaces.base import Surface
from costal._dist.rover_sim.scale import WorldScale

SAMPLES_PER_MOVE = 24  # elevation samples along each candidate segment
FEATURE_NAMES = ("path_m", "ascent_m", "descent_m", "turn_rad")


@dataclass(frozen=True)
class RouteProfile:
    """Elevation profiles of `m` straight moves, world metres.

    Args:
        ds: `(m, k)` planar length of each of the `k` segments.
        dz: `(m, k)` elevation change of each segment.
        turn_rad: `(m,)` absolute heading change before the move, radians in `[0, pi]`.
    """

    ds: np.ndarray
    dz: np.ndarray
    turn_rad: np.ndarray

    @property
    def path_m(self) -> np.ndarray:
        return np.sum(np.hypot(self.ds, self.dz), axis=1)

    @property
    def ascent_m(self) -> np.ndarray:
        return np.sum(np.maximum(self.dz, 0.0), axis=1)

    @property
    def descent_m(self) -> np.ndarray:
        return np.sum(np.maximum(-self.dz, 0.0), axis=1)

    def features(self) -> np.ndarray:
        """`(m, 4)` columns `FEATURE_NAMES`."""
        return np.column_stack([self.path_m, self.ascent_m, self.descent_m, self.turn_rad])

    @property
    def segment_m(self) -> np.ndarray:
        """`(m, k)` 3-D length of each segment."""
        return np.hypot(self.ds, self.dz)

    def tractive_force_N(self, mass_kg: float, g: float, crr: float) -> np.ndarray:
        """`(m, k)` force the wheels must supply on each segment (negative: braking downhill)."""
        seg = self.segment_m
        with np.errstate(divide="ignore", invalid="ignore"):
            slope_sin = np.where(seg > 0, self.dz / np.where(seg > 0, seg, 1.0), 0.0)
        return mass_kg * g * (crr + slope_sin)


def straight_profiles(surface: Surface, start_xy: np.ndarray, candidates: np.ndarray, heading_rad: float | None,
                      scale: WorldScale | None = None) -> RouteProfile:
    """Profiles of straight moves from `(2,)` `start_xy` to each of `(m, 2)` `candidates` (native),
    in world metres through `scale` (None: the surface's default `WorldScale`)."""
    start = np.asarray(start_xy, dtype=float)
    goals = np.atleast_2d(np.asarray(candidates, dtype=float))
    t = np.linspace(0.0, 1.0, SAMPLES_PER_MOVE + 1)
    xy = start + t[None, :, None] * (goals - start)[:, None, :]  # (m, k+1, 2)
    z = surface.elevation_at(xy.reshape(-1, 2)).reshape(xy.shape[:2])
    scale = scale or surface.world_scale
    planar = np.linalg.norm(scale.to_world_xy(goals - start), axis=1)
    ds = np.repeat((planar / SAMPLES_PER_MOVE)[:, None], SAMPLES_PER_MOVE, axis=1)
    dz = np.diff(scale.to_world_z(z), axis=1)
    return RouteProfile(ds=ds, dz=dz, turn_rad=turn_angles(start, goals, heading_rad))


def turn_angles(start: np.ndarray, goals: np.ndarray, heading_rad: float | None) -> np.ndarray:
    """`(m,)` absolute heading change from `heading_rad` to the bearing of each goal (0 if unknown)."""
    if heading_rad is None:
        return np.zeros(len(goals))
    bearing = np.arctan2(goals[:, 1] - start[1], goals[:, 0] - start[0])
    return np.abs((bearing - heading_rad + np.pi) % (2 * np.pi) - np.pi)


def final_heading(trajectory: np.ndarray, min_step_m: float = 1e-3) -> float | None:
    """Final heading of a `(k, 4)` `(t, x, y, z)` or `(k, 5)` `(..., yaw)` trajectory, or None.

    The measured yaw wins; without it, the direction of the last motion.
    """
    if trajectory.ndim == 2 and trajectory.shape[0] >= 1 and trajectory.shape[1] >= 5:
        return float(trajectory[-1, 4])
    if trajectory.shape[0] < 2:
        return None
    xy = trajectory[:, 1:3]
    steps = np.diff(xy, axis=0)
    moving = np.flatnonzero(np.linalg.norm(steps, axis=1) > min_step_m)
    if moving.size == 0:
        return None
    dx, dy = steps[moving[-1]]
    return float(np.arctan2(dy, dx))
