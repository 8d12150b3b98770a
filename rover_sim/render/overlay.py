"""Geoms drawn into a scene on top of the model: trajectory capsules, markers and the rover.

A traversal video adds thousands of trajectory segments, and a Python call per segment per frame
would cost more than the rendering. `Layers` therefore keeps a scene in three layers: the
model's own geoms (written once by `mjv_updateScene`), an append-only record (trail segments and
sample markers, which only accumulate as time runs forward) and a per-frame tail (the rover, the
segment still being driven). Each frame only writes what is new; the camera is moved with
`mjv_updateCamera`, which leaves the geoms alone.
"""

from __future__ import annotations

import mujoco
import numpy as np

from ..render.errors import RenderError
from ..world import CHASSIS

_IDENTITY = np.eye(3).ravel()
_ZERO3 = np.zeros(3)


class Layers:
    """Appends geoms after the model's (see module docstring).

    Args:
        scene: a scene just filled by `mjv_updateScene`; its current geoms are the model layer.
    """

    def __init__(self, scene: mujoco.MjvScene) -> None:
        self.scene = scene
        self.base = int(scene.ngeom)
        self.kept = 0

    def _next(self) -> mujoco.MjvGeom:
        scene = self.scene
        if scene.ngeom >= scene.maxgeom:
            raise RenderError(
                f"the scene is full ({scene.maxgeom} geoms); raise RenderSettings.max_geom or draw the trajectory "
                "with a coarser trail (a larger OverlayStyle.trail_tolerance_m)"
            )
        geom = scene.geoms[scene.ngeom]
        scene.ngeom += 1
        return geom

    def keep(self) -> mujoco.MjvGeom:
        """A geom of the record layer; call only between frames' `tail` calls, before any tail geom."""
        if self.scene.ngeom != self.base + self.kept:
            raise RenderError("Layers.keep after Layers.tail in the same frame; call new_frame() first")
        self.kept += 1
        return self._next()

    def tail(self) -> mujoco.MjvGeom:
        """A geom that lasts until the next `new_frame`."""
        return self._next()

    def new_frame(self) -> None:
        """Drop the previous frame's tail geoms."""
        self.scene.ngeom = self.base + self.kept


def capsule(geom: mujoco.MjvGeom, start: np.ndarray, end: np.ndarray, radius_m: float, rgba: np.ndarray,
            emission: float = 0.35) -> None:
    """Make `geom` a capsule from `start` to `end` `(3,)` world points, metres (a sphere if they meet)."""
    if float(np.linalg.norm(np.subtract(end, start))) < 1e-9:
        sphere(geom, start, radius_m, rgba, emission)
        return
    mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, _ZERO3, _ZERO3, _IDENTITY, rgba)
    mujoco.mjv_connector(geom, mujoco.mjtGeom.mjGEOM_CAPSULE, radius_m, start, end)
    geom.emission = emission


def sphere(geom: mujoco.MjvGeom, centre: np.ndarray, radius_m: float, rgba: np.ndarray, emission: float = 0.35) -> None:
    """Make `geom` a sphere at `centre` `(3,)`, metres."""
    mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_SPHERE, np.array([radius_m, 0.0, 0.0]),
                        np.asarray(centre, dtype=float), _IDENTITY, rgba)
    geom.emission = emission


def cylinder(geom: mujoco.MjvGeom, base: np.ndarray, height_m: float, radius_m: float, rgba: np.ndarray,
             emission: float = 0.35) -> None:
    """Make `geom` an upright cylinder standing on `base` `(3,)`, metres (start and end flags)."""
    centre = np.asarray(base, dtype=float) + [0.0, 0.0, height_m / 2]
    mujoco.mjv_initGeom(geom, mujoco.mjtGeom.mjGEOM_CYLINDER, np.array([radius_m, height_m / 2, 0.0]), centre,
                        _IDENTITY, rgba)
    geom.emission = emission


class RoverPainter:
    """Copies the rover's visible geoms from the physics model into a scene.

    The geoms are those of the chassis subtree in groups that MuJoCo shows by default
    (`mjv_defaultOption`), so the collider spheres stay hidden, exactly as in a viewer.

    Args:
        model: the physics model (`rover_sim.world`).
    """

    def __init__(self, model: mujoco.MjModel) -> None:
        chassis = model.body(CHASSIS).id
        shown = mujoco.MjvOption().geomgroup
        root = model.body_rootid
        ids = [g for g in range(model.ngeom)
               if root[model.geom_bodyid[g]] == root[chassis] and model.geom_bodyid[g] != 0
               and shown[min(int(model.geom_group[g]), len(shown) - 1)]]
        self.ids = np.array(ids, dtype=int)
        matid = model.geom_matid[self.ids]
        rgba = model.geom_rgba[self.ids].copy()
        has_mat = matid >= 0
        rgba[has_mat] = model.mat_rgba[matid[has_mat]]
        self.rgba = rgba.astype(np.float32)
        self.types = model.geom_type[self.ids].copy()
        self.sizes = model.geom_size[self.ids].copy()

    def paint(self, layers: Layers, data: mujoco.MjData) -> None:
        """Add the rover, posed as in `data` (kinematics computed), as tail geoms."""
        for k, g in enumerate(self.ids):
            geom = layers.tail()
            mujoco.mjv_initGeom(geom, int(self.types[k]), self.sizes[k], data.geom_xpos[g], data.geom_xmat[g], self.rgba[k])
            geom.specular = 0.3
