"""Still images of a finished traversal: one view per camera, side by side, written as PNG."""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

import numpy as np

from ..render.errors import RenderInputError
from ..render.overlay import Layers
from ..render.painter import OverlayStyle, TraversalPainter
from ..render.relief_view import RELIEF_LABEL
from ..render.renderer import STILL, OffscreenRenderer, RenderSettings
from ..render.scene import CAMERAS, CHASE, SHEET_GROUP, TOP, SceneModel
from ..render.timeline import Traversal

DEFAULT_STILL_CAMERAS = ("top", "oblique")


def render_still(scene: SceneModel, traversal: Traversal, *, cameras: Sequence[str] = DEFAULT_STILL_CAMERAS,
                 settings: RenderSettings = STILL, style: OverlayStyle | None = None) -> np.ndarray:
    """Render the end of `traversal`: the whole trail, every sample, start and end flags, the rover.

    A GP-mean sheet, if the scene has one, shows in every view but the top-down one. A scene that
    draws synthetic relief shows the tile under the rover's last pose, labelled
    (`rover_sim.render.relief_view`).

    Args:
        scene: the scene model (terrain coloured by the field, optional GP-mean sheet).
        traversal: the run's motion.
        cameras: one image per camera, left to right (``top``, ``oblique``, ``chase``).
        settings: image size (per view) and effects; `STILL` has shadows and multisampling.
        style: colours and sizes of the overlay.

    Returns:
        `(height, width * len(cameras), 3)` uint8 RGB.

    Raises:
        RenderInputError: an unknown camera or no camera.
        GLBackendError: no GL context could be created.
    """
    cameras = list(cameras)
    unknown = [c for c in cameras if c not in CAMERAS]
    if not cameras or unknown:
        raise RenderInputError(f"cameras must be a non-empty list of {CAMERAS}, got {cameras}")
    if scene.relief is not None:
        last = len(traversal.legs) - 1
        scene.show_relief(traversal.pose(last, float(traversal.durations_s[last]))[0][None, :2])
    painters = {close: TraversalPainter(scene, traversal, style, close_up=close) for close in {c == CHASE for c in cameras}}
    views = []
    with OffscreenRenderer(scene.model, settings) as renderer:
        renderer.label = None if scene.relief is None else RELIEF_LABEL
        for camera in cameras:
            painter = painters[camera == CHASE]
            renderer.option.geomgroup[SHEET_GROUP] = camera != TOP  # a sheet seen from above hides the trail
            scene.aim(camera)
            mjv_scene = renderer.update(scene.data, camera)
            scene.adjust(mjv_scene)
            layers = Layers(mjv_scene)
            painter.flags = camera != CHASE
            painter.start(layers)
            painter.finish(layers)
            if camera == CHASE:
                scene.set_chase(*painter.puppet.chase_camera())
                renderer.update_camera(scene.data, camera)
            views.append(renderer.render())
    return np.concatenate(views, axis=1)


def write_png(path: str | Path, image: np.ndarray) -> Path:
    """Write `(h, w, 3)` uint8 `image` to `path` as PNG (folders created); returns the path."""
    import imageio.v3 as iio

    path = Path(path)
    if path.suffix.lower() != ".png":
        raise RenderInputError(f"still images are PNG: give a path ending in .png, got {str(path)!r}")
    path.parent.mkdir(parents=True, exist_ok=True)
    iio.imwrite(path, image)
    return path
