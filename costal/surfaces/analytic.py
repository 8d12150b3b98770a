"""Analytic surfaces: the paper's Parabola (Eq. 7) and Townsend (Eq. 8), and user callables.

Townsend follows the reference scripts, which square the cosine (Eq. 8 in the paper lost the
square): `y = -cos^2((x1 - 0.1) x2) - x1 sin(3 x1 + x2)`; its range on the 21 x 21 grid is 5.59,
the paper's normalising range. Grids: Parabola `[-1, 1]^2` with `dx = 0.1`, Townsend
`[-2.5, 2.5]^2` with `dx = 0.25` (21 x 21 each; the paper's text says 0.1 for Townsend, but its
Table II and the scripts use 0.25).
"""

from __future__ import annotations

from collections.abc import Callable

import numpy as np

from costal.errors import InputError
from costal.surfaces.base import Surface, square_grid
from costal._dist.rover_sim.scale import WorldScale

TargetFn = Callable[[np.ndarray, np.ndarray], np.ndarray]
"""`f(x1, x2) -> y`, vectorised over arrays of equal shape."""

# Default world scales keep most of each surface drivable for a ~1 m rover (slopes reported by
# `rover_sim.terrain`); see the rover_sim issue notes for the measured slope distributions.
PARABOLA_SCALE = WorldScale(horizontal_m=10.0, vertical_m=1.0)
TOWNSEND_SCALE = WorldScale(horizontal_m=6.0, vertical_m=0.5)


def parabola(x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """Eq. 7 without noise."""
    return x1**2 + x2**2


def townsend(x1: np.ndarray, x2: np.ndarray) -> np.ndarray:
    """Eq. 8 as the reference scripts compute it (cosine squared), without noise."""
    return -np.cos((x1 - 0.1) * x2) ** 2 - x1 * np.sin(3.0 * x1 + x2)


def surface_from_function(
    name: str,
    target: TargetFn,
    *,
    lo: float,
    hi: float,
    dx: float,
    elevation: TargetFn | None = None,
    normalising_range: float | None = None,
    noise_variance: float = 0.02,
    noise_kind: str = "uniform",
    world_scale: WorldScale | None = None,
    description: str = "",
) -> Surface:
    """Build a surface on the square grid `[lo, hi]^2` from vectorised callables.

    Args:
        name: surface name.
        target: `f(x1, x2)` true target field.
        lo, hi, dx: grid bounds and spacing, native units.
        elevation: traversal elevation `g(x1, x2)`; defaults to `target` (terrain mapping).
        normalising_range: NRMSE range; defaults to the target's range on the grid.
        noise_variance, noise_kind: observation noise (see `Surface`).
        world_scale: metres per unit; defaults to 1 m per unit both ways.
        description: one line for listings.

    Raises:
        InputError: if the callables do not return finite arrays of the grid's shape.
    """
    points, shape = square_grid(lo, hi, dx)
    truth = _evaluate(name, target, points)
    drive = elevation if elevation is not None else target

    def elevation_fn(xy: np.ndarray) -> np.ndarray:
        xy = np.asarray(xy, dtype=float)
        return np.asarray(drive(xy[:, 0], xy[:, 1]), dtype=float)

    _evaluate(name, drive, points)
    value_range = float(truth.max() - truth.min())
    return Surface(
        name=name,
        points=points,
        truth=truth,
        shape=shape,
        dx=dx,
        elevation=elevation_fn,
        normalising_range=normalising_range if normalising_range is not None else value_range,
        noise_variance=noise_variance,
        noise_kind=noise_kind,
        world_scale=world_scale or WorldScale(horizontal_m=1.0, vertical_m=1.0),
        units={"planar": "unit", "target": "unit", "elevation": "unit"},
        description=description,
    )


def _evaluate(name: str, fn: TargetFn, points: np.ndarray) -> np.ndarray:
    try:
        values = np.asarray(fn(points[:, 0], points[:, 1]), dtype=float)
    except Exception as exc:  # a user's callable: report what it did, with the surface name
        raise InputError(f"surface {name!r}: the callable raised {type(exc).__name__}: {exc}") from exc
    if values.shape != (points.shape[0],):
        raise InputError(
            f"surface {name!r}: the callable must return one value per point, shape "
            f"({points.shape[0]},), got {values.shape}; make it vectorised over numpy arrays"
        )
    if not np.all(np.isfinite(values)):
        raise InputError(f"surface {name!r}: the callable returned non-finite values on the grid")
    return values


def build_parabola(**options: object) -> Surface:
    """The paper's noisy Parabola: 21 x 21 on `[-1, 1]^2`, range 2.00."""
    return surface_from_function(
        "parabola",
        parabola,
        lo=-1.0,
        hi=1.0,
        dx=0.1,
        normalising_range=2.00,
        world_scale=PARABOLA_SCALE,
        description="y = x1^2 + x2^2 on [-1, 1]^2, 21 x 21 (Eq. 7)",
        **options,  # type: ignore[arg-type]
    )


def build_townsend(**options: object) -> Surface:
    """The paper's noisy Townsend: 21 x 21 on `[-2.5, 2.5]^2`, range 5.59."""
    return surface_from_function(
        "townsend",
        townsend,
        lo=-2.5,
        hi=2.5,
        dx=0.25,
        normalising_range=5.59,
        world_scale=TOWNSEND_SCALE,
        description="y = -cos^2((x1-0.1)x2) - x1 sin(3x1+x2) on [-2.5, 2.5]^2, 21 x 21 (Eq. 8)",
        **options,  # type: ignore[arg-type]
    )
