"""Cost models registry: ``euclidean`` (the paper), ``terrain``, ``learned`` and ``route`` energy.

See `costal.costs.base` for the seam. A factory takes the surface and keyword options and
returns a fresh model for one run.
"""

from __future__ import annotations

from typing import Any

from costal.costs.base import CostModel, RoutePlanning
from costal.costs.energy import EnergyConstants, LearnedEnergyCost, TerrainEnergyCost
from costal.costs.euclidean import EuclideanCost
from costal.costs.routes import RouteEnergyCost, RoutePlanner
from costal.registry import Registry
from costal.surfaces.base import Surface

COST_MODELS: Registry[CostModel] = Registry("cost model")
COST_MODELS.register("euclidean", EuclideanCost, "planar straight-line distance (the paper)")
COST_MODELS.register("terrain", TerrainEnergyCost, "physics energy estimate over the known elevation, J")
COST_MODELS.register("learned", LearnedEnergyCost, "energy regressed on route features of measured legs, J")
COST_MODELS.register("route", RouteEnergyCost, "terrain energy along the cheapest planned route (driven as waypoints), J")


def make_cost_model(name: str, surface: Surface, **options: Any) -> CostModel:
    """A fresh cost model `name` for one run on `surface`."""
    return COST_MODELS.get(name).factory(surface, **options)


__all__ = [
    "COST_MODELS", "CostModel", "EnergyConstants", "EuclideanCost", "LearnedEnergyCost", "RouteEnergyCost",
    "RoutePlanner", "RoutePlanning", "TerrainEnergyCost", "make_cost_model",
]
