"""Cost models: registry contract, physics of the terrain estimate, the learned model's fallback."""

import numpy as np
import pytest

from costal.costs import COST_MODELS, EnergyConstants, LearnedEnergyCost, TerrainEnergyCost, make_cost_model
from costal.costs.features import straight_profiles
from costal.errors import InputError
from costal.movers import KinematicMover, Leg
from costal.policies import make_policy
from costal.surfaces import get_surface, surface_from_function
from rover_sim.scale import WorldScale

SCALE = WorldScale(horizontal_m=1.0, vertical_m=1.0)


def flat():
    return surface_from_function("flat", lambda a, b: 0 * a, lo=0.0, hi=10.0, dx=1.0, world_scale=SCALE,
                                 normalising_range=1.0)


def ramp(grade=0.1):
    return surface_from_function("ramp", lambda a, b: grade * a, lo=0.0, hi=10.0, dx=1.0, world_scale=SCALE)


@pytest.mark.parametrize("name", COST_MODELS.names())
def test_every_cost_model_predicts_non_negative_costs(name, lunar_dir):
    for surface_name in ("parabola", "townsend", "lunar"):
        s = get_surface(surface_name)
        model = make_cost_model(name, s)
        cost = model.predict(s.points[0], s.points[1:50])
        assert cost.shape == (49,) and np.all(cost >= 0) and np.all(np.isfinite(cost))
        assert model.unit_cost() > 0


def test_unknown_cost_model_lists_options():
    with pytest.raises(InputError, match="unknown cost model 'fuel'; choose one of: euclidean, learned, route, terrain"):
        make_policy("normalized@fuel")


def test_terrain_flat_ground_is_rolling_resistance_over_efficiency():
    model = TerrainEnergyCost(flat())
    k = model.k
    cost = model.predict(np.array([0.0, 0.0]), np.array([[5.0, 0.0]]))[0]
    rolling = k.rolling_resistance * k.mass_kg * k.gravity * 5.0 / k.drivetrain_efficiency
    assert rolling < cost < rolling * 1.05  # copper losses are a few percent on the flat


def test_terrain_uphill_pays_mgh_downhill_pays_no_return():
    s = ramp(0.1)
    model = TerrainEnergyCost(s)
    k = model.k
    up, down = model.predict(np.array([0.0, 5.0]), np.array([[8.0, 5.0]]))[0], model.predict(np.array([8.0, 5.0]), np.array([[0.0, 5.0]]))[0]
    mgh = k.mass_kg * k.gravity * 0.8
    assert up > (mgh + k.rolling_resistance * k.mass_kg * k.gravity * 8.0) / k.drivetrain_efficiency
    assert down < up / 5  # a 10% grade more than pays for 5% rolling resistance downhill


def test_turning_costs_energy():
    s = flat()
    model = TerrainEnergyCost(s)
    goal = np.array([[5.0, 0.0]])
    straight = model.predict(np.zeros(2), goal)[0]
    model.heading = np.pi  # facing away
    assert model.predict(np.zeros(2), goal)[0] > straight


def test_learned_falls_back_then_learns_a_linear_energy_law():
    s = ramp(0.05)
    learned = LearnedEnergyCost(s, min_legs=6)
    terrain = TerrainEnergyCost(s)
    rng = np.random.default_rng(0)
    mover = KinematicMover(s)
    start = np.array([5.0, 5.0])
    targets = s.points[rng.choice(s.size, 30, replace=False)]
    truth = lambda prof: 20.0 + 30.0 * prof.path_m + 400.0 * prof.ascent_m
    for i, goal in enumerate(targets):
        if i < 5:
            assert not learned.fitted
            assert np.allclose(learned.predict(start, targets), terrain.predict(start, targets))
        leg = mover.move(0, start, goal)
        energy = float(truth(straight_profiles(s, start, goal[None], None))[0])
        learned.update(Leg(**{**leg.__dict__, "energy_J": energy}))
        terrain.update(leg)
        start = goal
    assert learned.fitted
    held_out = s.points[rng.choice(s.size, 20, replace=False)]
    prof = straight_profiles(s, start, held_out, learned.fallback.heading)
    assert np.allclose(learned.predict(start, held_out), truth(prof), rtol=0.02)
    assert learned.calibration_error() < 0.5


def test_learned_ignores_legs_without_measured_energy():
    s = flat()
    learned = LearnedEnergyCost(s, min_legs=2)
    mover = KinematicMover(s)
    for goal in s.points[:5]:
        learned.update(mover.move(0, np.array([5.0, 5.0]), goal))  # kinematic: energy is NaN
    assert not learned.fitted and np.isnan(learned.calibration_error())


def test_energy_policies_use_energy_cost_models():
    assert make_policy("energy-normalized").cost_model == "learned"
    assert make_policy("energy-constrained:3").cost_model == "learned"
    assert make_policy("energy-normalized@terrain").cost_model == "terrain"
    assert make_policy("cost-weighted:0.5@terrain").spec == "cost-weighted:0.5@terrain"
    with pytest.raises(InputError, match="energy budget B"):
        make_policy("energy-constrained")


def test_energy_constants_follow_the_rover():
    from rover_sim.params import RoverParams

    params = RoverParams(chassis_mass_kg=80.0)
    heavy = EnergyConstants.from_rover(params)
    assert heavy.mass_kg == pytest.approx(params.total_mass_kg)
