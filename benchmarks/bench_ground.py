"""Benchmark and validation of the deformable ground (`rover_sim.ground`) against its closed forms.

Prints, for the default rover's wheel (r = 0.165 m, b = 0.10 m):

1. drawbar pull against slip of one wheel (Wong-Reece, `rover_sim.wheel_soil`) at two loads (a
   quarter of the rover at lunar and at Earth gravity) on two soils (``lunar-regolith``,
   ``dry-sand``);
2. static sinkage against load: the model beside Bekker's closed form;
3. the rover driven in MuJoCo 15 m up uniform slopes (`rover_sim.ground_rig.climb`, lunar
   gravity) on every soil and on the rigid stand-in: how the leg ended, the measured mean slip
   beside the closed-form steady slip at the same load and drawbar pull (``-`` where the curve
   has no equilibrium: steeper than the soil lets it climb), the largest sinkage and the energy per
   metre (the README's table);
4. the cost: CPU seconds per simulated second of those legs on each soil against the same legs
   on the rigid ground under the same (``fast``) physics, side by side, and the ratio. Each leg is
   driven `--repeat` times, the grounds taking turns, and its least CPU time counts (the legs are
   deterministic, so the repeats differ only by what else the machine was doing; the least is
   the leg's own cost, as `timeit` takes it).

    .venv/bin/python benchmarks/bench_ground.py                  # slopes 0 5 10 15 20 25
    .venv/bin/python benchmarks/bench_ground.py --slopes 0 15    # fewer legs
    .venv/bin/python benchmarks/bench_ground.py --repeat 5       # a busy machine: more turns
"""

from __future__ import annotations

import argparse
import math

import numpy as np

from rover_sim.environment import MOON
from rover_sim.ground_rig import Climb, climb
from rover_sim.params import RoverParams
from rover_sim.soil import RIGID, SOILS
from rover_sim.wheel_soil import bekker_sinkage_m, steady_slip, wheel_soil


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("--slopes", type=float, nargs="+", default=[0.0, 5.0, 10.0, 15.0, 20.0, 25.0])
    parser.add_argument("--soils", nargs="+", default=list(SOILS))
    parser.add_argument("--repeat", type=int, default=3, help="drives of each leg; the least CPU time counts")
    args = parser.parse_args()
    if args.repeat < 1:
        parser.error("--repeat must be at least 1")
    p = RoverParams()
    r, b = p.wheel_radius_m, p.wheel_width_m
    loads = {"Moon": p.total_mass_kg * 1.62 / 4, "Earth": p.total_mass_kg * 9.81 / 4}
    slips = np.array([0.0, 0.05, 0.1, 0.2, 0.3, 0.5, 0.7, 0.9])
    print("1. drawbar pull / load against slip, one wheel (Wong-Reece)")
    print(f"{'soil':16s} {'load N':>7s} " + " ".join(f"s={s:<4g}" for s in slips))
    for soil_name in ("lunar-regolith", "dry-sand"):
        for place, load in loads.items():
            dp = wheel_soil(SOILS[soil_name], r, b, load, slips).drawbar_N / load
            print(f"{soil_name:16s} {load:7.1f} " + " ".join(f"{v:+.3f}" for v in dp))
    print("\n2. static sinkage against load, mm (model / Bekker closed form)")
    grid = np.array([10.0, 20.0, 50.0, 100.0, 200.0])
    print(f"{'soil':16s} " + " ".join(f"{w:>12g}N" for w in grid))
    for name, soil in SOILS.items():
        z = wheel_soil(soil, r, b, grid, 0.0).sinkage_m * 1e3
        z0 = bekker_sinkage_m(soil, r, b, grid) * 1e3
        print(f"{name:16s} " + " ".join(f"{a:6.1f}/{c:<6.1f}" for a, c in zip(z, z0)))
    print("\n3. the rover in MuJoCo up uniform slopes, lunar gravity (15 m legs)")
    print(f"{'ground':16s} {'slope':>5s} {'end':>8s} {'slip':>6s} {'closed':>6s} {'sink mm':>7s} {'J/m':>7s} {'cpu/sim':>8s}")
    cost: dict[str, list[float]] = {}
    grounds = [RIGID, *args.soils]
    legs: dict[tuple[str, float], Climb] = {}
    for _ in range(args.repeat):  # the grounds take turns, so a busy spell slows them alike
        for slope in args.slopes:
            for ground in grounds:
                c = climb(MOON.with_ground(ground), slope)
                best = legs.get((ground, slope))
                if best is not None and (best.reason, best.sim_s) != (c.reason, c.sim_s):
                    raise SystemExit(f"{ground} at {slope} deg drove differently on a repeat: the legs must be deterministic")
                if best is None or c.cpu_s < best.cpu_s:
                    legs[ground, slope] = c
    for ground in grounds:
        for slope in args.slopes:
            c = legs[ground, slope]
            closed = "-" if c.slip_closed is None or math.isnan(c.slip_closed) else f"{c.slip_closed:.3f}"
            if c.slip_closed is None:
                closed = "n/a"
            slip = "-" if math.isnan(c.slip) else f"{c.slip:.3f}"
            print(f"{ground:16s} {slope:5.0f} {c.reason:>8s} {slip:>6s} {closed:>6s} {c.sinkage_m * 1e3:7.1f} "
                  f"{c.energy_per_m:7.1f} {c.cpu_s / c.sim_s * 1e3:6.2f}ms")
            totals = cost.setdefault(ground, [0.0, 0.0])
            totals[0] += c.cpu_s
            totals[1] += c.sim_s
    print(f"\n4. cost: CPU ms per simulated second, same slopes, fast physics (least of {args.repeat} drives per leg)")
    rigid = cost[RIGID][0] / cost[RIGID][1]
    for ground, (cpu, sim) in cost.items():
        print(f"{ground:16s} {cpu / sim * 1e3:7.2f} ms   x{cpu / sim / rigid:.2f} of rigid")
    print("\nclosed-form steepest climbable slope (drawbar pull max = downslope weight), lunar gravity:")
    for name, soil in SOILS.items():
        angles = np.arange(0.0, 40.0, 0.25)
        theta = np.radians(angles)
        s = steady_slip(soil, r, b, loads["Moon"] * np.cos(theta), loads["Moon"] * np.sin(theta))
        print(f"{name:16s} {angles[np.isfinite(s)].max():.2f} deg")


if __name__ == "__main__":
    main()
