"""Physics presets: ``reference`` reproduces the earlier legs (to floating point's last bits), ``fast`` agrees with it."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

from costal.errors import InputError
from costal.movers.rover import RoverMover, rover_world
from costal.surfaces import get_surface
from rover_sim.compare import LegTask, compare_worlds
from rover_sim.world import PHYSICS_PRESETS, PhysicsConfig, physics_preset

# The first leg of a Townsend run, driven with the settings every rover result had before the
# fast preset existed (energy and duration recorded with that code): grid point (2.0, 1.75) to
# (2.25, 1.75). On one machine the leg is reproduced bit for bit; another x86-64 CPU (AVX-512)
# gives the same duration and samples and an energy 2.6e-14 apart, the last bits of floating
# point, so values are held to 1e-12 relative (a change of physics moves them by far more). The
# trajectory's last row and column sums (t, x, y, z, yaw) were recorded on the second machine.
_REFERENCE_LEG = {
    "start": (2.0, 1.75),
    "goal": (2.25, 1.75),
    "energy_J": 332.38948481037835,
    "duration_s": 3.899999999999917,
    "samples": 79,
    "last_row": (3.899999999999917, 13.32110561186924, 10.41218047979584, -1.0570364048780583, -0.03310900657247886),
    "column_sums": (154.04999999999671, 1010.5233609031118, 825.4676875530637, -92.22756376124104, -2.2020326456006396),
}
_SAME_MACHINE_BITS = 1e-12  # relative: floating point's last bits across CPUs
_SOLVER_FIELDS = {"tolerance", "ls_tolerance", "jacobian", "islands"}  # all a preset may change


def test_presets_share_the_contact_model_and_differ_only_in_solver_precision() -> None:
    assert set(PHYSICS_PRESETS) == {"reference", "fast"}
    assert PhysicsConfig() == physics_preset("fast")
    reference, fast = physics_preset("reference"), physics_preset("fast")
    differ = {f.name for f in dataclasses.fields(PhysicsConfig) if getattr(reference, f.name) != getattr(fast, f.name)}
    assert differ == _SOLVER_FIELDS
    assert (reference.tolerance, reference.ls_tolerance, reference.jacobian) == (1e-8, 0.01, "auto")
    assert reference.islands and not fast.islands


def test_island_discovery_changes_no_number() -> None:
    """The rover is one island: turning MuJoCo's island discovery off (``fast``) must leave every
    step bit for bit as it was with it on, on legs with turns in place and climbs."""
    surface = get_surface("townsend")
    with_islands = RoverMover(surface, physics={"preset": "fast", "islands": True})
    without = RoverMover(surface, physics="fast")
    assert without.world.model.opt.disableflags != with_islands.world.model.opt.disableflags
    for slot, (start, goal) in enumerate((((2.0, 1.75), (2.25, 1.75)), ((1.0, -1.0), (0.5, -1.5)))):
        legs = [mover.move(slot, np.array(start), np.array(goal)) for mover in (with_islands, without)]
        assert legs[0].energy_J == legs[1].energy_J and legs[0].duration_s == legs[1].duration_s
        assert np.array_equal(legs[0].trajectory, legs[1].trajectory)


def test_unknown_preset_names_the_choices() -> None:
    with pytest.raises(ValueError, match="unknown physics preset 'exact'; choose one of: reference, fast"):
        physics_preset("exact")
    surface = get_surface("parabola")
    with pytest.raises(InputError, match="option physics='exact': unknown physics preset"):
        RoverMover(surface, physics="exact")
    with pytest.raises(InputError, match="option physics=.*unexpected keyword argument 'cone'"):
        RoverMover(surface, physics={"preset": "reference", "cone": "pyramidal"})


def test_physics_option_as_a_name_or_a_mapping_over_a_preset() -> None:
    surface = get_surface("parabola")
    assert RoverMover(surface).physics == physics_preset("fast")
    assert RoverMover(surface, physics="reference").physics == physics_preset("reference")
    mapped = RoverMover(surface, physics={"preset": "reference", "solref": [0.012, 1.0]}).physics
    assert mapped == dataclasses.replace(physics_preset("reference"), solref=(0.012, 1.0))
    assert RoverMover(surface, physics="reference").world is not RoverMover(surface).world
    # Renders of stored runs build the world from the campaign's options the same way.
    assert rover_world(surface, {"physics": "reference"}) is RoverMover(surface, physics="reference").world
    assert rover_world(surface, {"physics": {"preset": "fast", "islands": True}}).physics.islands


def test_reference_reproduces_the_previous_leg() -> None:
    leg = RoverMover(get_surface("townsend"), physics="reference").move(
        0, np.array(_REFERENCE_LEG["start"]), np.array(_REFERENCE_LEG["goal"])
    )
    assert leg.reason == "arrived"
    assert leg.energy_J == pytest.approx(_REFERENCE_LEG["energy_J"], rel=_SAME_MACHINE_BITS, abs=0)
    assert leg.duration_s == pytest.approx(_REFERENCE_LEG["duration_s"], rel=_SAME_MACHINE_BITS, abs=0)
    trajectory = np.asarray(leg.trajectory)
    assert len(trajectory) == _REFERENCE_LEG["samples"]
    np.testing.assert_allclose(trajectory[-1], _REFERENCE_LEG["last_row"], rtol=_SAME_MACHINE_BITS, atol=1e-12)
    np.testing.assert_allclose(trajectory.sum(axis=0), _REFERENCE_LEG["column_sums"], rtol=_SAME_MACHINE_BITS, atol=1e-12)


def test_fast_agrees_with_reference_leg_by_leg() -> None:
    """Eight Townsend legs from random grid points and headings to grid points 1-3 steps away.

    The full check (>= 300 legs on three surfaces, median <= 2 %, p95 <= 5 %) is
    `benchmarks/bench_rover.py --compare`; single legs with turns in place differ by a few
    per cent between any two solver precisions (1e-8 against 1e-10 included), so on eight legs
    the worst is held to 10 %.
    """
    surface = get_surface("townsend")
    reference = RoverMover(surface, physics="reference")
    fast = RoverMover(surface, physics="fast")
    rng = np.random.default_rng(7)
    tasks = []
    for _ in range(8):
        start = surface.points[rng.integers(surface.size)]
        step = rng.choice([-3, -2, -1, 1, 2, 3], size=2)
        x0, x1, y0, y1 = surface.bounds
        goal = np.clip(start + step * surface.dx, [x0, y0], [x1, y1])
        heading = float(rng.uniform(-math.pi, math.pi))
        to_world = surface.world_scale.to_world_xy
        tasks.append(LegTask(start_m=to_world(start), heading_rad=heading, goal_m=to_world(goal)))
    agreement = compare_worlds(reference.world, fast.world, tasks, fast.drive)
    summary = agreement.summary()
    reasons = [(r.reason, c.reason) for r, c in zip(agreement.reference, agreement.candidate)]
    assert agreement.outcome_agreement == 1.0, reasons
    assert summary["energy_median"] <= 0.02, agreement.energy_error
    assert summary["energy_worst"] <= 0.10, agreement.energy_error
