"""Renders of a traversal over synthetic relief (`rover_sim.render.relief_view`): the drawn ground
under the rover is the ground it drove on, the coarse DEM never hides it, and a scene that does not
draw relief is the scene of before. GL tests skip with the reason when no off-screen backend works.
"""

from __future__ import annotations

import copy

import mujoco
import numpy as np
import pytest

from rover_sim.environment import MOON
from rover_sim.relief import ReliefSpec
from rover_sim.relief_ground import ReliefGround
from rover_sim.render.field import FieldMap
from rover_sim.render.relief_view import RELIEF
from rover_sim.render.renderer import RenderSettings
from rover_sim.render.scene import CHASE, OBLIQUE, CHASE_NEAR_M, SceneConfig, SceneModel, build_scene
from rover_sim.render.timeline import Traversal, VideoTiming
from rover_sim.runs import LegJob, run_job
from rover_sim.scale import WorldScale
from rover_sim.terrain import TerrainConfig, sample_terrain
from rover_sim.world import TERRAIN, RoverWorld, build_world

SPEC = ReliefSpec(seed=11)  # fresh craters
SCALE = WorldScale(horizontal_m=1.0, vertical_m=1.0)
LOOK = SceneConfig(display_cells=48, texture_px=256)
DOWN = np.array([0.0, 0.0, -1.0])


def _dem(xy: np.ndarray) -> np.ndarray:
    """A gentle tilted plane with a long swell (native = metres)."""
    return 0.01 * xy[:, 0] + 0.5 * np.sin(xy[:, 1] / 40.0)


@pytest.fixture(scope="module")
def worlds() -> tuple[RoverWorld, RoverWorld]:
    """The same terrain with the relief tile as its ground, and without."""
    terrain = sample_terrain(_dem, (0.0, 60.0, 0.0, 60.0), SCALE, TerrainConfig(cell_m=0.5))
    tile = ReliefGround(spec=SPEC, elevation=_dem, scale=SCALE, terrain=terrain, cell_m=0.15)
    ground = MOON.with_ground("rigid")
    return build_world(terrain, environment=ground, relief=tile), build_world(terrain, environment=ground)


@pytest.fixture(scope="module")
def traversal(worlds) -> Traversal:
    """One leg driven past the rim of a 6.7 m crater (centre 25.9, 38.9 m), across a line where the
    tile re-centres (x = 24 m)."""
    world = worlds[0]
    leg = run_job(world, world.new_data(), LegJob(goals_m=np.array([[31.0, 35.0]]), spawn_xy_m=np.array([20.0, 35.0]))).legs[0]
    assert leg.reason == "arrived"
    path = np.column_stack([leg.times_s, leg.positions_m, leg.yaw_rad])
    return Traversal(legs=(path,), samples_xy_m=path[[0, -1], 1:3], sample_legs=np.array([0, 1]), z_is_chassis=True)


def _field() -> FieldMap:
    axis = np.linspace(5.0, 55.0, 11)
    gx, gy = np.meshgrid(axis, axis)
    points = np.column_stack([gx.ravel(), gy.ravel()])
    return FieldMap.from_points(points, np.sin(points[:, 0] / 10.0), label="target")


def _drawn(scene: SceneModel, xy: np.ndarray) -> tuple[float, int]:
    """Height and geom of the first thing drawn under world point `xy` (a ray from high above)."""
    geomid = np.array([-1], dtype=np.int32)
    dist = mujoco.mj_ray(scene.model, scene.data, np.array([xy[0], xy[1], 100.0]), DOWN, None, 1, -1, geomid)
    return 100.0 - dist, int(geomid[0])


def test_the_drawn_ground_under_the_rover_is_the_ground_it_drove_on(worlds, traversal) -> None:
    world, _ = worlds
    scene = build_scene(world, _field(), config=LOOK)
    plain = build_scene(world, _field(), config=LOOK, relief=False)
    path = traversal.legs[0][::10, 1:3]
    scene.show_relief(path)
    view = scene.relief
    assert view is not None and len(view.shown) == 2  # the leg crosses a stride line: two tiles
    physics = copy.copy(world.model)  # the physics tile, re-centred as a leg would
    data = mujoco.MjData(physics)
    terrain = physics.geom(TERRAIN).id
    gaps, relief_gaps, dem_gaps, relief = [], [], [], []
    for xy in path:
        view.place(scene.model, xy)
        scene.forward()
        drawn, geom = _drawn(scene, xy)
        assert geom == view.geom_id  # the relief is drawn there, not the coarse DEM
        world.relief.follow(physics, xy, TERRAIN)
        mujoco.mj_kinematics(physics, data)
        driven = 100.0 - mujoco.mj_rayHfield(physics, data, terrain, np.array([xy[0], xy[1], 100.0]), DOWN)
        ground = float(world.relief.ground_at(xy[None])[0])
        gaps.append(drawn - driven)
        relief_gaps.append(drawn - ground)
        dem_gaps.append(drawn - _drawn(plain, xy)[0])
        relief.append(ground - float(_dem(xy[None])[0]))  # the relief under the rover, metres
    # The same samples as the physics tile, at the same place: the ground the rover drove on.
    assert np.abs(gaps).max() < 1e-6
    assert np.abs(relief_gaps).max() < 0.02  # the relief ground's bilinear heights against the drawn triangles
    # Over the DEM-only drawing, the drawn ground rises and falls by the relief (the crater's ejecta).
    assert np.abs(relief).max() > 0.1 and np.abs(dem_gaps).max() > 0.1
    assert np.abs(np.subtract(dem_gaps, relief)).max() < 0.02


