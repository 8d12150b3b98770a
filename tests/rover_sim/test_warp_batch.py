"""MuJoCo Warp's rover legs (`rover_sim.warp_batch.WarpLanes`, on Warp's CPU device) against CPU
MuJoCo's (`rover_sim.batch.Lanes`) on short Townsend legs, with the rounding floor of the same
legs (`rover_sim.compare.rounding_twin`) measured beside them: four rigid legs, and on regolith
the one of the same four that arrives in seconds (the other three stall or time out after 8-30
simulated seconds, which Warp's CPU device takes tens of minutes for; measured on all four, one
ended differently: a timeout on CPU MuJoCo arrived on Warp).

Slow (Warp's CPU device steps the rover tens of times slower than MuJoCo, and compiles its
kernels once, minutes, into Warp's cache) and skipped where ``mujoco_warp`` is not importable.
The floor comparison is a strict xfail: MuJoCo Warp computes in 32-bit floats with its own
contact and solver kernels, and its legs lie outside the floor (measured: rigid, 8 legs, energy
median 0.7 % and worst 2.1 % against the floor's 5e-12 and 1.3 %); it turns into a failure, to
be made a plain test, the day they agree within it. The gap is not one 32-bit rounding of the
model's numbers: that moves these legs by parts per billion
(`tests/rover_sim/test_rover_compare.py::test_one_32_bit_rounding_moves_short_smooth_legs_by_parts_per_billion`).
"""

from __future__ import annotations

from dataclasses import dataclass

import numpy as np
import pytest

pytest.importorskip("mujoco_warp")

from costal.movers.rover import RoverMover  # noqa: E402
from costal.surfaces import get_surface  # noqa: E402
from rover_sim.batch import Lanes  # noqa: E402
from rover_sim.compare import rounding_twin  # noqa: E402
from rover_sim.runs import JobResult  # noqa: E402
from rover_sim.warp_batch import WarpLanes  # noqa: E402

from .conftest import short_townsend_jobs  # noqa: E402

pytestmark = pytest.mark.slow
GROUNDS = ("rigid", "lunar-regolith")


@dataclass(frozen=True)
class Driven:
    cpu: list[JobResult]
    floor: list[JobResult]
    warp: list[JobResult]
    lanes: WarpLanes

    def error(self, other: list[JobResult], field: str) -> np.ndarray:
        """`(n,)` relative difference of each leg's `field` from CPU MuJoCo's."""
        ref = np.array([_value(r, field) for r in self.cpu])
        return np.abs(np.array([_value(r, field) for r in other]) - ref) / ref


def _value(result: JobResult, field: str) -> float:
    leg = result.legs[0]
    return leg.energy.electrical_J if field == "energy" else leg.path_length_m


@pytest.fixture(scope="module", params=GROUNDS)
def driven(request: pytest.FixtureRequest) -> Driven:
    """The legs driven on CPU MuJoCo, its rounding twin and Warp's CPU device."""
    surface = get_surface("townsend", ground=request.param)
    mover = RoverMover(surface)
    twin = RoverMover(surface, physics=rounding_twin(mover.physics)).world
    jobs = short_townsend_jobs(4, seed=0)
    if request.param != "rigid":
        jobs = jobs[3:]
    lanes = WarpLanes(mover.world, device="cpu")
    return Driven(cpu=Lanes(mover.world).run(jobs), floor=Lanes(twin).run(jobs), warp=lanes.run(jobs), lanes=lanes)


def test_warp_legs_end_as_cpu_mujocos_on_the_same_clock(driven: Driven) -> None:
    assert driven.lanes.device == "cpu"
    assert [r.legs[0].reason for r in driven.warp] == [r.legs[0].reason for r in driven.cpu] == ["arrived"] * len(driven.cpu)
    for warp, cpu in zip(driven.warp, driven.cpu):
        w, c = warp.legs[0], cpu.legs[0]
        # the clock runs in float64 on the host: a leg's samples fall on CPU MuJoCo's control ticks
        periods = min(len(w.times_s), len(c.times_s))
        assert np.array_equal(w.times_s[:periods], c.times_s[:periods])
        assert w.energy.electrical_J > 0 and np.isfinite(warp.state).all()
        assert (warp.soil is None) == (cpu.soil is None)


def test_each_soil_world_steps_with_its_legs_soil_settings(driven: Driven) -> None:
    ground = driven.lanes.world.ground
    if ground is None:
        pytest.skip("rigid ground has no soil settings")
    uploaded = driven.lanes.warp_model.dof_damping.numpy()[:, ground.tread_dofs]
    compiled = driven.lanes.world.model.dof_damping[ground.tread_dofs]
    assert uploaded.shape == (len(driven.cpu), 4)
    # the last period's slip-hinge damping of the leg (what SoilGround wrote), not the compiled value
    lane_model = driven.lanes._lanes[0][0].model
    assert np.allclose(uploaded[0], lane_model.dof_damping[ground.tread_dofs], rtol=1e-6)
    assert not np.allclose(uploaded[0], compiled)


def test_the_floor_is_measured_on_the_same_legs(driven: Driven) -> None:
    """The twin changes the legs (a floor of zero would make the comparison below empty)."""
    assert [r.legs[0].reason for r in driven.floor] == [r.legs[0].reason for r in driven.cpu]
    assert driven.error(driven.floor, "energy").max() > 0


@pytest.mark.xfail(strict=True, reason="MuJoCo Warp's float32 legs lie outside CPU MuJoCo's rounding floor")
@pytest.mark.parametrize("field", ["energy", "path"])
def test_warp_agrees_with_cpu_mujoco_within_the_rounding_floor(driven: Driven, field: str) -> None:
    warp, floor = driven.error(driven.warp, field), driven.error(driven.floor, field)
    assert np.median(warp) <= np.median(floor) and warp.max() <= floor.max()
