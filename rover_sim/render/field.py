"""Scalar fields on regular grids in world metres, and their resampling onto image pixels."""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np

from ..render.errors import RenderInputError


@dataclass(frozen=True, kw_only=True, eq=False)
class FieldMap:
    """A scalar field on a regular grid, world frame.

    Args:
        values: `(rows, cols)` field; row `i` lies at `y_m[i]`, column `j` at `x_m[j]`.
        x_m: `(cols,)` increasing column coordinates, metres.
        y_m: `(rows,)` increasing row coordinates, metres.
        label: what the field is, for legends (e.g. ``"target"``, ``"GP mean"``).
    """

    values: np.ndarray
    x_m: np.ndarray
    y_m: np.ndarray
    label: str = ""

    def __post_init__(self) -> None:
        values = np.asarray(self.values, dtype=float)
        x = np.asarray(self.x_m, dtype=float)
        y = np.asarray(self.y_m, dtype=float)
        if x.ndim != 1 or y.ndim != 1 or values.shape != (len(y), len(x)) or min(values.shape) < 2:
            raise RenderInputError(
                f"FieldMap.values must be (len(y_m), len(x_m)) with both >= 2, got {values.shape} "
                f"for {len(y)} rows and {len(x)} columns"
            )
        if not (np.all(np.diff(x) > 0) and np.all(np.diff(y) > 0)):
            raise RenderInputError("FieldMap.x_m and y_m must be strictly increasing")
        for name, array in (("values", values), ("x_m", x), ("y_m", y)):
            array.setflags(write=False)
            object.__setattr__(self, name, array)

    @classmethod
    def from_points(cls, points_m: np.ndarray, values: np.ndarray, label: str = "") -> FieldMap:
        """Build from scattered samples of a full regular grid, in any order.

        Args:
            points_m: `(N, 2)` world-frame grid points, metres.
            values: `(N,)` field at the points.
            label: see the class.

        Raises:
            RenderInputError: the points are not every node of one regular grid.
        """
        points = np.asarray(points_m, dtype=float)
        values = np.asarray(values, dtype=float)
        if points.ndim != 2 or points.shape[1] != 2 or values.shape != (len(points),):
            raise RenderInputError(f"points_m must be (N, 2) and values (N,), got {points.shape} and {values.shape}")
        xs = np.unique(np.round(points[:, 0], 9))
        ys = np.unique(np.round(points[:, 1], 9))
        if len(xs) * len(ys) != len(points):
            raise RenderInputError(
                f"{len(points)} points do not form a full {len(ys)} x {len(xs)} grid; pass FieldMap(values=, x_m=, y_m=)"
            )
        grid = np.full((len(ys), len(xs)), np.nan)
        grid[np.searchsorted(ys, np.round(points[:, 1], 9)), np.searchsorted(xs, np.round(points[:, 0], 9))] = values
        return cls(values=grid, x_m=xs, y_m=ys, label=label)

    @property
    def bounds_m(self) -> tuple[float, float, float, float]:
        """`(x_min, x_max, y_min, y_max)`, metres."""
        return float(self.x_m[0]), float(self.x_m[-1]), float(self.y_m[0]), float(self.y_m[-1])

    @property
    def value_range(self) -> tuple[float, float]:
        """`(min, max)` of the finite values."""
        finite = self.values[np.isfinite(self.values)]
        return (float(finite.min()), float(finite.max())) if finite.size else (0.0, 1.0)

    def resample(self, x_m: np.ndarray, y_m: np.ndarray) -> np.ndarray:
        """The field on the grid `y_m x x_m` (cubic spline, linear on small grids); NaN outside.

        Returns:
            `(len(y_m), len(x_m))` values.
        """
        from scipy.interpolate import RectBivariateSpline

        x_m = np.asarray(x_m, dtype=float)
        y_m = np.asarray(y_m, dtype=float)
        ky, kx = (min(3, n - 1) for n in self.values.shape)
        values = np.nan_to_num(self.values, nan=float(np.nanmean(self.values)))
        spline = RectBivariateSpline(self.y_m, self.x_m, values, kx=kx, ky=ky)
        out = spline(np.clip(y_m, self.y_m[0], self.y_m[-1]), np.clip(x_m, self.x_m[0], self.x_m[-1]))
        low, high = self.value_range
        out = np.clip(out, low, high)  # a cubic spline overshoots between nodes; the colours must not
        x0, x1, y0, y1 = self.bounds_m
        out[(y_m < y0) | (y_m > y1), :] = np.nan
        out[:, (x_m < x0) | (x_m > x1)] = np.nan
        return out
