"""Off-screen renderer: pixels where the trajectory projects, non-blank images, spawned workers.

GL tests skip, with the reason, when no off-screen backend works here (probed in a child process,
as `costal doctor` does); the pure-numpy parts (schedules, simplification, fields) always run.
"""

from __future__ import annotations

import multiprocessing
import os
import subprocess
import sys

import numpy as np
import pytest

from rover_sim.render.errors import GLBackendError, RenderError, RenderInputError
from rover_sim.render.field import FieldMap
from rover_sim.render.painter import TRAIL_RGBA, simplify
from rover_sim.render.pose import headings
from rover_sim.render.renderer import RenderSettings
from rover_sim.render.timeline import Traversal, VideoTiming, frame_schedule, frames_per_leg
from rover_sim.scale import WorldScale

SCALE = WorldScale(horizontal_m=4.0, vertical_m=1.0)
BOUNDS = (-1.0, 1.0, -1.0, 1.0)
LEGS_XY = [((-0.8, -0.8), (0.6, -0.8)), ((0.6, -0.8), (0.6, 0.7)), ((0.6, 0.7), (-0.5, 0.2))]  # native units


def bowl(xy: np.ndarray) -> np.ndarray:
    return 0.15 * (xy[:, 0] ** 2 + xy[:, 1] ** 2)


def target(xy: np.ndarray) -> np.ndarray:
    return np.sin(2 * xy[:, 0]) * np.cos(xy[:, 1])


def straight_legs(speed_mps: float = 0.5, step_m: float = 0.1) -> list[np.ndarray]:
    """Kinematic-style legs (t, x, y, z-ground) in world metres along `LEGS_XY`."""
    legs = []
    for a, b in LEGS_XY:
        a_m, b_m = SCALE.to_world_xy(np.array(a)), SCALE.to_world_xy(np.array(b))
        n = max(2, int(np.ceil(np.linalg.norm(b_m - a_m) / step_m)) + 1)
        xy = a_m + np.linspace(0, 1, n)[:, None] * (b_m - a_m)
        z = SCALE.to_world_z(bowl(SCALE.to_native_xy(xy)))
        t = np.concatenate([[0.0], np.cumsum(np.linalg.norm(np.diff(xy, axis=0), axis=1))]) / speed_mps
        legs.append(np.column_stack([t, xy, z]))
    return legs


def traversal() -> Traversal:
    legs = straight_legs()
    samples = np.array([legs[0][0, 1:3]] + [leg[-1, 1:3] for leg in legs])
    return Traversal(legs=tuple(legs), samples_xy_m=samples, sample_legs=np.arange(len(samples)))


def build(sheet: bool = False):  # -> SceneModel
    from rover_sim.render.scene import SceneConfig, build_scene
    from rover_sim.terrain import sample_terrain
    from rover_sim.world import build_world

    world = build_world(sample_terrain(bowl, BOUNDS, SCALE))
    axis = np.linspace(-1, 1, 11)
    gx, gy = np.meshgrid(axis, axis)
    points = np.column_stack([gx.ravel(), gy.ravel()])
    field = FieldMap.from_points(SCALE.to_world_xy(points), target(points), label="target")
    second = FieldMap.from_points(SCALE.to_world_xy(points), 0.8 * target(points)) if sheet else None
    return build_scene(world, field, sheet=second, config=SceneConfig(display_cells=48, texture_px=256))


def project(scene, camera: str, point: np.ndarray, width: int, height: int) -> tuple[int, int]:
    """Pixel `(row, col)` of world `point` in `camera` (pinhole, vertical fovy, MuJoCo's axes)."""
    cam = scene.model.camera(camera).id
    pos = scene.data.cam_xpos[cam]
    axes = scene.data.cam_xmat[cam].reshape(3, 3)  # columns: camera x (right), y (up), z (backwards)
    local = axes.T @ (np.asarray(point) - pos)
    assert local[2] < 0, "the point is behind the camera"
    focal = (height / 2) / np.tan(np.radians(scene.model.cam_fovy[cam]) / 2)
    col = width / 2 + focal * local[0] / -local[2]
    row = height / 2 - focal * local[1] / -local[2]
    return int(np.floor(row)), int(np.floor(col))


