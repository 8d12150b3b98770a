"""What a campaign records about each surface: `costal.store.surfaces` (shared with ``costal run``)."""

from costal.store.surfaces import GRID_COLUMNS, grid_frame, surface_digest, surface_info

__all__ = ["GRID_COLUMNS", "grid_frame", "surface_digest", "surface_info"]
