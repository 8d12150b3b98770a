"""The soil evaluation over a leading axis of legs equals each leg's own `SoilGround.update`, bit for bit."""

from __future__ import annotations

import math

import mujoco
import numpy as np
import pytest

from rover_sim.drive import drive_leg
from rover_sim.environment import MOON
from rover_sim.ground import SoilGround
from rover_sim.ground_batch import LegInputs, read_legs, soil_settings
from rover_sim.scale import WorldScale
from rover_sim.spawn import spawn
from rover_sim.terrain import sample_terrain
from rover_sim.world import RoverWorld, build_world

_BOUNDS = (-8.0, 8.0, -8.0, 8.0)


def _bumpy(xy: np.ndarray) -> np.ndarray:
    """A 9 deg ramp along x with a 0.3 m swell: loads, slips and lateral speeds all vary."""
    return math.tan(math.radians(9.0)) * xy[:, 0] + 0.3 * np.sin(xy[:, 1] / 2.0) * np.cos(xy[:, 0] / 3.0)


@pytest.fixture(scope="module")
def world() -> RoverWorld:
    terrain = sample_terrain(_bumpy, _BOUNDS, WorldScale(horizontal_m=1.0, vertical_m=1.0))
    return build_world(terrain, environment=MOON)


def _record(world: RoverWorld, legs: list[tuple[tuple[float, float], float, tuple[float, float]]]):
    """Drive `legs` (start, heading, goal) and keep, at every control period, each leg's state
    inputs and what `SoilGround.update` set."""
    ground = world.ground
    assert isinstance(ground, SoilGround)
    seen: list[tuple[tuple, np.ndarray]] = []
    original = SoilGround.update

    def spy(self: SoilGround, model: mujoco.MjModel, data: mujoco.MjData) -> None:
        row = self.read(model, data)
        original(self, model, data)
        out = np.array([model.dof_damping[self.tread_dofs], data.qfrc_applied[self.tread_dofs],
                        model.tendon_frictionloss[self.tendons], model.geom_friction[self.tread_geoms, 0],
                        self.last_slip, self.last_sinkage])
        seen.append((row, out))

    SoilGround.update = spy  # type: ignore[method-assign]
    try:
        for start, heading, goal in legs:
            data = world.new_data()
            spawn(world, data, np.array(start), heading)
            drive_leg(world, data, np.array(goal))
    finally:
        SoilGround.update = original  # type: ignore[method-assign]
    return seen


def test_batch_equals_each_legs_update_bit_for_bit(world: RoverWorld) -> None:
    # An uphill leg, a turn in place followed by a downhill leg, and a diagonal across the swell.
    seen = _record(world, [((-6.0, 0.0), 0.0, (5.0, 0.0)), ((4.0, 1.0), 0.0, (-5.0, -2.0)),
                           ((-5.0, -5.0), 0.7, (5.0, 5.0))])
    assert len(seen) > 300
    rows = [r for r, _ in seen]
    inputs = LegInputs(qvel=np.array([r[0] for r in rows]), command=np.array([r[1] for r in rows]),
                       loads_N=np.array([r[2] for r in rows]), quat_wz=np.array([(r[3], r[4]) for r in rows]))
    batch = soil_settings(world.ground, inputs)  # type: ignore[arg-type]
    expected = np.array([out for _, out in seen])
    got = np.stack([batch.damping, batch.offset, batch.resistance_Nm, batch.friction, batch.slip, batch.sinkage_m],
                   axis=1)
    assert np.array_equal(got.view(np.int64), expected.view(np.int64))  # every bit, signed zeros included
    # The recorded periods span what the evaluation branches on: braking and driving wheels,
    # slips at the table's ends, skidding sideways while turning.
    slips = expected[:, 4]
    assert slips.min() < 0 < 0.3 < slips.max()
    assert (expected[:, 3] < world.ground._mu).any()  # type: ignore[union-attr]


def test_read_and_write_a_leg_row(world: RoverWorld) -> None:
    ground = world.ground
    assert isinstance(ground, SoilGround)
    datas = []
    for x in (-6.0, 2.0):
        data = world.new_data()
        spawn(world, data, np.array([x, 0.0]), 0.3)
        data.ctrl[world.drive] = [3.0, 3.0, 3.0, 3.0]
        datas.append(data)
    models = [world.model, world.model]
    inputs = read_legs(ground, models, datas)
    assert inputs.qvel.shape == (2, world.model.nv) and inputs.loads_N.shape == (2, 4)
    # A settled rover carries its lunar weight (50 kg x 1.62 m/s^2) on its four treads.
    np.testing.assert_allclose(inputs.loads_N.sum(axis=1), 50.0 * 1.62 * math.cos(math.radians(9.0)), rtol=0.1)
    batch = soil_settings(ground, inputs)
    batch.write(ground, 1, world.model, datas[1])
    written = (world.model.dof_damping[ground.tread_dofs].copy(), datas[1].qfrc_applied[ground.tread_dofs].copy())
    ground.update(world.model, datas[1])
    assert np.array_equal(written[0], world.model.dof_damping[ground.tread_dofs])
    assert np.array_equal(written[1], datas[1].qfrc_applied[ground.tread_dofs])
    with pytest.raises(ValueError, match="LegInputs.loads_N"):
        LegInputs(qvel=inputs.qvel, command=inputs.command, loads_N=np.zeros((3, 4)), quat_wz=inputs.quat_wz)


@pytest.mark.parametrize("indices", [[8, 10, 12, 14], [0, 1, 2, 3], [9, 11, 13, 15], [3, 7, 8, 9], [5], [4, 4, 4, 4],
                                     [14, 12, 10, 8], [2, 5, 8]])
def test_the_coupling_addresses_select_the_same_elements_as_slices(indices: list[int]) -> None:
    from rover_sim.ground import _as_slice

    values = np.arange(20.0) * 1.5
    at = _as_slice(np.array(indices))
    np.testing.assert_array_equal(values[at], values[np.array(indices)])
    evenly = len(indices) > 1 and indices[1] > indices[0] and len(set(np.diff(indices).tolist())) == 1
    assert isinstance(at, slice) == evenly
    written, expected = np.zeros(20), np.zeros(20)
    written[at], expected[np.array(indices)] = 7.0, 7.0
    np.testing.assert_array_equal(written, expected)


def test_the_vehicle_lays_its_coupling_addresses_out_evenly(world: RoverWorld) -> None:
    """The rover's hub and tread hinges alternate, so `SoilGround.write` sets slices, not gathers."""
    ground = world.ground
    assert isinstance(ground, SoilGround)
    assert all(isinstance(at, slice) for at in (ground._tread_at, ground._tendon_at, ground._geom_at))
