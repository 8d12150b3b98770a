"""The video's side panel: the map being learned and the error-versus-distance curve so far.

The panel changes only when a leg completes (a new sample, a refit), so `SidePanel` draws it once
per completed-leg count with matplotlib's Agg canvas (no pyplot, no global state) and returns the
cached image for every frame in between: per frame the panel costs a copy. Each draw blits: the
static parts (axes, ticks, labels, colour bar) are drawn once, an update redraws only the map,
the samples, the curve and the status line. Top: a map on the sample grid (the GP mean or
variance after each refit, or the observed values at the points sampled so far) with the
samples marked and the latest ringed. Bottom: RMSE against the distance driven, up to now, on
axes fixed for the whole run.
"""

from __future__ import annotations

from dataclasses import dataclass
from typing import Any

import numpy as np

from ..render.errors import RenderInputError

_DPI = 100
_FONT_PT = 7.5


@dataclass(frozen=True, kw_only=True, eq=False)
class PanelData:
    """What the panel shows after `c = 0 .. L` completed legs (arrays indexed by `c`).

    Args:
        bounds_m: `(x_min, x_max, y_min, y_max)` of the sample grid, world metres.
        distance_m: `(L + 1,)` distance driven, metres.
        rmse: `(L + 1,)` RMSE of the model against the truth (NaN before the first fit).
        samples_xy_m: `(n, 2)` sampled points, world metres, in the order taken.
        sample_values: `(n,)` observed values there.
        sample_legs: `(n,)` completed legs when each was taken.
        value_range: `(low, high)` of the colour map for values and means.
        maps: `(L + 1, rows, cols)` map after each count (row 0 at `y_min`), or None to show the
            observed samples only.
        map_label: what `maps` holds, e.g. ``"GP mean"`` or ``"GP variance"``.
        map_range: colour range of `maps`; None uses `value_range`.
        energy_J: `(L + 1,)` energy used, J, or None when not measured.
        title: first line of the panel (surface and policy).
    """

    bounds_m: tuple[float, float, float, float]
    distance_m: np.ndarray
    rmse: np.ndarray
    samples_xy_m: np.ndarray
    sample_values: np.ndarray
    sample_legs: np.ndarray
    value_range: tuple[float, float]
    maps: np.ndarray | None = None
    map_label: str = "observed samples"
    map_range: tuple[float, float] | None = None
    energy_J: np.ndarray | None = None
    title: str = ""

    def __post_init__(self) -> None:
        count = len(np.asarray(self.distance_m))
        if np.shape(self.rmse) != (count,):
            raise RenderInputError(f"PanelData.rmse must be ({count},) like distance_m, got {np.shape(self.rmse)}")
        if self.energy_J is not None and np.shape(self.energy_J) != (count,):
            raise RenderInputError(f"PanelData.energy_J must be ({count},) like distance_m, got {np.shape(self.energy_J)}")
        n = len(np.asarray(self.sample_values))
        if np.shape(self.samples_xy_m) != (n, 2) or np.shape(self.sample_legs) != (n,):
            raise RenderInputError("PanelData.samples_xy_m, sample_values and sample_legs must describe the same n samples")
        if self.maps is not None and (np.ndim(self.maps) != 3 or len(self.maps) != count):
            raise RenderInputError(f"PanelData.maps must be ({count}, rows, cols), got {np.shape(self.maps)}")

    @property
    def legs(self) -> int:
        return len(self.distance_m) - 1


