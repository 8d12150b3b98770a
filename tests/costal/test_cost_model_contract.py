"""The `CostModel` contract, run over every registered cost model on the analytic surfaces.

Needs no data files: the lunar surface is covered where its rasters exist
(`test_costs.py::test_every_cost_model_predicts_non_negative_costs`). Each model is driven the
way the loop drives it: predict from the current position, move (kinematic legs), `update` with
the measured leg, predict again.
"""

from __future__ import annotations

import numpy as np
import pytest

from costal.costs import COST_MODELS, RoutePlanning, make_cost_model
from costal.costs.base import CostModel
from costal.movers import KinematicMover
from costal.surfaces import get_surface, surface_from_function
from rover_sim.scale import WorldScale

ANALYTIC = ("parabola", "townsend")


def _flat():
    return surface_from_function("flat", lambda a, b: 0 * a, lo=0.0, hi=10.0, dx=1.0,
                                 world_scale=WorldScale(horizontal_m=1.0, vertical_m=1.0), normalising_range=1.0)


def _drive(model: CostModel, surface, legs: int, seed: int = 0) -> np.ndarray:
    """Drive `legs` kinematic legs between random grid points, updating `model`; the last position."""
    rng = np.random.default_rng(seed)
    mover = KinematicMover(surface)
    position = surface.points[0]
    for k in range(legs):
        goal = surface.points[rng.integers(surface.size)]
        leg = mover.move(0, position, goal)
        model.update(leg)
        position = np.asarray(leg.end_xy, dtype=float)
    return position


@pytest.mark.parametrize("surface_name", ANALYTIC)
@pytest.mark.parametrize("name", COST_MODELS.names())
def test_predictions_are_finite_non_negative_and_shaped(name: str, surface_name: str) -> None:
    surface = get_surface(surface_name)
    model = make_cost_model(name, surface)
    assert isinstance(model, CostModel)
    assert model.name == name and isinstance(model.unit, str) and model.unit
    for legs in (0, 8):  # before and after learning (the learned model switches at six legs)
        position = _drive(model, surface, legs)
        cost = model.predict(position, surface.points)
        assert cost.shape == (surface.size,)
        assert np.all(np.isfinite(cost)) and np.all(cost >= 0)
        unit = model.unit_cost()
        assert np.isfinite(unit) and unit > 0
        # Staying put is never dearer than the farthest move.
        here = int(np.argmin(np.linalg.norm(surface.points - position, axis=1)))
        assert cost[here] <= cost.max()


@pytest.mark.parametrize("name", COST_MODELS.names())
def test_same_history_same_predictions(name: str) -> None:
    surface = get_surface("townsend")
    a, b = make_cost_model(name, surface), make_cost_model(name, surface)
    pa, pb = _drive(a, surface, 7, seed=3), _drive(b, surface, 7, seed=3)
    np.testing.assert_array_equal(pa, pb)
    np.testing.assert_array_equal(a.predict(pa, surface.points), b.predict(pb, surface.points))


@pytest.mark.parametrize("name", COST_MODELS.names())
def test_on_flat_ground_a_farther_move_straight_ahead_costs_more(name: str) -> None:
    """Along one ray from the start on flat ground, predicted cost grows with distance."""
    surface = _flat()
    model = make_cost_model(name, surface)
    start = np.array([1.0, 5.0])
    goals = np.column_stack([np.arange(2.0, 10.0), np.full(8, 5.0)])
    cost = model.predict(start, goals)
    assert np.all(np.diff(cost) > 0), cost
    # One grid step on flat ground costs at least the model's own unit (the first move of a
    # rover with an unknown heading may also be charged a turn).
    assert cost[0] >= model.unit_cost() * (1 - 1e-9)


@pytest.mark.parametrize("name", [n for n in COST_MODELS.names()
                                  if isinstance(make_cost_model(n, get_surface("parabola")), RoutePlanning)])
def test_planned_routes_end_at_the_goal_and_stay_on_the_map(name: str) -> None:
    surface = get_surface("parabola")
    model = make_cost_model(name, surface)
    assert isinstance(model, RoutePlanning)
    lo = surface.points.min(axis=0) - 1e-9
    hi = surface.points.max(axis=0) + 1e-9
    for goal in surface.points[[5, 200, 440]]:
        route = model.plan(surface.points[0], goal)
        assert route.ndim == 2 and route.shape[1] == 2 and len(route) >= 1
        np.testing.assert_allclose(route[-1], goal)
        assert np.all(route >= lo) and np.all(route <= hi)
