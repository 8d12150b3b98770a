"""Slope distribution of a terrain: how much of it a rover can drive.

The slope at a heightfield sample is `atan(|grad z|)` from central differences of the sampled
heights (one-sided at the field's edge), in degrees. The report covers the learner's sample grid
(the margin is excluded: nothing is measured there) and states the world scale it depends on,
because the vertical-to-horizontal ratio of the `WorldScale` is what sets every slope.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from .terrain import Terrain

PERCENTILES = (50.0, 90.0, 95.0, 99.0, 100.0)
THRESHOLDS_DEG = (10.0, 15.0, 20.0, 25.0, 30.0)


@dataclass(frozen=True, kw_only=True)
class SlopeReport:
    """Slope statistics over the sample grid.

    Args:
        percentiles_deg: slope at each of `PERCENTILES`, degrees.
        fraction_above: share of samples steeper than each of `THRESHOLDS_DEG`.
        relief_m: highest minus lowest elevation over the grid, metres.
        size_m: `(width, height)` of the grid, metres.
        scale_text: the world scale, as `WorldScale.describe()` writes it.
    """

    percentiles_deg: dict[float, float]
    fraction_above: dict[float, float]
    relief_m: float
    size_m: tuple[float, float]
    scale_text: str

    def describe(self) -> str:
        """One line: size, relief, slope percentiles and the steep fractions."""
        pct = ", ".join(f"p{p:g} {v:.1f}" for p, v in self.percentiles_deg.items())
        steep = ", ".join(f">{t:g} deg {100 * f:.0f}%" for t, f in self.fraction_above.items())
        return (
            f"{self.size_m[0]:.0f} m x {self.size_m[1]:.0f} m, relief {self.relief_m:.2f} m "
            f"({self.scale_text}); slope deg: {pct}; {steep}"
        )


def slope_field_deg(terrain: Terrain) -> np.ndarray:
    """`(ny, nx)` slope at every heightfield sample, degrees."""
    dz_dy, dz_dx = np.gradient(terrain.heights_m, terrain.cell_m)
    return np.degrees(np.arctan(np.hypot(dz_dx, dz_dy)))


def slope_distribution(terrain: Terrain) -> SlopeReport:
    """Slope statistics over the terrain's sample grid (margin excluded)."""
    x0, x1, y0, y1 = terrain.grid_bounds_m
    half = terrain.cell_m / 2
    cols = (terrain.x_m >= x0 - half) & (terrain.x_m <= x1 + half)
    rows = (terrain.y_m >= y0 - half) & (terrain.y_m <= y1 + half)
    slopes = slope_field_deg(terrain)[np.ix_(rows, cols)].ravel()
    heights = terrain.heights_m[np.ix_(rows, cols)]
    return SlopeReport(
        percentiles_deg={p: float(np.percentile(slopes, p)) for p in PERCENTILES},
        fraction_above={t: float(np.mean(slopes > t)) for t in THRESHOLDS_DEG},
        relief_m=float(heights.max() - heights.min()),
        size_m=(x1 - x0, y1 - y0),
        scale_text=terrain.scale.describe(),
    )
