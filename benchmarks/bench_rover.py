"""Benchmark of the MuJoCo rover: real-time factor per surface and the wall time of a trial.

For each surface it builds the rover mover (terrain + model), reports the world scale and the
slope distribution, then drives one trial's worth of legs for one run: `--legs` legs between
random grid neighbours 1-3 grid steps apart (Chebyshev distance) plus `--long` legs to random grid
points at least half the grid width away, each leg starting where the previous one stopped.
It reports the real-time factor (simulated seconds per wall second, and per CPU second of this
process, which is robust to other load on the machine), legs that failed and why, and the
measured energy per metre of path. `--flat` adds straight driving on flat ground, and
`--parallel B` times a lockstep batch of B runs with `workers=1` against `workers=2`; `--physics`
picks the solver preset (`rover_sim.world.PHYSICS_PRESETS`, default ``fast``).

`--compare` drives one leg set per surface under the ``reference`` and the ``fast`` physics,
side by side (`rover_sim.compare`): `--legs` legs to random grid neighbours 1-3 steps away and
`--long` legs to far grid points, each from a fresh spawn at a random grid point with a random
heading, every leg driven under both presets in turn. It prints per surface and pooled the speed
ratio (CPU time per simulated second, reference over fast), the leg-by-leg energy agreement
(median, 95th percentile and worst relative difference of electrical energy) and the fraction
of legs with the same outcome. `--profile` drives `--legs` legs per surface under `--physics`
and prints MuJoCo's timers per physics step by stage (collision, constraint construction,
constraint solve) beside the leg's whole CPU time per step. `--compare` also drives every leg
in a third world, the reference's `rounding_twin` (its contact time constant changed by 1e-10),
and prints that world's agreement with the reference as the floor the fast preset's is judged
against: the legs are chaotic, so no change of the solver can agree better than a rounding
change does.

`--bounds` measures what bounds the speed of the rover physics. It drives `--legs` legs under
the fast preset, records their drive commands of every physics step (MuJoCo's control
callback), and replays them a control period at a time in each model, timing `mj_step` alone
(CPU time per physics step; each leg is driven and replayed in every model in turn): the
reference and fast presets, and three lighter models built from the fast one, each a lower
bound of what a cheaper contact could reach: the wheels touching, instead of the heightfield,
four planes placed every control period on the exact heightfield triangle under each wheel
(`rover_sim.world.surface_facets`; the cheapest contact MuJoCo offers, with the same solver work
per contact); no ground contact at all (gravity off, so only the wheels' rolling-resistance
friction rows remain); and no constraints at all. Beside them it prints the whole per-step CPU
time of the real legs (`drive_leg`: controller, recording and metering included) under both presets, and the per-step time a 2x speed-up of the reference would need.

    .venv/bin/python benchmarks/bench_rover.py            # full: 110 + 5 legs on each surface
    .venv/bin/python benchmarks/bench_rover.py --quick    # seconds: 12 + 1 legs on Townsend
    .venv/bin/python benchmarks/bench_rover.py --compare  # 3 x 115 legs, both presets
    .venv/bin/python benchmarks/bench_rover.py --compare --quick   # 6 legs on Townsend
    .venv/bin/python benchmarks/bench_rover.py --profile --legs 20  # MuJoCo's timers per stage
    .venv/bin/python benchmarks/bench_rover.py --bounds --legs 10   # what bounds the step's cost
"""

from __future__ import annotations

import argparse
import json
import math
import os
import sys
import time
from collections import Counter
from pathlib import Path

import mujoco
import numpy as np

from costal.errors import CostalError
from costal.movers import MoveRequest
from costal.movers.rover import RoverMover
from costal.surfaces import LUNAR_DIR_ENV, get_surface
from costal.surfaces.base import Surface
from rover_sim.compare import Agreement, LegTask, compare_worlds, rounding_twin
from rover_sim.drive import drive_leg
from rover_sim.runs import DriveConfig
from rover_sim.spawn import spawn
from rover_sim.vehicle import AXLE, WHEELS
from rover_sim.world import PHYSICS_PRESETS, TERRAIN, RoverWorld, build_world, surface_facets

REPO = Path(__file__).resolve().parents[1]
LUNAR_DIR = REPO / ".." / "shared" / "data" / "lunar"


