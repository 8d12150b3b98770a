"""World scale: how a surface's native units map to simulator metres.

A surface lives in its own units (Parabola and Townsend are unitless, the lunar window is in
kilometres horizontally and metres vertically). The simulator lives in metres. `WorldScale` is
the one explicit, reported conversion between the two; nothing else in the project guesses it.

This module is dependency-free on purpose: `costal` surfaces carry a default `WorldScale`
without importing MuJoCo.
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np


@dataclass(frozen=True, kw_only=True)
class WorldScale:
    """Conversion from surface units to world metres.

    Args:
        horizontal_m: metres of world per native horizontal unit (applies to x1 and x2).
        vertical_m: metres of world per native elevation unit.
    """

    horizontal_m: float
    vertical_m: float

    def __post_init__(self) -> None:
        for name in ("horizontal_m", "vertical_m"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and np.isfinite(value) and value > 0):
                raise ValueError(
                    f"WorldScale.{name} must be a finite positive number of metres per unit, "
                    f"got {value!r}"
                )

    def to_world_xy(self, xy: np.ndarray) -> np.ndarray:
        """`(..., 2)` native planar coordinates -> world metres."""
        return np.asarray(xy, dtype=float) * self.horizontal_m

    def to_native_xy(self, xy_m: np.ndarray) -> np.ndarray:
        """`(..., 2)` world metres -> native planar coordinates."""
        return np.asarray(xy_m, dtype=float) / self.horizontal_m

    def to_world_z(self, z: np.ndarray) -> np.ndarray:
        """Native elevation -> world metres."""
        return np.asarray(z, dtype=float) * self.vertical_m

    def describe(self) -> str:
        return f"1 unit = {self.horizontal_m:g} m horizontal, 1 elevation unit = {self.vertical_m:g} m"
