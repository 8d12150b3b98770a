"""What bounds the rover's physics step: the lighter models `bench_rover.py --bounds` times.

The models are built from the fast preset with `rover_sim.world.build_world(edit=...)`: the
wheels on planes laid on the heightfield triangle under each wheel (`rover_sim.world.
surface_facets`; moved every control period), no ground contact, and no constraints. `bounds`
records the per-step drive commands of real fast legs and replays them in every model in turn,
timing `mj_step` alone (see `bench_rover.py`'s docstring for what the rows mean).
"""

from __future__ import annotations

import time

import mujoco
import numpy as np

from costal.movers.rover import RoverMover
from costal.surfaces.base import Surface
from rover_sim.compare import LegTask
from rover_sim.drive import drive_leg
from rover_sim.runs import DriveConfig
from rover_sim.spawn import spawn
from rover_sim.vehicle import AXLE, WHEELS
from rover_sim.world import TERRAIN, RoverWorld, build_world, surface_facets


def _ground_planes(spec: mujoco.MjSpec) -> None:
    """Each wheel collides with its own mocap plane instead of the heightfield (same contact
    parameters as the terrain's); `_place_planes` puts the planes on the terrain."""
    terrain = spec.geom(TERRAIN)
    for i, wheel in enumerate(WHEELS):
        bit = 1 << (2 + i)  # bits 0 and 1 are the terrain's and the rover's
        geom = spec.geom(f"wheel_{wheel}")
        geom.contype, geom.conaffinity = bit, 0
        # Parked far below the terrain until `_place_planes` moves them (`spawn` resets them here).
        body = spec.worldbody.add_body(name=f"ground_{wheel}", mocap=True, pos=[0.0, 0.0, -1e4])
        body.add_geom(name=f"ground_{wheel}", type=mujoco.mjtGeom.mjGEOM_PLANE, size=[1.0, 1.0, 1.0],
                      friction=terrain.friction, solref=terrain.solref, solimp=terrain.solimp,
                      priority=1, condim=3, contype=0, conaffinity=bit, group=5)


def _no_ground(spec: mujoco.MjSpec) -> None:
    """No ground contact and no gravity: the rover floats, its wheels turning."""
    spec.option.gravity = [0.0, 0.0, 0.0]
    terrain = spec.geom(TERRAIN)
    terrain.contype = terrain.conaffinity = 0


def _no_constraints(spec: mujoco.MjSpec) -> None:
    """`_no_ground`, and neither rolling-resistance friction nor the axle's roll limit."""
    _no_ground(spec)
    for wheel in WHEELS:
        spec.joint(f"wheel_{wheel}").frictionloss = 0.0
    spec.joint(AXLE).limited = mujoco.mjtLimited.mjLIMITED_FALSE


def _place_planes(world: RoverWorld, data: mujoco.MjData, mocap: list[int], geoms: list[int]) -> None:
    """Put each wheel's plane on the heightfield triangle its sphere touches: the triangle under
    the foot of the sphere on that triangle's plane (found by projecting twice)."""
    centres = data.geom_xpos[geoms]
    radius = world.params.wheel_radius_m
    _, normals = surface_facets(world.model, centres[:, :2])
    for _ in range(2):
        feet = centres[:, :2] - radius * normals[:, :2]
        heights, normals = surface_facets(world.model, feet)
    data.mocap_pos[mocap] = np.column_stack([feet, heights])
    quat = np.column_stack([1.0 + normals[:, 2], -normals[:, 1], normals[:, 0], np.zeros(len(normals))])
    data.mocap_quat[mocap] = quat / np.linalg.norm(quat, axis=1, keepdims=True)  # rotates +z onto the normal


def _leg_controls(world: RoverWorld, task: LegTask, drive: DriveConfig) -> np.ndarray:
    """`(steps, nu)` drive commands of every physics step of `task` driven in `world`.

    They are read by MuJoCo's control callback, which every physics step calls; `drive_leg`
    sets them once per control period.
    """
    commands: list[np.ndarray] = []
    data = world.new_data()
    spawn(world, data, task.start_m, task.heading_rad, drive.spawn_settle_s)
    mujoco.set_mjcb_control(lambda m, d: commands.append(d.ctrl.copy()))
    try:
        drive_leg(world, data, task.goal_m, drive.controller, drive.limits)
    finally:
        mujoco.set_mjcb_control(None)
    return np.array(commands)