def is_trail(pixel: np.ndarray) -> bool:
    """Magenta, lit or shaded: strong red, little green, blue between a third and all of the red.

    No viridis colour (dark purple to yellow), the ground, the sky, the white samples or the red
    end flag passes."""
    r, g, b = (int(v) for v in pixel)
    return r > 120 and g < 0.5 * r and 0.3 * r < b < 1.1 * r + 5


def trail_point(scene, leg: int, fraction: float) -> np.ndarray:
    a, b = (SCALE.to_world_xy(np.array(p)) for p in LEGS_XY[leg])
    xy = a + fraction * (b - a)
    from rover_sim.render.painter import TraversalPainter

    painter = TraversalPainter(scene, traversal())
    return np.array([*xy, float(scene.ground_at(xy[None])[0]) + painter.lift])


# --- pure numpy ---------------------------------------------------------------------------------


def test_frame_schedule_counts_start_legs_and_hold() -> None:
    trav = traversal()
    timing = VideoTiming(fps=10, speedup=2.0, hold_s=0.5)
    counts = frames_per_leg(trav.durations_s, timing)
    assert counts.tolist() == np.ceil(trav.durations_s * 10 / 2.0).astype(int).tolist()
    schedule = frame_schedule(trav, timing)
    assert len(schedule) == 1 + counts.sum() + 5
    assert schedule.completed[0] == 0 and schedule.completed[-1] == len(trav.legs)
    assert np.all(np.diff(schedule.completed) >= 0)


def test_duration_shares_exact_frame_total_and_rejects_too_short() -> None:
    trav = traversal()
    schedule = frame_schedule(trav, VideoTiming(fps=10, duration_s=3.0, hold_s=0.0))
    assert len(schedule) == 30
    with pytest.raises(RenderInputError, match="--duration"):
        frame_schedule(trav, VideoTiming(fps=1, duration_s=2.0, hold_s=0.0))


def test_max_frames_per_leg_caps_a_long_leg() -> None:
    legs = (np.array([[0.0, 0, 0, 0], [1000.0, 1, 0, 0]]), np.array([[0.0, 1, 0, 0], [1.0, 2, 0, 0]]))
    counts = frames_per_leg(Traversal(legs=legs, samples_xy_m=np.zeros((0, 2)), sample_legs=np.zeros(0)).durations_s,
                            VideoTiming(fps=30, speedup=1.0, max_frames_per_leg=40, max_duration_s=1e6))
    assert counts.tolist() == [40, 30]


def test_timing_and_settings_errors_say_what_to_pass() -> None:
    with pytest.raises(RenderInputError, match="fps must be a positive number"):
        VideoTiming(fps=0)
    with pytest.raises(RenderInputError, match=r"width must be an int in \[16"):
        RenderSettings(width=4)
    with pytest.raises(RenderInputError, match="leg 0 must be a finite"):
        Traversal(legs=(np.zeros((3, 2)),), samples_xy_m=np.zeros((0, 2)), sample_legs=np.zeros(0))


def test_a_video_too_long_to_schedule_is_refused_as_input() -> None:
    """A day of video (or a billion frames per second) is one input error, not an out-of-memory fault."""
    from rover_sim.render.timeline import MAX_VIDEO_FRAMES

    with pytest.raises(RenderInputError, match="at most 1,000,000"):
        VideoTiming(duration_s=1e9)
    with pytest.raises(RenderInputError, match="lower --fps"):
        VideoTiming(fps=1e9)
    hour = VideoTiming(duration_s=3600.0)  # a long video is still fine: 108,000 frames, start and hold included
    assert frames_per_leg(np.array([1.0, 2.0]), hour).sum() + 1 + 30 == 108_000 < MAX_VIDEO_FRAMES


def test_simplify_keeps_corners_and_drops_collinear_points() -> None:
    line = np.column_stack([np.linspace(0, 10, 101), np.zeros(101), np.zeros(101)])
    corner = np.vstack([line, np.column_stack([np.full(50, 10.0), np.linspace(0.2, 10, 50), np.zeros(50)])])
    keep = simplify(corner, 0.01)
    assert keep.tolist() == [0, 100, 150]


