"""Draws a traversal into a scene at a moment: the trail so far, samples taken, flags, the rover.

The trail is the path simplified to within `trail_tolerance_m` (`simplify`), drawn as capsules
floating `lift_m` above the drawn terrain. Samples are
spheres, the start a green and the end a red flag. Sizes default to fractions of the sample
grid's width, so a 20 m and a 25 km surface look alike.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..render.errors import RenderInputError
from ..render.overlay import Layers, RoverPainter, capsule, cylinder, sphere
from ..render.pose import RoverPuppet
from ..render.scene import SceneModel
from ..render.timeline import Traversal

TRAIL_RGBA = (1.0, 0.1, 0.55, 1.0)  # magenta: absent from viridis/cividis, the default field maps


@dataclass(frozen=True, kw_only=True)
class OverlayStyle:
    """Colours and sizes of the drawn traversal; None sizes scale with the grid width `w` (in a
    close-up, `TraversalPainter(close_up=True)`, at rover scale: the trail's radius at most a tenth
    of its track, a tyre-track line, and a sample marker's at most a quarter, under the chassis).

    Args:
        trail_rgba: trajectory colour.
        trail_radius_m: capsule radius, metres (default `w / 250`).
        trail_tolerance_m: largest gap between the drawn and the recorded path, metres (default
            half the trail radius).
        sample_rgba: sample marker colour.
        sample_radius_m: sample marker radius, metres (default `w / 110`).
        start_rgba: start flag colour.
        end_rgba: end flag colour.
        flag_height_m: flag height, metres (default `w / 12`).
        lift_m: trail height above the drawn terrain, metres (default `1.5 * trail_radius_m`).
        rover: draw the rover.
    """

    trail_rgba: tuple[float, float, float, float] = TRAIL_RGBA
    trail_radius_m: float | None = None
    trail_tolerance_m: float | None = None
    sample_rgba: tuple[float, float, float, float] = (1.0, 1.0, 1.0, 1.0)
    sample_radius_m: float | None = None
    start_rgba: tuple[float, float, float, float] = (0.1, 0.85, 0.2, 1.0)
    end_rgba: tuple[float, float, float, float] = (0.95, 0.15, 0.1, 1.0)
    flag_height_m: float | None = None
    lift_m: float | None = None
    rover: bool = True

    def __post_init__(self) -> None:
        for name in ("trail_rgba", "sample_rgba", "start_rgba", "end_rgba"):
            value = getattr(self, name)
            if len(value) != 4 or not all(0 <= c <= 1 for c in value):
                raise RenderInputError(f"OverlayStyle.{name} must be four values in [0, 1], got {value!r}")
        for name in ("trail_radius_m", "trail_tolerance_m", "sample_radius_m", "flag_height_m", "lift_m"):
            value = getattr(self, name)
            if value is not None and not value > 0:
                raise RenderInputError(f"OverlayStyle.{name} must be None or > 0 metres, got {value!r}")


def simplify(points: np.ndarray, tolerance: float) -> np.ndarray:
    """Indices of the vertices Ramer-Douglas-Peucker keeps: every point of `(n, d)` `points` lies
    within `tolerance` of the kept polyline. The first and last points are always kept."""
    n = len(points)
    keep = np.zeros(n, dtype=bool)
    keep[[0, n - 1]] = True
    stack = [(0, n - 1)]
    while stack:
        a, b = stack.pop()
        if b - a < 2:
            continue
        chord = points[b] - points[a]
        rel = points[a + 1: b] - points[a]
        length = float(np.linalg.norm(chord))
        if length > 0:
            along = np.clip(rel @ chord / length**2, 0.0, 1.0)
            gap = np.linalg.norm(rel - along[:, None] * chord, axis=1)
        else:
            gap = np.linalg.norm(rel, axis=1)
        worst = int(np.argmax(gap))
        if gap[worst] > tolerance:
            mid = a + 1 + worst
            keep[mid] = True
            stack += [(a, mid), (mid, b)]
    return np.flatnonzero(keep)


class TraversalPainter:
    """Draws `traversal` into frames of `scene` (module docstring).

    Args:
        scene: the scene model.
        traversal: the run's motion.
        style: colours and sizes.
        close_up: the view is close to the rover (``chase``): default sizes stay within the
            rover's (`OverlayStyle`): a trail sized for the map (24 m at `w / 250` on the lunar window at
            true scale, 0.24 m on a 60 m map) would hide the rover it follows.

    Attributes:
        flags: draw the start and end flags (set before `start`).
    """

    def __init__(self, scene: SceneModel, traversal: Traversal, style: OverlayStyle | None = None, *,
                 close_up: bool = False) -> None:
        self.flags = True  # set False for close-up (chase) views, where a flag would hide the rover
        self.scene = scene
        self.traversal = traversal
        self.style = style = style or OverlayStyle()
        x0, x1, y0, y1 = scene.field.bounds_m
        width = max(x1 - x0, y1 - y0)
        track = scene.world.params.track_m if close_up else math.inf
        self.radius = style.trail_radius_m or min(width / 250, track / 10)
        self.lift = style.lift_m or 1.5 * self.radius
        self.marker = style.sample_radius_m or min(width / 110, track / 4)
        self.flag = style.flag_height_m or width / 12
        self._rgba = {k: np.asarray(getattr(style, f"{k}_rgba"), dtype=np.float32) for k in ("trail", "sample", "start", "end")}
        self.vertices, self.clock = self._trail(style.trail_tolerance_m or 0.5 * self.radius)
        self.samples = np.column_stack([traversal.samples_xy_m, scene.ground_at(traversal.samples_xy_m) + 0.6 * self.marker])
        self.puppet = RoverPuppet(scene.world, None if scene.relief is None else scene.relief.ground_at)
        self.at_xy = np.asarray(traversal.legs[0][0, 1:3], dtype=float)
        """Where the rover was drawn last, world metres (the drawn relief tile follows it)."""
        self.rover = RoverPainter(scene.world.model)
        self._drawn_vertices = 0
        self._drawn_samples = 0

    def _trail(self, tolerance_m: float) -> tuple[np.ndarray, np.ndarray]:
        """Trail vertices lifted above the drawn terrain, and their traversal clock.

        The path is resampled every `tolerance_m` (so the lifted trail follows the terrain, not
        the chords between recorded points), then simplified (Ramer-Douglas-Peucker in 3-D) to
        the fewest vertices within `tolerance_m` of it: a straight kinematic leg becomes one
        capsule, a rover leg a handful, and drawing stays cheap for thousands of legs.
        """
        xyz, clock = self.traversal.path()
        step = np.linalg.norm(np.diff(xyz[:, :2], axis=0), axis=1)
        s = np.concatenate([[0.0], np.cumsum(step)])
        fine = np.unique(np.concatenate([s, np.arange(0.0, s[-1], tolerance_m)]))
        xy = np.column_stack([np.interp(fine, s, xyz[:, 0]), np.interp(fine, s, xyz[:, 1])])
        clock = np.interp(fine, s, clock)
        lifted = np.column_stack([xy, self.scene.ground_at(xy) + self.lift])
        keep = simplify(lifted, tolerance_m)
        return lifted[keep], clock[keep]

    def _lifted(self, xy: np.ndarray) -> np.ndarray:
        return np.array([xy[0], xy[1], float(self.scene.ground_at(xy[None])[0]) + self.lift])

    def start(self, layers: Layers) -> None:
        """Begin a sequence of frames in `layers` (record layer empty)."""
        self._drawn_vertices = 1  # the first vertex starts the trail; segments end at later ones
        self._drawn_samples = 0
        if self.flags:
            first = self.traversal.legs[0][0, 1:3]
            cylinder(layers.keep(), self._ground(first), self.flag, self.marker * 0.6, self._rgba["start"])

    def _ground(self, xy: np.ndarray) -> np.ndarray:
        return np.array([xy[0], xy[1], float(self.scene.ground_at(np.asarray(xy)[None])[0])])

    def draw(self, layers: Layers, leg: int, t_s: float, completed: int) -> None:
        """Draw the moment `t_s` seconds into leg `leg` with `completed` legs done."""
        layers.new_frame()
        position, yaw, progress = self.traversal.pose(leg, t_s)
        self.at_xy = np.asarray(position[:2], dtype=float)
        now = leg + progress
        rgba = self._rgba["trail"]
        while self._drawn_vertices < len(self.vertices) and self.clock[self._drawn_vertices] <= now + 1e-12:
            i = self._drawn_vertices
            capsule(layers.keep(), self.vertices[i - 1], self.vertices[i], self.radius, rgba)
            self._drawn_vertices += 1
        legs = self.traversal.sample_legs
        while self._drawn_samples < len(legs) and legs[self._drawn_samples] <= completed:
            sphere(layers.keep(), self.samples[self._drawn_samples], self.marker, self._rgba["sample"])
            self._drawn_samples += 1
        tip = self._lifted(position[:2])
        if self._drawn_vertices < len(self.vertices):  # the part of the current segment driven so far
            capsule(layers.tail(), self.vertices[self._drawn_vertices - 1], tip, self.radius, rgba)
        if self.flags and completed >= len(self.traversal.legs):
            cylinder(layers.tail(), self._ground(position[:2]), self.flag, self.marker * 0.6, self._rgba["end"])
        z = position[2] if self.traversal.z_is_chassis else None
        data = self.puppet.place(position[:2], yaw, z)
        if self.style.rover:
            self.rover.paint(layers, data)

    def finish(self, layers: Layers) -> None:
        """Draw the final moment of the traversal."""
        last = len(self.traversal.legs) - 1
        self.draw(layers, last, float(self.traversal.durations_s[last]), last + 1)
