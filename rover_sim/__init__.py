"""rover_sim: a wheeled rover on MuJoCo heightfields that measures what each move costs.

Importing this package does not import MuJoCo; the simulator modules do, when used. The names
below are loaded on first access (PEP 562), so `from rover_sim import RoverParams` stays cheap.

Modules, one concept each: `scale` (native units -> metres), `terrain` (surface -> heightfield),
`slopes` (slope distribution), `params` (the rover's numbers), `vehicle` (the rover in MjSpec),
`world` (terrain + rover + scene compiled), `route` (the path a leg follows), `controller`
(pure pursuit), `energy` (meter),
`drive` (one leg, stuck detection), `spawn` (placing a rover), `runs` (state across legs),
`parallel` (process pool), `compare` (the same legs under two solver presets). `render` (off-screen rendering) is a separate subpackage.
"""

from __future__ import annotations

import importlib
from typing import Any

from rover_sim.scale import WorldScale

_LAZY = {
    "RoverParams": "rover_sim.params",
    "TerrainConfig": "rover_sim.terrain",
    "Terrain": "rover_sim.terrain",
    "sample_terrain": "rover_sim.terrain",
    "SlopeReport": "rover_sim.slopes",
    "slope_distribution": "rover_sim.slopes",
    "PhysicsConfig": "rover_sim.world",
    "PHYSICS_PRESETS": "rover_sim.world",
    "physics_preset": "rover_sim.world",
    "RoverWorld": "rover_sim.world",
    "build_world": "rover_sim.world",
    "ControllerConfig": "rover_sim.controller",
    "PurePursuit": "rover_sim.controller",
    "Route": "rover_sim.route",
    "EnergyReport": "rover_sim.energy",
    "ELECTRICAL_TERMS": "rover_sim.energy",
    "LegLimits": "rover_sim.drive",
    "LegResult": "rover_sim.drive",
    "SimulationDiverged": "rover_sim.drive",
    "drive_leg": "rover_sim.drive",
    "spawn": "rover_sim.spawn",
    "DriveConfig": "rover_sim.runs",
    "LegJob": "rover_sim.runs",
    "JobResult": "rover_sim.runs",
    "run_job": "rover_sim.runs",
    "LegPool": "rover_sim.parallel",
    "LegTask": "rover_sim.compare",
    "Agreement": "rover_sim.compare",
    "compare_worlds": "rover_sim.compare",
}

__all__ = ["WorldScale", *_LAZY]


def __getattr__(name: str) -> Any:
    module = _LAZY.get(name)
    if module is None:
        raise AttributeError(f"module 'rover_sim' has no attribute {name!r}")
    return getattr(importlib.import_module(module), name)