def test_headings_follow_travel_and_hold_when_still() -> None:
    xy = np.array([[0, 0], [1, 0], [1, 0], [1, 1], [1, 1]], dtype=float)
    yaw = headings(xy)
    assert np.allclose(yaw, [0, np.pi / 2, np.pi / 2, np.pi / 2, np.pi / 2])


def test_field_from_points_rejects_incomplete_grids() -> None:
    axis = np.linspace(0, 1, 4)
    gx, gy = np.meshgrid(axis, axis)
    pts = np.column_stack([gx.ravel(), gy.ravel()])
    field = FieldMap.from_points(pts[::-1], pts[::-1, 0])
    assert np.allclose(field.values, gx)
    with pytest.raises(RenderInputError, match="full 4 x 4 grid"):
        FieldMap.from_points(pts[1:], pts[1:, 0])


def test_unknown_backend_names_the_choices() -> None:
    from rover_sim.render.backend import create_context

    with pytest.raises(GLBackendError, match="one of egl, osmesa, glfw"):
        create_context(8, 8, backend="vulkan")


# --- GL -------------------------------------------------------------------------------------------


@pytest.mark.gl
@pytest.mark.parametrize("camera", ["top", "oblique"])
def test_trajectory_colour_where_a_trail_point_projects(gl: None, camera: str) -> None:
    from rover_sim.render.renderer import STILL
    from rover_sim.render.still import render_still

    scene = build()
    width, height = 320, 240
    image = render_still(scene, traversal(), cameras=[camera], settings=STILL.with_size(width, height))
    assert image.shape == (height, width, 3)
    for leg, fraction in ((0, 0.3), (1, 0.5), (2, 0.6)):
        row, col = project(scene, camera, trail_point(scene, leg, fraction), width, height)
        patch = image[max(row - 1, 0): row + 2, max(col - 1, 0): col + 2].reshape(-1, 3)
        assert any(is_trail(p) for p in patch), f"{camera}: no trail colour near ({row}, {col}): {patch.tolist()}"
    # Control: the grid centre is off the trail, so it shows the field, not the trail colour.
    row, col = project(scene, camera, [0.0, 0.0, float(scene.ground_at(np.zeros((1, 2)))[0])], width, height)
    assert not is_trail(image[row, col])
    assert tuple(TRAIL_RGBA[:3]) == (1.0, 0.1, 0.55)


@pytest.mark.gl
def test_still_is_not_blank_and_shows_both_views(gl: None) -> None:
    from rover_sim.render.renderer import STILL
    from rover_sim.render.still import render_still

    image = render_still(build(sheet=True), traversal(), settings=STILL.with_size(160, 120))
    assert image.shape == (120, 320, 3)
    for view in (image[:, :160], image[:, 160:]):
        assert view.std() > 20
        assert len(np.unique(view.reshape(-1, 3), axis=0)) > 200
    assert np.sum([is_trail(p) for p in image.reshape(-1, 3)]) > 20


@pytest.mark.gl
def test_renderer_is_a_context_manager_and_names_missing_cameras(gl: None) -> None:
    from rover_sim.render.renderer import OffscreenRenderer

    scene = build()
    with OffscreenRenderer(scene.model, RenderSettings(width=64, height=48)) as renderer:
        with pytest.raises(RenderInputError, match=r"camera 'side' does not exist; choose one of \['top'"):
            renderer.camera("side")
        renderer.update(scene.data, "top")
        assert renderer.render().shape == (48, 64, 3)
    with pytest.raises(RenderError, match="not open"):
        renderer.render()


def _render_in_worker(size: int) -> tuple[tuple[int, ...], float, str]:
    from rover_sim.render.backend import selected_backend
    from rover_sim.render.renderer import OffscreenRenderer

    scene = build()
    with OffscreenRenderer(scene.model, RenderSettings(width=size, height=size)) as renderer:
        renderer.update(scene.data, "oblique")
        image = renderer.render()
    return image.shape, float(image.std()), selected_backend()


