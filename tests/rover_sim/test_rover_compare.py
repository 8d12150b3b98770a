"""The leg-by-leg comparison's floor world, and the terrain surface MuJoCo collides with."""

from __future__ import annotations

import dataclasses

import mujoco
import numpy as np
import pytest

from costal.movers.rover import RoverMover
from costal.surfaces import get_surface
from rover_sim.compare import ROUNDING_CHANGE, Agreement, LegOutcome, LegTask, compare_worlds, rounding_twin
from rover_sim.world import PHYSICS_PRESETS, TERRAIN, build_world, physics_preset, surface_facets

from .conftest import flat, ramp, short_townsend_jobs


@pytest.mark.parametrize("preset", sorted(PHYSICS_PRESETS))
def test_the_rounding_twin_changes_only_the_contact_time_constant_by_one_part_in_1e10(preset: str) -> None:
    physics = physics_preset(preset)
    twin = rounding_twin(physics)
    changed = {f.name for f in dataclasses.fields(physics) if getattr(physics, f.name) != getattr(twin, f.name)}
    assert changed == {"solref"}
    assert twin.solref[1] == physics.solref[1]
    assert twin.solref[0] / physics.solref[0] - 1 == pytest.approx(ROUNDING_CHANGE, rel=1e-3)


def test_a_rounding_change_leaves_a_straight_leg_on_flat_ground_as_it_was(make_world) -> None:
    """Straight driving on flat ground is not chaotic: the floor world agrees to 1e-6 there."""
    reference = make_world(flat, "reference")
    floor = build_world(reference.terrain, physics=rounding_twin(reference.physics))
    tasks = [LegTask(start_m=np.array([-6.0, y]), heading_rad=0.0, goal_m=np.array([6.0, y])) for y in (-2.0, 2.0)]
    agreement = compare_worlds(reference, reference, tasks, floor=floor)
    row = agreement.summary()
    assert [o.reason for o in agreement.reference] == ["arrived", "arrived"]
    assert row["energy_worst"] == 0.0  # the same world twice: bit for bit
    assert row["floor_energy_worst"] < 1e-6 and row["floor_outcome_agreement"] == 1.0
    assert all(o.energy_J > 100 for o in agreement.floor)  # 12 m of driving: hundreds of joules


def test_an_agreement_needs_as_many_floor_legs_as_reference_legs() -> None:
    leg = LegOutcome(energy_J=10.0, reason="arrived", duration_s=1.0, cpu_s=0.1)
    with pytest.raises(ValueError, match="same non-zero number of legs"):
        Agreement(reference=(leg, leg), candidate=(leg, leg), floor=(leg,))
    assert "floor_energy_median" not in Agreement(reference=(leg,), candidate=(leg,)).summary()


def _facet_worlds():
    yield "ramp 20 deg", None
    for name in ("parabola", "townsend", "lunar"):
        yield name, name