def neighbour_goal(surface: Surface, at: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A grid point 1-3 grid steps from the grid point nearest `at` (Chebyshev), inside the grid."""
    here = surface.points[surface.nearest_index(at)]
    x0, x1, y0, y1 = surface.bounds
    while True:
        step = rng.integers(-3, 4, size=2)
        goal = here + step * surface.dx
        if 1 <= np.abs(step).max() <= 3 and x0 - 1e-9 <= goal[0] <= x1 + 1e-9 and y0 - 1e-9 <= goal[1] <= y1 + 1e-9:
            return goal


def far_goal(surface: Surface, at: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """A random grid point at least half the grid width from `at`."""
    far = surface.points[np.hypot(*(surface.points - at).T) >= surface.width / 2]
    return far[rng.integers(len(far))]


def trial(surface: Surface, legs: int, long_legs: int, seed: int, physics: str = "fast") -> dict:
    """Drive one run's trial of legs; returns timings and tallies."""
    build = time.perf_counter()
    mover = RoverMover(surface, physics=physics)
    build_s = time.perf_counter() - build
    rng = np.random.default_rng(seed)
    position = surface.points[rng.integers(surface.size)]
    kinds = ["neighbour"] * legs + ["long"] * long_legs
    sim_s = wall_s = cpu_s = 0.0
    reasons: Counter[str] = Counter()
    energy = path = mech = 0.0
    for kind in kinds:
        goal = neighbour_goal(surface, position, rng) if kind == "neighbour" else far_goal(surface, position, rng)
        wall, cpu = time.perf_counter(), time.process_time()
        leg = mover.move(0, position, goal)
        wall_s += time.perf_counter() - wall
        cpu_s += time.process_time() - cpu
        sim_s += leg.duration_s
        reasons[leg.reason] += 1
        energy += leg.energy_J
        mech += leg.energy_components["mechanical_positive_J"]
        path += leg.path_length_m
        position = leg.end_xy
    return {
        "surface": surface.name,
        "physics": physics,
        "scale": surface.world_scale.describe(),
        "terrain_cells": list(mover.world.terrain.heights_m.shape),
        "build_s": build_s,
        "slopes": mover.slopes().describe(),
        "legs": len(kinds),
        "reasons": dict(reasons),
        "sim_s": sim_s,
        "wall_s": wall_s,
        "cpu_s": cpu_s,
        "rtf_wall": sim_s / wall_s,
        "rtf_cpu": sim_s / cpu_s,
        "electrical_J_per_m": energy / path,
        "wheel_work_J_per_m": mech / path,
        "path_m": path,
    }


def flat_ground() -> dict:
    """Straight legs on flat ground: J per metre against C_rr m g."""
    from costal.surfaces import surface_from_function

    surface = surface_from_function(
        "flat", lambda x1, x2: x1, elevation=lambda x1, x2: 0 * x1, lo=-10.0, hi=10.0, dx=1.0
    )
    mover = RoverMover(surface)
    legs = [mover.move(run, np.array([-8.0, y]), np.array([8.0, y])) for run, y in enumerate((-4.0, 0.0, 4.0))]
    p, env = mover.params, surface.environment
    return {
        "wheel_work_J_per_m": float(np.mean([l.energy_components["mechanical_positive_J"] / l.planar_m for l in legs])),
        "electrical_J_per_m": float(np.mean([l.energy_J / l.planar_m for l in legs])),
        "crr_m_g": env.rolling_resistance_for(p) * p.total_mass_kg * env.gravity_mps2,
    }


def parallel(surface: Surface, runs: int, steps: int, seed: int) -> dict:
    """Wall time of lockstep batches of `runs` legs with 1 and 2 workers (the same legs).

    The first batch, which with 2 workers also starts the pool, is timed apart from the rest.
    """
    out: dict = {}
    for workers in (1, 2):
        rng = np.random.default_rng(seed)
        with RoverMover(surface, workers=workers) as mover:
            positions = [surface.points[rng.integers(surface.size)] for _ in range(runs)]
            times = []
            for _ in range(steps):
                goals = [neighbour_goal(surface, at, rng) for at in positions]
                requests = [MoveRequest(r, positions[r], goals[r]) for r in range(runs)]
                start = time.perf_counter()
                positions = [leg.end_xy for leg in mover.move_many(requests)]
                times.append(time.perf_counter() - start)
        out[f"workers_{workers}"] = {"first_batch_s": times[0], "other_batches_s": sum(times[1:])}
    out["speedup_after_start"] = out["workers_1"]["other_batches_s"] / out["workers_2"]["other_batches_s"]
    return out


def leg_tasks(surface: Surface, legs: int, long_legs: int, seed: int) -> list[LegTask]:
    """Independent legs: a random grid point, a random heading, a neighbour (or far) goal."""
    rng = np.random.default_rng(seed)
    scale = surface.world_scale
    tasks = []
    for kind in ["neighbour"] * legs + ["long"] * long_legs:
        start = surface.points[rng.integers(surface.size)]
        goal = neighbour_goal(surface, start, rng) if kind == "neighbour" else far_goal(surface, start, rng)
        heading = float(rng.uniform(-math.pi, math.pi))
        tasks.append(LegTask(start_m=scale.to_world_xy(start), heading_rad=heading, goal_m=scale.to_world_xy(goal)))
    return tasks


def compare(surface: Surface, legs: int, long_legs: int, seed: int) -> Agreement:
    """The leg set of `surface` driven under the reference, the fast and the floor physics."""
    reference = RoverMover(surface, physics="reference")
    fast = RoverMover(surface, physics="fast")
    floor = RoverMover(surface, physics=rounding_twin(reference.physics))
    tasks = leg_tasks(surface, legs, long_legs, seed)
    return compare_worlds(reference.world, fast.world, tasks, fast.drive, floor=floor.world)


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


def bounds(surface: Surface, legs: int, seed: int) -> dict:
    """CPU us per physics step of the presets and of lighter models (see module docstring).

    The `legs` legs are driven under ``fast``, their per-step drive commands recorded, and each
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
    for task in leg_tasks(surface, legs, 0, seed):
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


_STAGES = {
    "collision": mujoco.mjtTimer.mjTIMER_POS_COLLISION,
    "make constraints": mujoco.mjtTimer.mjTIMER_POS_MAKE,
    "constraint solve": mujoco.mjtTimer.mjTIMER_CONSTRAINT,
}


def profile(surface: Surface, legs: int, seed: int, physics: str) -> dict:
    """Where a step's time goes: MuJoCo's own timers over the `leg_tasks` legs of `surface`.

    The timers measure wall time inside `mj_step`, which other load on the machine inflates, so
    the stages are reported as shares of it; the leg's CPU time per step is measured apart.
    """
    mover = RoverMover(surface, physics=physics)
    world, drive = mover.world, mover.drive
    totals = dict.fromkeys(["step", *_STAGES], 0.0)
    steps = 0
    cpu = 0.0
    for task in leg_tasks(surface, legs, 0, seed):
        data = world.new_data()
        spawn(world, data, task.start_m, task.heading_rad, drive.spawn_settle_s)
        for timer in data.timer:
            timer.duration, timer.number = 0.0, 0
        start = time.process_time()
        drive_leg(world, data, task.goal_m, drive.controller, drive.limits)
        cpu += time.process_time() - start
        step = data.timer[int(mujoco.mjtTimer.mjTIMER_STEP)]
        steps += step.number
        totals["step"] += step.duration
        for name, timer in _STAGES.items():
            totals[name] += data.timer[int(timer)].duration
    row = {f"{name}_share": value / totals["step"] for name, value in totals.items() if name != "step"}
    row["leg_cpu_us"] = 1e6 * cpu / steps
    row["steps"] = steps
    return row


def _agreement_line(label: str, agreement: Agreement) -> str:
    row = agreement.summary()
    ref = Counter(o.reason for o in agreement.reference)
    new = Counter(o.reason for o in agreement.candidate)
    line = (
        f"{label:9s} {int(row['legs']):4d} legs | CPU per simulated s: reference "
        f"{row['reference_ms_per_sim_s']:.2f} ms, fast {row['candidate_ms_per_sim_s']:.2f} ms, "
        f"ratio x{row['speed_ratio']:.2f} | energy error: median {100 * row['energy_median']:.2f} %, "
        f"p95 {100 * row['energy_p95']:.2f} %, worst {100 * row['energy_worst']:.2f} % "
        f"| same outcome {100 * row['outcome_agreement']:.1f} % | reference {dict(ref)}, fast {dict(new)}"
    )
    if agreement.floor is not None:
        line += (
            f"\n{'':9s} floor (reference vs its rounding twin): energy error median "
            f"{100 * row['floor_energy_median']:.2f} %, p95 {100 * row['floor_energy_p95']:.2f} %, "
            f"worst {100 * row['floor_energy_worst']:.2f} % | same outcome {100 * row['floor_outcome_agreement']:.1f} %"
        )
    return line


def run_compare(names: list[str], legs: int, long_legs: int, seed: int) -> dict:
    """Print the side-by-side table; returns the per-surface and pooled summaries."""
    print(f"physics reference {PHYSICS_PRESETS['reference']}")
    print(f"physics fast      {PHYSICS_PRESETS['fast']}")
    results: dict = {}
    agreements = []
    for name in names:
        agreement = compare(get_surface(name), legs, long_legs, seed)
        agreements.append(agreement)
        results[name] = agreement.summary()
        print(_agreement_line(name, agreement), flush=True)
    pooled = Agreement(
        reference=tuple(o for a in agreements for o in a.reference),
        candidate=tuple(o for a in agreements for o in a.candidate),
        floor=tuple(o for a in agreements for o in a.floor or ()),
    )
    results["all"] = pooled.summary()
    print(_agreement_line("all", pooled))
    return results


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--quick", action="store_true", help="12 + 1 legs on Townsend only")
    parser.add_argument("--surfaces", nargs="+", default=None, help="default: parabola townsend lunar")
    parser.add_argument("--legs", type=int, default=110, help="neighbour legs per trial")
    parser.add_argument("--long", type=int, default=5, help="long legs per trial")
    parser.add_argument("--seed", type=int, default=0)
    parser.add_argument("--flat", action="store_true", help="also measure J/m on flat ground")
    parser.add_argument("--parallel", type=int, default=0, metavar="B", help="also time B runs with 1 vs 2 workers")
    parser.add_argument("--physics", choices=sorted(PHYSICS_PRESETS), default="fast", help="solver preset of a trial")
    mode = parser.add_mutually_exclusive_group()
    mode.add_argument("--compare", action="store_true", help="reference vs fast physics on the same legs")
    mode.add_argument("--profile", action="store_true", help="MuJoCo's timers per step, by pipeline stage")
    mode.add_argument("--bounds", action="store_true", help="per-step CPU of the presets and of lighter models")
    parser.add_argument("--json", type=Path, help="write the results here")
    args = parser.parse_args()
    os.environ.setdefault(LUNAR_DIR_ENV, str(LUNAR_DIR.resolve()))
    if args.quick:
        args.surfaces = args.surfaces or ["townsend"]
        args.legs, args.long = (6, 0) if args.compare else (12, 1)
    if args.legs < 0 or args.long < 0:
        parser.error("--legs and --long count legs: give whole numbers >= 0")
    if args.legs + args.long == 0 or (args.legs == 0 and (args.bounds or args.profile)):
        parser.error("nothing to drive: give --legs >= 1" + ("" if args.bounds or args.profile else " or --long >= 1"))
    names = args.surfaces or ["parabola", "townsend", "lunar"]
    if args.profile:
        profiled: dict[str, dict] = {}
        for name in names:
            row = profiled[name] = profile(get_surface(name), args.legs, args.seed, args.physics)
            stages = ", ".join(f"{stage} {100 * row[f'{stage}_share']:.0f} %" for stage in _STAGES)
            print(f"{name:9s} {args.physics} physics, {row['steps']} steps: {row['leg_cpu_us']:.1f} us CPU per "
                  f"step; of mj_step's time: {stages}")
        if args.json:
            args.json.write_text(json.dumps({"profile": profiled}, indent=2))
        return
    if args.bounds:
        bounded: dict[str, dict] = {}
        for name in names:
            row = bounded[name] = bounds(get_surface(name), args.legs, args.seed)
            print(f"{name}: CPU us per physics step over {args.legs} legs ({row['steps']} steps); "
                  "models replay the fast legs' commands, mj_step timed alone")
            for key, value in row.items():
                if key != "steps":
                    print(f"  {key:30s} {value:6.1f}")
        if args.json:
            args.json.write_text(json.dumps({"bounds": bounded}, indent=2))
        return
    if args.compare:
        results = {"compare": run_compare(names, args.legs, args.long, args.seed)}
        if args.json:
            args.json.write_text(json.dumps(results, indent=2))
        return
    results: dict = {"trials": []}
    for name in names:
        row = trial(get_surface(name), args.legs, args.long, args.seed, args.physics)
        results["trials"].append(row)
        print(
            f"{name:9s} {row['legs']} legs ({args.physics} physics): sim {row['sim_s']:.0f} s, "
            f"wall {row['wall_s']:.1f} s, "
            f"RTF {row['rtf_wall']:.0f}x wall / {row['rtf_cpu']:.0f}x CPU; {row['reasons']}; "
            f"{row['electrical_J_per_m']:.0f} J/m electrical, {row['wheel_work_J_per_m']:.0f} J/m wheel work; "
            f"build {row['build_s']:.2f} s, hfield {row['terrain_cells']}"
        )
        print(f"          terrain {row['slopes']}")
    if args.flat:
        results["flat"] = flat_ground()
        f = results["flat"]
        print(f"flat      {f['wheel_work_J_per_m']:.1f} J/m wheel work (C_rr m g = {f['crr_m_g']:.1f}), "
              f"{f['electrical_J_per_m']:.1f} J/m electrical")
    if args.parallel:
        results["parallel"] = p = parallel(get_surface("townsend"), args.parallel, 6, args.seed)
        one, two = p["workers_1"], p["workers_2"]
        print(f"parallel  {args.parallel} runs x 6 steps on townsend: first batch {one['first_batch_s']:.1f} s "
              f"(1 worker) / {two['first_batch_s']:.1f} s (2 workers, pool start included); next 5 batches "
              f"{one['other_batches_s']:.1f} s / {two['other_batches_s']:.1f} s (x{p['speedup_after_start']:.2f})")
    if args.json:
        args.json.write_text(json.dumps(results, indent=2))


if __name__ == "__main__":
    try:
        main()
    except CostalError as error:  # an unknown surface, missing lunar rasters: a message, not a traceback
        print(f"bench_rover.py: {error}", file=sys.stderr)
        raise SystemExit(2) from None