@pytest.mark.gl
def test_renders_in_spawned_worker_processes(gl: None) -> None:
    with multiprocessing.get_context("spawn").Pool(2) as pool:
        results = pool.map(_render_in_worker, [48, 64])
    assert [r[0] for r in results] == [(48, 48, 3), (64, 64, 3)]
    assert all(r[1] > 5 for r in results)
    from rover_sim.render.backend import selected_backend

    assert all(r[2] == selected_backend() for r in results)


@pytest.mark.gl
def test_a_failing_context_names_the_packages_to_install(gl: None) -> None:
    code = ("from rover_sim.render.backend import create_context\n"
            "from rover_sim.render.errors import GLBackendError\n"
            "try:\n    create_context(8, 8, 'egl')\nexcept GLBackendError as exc:\n    print(exc)\n")
    env = dict(os.environ, MUJOCO_GL="egl", MUJOCO_EGL_DEVICE_ID="999")  # no such device
    out = subprocess.run([sys.executable, "-c", code], env=env, capture_output=True, text=True, timeout=60)
    assert "could not create an off-screen OpenGL context" in out.stdout
    assert "apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri" in out.stdout
    assert "MUJOCO_GL=osmesa" in out.stdout


def _wide_scene_and_leg():  # -> tuple[SceneModel, Traversal]
    """A 6 km map at true scale (the lunar window's size) and a 10 m straight leg across its middle."""
    from rover_sim.render.scene import SceneConfig, build_scene
    from rover_sim.terrain import TerrainConfig, sample_terrain
    from rover_sim.world import build_world

    true = WorldScale(horizontal_m=1.0, vertical_m=1.0)
    terrain = sample_terrain(lambda xy: 0.01 * xy[:, 0], (0.0, 6000.0, 0.0, 6000.0), true, TerrainConfig(cell_m=100.0))
    axis = np.linspace(100.0, 5900.0, 11)
    gx, gy = np.meshgrid(axis, axis)
    points = np.column_stack([gx.ravel(), gy.ravel()])
    field = FieldMap.from_points(points, np.sin(points[:, 0] / 1000.0), label="target")
    scene = build_scene(build_world(terrain), field, config=SceneConfig(display_cells=32, texture_px=128))
    x = np.linspace(3000.0, 3010.0, 21)
    leg = np.column_stack([2.0 * (x - x[0]), x, np.full_like(x, 3000.0), 0.01 * x])
    return scene, Traversal(legs=(leg,), samples_xy_m=leg[[0, -1], 1:3], sample_legs=np.array([0, 1]))


def test_the_chase_view_clips_centimetres_from_its_camera_the_overviews_at_mujocos_default() -> None:
    from rover_sim.render.scene import CHASE, CHASE_NEAR_M, OBLIQUE, TOP

    scene, _ = _wide_scene_and_leg()
    extent = float(scene.model.stat.extent)
    default = scene.overview_near
    assert default * extent > 50.0  # MuJoCo's 1 % of a 6 km model: farther than the chase camera sits
    scene.aim(CHASE)
    assert scene.model.vis.map.znear * extent == pytest.approx(CHASE_NEAR_M)
    for camera in (TOP, OBLIQUE):
        scene.aim(camera)
        assert scene.model.vis.map.znear == default


@pytest.mark.gl
def test_a_chase_view_of_a_map_kilometres_wide_shows_the_rover_and_its_trail(gl) -> None:
    """At true scale the map-sized default near plane (85 m) and trail (24 m radius) left a chase
    view with sky or a magenta wall only; its close-up sizes are the rover's."""
    from rover_sim.render.still import render_still

    scene, leg = _wide_scene_and_leg()
    image = render_still(scene, leg, cameras=["chase"], settings=RenderSettings(width=160, height=120)).astype(int)
    r, g, b = image[..., 0], image[..., 1], image[..., 2]
    trail = (np.abs(r - 255 * TRAIL_RGBA[0]) < 60) & (g < 90) & (np.abs(b - 255 * TRAIL_RGBA[2]) < 70)
    chassis = (r > 150) & (g > 130) & (b < 80)  # the yellow chassis
    assert 0.005 < trail.mean() < 0.2  # a line behind the rover, not a wall
    assert chassis.mean() > 0.01
