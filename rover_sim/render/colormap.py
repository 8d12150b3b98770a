"""Colour maps as 256-entry lookup tables, so that colouring a field costs one numpy gather."""

from __future__ import annotations

import functools

import numpy as np

from ..render.errors import RenderInputError

_LEVELS = 256


@functools.lru_cache(maxsize=16)
def lookup_table(name: str) -> np.ndarray:
    """`(256, 3)` uint8 RGB table of matplotlib colour map `name` (read-only).

    Raises:
        RenderInputError: an unknown colour map (the message lists a few known ones).
    """
    import matplotlib

    try:
        cmap = matplotlib.colormaps[name]
    except KeyError as exc:
        raise RenderInputError(
            f"unknown colour map {name!r}; use a matplotlib name such as viridis, cividis, magma, terrain"
        ) from exc
    table = np.round(cmap(np.linspace(0.0, 1.0, _LEVELS))[:, :3] * 255).astype(np.uint8)
    table.setflags(write=False)
    return table


def colorize(values: np.ndarray, vmin: float, vmax: float, cmap: str = "viridis") -> np.ndarray:
    """Map `values` (any shape) onto colours; NaN becomes mid grey.

    Args:
        values: the field.
        vmin: value drawn with the first colour.
        vmax: value drawn with the last colour (equal to `vmin` draws everything with the first).
        cmap: matplotlib colour map name.

    Returns:
        `(*values.shape, 3)` uint8 RGB.
    """
    values = np.asarray(values, dtype=float)
    span = vmax - vmin
    unit = np.zeros_like(values) if not span > 0 else (values - vmin) / span
    index = np.clip(np.nan_to_num(unit, nan=0.0) * (_LEVELS - 1) + 0.5, 0, _LEVELS - 1).astype(np.intp)
    rgb = lookup_table(cmap)[index]
    rgb[np.isnan(values)] = 128
    return rgb