@pytest.mark.parametrize(("label", "surface"), list(_facet_worlds()), ids=[label for label, _ in _facet_worlds()])
def test_surface_facets_are_the_triangles_mujoco_collides_with(make_world, request: pytest.FixtureRequest,
                                                               label: str, surface: str | None) -> None:
    """Heights against MuJoCo's own ray cast onto the heightfield; normals against the slopes
    of neighbouring ray casts 10 um apart (the lunar case skips without the rasters)."""
    if surface == "lunar":
        request.getfixturevalue("lunar_dir")
    world = make_world(ramp(20.0, foot_x_m=-4.0)) if surface is None else RoverMover(get_surface(surface)).world
    model, data = world.model, world.new_data()
    mujoco.mj_forward(model, data)
    x0, x1, y0, y1 = world.terrain.extent_m
    rng = np.random.default_rng(3)
    xy = np.column_stack([rng.uniform(x0 + 0.01, x1 - 0.01, 300), rng.uniform(y0 + 0.01, y1 - 0.01, 300)])
    heights, normals = surface_facets(model, xy)
    top = float(world.terrain.heights_m.max()) + 10.0
    terrain = model.geom(TERRAIN).id
    hit = np.array([-1], dtype=np.int32)

    def ray(points: np.ndarray) -> np.ndarray:
        out = []
        for x, y in points:
            dist = mujoco.mj_ray(model, data, np.array([x, y, top]), np.array([0.0, 0.0, -1.0]), None, 1, -1, hit)
            assert hit[0] == terrain
            out.append(top - dist)
        return np.array(out)

    np.testing.assert_allclose(heights, ray(xy), rtol=0, atol=1e-9)
    assert np.allclose(np.linalg.norm(normals, axis=1), 1.0) and np.all(normals[:, 2] > 0)
    step = 1e-5
    slope_x = (ray(xy + [step, 0.0]) - ray(xy)) / step
    slope_y = (ray(xy + [0.0, step]) - ray(xy)) / step
    # A point 10 um from a triangle edge may step across it: nearly all agree to 1e-6.
    agree = (np.abs(slope_x + normals[:, 0] / normals[:, 2]) < 1e-6) & (np.abs(slope_y + normals[:, 1] / normals[:, 2]) < 1e-6)
    assert agree.mean() >= 0.97, agree.mean()


def test_build_world_edit_sees_the_finished_spec_and_a_visual_marker_changes_no_number(make_world) -> None:
    """`edit` gets the spec with terrain and rover in it; a non-colliding marker added there
    compiles into the world and leaves a leg's energy as it was."""
    plain = make_world(flat)
    seen: list[str] = []

    def add_marker(spec: mujoco.MjSpec) -> None:
        seen.extend(g.name for g in spec.geoms if g.name in (TERRAIN, "wheel_front_left"))
        body = spec.worldbody.add_body(name="goal_marker", pos=[6.0, 0.0, 0.5])
        body.add_geom(name="goal_marker", type=mujoco.mjtGeom.mjGEOM_SPHERE, size=[0.1, 0, 0],
                      contype=0, conaffinity=0, rgba=[1, 0, 0, 1])

    marked = build_world(plain.terrain, plain.params, plain.physics, plain.environment, edit=add_marker)
    assert sorted(seen) == [TERRAIN, "wheel_front_left"]
    assert marked.model.geom("goal_marker").type == mujoco.mjtGeom.mjGEOM_SPHERE
    task = [LegTask(start_m=np.array([-6.0, 0.0]), heading_rad=0.0, goal_m=np.array([6.0, 0.0]))]
    row = compare_worlds(plain, marked, task).summary()
    assert row["energy_worst"] == 0.0 and row["outcome_agreement"] == 1.0


def test_one_32_bit_rounding_moves_short_smooth_legs_by_parts_per_billion() -> None:
    """Short Townsend legs (the Warp test's set, `tests/rover_sim/test_warp_batch.py`) are smooth
    in the model's numbers: the contact time constant changed by 2^-24, one 32-bit rounding,
    moves their energy by a median of a few parts per billion (one of the eight, which slips on a
    facet edge, by tenths of a percent). So MuJoCo Warp's median 0.7 % on these legs is not the
    size of a 32-bit rounding of the model; it comes from how Warp computes them."""
    from rover_sim.batch import Lanes

    jobs = short_townsend_jobs(8, seed=0)
    surface = get_surface("townsend")
    mover = RoverMover(surface)
    twin = RoverMover(surface, physics=rounding_twin(mover.physics, relative=2.0 ** -24)).world
    energy = [np.array([r.legs[0].energy.electrical_J for r in Lanes(world).run(jobs)]) for world in (mover.world, twin)]
    change = np.abs(energy[1] - energy[0]) / energy[0]
    assert 0.0 < np.median(change) < 1e-7
    assert np.sum(change < 1e-6) >= 7
