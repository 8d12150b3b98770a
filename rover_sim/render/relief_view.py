"""Drawing a world's synthetic relief: the rover-following tile, where the drawn rover is.

A world that drives synthetic relief (`RoverWorld.relief`, `rover_sim.relief_ground`) has no
heightfield of its whole terrain: its ground is a fine tile (257 x 257 samples at 0.15 m) that
follows the rover. The scene draws the DEM from the coarse terrain at `SceneConfig.display_cells`
cells (tens of metres a cell at true scale), where metre-scale craters cannot show. A scene of
such a world therefore also holds a copy of the tile: a heightfield geom `RELIEF` of the same
size, range and samples, which `ReliefView.place` moves to where the drawn rover is, with the
same samples the physics tile holds there (`ReliefGround.hfield_values`): the drawn ground under
the rover is the ground it drove on, to the float32 a heightfield stores.

Around the tile the coarse DEM is drawn as before, lowered by `ReliefView.drop_m`: the most the
drawn DEM rises above any tile that will be shown (the higher of a cell's two triangulations, so
whichever diagonal the rasteriser takes), plus 1 cm. The coarse DEM thus never hides a crater
bowl of the tile, and the tile shows as a slab up to `drop_m` proud of the ground around it,
which is how the physics has it too (outside its tile there is no ground). The ``chase`` view
draws the tile under the rover on a map kilometres wide because its near clipping plane is
centimetres from the camera (`rover_sim.render.scene.CHASE_NEAR_M`). Trails, samples and
flags are placed on the drawn ground: the relief's where a tile the render draws covers them, the
lowered DEM elsewhere. The tile is drawn in the ground colour, and views of
a scene that draws relief carry the label `RELIEF_LABEL`.

Each tile shown is built once per centre (about 73 ms, `ReliefGround.tile`; a video builds the
tiles of its frames twice, once to find `drop_m` and once to draw them, since the tile cache
holds a few). Everything here is a pure function of the recorded positions and the relief's
seed: renders of a run are the same every time.
"""

from __future__ import annotations

from collections.abc import Callable

import mujoco
import numpy as np

from ..relief_ground import ReliefGround

RELIEF = "relief"  # geom and hfield name of the drawn tile
RELIEF_LABEL = "synthetic relief"
_CLEARANCE_M = 0.01  # the lowered DEM stays this far below every tile shown


