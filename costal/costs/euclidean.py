"""Euclidean cost: planar straight-line distance in native units (the paper's action cost)."""

from __future__ import annotations

import numpy as np

from costal.movers.base import Leg
from costal.surfaces.base import Surface


class EuclideanCost:
    """Planar straight-line distance in native units (the paper's action cost)."""

    name = "euclidean"
    unit = "native planar units"

    def __init__(self, surface: Surface) -> None:
        self.dx = surface.dx

    def predict(self, start_xy: np.ndarray, candidates: np.ndarray) -> np.ndarray:
        return np.linalg.norm(np.asarray(candidates, dtype=float) - np.asarray(start_xy, dtype=float), axis=1)

    def update(self, leg: Leg) -> None:
        """Distance needs no learning."""

    def unit_cost(self) -> float:
        return self.dx
