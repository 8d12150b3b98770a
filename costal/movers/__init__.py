"""Movers registry: ``kinematic`` (straight lines) and ``rover`` (MuJoCo, see `costal.movers.rover`).

A mover factory takes the surface and keyword options and returns a `Mover` bound to it.
"""

from __future__ import annotations

from typing import Any

from costal.movers.base import DeclaresDrive, DriveConstants, Leg, MoveRequest, Mover, SequentialMoves, drive_constants
from costal.movers.kinematic import KinematicConfig, KinematicMover
from costal.registry import Registry
from costal.surfaces.base import Surface

MOVERS: Registry[Mover] = Registry("mover")


def _kinematic(surface: Surface, **options: Any) -> Mover:
    return KinematicMover(surface, KinematicConfig(**options))


def _rover(surface: Surface, **options: Any) -> Mover:
    # Imported on use: MuJoCo is loaded only by campaigns that drive the rover.
    from costal.movers.rover import RoverMover

    return RoverMover(surface, **options)


MOVERS.register("kinematic", _kinematic, "straight line at a nominal speed; path length over the surface")
MOVERS.register("rover", _rover, "4-wheel skid-steer rover in MuJoCo; measured path length and energy")


def make_mover(name: str, surface: Surface, **options: Any) -> Mover:
    """Build mover `name` bound to `surface`."""
    return MOVERS.get(name).factory(surface, **options)


__all__ = ["MOVERS", "DeclaresDrive", "DriveConstants", "KinematicConfig", "KinematicMover", "Leg", "MoveRequest", "Mover", "SequentialMoves", "drive_constants", "make_mover"]