class ReliefView:
    """The drawn copy of a world's relief tile (module docstring).

    Args:
        relief: the world's relief ground.
    """

    def __init__(self, relief: ReliefGround) -> None:
        self.relief = relief
        self.drop_m = 0.0
        self.centre: tuple[int, int] | None = None
        self.shown: frozenset[tuple[int, int]] = frozenset()
        """The tile centres `lower` made room for: the tiles the render will draw."""
        self._hfield = self._geom = self._adr = -1
        self._terrain_z = 0.0

    def add_to(self, spec: mujoco.MjSpec, rgba: tuple[float, float, float, float]) -> None:
        """Add the tile's heightfield and a plain geom (no collisions) to the scene's `spec`."""
        r = self.relief
        half = r.half_cells * r.cell_m
        placeholder = np.zeros(r.samples * r.samples)
        placeholder[-1] = 1.0  # overwritten by `place` before any frame; MuJoCo rescales compiled data
        spec.add_hfield(name=RELIEF, size=[half, half, r.range_m, r.base_m], nrow=r.samples, ncol=r.samples,
                        userdata=placeholder)
        spec.add_material(name=RELIEF, rgba=list(rgba), specular=0.05, shininess=0.1)
        spec.worldbody.add_geom(name=RELIEF, type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname=RELIEF, material=RELIEF,
                                pos=[0.0, 0.0, r.low_m], contype=0, conaffinity=0)

    def bind(self, model: mujoco.MjModel, terrain_geom: str) -> None:
        """Look up the compiled tile, and the DEM geom that `lower` moves."""
        self._hfield = int(model.hfield(RELIEF).id)
        self._adr = int(model.hfield_adr[self._hfield])
        self._geom = int(model.geom(RELIEF).id)
        self._terrain = int(model.geom(terrain_geom).id)
        self._terrain_z = float(model.geom_pos[self._terrain, 2])

    @property
    def geom_id(self) -> int:
        """Id of the tile's geom in the scene model."""
        return self._geom

    def centres(self, xy_m: np.ndarray) -> list[tuple[int, int]]:
        """The distinct tile centres for a rover at `(k, 2)` world points, in first-seen order."""
        return list(dict.fromkeys(self.relief.centre_for(p) for p in np.atleast_2d(np.asarray(xy_m, dtype=float))))

    def lower(self, model: mujoco.MjModel, xy_m: np.ndarray, drawn_top: Callable[[np.ndarray], np.ndarray]) -> float:
        """Lower the drawn DEM below every tile shown for a rover at `(k, 2)` points `xy_m`.

        `drawn_top` gives the highest the unlowered DEM is drawn at `(m, 2)` points. Sets and
        returns `drop_m`."""
        r = self.relief
        span = np.arange(-r.half_cells, r.half_cells + 1) * r.cell_m
        drop = 0.0
        for centre in self.centres(xy_m):
            cx, cy = r.centre_m(centre)
            gx, gy = np.meshgrid(cx + span, cy + span)
            above = drawn_top(np.column_stack([gx.ravel(), gy.ravel()])) - r.tile(centre).ravel()
            drop = max(drop, float(above.max()) + _CLEARANCE_M)
        self.drop_m = drop
        self.shown = frozenset(self.centres(xy_m))
        model.geom_pos[self._terrain, 2] = self._terrain_z - drop
        return drop

    def place(self, model: mujoco.MjModel, xy_m: np.ndarray) -> bool:
        """Put the tile where the physics holds it for a rover at `xy_m`; False when it is there already."""
        r = self.relief
        centre = r.centre_for(np.asarray(xy_m, dtype=float))
        if centre == self.centre:
            return False
        n = r.samples * r.samples
        model.hfield_data[self._adr : self._adr + n] = r.hfield_values(centre)
        cx, cy = r.centre_m(centre)
        model.geom_pos[self._geom] = [cx, cy, r.low_m]
        self.centre = centre
        return True

    def sync(self, model: mujoco.MjModel, scene: mujoco.MjvScene, upload: Callable[[int], None]) -> None:
        """After `place` between frames of a scene filled once: upload the tile's samples (`upload`
        takes an hfield id) and move its geom in `scene`."""
        upload(self._hfield)
        for i in range(scene.ngeom):
            geom = scene.geoms[i]
            if geom.objtype == mujoco.mjtObj.mjOBJ_GEOM and geom.objid == self._geom:
                geom.pos[:] = model.geom_pos[self._geom]

    def ground_at(self, xy_m: np.ndarray) -> np.ndarray:
        """The relief ground's height at `(k, 2)` world points, metres (`ReliefGround.ground_at`)."""
        return self.relief.ground_at(xy_m)

    def on_shown(self, xy_m: np.ndarray) -> tuple[np.ndarray, np.ndarray]:
        """`(k,)` True for the world points that lie on a tile the render draws (`shown`), and
        their heights there, metres (read from a drawn tile: every tile holds the same ground)."""
        r = self.relief
        xy = np.atleast_2d(np.asarray(xy_m, dtype=float))
        inside = np.zeros(len(xy), dtype=bool)
        heights = np.zeros(len(xy))
        reach = r.half_cells // r.stride_cells + 1
        # Nearest tiles first: points along a path then read the tiles in turn (the tile cache holds a few).
        offsets = sorted(((a, b) for a in range(-reach, reach + 1) for b in range(-reach, reach + 1)),
                         key=lambda ab: (abs(ab[0]) + abs(ab[1]), ab))
        for k, (x, y) in enumerate(xy / r.cell_m):
            j, i = round(x / r.stride_cells), round(y / r.stride_cells)
            for a, b in offsets:
                centre = (r.stride_cells * (j + a), r.stride_cells * (i + b))
                if centre in self.shown and abs(x - centre[0]) <= r.half_cells and abs(y - centre[1]) <= r.half_cells:
                    inside[k] = True
                    heights[k] = float(r.height_on(centre, xy[k : k + 1])[0])
                    break
        return inside, heights


def triangulated_top(x: np.ndarray, y: np.ndarray, h: np.ndarray, xy_m: np.ndarray) -> np.ndarray:
    """The higher of a heightfield's two triangulations (either diagonal of each cell) at `(k, 2)`
    points, for heights `h` `(len(y), len(x))` on the regular grid `x` by `y`, metres."""
    xy = np.atleast_2d(np.asarray(xy_m, dtype=float))
    fx = np.clip((xy[:, 0] - x[0]) / (x[1] - x[0]), 0, len(x) - 1 - 1e-9)
    fy = np.clip((xy[:, 1] - y[0]) / (y[1] - y[0]), 0, len(y) - 1 - 1e-9)
    j, i = fx.astype(int), fy.astype(int)
    tx, ty = fx - j, fy - i
    h00, h10, h01, h11 = h[i, j], h[i, j + 1], h[i + 1, j], h[i + 1, j + 1]
    main = np.where(tx >= ty, h00 + tx * (h10 - h00) + ty * (h11 - h10), h00 + ty * (h01 - h00) + tx * (h11 - h01))
    cross = np.where(tx + ty <= 1, h00 + tx * (h10 - h00) + ty * (h01 - h00),
                     h11 + (1 - tx) * (h01 - h11) + (1 - ty) * (h10 - h11))
    return np.maximum(main, cross)


__all__ = ["RELIEF", "RELIEF_LABEL", "ReliefView", "triangulated_top"]