class SidePanel:
    """Callable `completed -> (height, width, 3)` uint8 panel image (module docstring).

    Args:
        data: the run's series.
        width: panel width, pixels.
        height: panel height, pixels (the 3-D view's height).
        cmap: colour map of the map.
    """

    def __init__(self, data: PanelData, width: int, height: int, cmap: str = "viridis") -> None:
        from matplotlib.backends.backend_agg import FigureCanvasAgg
        from matplotlib.figure import Figure

        if width < 120 or height < 160:
            raise RenderInputError(f"the side panel needs at least 120 x 160 pixels, got {width} x {height}")
        self.data = data
        self.width, self.height = width, height
        self._cached: tuple[int, np.ndarray] | None = None
        fig = Figure(figsize=(width / _DPI, height / _DPI), dpi=_DPI, facecolor="white")
        self._canvas = FigureCanvasAgg(fig)
        fig.text(0.04, 0.985, data.title, fontsize=_FONT_PT + 0.5, va="top", weight="bold")
        self._status = fig.text(0.04, 0.945, "", fontsize=_FONT_PT, va="top")
        x0, x1, y0, y1 = data.bounds_m
        map_ax = fig.add_axes((0.14, 0.47, 0.62, 0.40))
        color_ax = fig.add_axes((0.80, 0.47, 0.04, 0.40))
        curve_ax = fig.add_axes((0.17, 0.08, 0.76, 0.28))
        for ax in (map_ax, color_ax, curve_ax):
            ax.tick_params(labelsize=_FONT_PT - 1)
        low, high = data.map_range or data.value_range
        self._map_ax = map_ax
        self._image: Any = None
        mappable: Any = None
        if data.maps is not None:
            self._image = map_ax.imshow(np.full(data.maps.shape[1:], np.nan), origin="lower", extent=(x0, x1, y0, y1),
                                        cmap=cmap, vmin=low, vmax=high, interpolation="bilinear", aspect="equal")
            mappable = self._image
        self._samples = map_ax.scatter([], [], c=[], s=12, cmap=cmap, vmin=data.value_range[0], vmax=data.value_range[1],
                                       edgecolors="white" if data.maps is not None else "black", linewidths=0.4)
        self._samples.set_clip_on(False)  # samples on the grid's edge stay whole
        if data.maps is None:
            mappable = self._samples
        (self._latest,) = map_ax.plot([], [], "o", ms=6, mfc="none", mec="#ff1a8c", mew=1.4)
        map_ax.set_xlim(x0, x1)
        map_ax.set_ylim(y0, y1)
        map_ax.set_aspect("equal")
        map_ax.set_title(data.map_label, fontsize=_FONT_PT)
        map_ax.set_xlabel("x (m)", fontsize=_FONT_PT - 1, labelpad=1)
        map_ax.set_ylabel("y (m)", fontsize=_FONT_PT - 1, labelpad=1)
        fig.colorbar(mappable, cax=color_ax)
        distance = np.asarray(data.distance_m, dtype=float)
        rmse = np.asarray(data.rmse, dtype=float)
        finite = rmse[np.isfinite(rmse)]
        curve_ax.set_xlim(0.0, max(float(distance[-1]), 1e-9) * 1.02)
        curve_ax.set_ylim(0.0, (float(finite.max()) if finite.size else 1.0) * 1.08)
        curve_ax.set_xlabel("distance driven (m)", fontsize=_FONT_PT - 1, labelpad=1)
        curve_ax.set_ylabel("RMSE", fontsize=_FONT_PT - 1, labelpad=1)
        curve_ax.grid(alpha=0.3, lw=0.5)
        (self._curve,) = curve_ax.plot([], [], color="#d6127a", lw=1.3)
        (self._now,) = curve_ax.plot([], [], "o", color="#d6127a", ms=3.5)
        self._fig = fig
        # Blitting: the axes, ticks, labels and colour bar are drawn once; each update restores
        # that background and draws only the changing artists (about 10x cheaper than a full draw).
        self._dynamic = [a for a in (self._image, self._samples, self._latest, self._curve, self._now, self._status)
                         if a is not None]
        for artist in self._dynamic:
            artist.set_animated(True)
        self._canvas.draw()
        self._background = self._canvas.copy_from_bbox(fig.bbox)

    def __call__(self, completed: int) -> np.ndarray:
        if not 0 <= completed <= self.data.legs:
            raise RenderInputError(f"completed legs must be in [0, {self.data.legs}], got {completed}")
        if self._cached is not None and self._cached[0] == completed:
            return self._cached[1]
        image = self._draw(completed)
        self._cached = (completed, image)
        return image

    def _draw(self, c: int) -> np.ndarray:
        d = self.data
        taken = np.asarray(d.sample_legs) <= c
        xy = np.asarray(d.samples_xy_m)[taken]
        self._samples.set_offsets(xy if len(xy) else np.zeros((0, 2)))
        self._samples.set_array(np.asarray(d.sample_values)[taken])
        self._latest.set_data(xy[-1:, 0], xy[-1:, 1])
        if self._image is not None and d.maps is not None:
            self._image.set_data(d.maps[c])
        distance = np.asarray(d.distance_m)[: c + 1]
        rmse = np.asarray(d.rmse)[: c + 1]
        fitted = np.isfinite(rmse)
        self._curve.set_data(distance[fitted], rmse[fitted])
        self._now.set_data(distance[fitted][-1:], rmse[fitted][-1:])
        status = f"leg {c}/{d.legs}   {len(xy)} samples   {distance[-1]:.0f} m"
        if d.energy_J is not None and np.isfinite(d.energy_J[c]):
            status += f"   {d.energy_J[c] / 1000:.1f} kJ"
        if fitted.any():
            status += f"   RMSE {rmse[fitted][-1]:.3f}"
        self._status.set_text(status)
        self._canvas.restore_region(self._background)
        for artist in self._dynamic:
            self._fig.draw_artist(artist)
        rgba = np.asarray(self._canvas.buffer_rgba())
        if rgba.shape[:2] != (self.height, self.width):
            raise RenderInputError(
                f"matplotlib drew the panel at {rgba.shape[1]} x {rgba.shape[0]} pixels instead of "
                f"{self.width} x {self.height}; use a panel size that is a whole number of pixels at {_DPI} dpi"
            )
        return np.ascontiguousarray(rgba[..., :3])
