"""Traversal videos: the 3-D view with the trail growing, an optional side panel, H.264 MP4.

Frames follow `rover_sim.render.timeline.frame_schedule`. Each frame poses the rover, appends the
trail and samples reached since the previous frame (`rover_sim.render.overlay.Layers`), renders,
and places the side panel (`panel(completed)`, an image the height of the view, cached by the
caller per completed leg) to the right. A scene that draws synthetic relief moves its tile to the
rover at each frame that crosses a stride line and labels the view (`rover_sim.render.relief_view`).
Frames stream to ffmpeg (imageio-ffmpeg, libx264,
yuv420p), which encodes in its own process while the next frame renders.
"""

from __future__ import annotations

import os
import time
from collections.abc import Callable
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np

from ..render.errors import RenderError, RenderInputError
from ..render.overlay import Layers
from ..render.painter import OverlayStyle, TraversalPainter
from ..render.relief_view import RELIEF_LABEL
from ..render.renderer import VIDEO, OffscreenRenderer, RenderSettings
from ..render.scene import CAMERAS, CHASE, SceneModel
from ..render.timeline import Traversal, VideoTiming, frame_schedule

Panel = Callable[[int], np.ndarray]
"""`completed legs -> (height, panel_width, 3)` uint8 image shown right of the 3-D view."""

_QUALITY = 7  # imageio-ffmpeg quality scale 0-10; 7 keeps thin trails crisp at modest size


@dataclass(frozen=True)
class VideoReport:
    """What `render_video` wrote.

    Args:
        path: the MP4 file.
        frames: frames written.
        size: `(width, height)` of a frame, pixels.
        fps: frames per second.
        seconds: wall time of the whole render, seconds.
    """

    path: Path
    frames: int
    size: tuple[int, int]
    fps: float
    seconds: float


def render_video(scene: SceneModel, traversal: Traversal, path: str | Path, *, camera: str = "oblique",
                 timing: VideoTiming | None = None, settings: RenderSettings = VIDEO, panel: Panel | None = None,
                 panel_width: int = 0, style: OverlayStyle | None = None, progress: bool = False) -> VideoReport:
    """Render `traversal` as an MP4 video (module docstring).

    Args:
        scene: the scene model.
        traversal: the run's motion.
        path: output file, ``.mp4``.
        camera: ``oblique`` (overview), ``top`` or ``chase``.
        timing: frame rate and time compression.
        settings: size of the 3-D view and effects; `VIDEO` is the fast preset.
        panel: side panel images, or None for the 3-D view alone.
        panel_width: width of the panel images, pixels (required with `panel`).
        style: colours and sizes of the overlay.
        progress: show a tqdm progress bar.

    Raises:
        RenderInputError: a bad path, camera or size (H.264 needs even frame sizes).
        GLBackendError: no GL context could be created.
        RenderError: ffmpeg failed.
    """
    start = time.perf_counter()
    path = Path(path)
    width, height = _frame_size(path, camera, settings, panel, panel_width)
    timing = timing or VideoTiming()
    schedule = frame_schedule(traversal, timing)
    if scene.relief is not None:
        scene.show_relief(np.array([traversal.pose(int(leg), float(t_s))[0][:2]
                                    for leg, t_s in zip(schedule.leg, schedule.t_s)]))
    painter = TraversalPainter(scene, traversal, style, close_up=camera == CHASE)
    path.parent.mkdir(parents=True, exist_ok=True)
    # Encode into a hidden file beside `path` and rename it at the end: a failed render leaves
    # neither a truncated video nor a missing one where a video of the user's already was.
    partial = path.with_name(f".{path.stem}.{os.getpid()}.partial.mp4")
    bar = _progress(len(schedule), path.name) if progress else None
    try:
        written = _encode(scene, painter, schedule, partial, camera=camera, fps=timing.fps, settings=settings,
                          panel=panel, size=(width, height), bar=bar)
        os.replace(partial, path)
    except (BrokenPipeError, OSError) as exc:
        raise RenderError(f"ffmpeg could not write {path} ({exc}); check the folder is writable and that "
                          "imageio-ffmpeg works (`costal doctor`)") from exc
    finally:
        if bar is not None:
            bar.close()
        partial.unlink(missing_ok=True)
    return VideoReport(path=path, frames=written, size=(width, height), fps=timing.fps,
                       seconds=time.perf_counter() - start)


def _frame_size(path: Path, camera: str, settings: RenderSettings, panel: Panel | None,
                panel_width: int) -> tuple[int, int]:
    """`(width, height)` of a frame, after checking the path, camera and sizes."""
    if path.suffix.lower() != ".mp4":
        raise RenderInputError(f"videos are MP4 (H.264): give a path ending in .mp4, got {str(path)!r}")
    if camera not in CAMERAS:
        raise RenderInputError(f"camera must be one of {CAMERAS}, got {camera!r}")
    if (panel is None) != (panel_width == 0):
        raise RenderInputError("give both panel and panel_width (> 0 pixels), or neither")
    width, height = settings.width + panel_width, settings.height
    if width % 2 or height % 2:
        raise RenderInputError(
            f"H.264 (yuv420p) needs even frame sizes, got {width} x {height} (view {settings.width} + panel "
            f"{panel_width}); use an even --width, --height and panel width"
        )
    return width, height


def _encode(scene: SceneModel, painter: TraversalPainter, schedule: Any, out: Path, *, camera: str, fps: float,
            settings: RenderSettings, panel: Panel | None, size: tuple[int, int], bar: Any) -> int:
    """Render every scheduled frame into ffmpeg's pipe; returns the frames written."""
    import imageio_ffmpeg

    width, height = size
    frame = np.zeros((height, width, 3), dtype=np.uint8)
    view = frame[:, : settings.width]
    writer = imageio_ffmpeg.write_frames(str(out), (width, height), fps=fps, codec="libx264",
                                         pix_fmt_out="yuv420p", quality=_QUALITY, macro_block_size=2,
                                         ffmpeg_log_level="error")
    written = 0
    try:
        writer.send(None)
        with OffscreenRenderer(scene.model, settings) as renderer:
            renderer.label = None if scene.relief is None else RELIEF_LABEL
            scene.aim(camera)
            mjv_scene = renderer.update(scene.data, camera)
            scene.adjust(mjv_scene)
            layers = Layers(mjv_scene)
            painter.flags = camera != CHASE
            painter.start(layers)
            for leg, t_s, completed in zip(schedule.leg, schedule.t_s, schedule.completed):
                painter.draw(layers, int(leg), float(t_s), int(completed))
                if scene.relief is not None and scene.relief.place(scene.model, painter.at_xy):
                    scene.relief.sync(scene.model, mjv_scene, renderer.upload_hfield)
                if camera == CHASE:
                    scene.set_chase(*painter.puppet.chase_camera())
                    renderer.update_camera(scene.data, camera)
                renderer.render(out=view)
                if panel is not None:
                    frame[:, settings.width:] = _checked(panel(int(completed)), (height, width - settings.width, 3))
                writer.send(frame)
                written += 1
                if bar is not None:
                    bar.update(1)
    finally:
        writer.close()  # waits for ffmpeg to finish the file
    return written


def _checked(image: np.ndarray, shape: tuple[int, int, int]) -> np.ndarray:
    if image.shape != shape or image.dtype != np.uint8:
        raise RenderInputError(f"the side panel must return {shape} uint8 images, got {image.shape} {image.dtype}")
    return image


def _progress(total: int, label: str) -> Any:
    from tqdm import tqdm

    return tqdm(total=total, desc=f"render {label}", unit="frame", leave=False)