def test_the_lowered_dem_never_hides_a_tile_that_is_shown(worlds, traversal) -> None:
    world, _ = worlds
    scene = build_scene(world, _field(), config=LOOK)
    path = traversal.legs[0][:, 1:3]
    scene.show_relief(path)
    view = scene.relief
    assert view is not None and 0.0 < view.drop_m < 2 * SPEC.depth_ratio * SPEC.d_max_m
    half = 0.98 * world.relief.half_cells * world.relief.cell_m
    offsets = np.linspace(-half, half, 15)
    for centre in sorted(view.shown):
        view.place(scene.model, np.asarray(world.relief.centre_m(centre)))
        scene.forward()
        cx, cy = world.relief.centre_m(centre)
        hits = {_drawn(scene, np.array([cx + a, cy + b]))[1] for a in offsets for b in offsets}
        assert hits == {view.geom_id}
    # Trail and markers sit on the relief where a drawn tile covers them, on the lowered DEM elsewhere.
    on = path[len(path) // 2][None]
    assert scene.ground_at(on)[0] == pytest.approx(world.relief.ground_at(on)[0])
    off = np.array([[5.0, 5.0]])
    plain = build_scene(world, _field(), config=LOOK, relief=False)
    assert scene.ground_at(off)[0] == pytest.approx(plain.ground_at(off)[0] - view.drop_m)


def test_a_scene_without_relief_is_the_scene_of_before(worlds) -> None:
    world, flat = worlds
    ignored = build_scene(world, _field(), config=LOOK, relief=False)
    before = build_scene(flat, _field(), config=LOOK)
    for scene in (ignored, before):
        assert scene.relief is None and mujoco.mj_name2id(scene.model, mujoco.mjtObj.mjOBJ_GEOM, RELIEF) == -1
    assert np.array_equal(ignored.model.hfield_data, before.model.hfield_data)
    assert ignored.model.vis.map.znear == before.model.vis.map.znear  # MuJoCo's default near plane
    drawn = build_scene(world, _field(), config=LOOK)
    assert drawn.model.vis.map.znear == before.model.vis.map.znear  # relief leaves the overviews' plane
    assert np.array_equal(ignored.model.geom_pos, before.model.geom_pos)
    xy = np.array([[12.3, 40.1], [30.0, 30.0]])
    assert np.array_equal(ignored.ground_at(xy), before.ground_at(xy))
    before.show_relief(xy)  # nothing to do without relief
    assert np.array_equal(before.model.geom_pos, ignored.model.geom_pos)


@pytest.mark.gl
def test_a_chase_still_draws_the_relief_and_names_it(gl, worlds, traversal) -> None:
    from rover_sim.render.still import render_still

    world, flat = worlds
    settings = RenderSettings(width=160, height=120)
    drawn = render_still(build_scene(world, _field(), config=LOOK), traversal, cameras=["chase"], settings=settings)
    ignored = render_still(build_scene(world, _field(), config=LOOK, relief=False), traversal, cameras=["chase"],
                           settings=settings)
    before = render_still(build_scene(flat, _field(), config=LOOK), traversal, cameras=["chase"], settings=settings)
    assert np.array_equal(ignored, before)  # without relief drawn, the image of a world without relief
    changed = np.any(drawn != ignored, axis=2)
    assert changed.mean() > 0.3  # the ground around the rover is the relief, not the coloured DEM
    # The label: white text in the bottom-left corner, where the image without relief has none.
    def white(image: np.ndarray) -> int:
        return int((image[-18:, :60].astype(int).sum(axis=2) > 700).sum())

    assert white(drawn) > 10 and white(ignored) == 0


@pytest.mark.gl
def test_a_video_moves_the_drawn_tile_with_the_rover(gl, worlds, traversal, tmp_path) -> None:
    import imageio

    from rover_sim.render.still import render_still
    from rover_sim.render.video import render_video

    world, _ = worlds
    scene = build_scene(world, _field(), config=LOOK)
    settings = RenderSettings(width=96, height=72)
    report = render_video(scene, traversal, tmp_path / "relief.mp4", camera="chase",
                          timing=VideoTiming(fps=10.0, speedup=20.0), settings=settings)
    assert report.frames >= 3
    with imageio.get_reader(report.path) as reader:
        last = [frame for frame in reader.iter_data()][-1].astype(int)
    # The last frame is the still of the end (the tile uploaded where the rover ended), up to the
    # encoder's loss; the same view without the relief is far from it.
    end_still = render_still(build_scene(world, _field(), config=LOOK), traversal, cameras=["chase"], settings=settings)
    plain = render_still(build_scene(world, _field(), config=LOOK, relief=False), traversal, cameras=["chase"],
                         settings=settings)
    assert np.abs(last - end_still).mean() < 4.0 and np.abs(last - plain).mean() > 20.0
    assert scene.relief is not None and len(scene.relief.shown) == 2
    end = traversal.legs[0][-1, 1:3]
    assert scene.relief.centre == world.relief.centre_for(end)  # the tile followed the rover across the line
    drawn, geom = _drawn(scene, end)
    assert geom == scene.relief.geom_id and drawn == pytest.approx(float(world.relief.ground_at(end[None])[0]), abs=0.02)