def bounds(surface: Surface, tasks: list[LegTask]) -> dict:
    """CPU us per physics step of the presets and of lighter models (see module docstring).

    The `tasks` legs are driven under ``fast``, their per-step drive commands recorded, and each
    model replays those commands open loop (a control period at a time, as `drive_leg` steps),
    so every model is timed in the same regime of driving, turning in place and braking. Under
    ``fast`` the replay is the leg itself, bit for bit, so a leg's CPU time less the replay's is
    what the drive loop costs outside `mj_step`.
    """
    fast_mover = RoverMover(surface, physics="fast")
    reference_mover = RoverMover(surface, physics="reference")
    drive = fast_mover.drive
    base = fast_mover.world
    make = lambda edit: build_world(base.terrain, base.params, base.physics, base.environment, edit)  # noqa: E731
    worlds = {
        "reference": reference_mover.world,
        "fast": base,
        "fast, wheels on facet planes": make(_ground_planes),
        "fast, no ground contact": make(_no_ground),
        "fast, no constraints": make(_no_constraints),
    }
    substeps = int(round(1.0 / (drive.controller.control_hz * base.timestep_s)))
    row: dict = {}
    leg_cpu, leg_steps = {"reference": 0.0, "fast": 0.0}, {"reference": 0, "fast": 0}
    cpu, steps = dict.fromkeys(worlds, 0.0), 0
    # Each leg is driven and replayed in every model in turn, so drifts in load hit all alike.
    for task in tasks:
        commands = _leg_controls(base, task, drive)
        steps += len(commands)
        for name, mover in (("reference", reference_mover), ("fast", fast_mover)):
            seconds, leg_steps_now = _timed_leg(mover.world, task, drive)
            leg_cpu[name] += seconds
            leg_steps[name] += leg_steps_now
        for name, world in worlds.items():
            planes = name.endswith("planes")
            mocap = [int(world.model.body(f"ground_{w}").mocapid[0]) for w in WHEELS] if planes else []
            geoms = [int(world.model.geom(f"wheel_{w}").id) for w in WHEELS]
            data = world.new_data()
            _spawn(world, data, task, drive.spawn_settle_s, mocap, geoms, substeps)
            for at in range(0, len(commands), substeps):
                if planes:
                    _place_planes(world, data, mocap, geoms)
                data.ctrl[:] = commands[at]
                start = time.process_time()
                mujoco.mj_step(world.model, data, nstep=min(substeps, len(commands) - at))
                cpu[name] += time.process_time() - start
    row.update({name: 1e6 * seconds / steps for name, seconds in cpu.items()})
    for name in ("reference", "fast"):
        row[f"{name} legs, all costs"] = 1e6 * leg_cpu[name] / leg_steps[name]
    row["2x of reference legs"] = row["reference legs, all costs"] / 2
    row["fast legs, outside mj_step"] = row["fast legs, all costs"] - row["fast"]
    row["steps"] = steps
    return row


def _timed_leg(world: RoverWorld, task: LegTask, drive: DriveConfig) -> tuple[float, int]:
    """CPU seconds and physics steps of `task` driven in `world`."""
    data = world.new_data()
    spawn(world, data, task.start_m, task.heading_rad, drive.spawn_settle_s)
    start = time.process_time()
    leg = drive_leg(world, data, task.goal_m, drive.controller, drive.limits)
    return time.process_time() - start, int(round(leg.duration_s / world.timestep_s))


def _spawn(world: RoverWorld, data: mujoco.MjData, task: LegTask, settle_s: float, mocap: list[int],
           geoms: list[int], substeps: int) -> None:
    """`spawn`; in the facet-plane world the planes follow the wheels, every `substeps` physics
    steps, while the rover settles with its wheels free."""
    if not mocap:
        spawn(world, data, task.start_m, task.heading_rad, settle_s)
        return
    spawn(world, data, task.start_m, task.heading_rad, settle_s=0.0)  # placed just above the ground
    for _ in range(max(1, int(round(settle_s / (substeps * world.timestep_s))))):
        _place_planes(world, data, mocap, geoms)
        mujoco.mj_step(world.model, data, nstep=substeps)
