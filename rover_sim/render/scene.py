"""The render-only scene model: the terrain coloured by a field, the sun, and the three cameras.

The physics model (`rover_sim.world`) stays untouched: rendering compiles its own small model with
`MjSpec`, from the same `Terrain` and with the world's ``"sun"`` light and ``"top"`` camera looked
up by name. It holds

- a display heightfield resampled to at most `SceneConfig.display_cells` cells per side (the
  physics field is finer than a CPU rasteriser can draw 30 times a second), textured with the
  field colour map inside the sample grid and plain ground outside it, the grid's edge outlined;
- optionally a translucent sheet over the grid whose height and colour show a second field (the
  learned GP mean), lifted above the terrain, in geom group `SHEET_GROUP`;
- cameras ``"top"`` (the world's), ``"oblique"`` (looking at the grid from `oblique_azimuth_deg`,
  `oblique_elevation_deg`, framing it) and ``"chase"`` on a mocap body that `SceneModel.set_chase`
  moves to the world's chase camera each frame. `SceneModel.aim` sets the near clipping plane
  per camera before a view is drawn: the overviews keep MuJoCo's default (1 % of the model's
  extent, which keeps their depth resolution), the chase view has it `CHASE_NEAR_M` from the
  camera (the default is 85 m on the lunar window at true scale, farther than the chase camera
  is from the rover, whose view would show sky only);
- where the world drives synthetic relief (and `build_scene` is asked to draw it), a copy of its
  rover-following tile, moved to where the drawn rover is (`rover_sim.render.relief_view`).

The rover is not part of this model: `rover_sim.render.overlay` draws its geoms into the scene.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import mujoco
import numpy as np

from ..render.colormap import colorize
from ..render.errors import RenderInputError
from ..render.field import FieldMap
from ..render.relief_view import RELIEF, ReliefView, triangulated_top
from ..world import RoverWorld

TOP, OBLIQUE, CHASE = "top", "oblique", "chase"
CAMERAS = (TOP, OBLIQUE, CHASE)
SHEET_GROUP = 2  # geom group of the GP-mean sheet: hide it with MjvOption.geomgroup[SHEET_GROUP] = 0
_SURFACES = ("terrain", "sheet", RELIEF)  # geom names of the drawn heightfields
_CHASE_RIG = "chase_rig"
CHASE_NEAR_M = 0.05  # the chase view's near clipping plane, metres from the camera (`SceneModel.aim`)
_EDGE_RGB = (40, 40, 40)  # outline of the sample grid in the terrain texture
_EDGE_PX = 2  # its half-width, texture pixels
_MIN_RELIEF_M = 1e-3  # MuJoCo needs a positive hfield elevation scale
_SHEET_NODES = 65  # the GP-mean sheet is drawn with this many heights per side (smooth, cheap)
_FRAME_PAD = 1.08  # the oblique camera frames the grid with 8 % to spare
_ASPECT = 4 / 3  # image width / height the oblique camera is framed for (wider images show more)


@dataclass(frozen=True, kw_only=True)
class SceneConfig:
    """How the scene looks.

    Args:
        cmap: matplotlib colour map of the field.
        value_range: `(low, high)` field values at the ends of the colour map; None uses the field's.
        texture_px: terrain texture resolution, pixels per side.
        display_cells: most heightfield cells per side drawn (the physics field is resampled).
        ground_rgb: colour of the terrain outside the sample grid, 0-1.
        oblique_azimuth_deg: direction the oblique camera looks from, degrees from +x (world frame).
        oblique_elevation_deg: its height above the horizon seen from the grid centre, degrees.
        sheet_alpha: opacity of the second-field sheet (GP mean).
        sheet_lift: height of the sheet's lowest point above the terrain's highest, in grid widths.
        sheet_relief: height range of the sheet, in grid widths.
        geom_slices: facets around capsules, spheres and cylinders (MuJoCo's default is 28; the
            trail's thousands of capsules need few).
        geom_stacks: facets along them (MuJoCo's default is 16).
    """

    cmap: str = "viridis"
    value_range: tuple[float, float] | None = None
    texture_px: int = 1024
    display_cells: int = 64
    ground_rgb: tuple[float, float, float] = (0.56, 0.53, 0.49)
    oblique_azimuth_deg: float = -115.0
    oblique_elevation_deg: float = 38.0
    sheet_alpha: float = 0.6
    sheet_lift: float = 0.06
    sheet_relief: float = 0.15
    geom_slices: int = 8
    geom_stacks: int = 3

    def __post_init__(self) -> None:
        if self.value_range is not None and not (len(self.value_range) == 2 and self.value_range[1] >= self.value_range[0]):
            raise RenderInputError(f"SceneConfig.value_range must be (low, high) with high >= low, got {self.value_range!r}")
        if not (isinstance(self.texture_px, int) and 16 <= self.texture_px <= 4096):
            raise RenderInputError(f"SceneConfig.texture_px must be an int in [16, 4096], got {self.texture_px!r}")
        if not (isinstance(self.display_cells, int) and self.display_cells >= 4):
            raise RenderInputError(f"SceneConfig.display_cells must be an int >= 4, got {self.display_cells!r}")
        if not (0 < self.oblique_elevation_deg < 90):
            raise RenderInputError(f"SceneConfig.oblique_elevation_deg must be in (0, 90), got {self.oblique_elevation_deg!r}")
        if not (0 < self.sheet_alpha <= 1):
            raise RenderInputError(f"SceneConfig.sheet_alpha must be in (0, 1], got {self.sheet_alpha!r}")
        if not (self.sheet_lift >= 0 and self.sheet_relief > 0):
            raise RenderInputError("SceneConfig.sheet_lift must be >= 0 and sheet_relief > 0 (grid widths)")
        if not (isinstance(self.geom_slices, int) and self.geom_slices >= 3 and isinstance(self.geom_stacks, int)
                and self.geom_stacks >= 1):
            raise RenderInputError("SceneConfig.geom_slices must be an int >= 3 and geom_stacks an int >= 1")
        if len(self.ground_rgb) != 3 or not all(0 <= c <= 1 for c in self.ground_rgb):
            raise RenderInputError(f"SceneConfig.ground_rgb must be three values in [0, 1], got {self.ground_rgb!r}")


@dataclass(frozen=True, kw_only=True, eq=False)
class SceneModel:
    """A compiled scene (see module docstring) and what overlays need to know about it.

    Args:
        model: the render model.
        data: its state (cameras and the chase rig).
        world: the physics world it shows.
        field: the field the terrain is coloured by.
        value_range: field values at the ends of the colour map.
        display_x_m: `(nx,)` column coordinates of the display heightfield, metres.
        display_y_m: `(ny,)` row coordinates, metres.
        display_heights_m: `(ny, nx)` display heights, metres.
        config: the look.
        relief: the drawn relief tile, or None where no relief is drawn.
        overview_near: the compiled near clipping plane (a fraction of the model's extent,
            `MjModel.vis.map.znear`), which the overview cameras keep.
    """

    model: mujoco.MjModel
    data: mujoco.MjData
    world: RoverWorld
    field: FieldMap
    value_range: tuple[float, float]
    display_x_m: np.ndarray
    display_y_m: np.ndarray
    display_heights_m: np.ndarray
    config: SceneConfig
    relief: ReliefView | None = None
    overview_near: float = 0.01

    def aim(self, camera: str) -> None:
        """Set the near clipping plane for a view from `camera` (module docstring); call it before
        `OffscreenRenderer.update`, which reads it."""
        chase = min(self.overview_near, CHASE_NEAR_M / float(self.model.stat.extent))
        self.model.vis.map.znear = chase if camera == CHASE else self.overview_near

    def ground_at(self, xy_m: np.ndarray) -> np.ndarray:
        """Height of the drawn terrain at `(k, 2)` world points (bilinear), metres: with drawn relief,
        the relief's where a tile the render draws covers the point, else the lowered DEM."""
        xy = np.atleast_2d(np.asarray(xy_m, dtype=float))
        x, y, h = self.display_x_m, self.display_y_m, self.display_heights_m
        fx = np.clip((xy[:, 0] - x[0]) / (x[1] - x[0]), 0, len(x) - 1 - 1e-9)
        fy = np.clip((xy[:, 1] - y[0]) / (y[1] - y[0]), 0, len(y) - 1 - 1e-9)
        j, i = fx.astype(int), fy.astype(int)
        tx, ty = fx - j, fy - i
        low = h[i, j] * (1 - tx) + h[i, j + 1] * tx
        high = h[i + 1, j] * (1 - tx) + h[i + 1, j + 1] * tx
        if self.relief is None:
            return low * (1 - ty) + high * ty
        out = low * (1 - ty) + high * ty - self.relief.drop_m
        on_tile, relief = self.relief.on_shown(xy)
        return np.where(on_tile, relief, out)

    def show_relief(self, xy_m: np.ndarray) -> None:
        """Before drawing a rover at `(k, 2)` world points `xy_m` (a still: its last pose; a video:
        every frame's): lower the drawn DEM below each of their tiles and put the tile at the
        first point (`rover_sim.render.relief_view`). Nothing where no relief is drawn."""
        if self.relief is None:
            return
        x, y, h = self.display_x_m, self.display_y_m, self.display_heights_m
        self.relief.lower(self.model, xy_m, lambda points: triangulated_top(x, y, h, points))
        self.relief.centre = None
        self.relief.place(self.model, np.atleast_2d(xy_m)[0])
        self.forward()

    def adjust(self, scene: mujoco.MjvScene) -> None:
        """After `mjv_updateScene`: the terrain and the sheet cast no shadows.

        A heightfield shadowing itself under a high sun shows as shadow acne (speckles) at any
        shadow-map size; what matters in a still is the rover's and the trail's shadows.
        """
        surfaces = {self.model.geom(name).id for name in _SURFACES if mujoco.mj_name2id(
            self.model, mujoco.mjtObj.mjOBJ_GEOM, name) >= 0}
        for i in range(scene.ngeom):
            geom = scene.geoms[i]
            if geom.objtype == mujoco.mjtObj.mjOBJ_GEOM and geom.objid in surfaces:
                geom.castshadow = 0

    def set_chase(self, pos: np.ndarray, xmat: np.ndarray) -> None:
        """Put the ``"chase"`` camera at world pose `pos` `(3,)`, `xmat` `(9,)` and update cameras."""
        body = self.model.body(_CHASE_RIG)
        mocap = int(self.model.body_mocapid[body.id])
        self.data.mocap_pos[mocap] = pos
        mujoco.mju_mat2Quat(self.data.mocap_quat[mocap], np.asarray(xmat, dtype=float).reshape(9))
        self.forward()

    def forward(self) -> None:
        """Recompute body and camera poses of the render model."""
        mujoco.mj_kinematics(self.model, self.data)
        mujoco.mj_camlight(self.model, self.data)


def build_scene(world: RoverWorld, field: FieldMap, *, sheet: FieldMap | None = None,
                config: SceneConfig | None = None, relief: bool = True) -> SceneModel:
    """Compile the scene model of `world` with the terrain coloured by `field` (module docstring).

    Args:
        world: the physics world (terrain, light, cameras).
        field: the field to colour the terrain with (the mapping target), world metres.
        sheet: optional second field drawn as a translucent sheet (the learned GP mean).
        config: the look.
        relief: draw the world's synthetic relief where it has one (`RoverWorld.relief`); False
            for a run whose mover did not drive it (a kinematic run on a surface with relief).

    Raises:
        RenderInputError: a field that does not lie on the terrain, or a bad configuration.
    """
    config = config or SceneConfig()
    terrain = world.terrain
    x0, x1, y0, y1 = terrain.extent_m
    fx0, fx1, fy0, fy1 = field.bounds_m
    if fx0 < x0 or fx1 > x1 or fy0 < y0 or fy1 > y1:
        raise RenderInputError(
            f"the field spans {field.bounds_m} m but the terrain only {terrain.extent_m} m; build both with "
            "the same WorldScale"
        )
    value_range = config.value_range or field.value_range
    cells = min(config.display_cells, len(terrain.x_m) - 1, len(terrain.y_m) - 1)
    step = max(x1 - x0, y1 - y0) / cells
    dx = np.linspace(x0, x1, int(round((x1 - x0) / step)) + 1)
    dy = np.linspace(y0, y1, int(round((y1 - y0) / step)) + 1)
    gx, gy = np.meshgrid(dx, dy)
    heights = terrain.height_at(np.column_stack([gx.ravel(), gy.ravel()])).reshape(gy.shape)
    spec = mujoco.MjSpec()
    spec.modelname = "rover_scene"
    spec.compiler.degree = True
    _add_visual(spec, config)
    texture = _terrain_texture(field, (x0, x1, y0, y1), value_range, config)
    _add_heightfield(spec, "terrain", heights, (x0, x1, y0, y1), texture, rgba=(1, 1, 1, 1), base_m=terrain.config.base_m)
    view = ReliefView(world.relief) if relief and world.relief is not None else None
    if view is not None:
        view.add_to(spec, rgba=(*config.ground_rgb, 1.0))
    if sheet is not None:
        _add_sheet(spec, sheet, float(heights.max()), value_range, config)
    _add_light(spec, world)
    top_m = float(heights.max())
    if sheet is not None:
        sx0, sx1, sy0, sy1 = sheet.bounds_m
        top_m += (config.sheet_lift + config.sheet_relief) * max(sx1 - sx0, sy1 - sy0)
    _add_cameras(spec, world, field, (float(heights.min()), top_m), config)
    model = spec.compile()
    if view is not None:
        view.bind(model, "terrain")
        view.place(model, np.asarray(terrain.centre_m))
    data = mujoco.MjData(model)
    scene = SceneModel(model=model, data=data, world=world, field=field, value_range=value_range,
                       display_x_m=dx, display_y_m=dy, display_heights_m=heights, config=config, relief=view,
                       overview_near=float(model.vis.map.znear))
    scene.forward()
    return scene


def _add_visual(spec: mujoco.MjSpec, config: SceneConfig) -> None:
    spec.visual.quality.numslices = config.geom_slices
    spec.visual.quality.numstacks = config.geom_stacks
    spec.visual.headlight.ambient = [0.15, 0.15, 0.15]
    spec.visual.headlight.diffuse = [0.25, 0.25, 0.25]
    spec.visual.headlight.specular = [0.0, 0.0, 0.0]


def _terrain_texture(field: FieldMap, extent: tuple[float, float, float, float], value_range: tuple[float, float],
                     config: SceneConfig) -> np.ndarray:
    """`(px, px, 3)` texture over the whole heightfield: the field inside its grid, ground outside."""
    x0, x1, y0, y1 = extent
    n = config.texture_px
    # MuJoCo stretches a 2-D texture once over a heightfield, texture row 0 at the +y edge.
    tx = x0 + (np.arange(n) + 0.5) / n * (x1 - x0)
    ty = y1 - (np.arange(n) + 0.5) / n * (y1 - y0)
    values = field.resample(tx, ty[::-1])[::-1]
    rgb = colorize(values, *value_range, cmap=config.cmap)
    rgb[np.isnan(values)] = np.round(np.asarray(config.ground_rgb) * 255).astype(np.uint8)
    fx0, fx1, fy0, fy1 = field.bounds_m
    col = np.searchsorted(tx, [fx0, fx1])
    row = np.sort(n - np.searchsorted(ty[::-1], [fy0, fy1]))
    for r in row:
        rgb[max(r - _EDGE_PX, 0): r + _EDGE_PX, col[0]: col[1]] = _EDGE_RGB
    for c in col:
        rgb[row[0]: row[1], max(c - _EDGE_PX, 0): c + _EDGE_PX] = _EDGE_RGB
    return rgb


def _add_heightfield(spec: mujoco.MjSpec, name: str, heights: np.ndarray, extent: tuple[float, float, float, float],
                     texture: np.ndarray, *, rgba: tuple[float, ...], base_m: float, lift_m: float = 0.0,
                     group: int = 0) -> None:
    x0, x1, y0, y1 = extent
    low = float(heights.min())
    relief = max(float(heights.max()) - low, _MIN_RELIEF_M)
    # MjSpec hfield rows run bottom-to-top (row 0 at y_min), as the height grids here do.
    spec.add_hfield(name=name, size=[(x1 - x0) / 2, (y1 - y0) / 2, relief, base_m], nrow=heights.shape[0],
                    ncol=heights.shape[1], userdata=((heights - low) / relief).ravel())
    tex = spec.add_texture(name=name, type=mujoco.mjtTexture.mjTEXTURE_2D, width=texture.shape[1],
                           height=texture.shape[0], nchannel=3)
    tex.data = np.ascontiguousarray(texture, dtype=np.uint8).tobytes()
    material = spec.add_material(name=name, rgba=list(rgba), specular=0.05, shininess=0.1)
    material.textures[mujoco.mjtTextureRole.mjTEXROLE_RGB] = name
    spec.worldbody.add_geom(name=name, type=mujoco.mjtGeom.mjGEOM_HFIELD, hfieldname=name, material=name,
                            pos=[(x0 + x1) / 2, (y0 + y1) / 2, low + lift_m], contype=0, conaffinity=0, group=group)


def _add_sheet(spec: mujoco.MjSpec, sheet: FieldMap, terrain_top_m: float, value_range: tuple[float, float],
               config: SceneConfig) -> None:
    x0, x1, y0, y1 = sheet.bounds_m
    width = max(x1 - x0, y1 - y0)
    low, high = value_range
    gx = np.linspace(x0, x1, _SHEET_NODES)
    gy = np.linspace(y0, y1, _SHEET_NODES)
    unit = (sheet.resample(gx, gy) - low) / (high - low) if high > low else np.zeros((len(gy), len(gx)))
    heights = np.clip(np.nan_to_num(unit, nan=0.0), 0.0, 1.0) * config.sheet_relief * width
    n = config.texture_px // 2
    tx = x0 + (np.arange(n) + 0.5) / n * (x1 - x0)
    ty = y0 + (np.arange(n) + 0.5) / n * (y1 - y0)
    texture = colorize(sheet.resample(tx, ty), low, high, cmap=config.cmap)[::-1]
    _add_heightfield(spec, "sheet", heights, (x0, x1, y0, y1), texture, rgba=(1, 1, 1, config.sheet_alpha),
                     base_m=_MIN_RELIEF_M, lift_m=terrain_top_m + config.sheet_lift * width - float(heights.min()),
                     group=SHEET_GROUP)


def _framing_distance(points: np.ndarray, forward: np.ndarray, right: np.ndarray, up: np.ndarray,
                      fovy_deg: float) -> float:
    """Camera distance from the centre at which `(k, 3)` centred points fill the view to `1 / _FRAME_PAD`."""
    tan_y = math.tan(math.radians(fovy_deg) / 2)
    tan_x = tan_y * _ASPECT
    lo, hi = 1e-6, 1e6
    for _ in range(60):  # bisection on a monotone fit: further away, smaller on screen
        d = math.sqrt(lo * hi)
        depth = d + points @ forward
        fits = np.all(depth > 0) and max(np.max(np.abs(points @ right) / (depth * tan_x)),
                                         np.max(np.abs(points @ up) / (depth * tan_y))) <= 1 / _FRAME_PAD
        lo, hi = (lo, d) if fits else (d, hi)
    return hi


def _add_light(spec: mujoco.MjSpec, world: RoverWorld) -> None:
    sun = world.model.light("sun")
    spec.worldbody.add_light(name="sun", type=mujoco.mjtLightType.mjLIGHT_DIRECTIONAL, pos=sun.pos.tolist(),
                             dir=sun.dir.tolist(), diffuse=sun.diffuse.tolist(), ambient=sun.ambient.tolist(),
                             specular=[0.1, 0.1, 0.1], castshadow=bool(sun.castshadow))


def _add_cameras(spec: mujoco.MjSpec, world: RoverWorld, field: FieldMap, z_range: tuple[float, float],
                 config: SceneConfig) -> None:
    top = world.model.camera(TOP)
    spec.worldbody.add_camera(name=TOP, pos=top.pos.tolist(), quat=top.quat.tolist(), fovy=float(top.fovy[0]))
    fovy = float(top.fovy[0])
    x0, x1, y0, y1 = field.bounds_m
    low, high = z_range
    centre = np.array([(x0 + x1) / 2, (y0 + y1) / 2, (low + high) / 2])
    corners = np.array([[x, y, z] for x in (x0, x1) for y in (y0, y1) for z in (low, high)])
    az, el = math.radians(config.oblique_azimuth_deg), math.radians(config.oblique_elevation_deg)
    back = np.array([math.cos(el) * math.cos(az), math.cos(el) * math.sin(az), math.sin(el)])
    forward = -back
    right = np.cross(forward, [0.0, 0.0, 1.0])
    right /= np.linalg.norm(right)
    up = np.cross(-forward, right)
    distance = _framing_distance(corners - centre, forward, right, up, fovy)
    spec.worldbody.add_camera(name=OBLIQUE, pos=(centre + distance * back).tolist(),
                              xyaxes=[*right.tolist(), *up.tolist()], fovy=fovy)
    rig = spec.worldbody.add_body(name=_CHASE_RIG, mocap=True, pos=centre.tolist())
    rig.add_camera(name=CHASE, fovy=float(world.model.camera(CHASE).fovy[0]))
