"""Surfaces registry: the paper's environments and user-added ones.

`get_surface(name, **options)` builds (and caches per process) a registered surface. Users add
surfaces without editing the package: `register_surface(name, factory)` from Python, a
``costal.surfaces`` entry point, or a ``module:callable`` spec wherever a name is accepted.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from importlib.metadata import entry_points
from typing import Any

from costal.errors import InputError
from costal.registry import Registry
from costal.surfaces.analytic import build_parabola, build_townsend, surface_from_function
from costal.surfaces.base import Surface, square_grid
from costal.surfaces.lunar import LUNAR_DIR_ENV, build_lunar, surface_from_geotiffs

SURFACES: Registry[Surface] = Registry("surface")
SURFACES.register("parabola", build_parabola, "noisy Parabola, 21 x 21 on [-1, 1]^2 (Eq. 7)")
SURFACES.register("townsend", build_townsend, "noisy Townsend, 21 x 21 on [-2.5, 2.5]^2 (Eq. 8)")
SURFACES.register("lunar", build_lunar, "Shoemaker crater LAMP ratio over a DEM, 25 x 25 km-window")


def register_surface(name: str, factory: Callable[..., Surface], summary: str = "") -> None:
    """Register a user surface factory (called with the surface options as keywords)."""
    SURFACES.register(name, factory, summary or f"user surface {name}")


def _load_entry_points() -> None:
    for ep in entry_points(group="costal.surfaces"):
        if ep.name not in SURFACES:
            SURFACES.register(ep.name, ep.load(), f"plugin surface from {ep.value}")


def get_surface(name: str, **options: Any) -> Surface:
    """Build surface `name` (a registered name or a ``module:callable`` spec).

    Options are passed to the factory (e.g. ``lamp=``, ``dem=`` for ``lunar``); options that are
    None are left out. Rasters are cached per process (`costal.geotiff.read_raster`).
    """
    options = {k: v for k, v in options.items() if v is not None}
    if ":" in name and name not in SURFACES:
        return _from_spec(name, options)
    if name not in SURFACES:
        _load_entry_points()
    factory = SURFACES.get(name).factory
    try:
        return factory(**options)
    except TypeError as exc:
        raise InputError(f"surface {name!r} does not accept options {options}: {exc}") from exc


def _from_spec(spec: str, options: dict[str, Any]) -> Surface:
    module_name, _, attr = spec.partition(":")
    try:
        factory = getattr(importlib.import_module(module_name), attr)
    except (ImportError, AttributeError) as exc:
        raise InputError(
            f"surface spec {spec!r}: cannot import {attr!r} from module {module_name!r} ({exc}); "
            f"use a registered name ({', '.join(SURFACES.names())}) or an importable module:callable"
        ) from exc
    surface = factory(**options)
    if not isinstance(surface, Surface):
        raise InputError(f"surface spec {spec!r} returned {type(surface).__name__}, expected a costal Surface")
    return surface


__all__ = [
    "LUNAR_DIR_ENV",
    "SURFACES",
    "Surface",
    "get_surface",
    "register_surface",
    "square_grid",
    "surface_from_function",
    "surface_from_geotiffs",
]
