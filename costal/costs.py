"""The `CostModel` seam: the predicted cost of candidate moves, before moving.

A cost model is created per run (it may learn from that run's legs), predicts the cost of
moving from the current position to each candidate, and is told about every measured leg.
Cost is kept apart from utility (cf. botorch `acquisition/cost_aware.py`): policies combine a
learner's prediction with whatever cost model they are given.

`unit_cost` is the cost of one grid step on flat ground, so that budgets can be stated in grid
steps whatever the cost's unit.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, Protocol, runtime_checkable

import numpy as np

from costal.movers.base import Leg
from costal.registry import Registry
from costal.surfaces.base import Surface


@runtime_checkable
class CostModel(Protocol):
    """Predicts the cost of moves on one surface for one run."""

    name: str
    unit: str

    def predict(self, start_xy: np.ndarray, candidates: np.ndarray) -> np.ndarray:
        """`(2,)` native start, `(m, 2)` native candidates -> `(m,)` predicted cost, >= 0."""
        ...

    def update(self, leg: Leg) -> None:
        """Learn from one measured leg."""
        ...

    def unit_cost(self) -> float:
        """Cost of one flat grid step (`dx`), in this model's unit."""
        ...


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


CostFactory = Callable[..., CostModel]
COST_MODELS: Registry[CostModel] = Registry("cost model")
COST_MODELS.register("euclidean", EuclideanCost, "planar straight-line distance (the paper)")


def make_cost_model(name: str, surface: Surface, **options: Any) -> CostModel:
    """A fresh cost model `name` for one run on `surface`."""
    return COST_MODELS.get(name).factory(surface, **options)
