"""The `CostModel` seam: the predicted cost of candidate moves, before moving.

A cost model is created per run (it may learn from that run's legs), predicts the cost of
moving from the current position to each candidate, and is told about every measured leg.
Cost is kept apart from utility (cf. botorch `acquisition/cost_aware.py`): policies combine a
learner's prediction with whatever cost model they are given.

`unit_cost` is the cost of one grid step on flat ground, so that budgets can be stated in grid
steps whatever the cost's unit.
"""

from __future__ import annotations

from typing import Protocol, runtime_checkable

import numpy as np

from costal.movers.base import Leg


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


@runtime_checkable
class RoutePlanning(Protocol):
    """A cost model that also plans the route it priced; the mover drives its waypoints."""

    def plan(self, start_xy: np.ndarray, goal_xy: np.ndarray) -> np.ndarray:
        """`(k, 2)` native waypoints from (excluding) the start to the goal (last)."""
        ...
