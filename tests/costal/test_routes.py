"""Route planning on synthetic terrain with a known cheapest path."""

import numpy as np
import pytest

from costal.costs import RouteEnergyCost, TerrainEnergyCost
from costal.costs.routes import _OFFSETS
from costal.loop import LoopConfig, RunSpec, run_lockstep
from costal.movers import KinematicMover
from costal.surfaces import surface_from_function
from models import PAPER
from dataclasses import replace
from rover_sim.scale import WorldScale


def ridge_with_gap(a, b):
    """A 3 m ridge along x1 = 5 with a gap at x2 in [7, 9]."""
    ridge = 3.0 * np.exp(-((a - 5.0) ** 2) / 0.5)
    gap = np.exp(-((b - 8.0) ** 2) / 0.8)
    return ridge * (1.0 - gap)


def surface():
    return surface_from_function("ridge", ridge_with_gap, lo=0.0, hi=10.0, dx=0.5,
                                 world_scale=WorldScale(horizontal_m=1.0, vertical_m=1.0))


def test_sixteen_neighbours():
    assert len(_OFFSETS) == 16 and len(set(_OFFSETS)) == 16


def test_cheapest_route_goes_through_the_gap():
    s = surface()
    cost = RouteEnergyCost(s, refine=1)
    start, goal = np.array([2.0, 2.0]), np.array([8.0, 2.0])
    route = cost.plan(start, goal)
    crossing = route[np.argmin(np.abs(route[:, 0] - 5.0))]
    assert 6.5 <= crossing[1] <= 9.5  # crosses the ridge in the gap
    assert np.allclose(route[-1], goal)
    straight = TerrainEnergyCost(s).predict(start, goal[None])[0]
    planned = cost.predict(start, goal[None])[0]
    assert planned < 0.6 * straight  # detour is cheaper than climbing 3 m


def test_route_costs_match_the_sum_of_their_edges_on_flat_ground():
    flat = surface_from_function("flat", lambda a, b: 0 * a, lo=0.0, hi=4.0, dx=1.0, normalising_range=1.0,
                                 world_scale=WorldScale(horizontal_m=1.0, vertical_m=1.0))
    cost = RouteEnergyCost(flat, refine=1)
    unit = cost.unit_cost()
    predicted = cost.predict(np.array([0.0, 0.0]), np.array([[4.0, 0.0], [2.0, 1.0]]))
    assert predicted[0] == pytest.approx(4 * unit, rel=1e-6)
    assert predicted[1] == pytest.approx(np.hypot(2, 1) * unit, rel=1e-6)  # one knight move


def test_loop_drives_planned_routes():
    s = surface()
    config = LoopConfig(budget=3, fit=replace(PAPER, iterations=5))
    (result,) = run_lockstep(s, [RunSpec(policy="energy-normalized@route", trial=0)], seed=0,
                             mover=KinematicMover(s), config=config)
    assert result.ok
    al = result.records[result.records["phase"] == "al"]
    # a routed leg is never shorter than its straight planar distance
    assert np.all(al["leg_path_m"].to_numpy() >= al["leg_planar_m"].to_numpy() - 1e-9)


def test_the_grouped_graph_build_gives_the_per_node_edge_weights_bit_for_bit():
    """The planning graph groups edges by source with one sort; every weight equals a plain
    per-node estimate over that node's edges (in the order they were listed), bit for bit."""
    from costal.costs.routes import RoutePlanner

    s = surface()
    energy = TerrainEnergyCost(s)
    planner = RoutePlanner(s, energy, refine=2)
    graph = planner.graph.tocoo()
    assert graph.nnz > 16 * len(planner.nodes) * 0.8  # most nodes have all 16 neighbours
    for start in (0, 57, len(planner.nodes) // 2, len(planner.nodes) - 1):
        edges = graph.row == start
        ends = graph.col[edges]
        expected = np.maximum(energy.estimate(energy.profiles(planner.nodes[start], planner.nodes[ends], None)), 1e-9)
        np.testing.assert_array_equal(graph.data[edges], expected)


def test_a_refinement_beyond_the_planning_graph_limit_is_refused_with_what_fits():
    from costal.costs.routes import MAX_ROUTE_NODES
    from costal.errors import InputError

    s = surface()  # 21 x 21 grid points
    with pytest.raises(InputError, match=r"refine=100 makes a planning graph of 4,004,001 nodes on ridge's grid, more than "
                                         r"the 250,000 it plans over; use refine <= 24"):
        RouteEnergyCost(s, refine=100)
    with pytest.raises(InputError, match="use refine <= 24"):
        RouteEnergyCost(s, refine=25)  # 501 x 501 nodes: just over
    assert (20 * 24 + 1) ** 2 <= MAX_ROUTE_NODES < (20 * 25 + 1) ** 2  # 24 is the largest that fits
