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
time of the real legs (`drive_leg`: controller, recording and metering included) under both presets, and the per-step time a 2x speed-up of the reference would need. The models and the replay
live in `rover_bounds.py` beside this script.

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
from rover_sim.spawn import spawn
from rover_sim.world import PHYSICS_PRESETS
from rover_bounds import bounds  # this folder's module (a script's folder is on sys.path)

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
            surface = get_surface(name)
            row = bounded[name] = bounds(surface, leg_tasks(surface, args.legs, 0, args.seed))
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
