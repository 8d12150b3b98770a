"""GeoTIFF rasters: read values, honour nodata, map pixels to projected metres.

Rasters are read with `tifffile` (LZW through `imagecodecs`). The georeferencing used is the
one the Shoemaker files carry: `ModelTiepointTag` (upper-left corner of the upper-left pixel)
and `ModelPixelScaleTag`; x grows with column, y falls with row. Two DEM encodings are
recognised: float metres (nodata from `GDAL_NODATA`), and the LOLA int16 half-metre encoding
(value x 0.5 = metres, nodata 32767).
"""

from __future__ import annotations

from dataclasses import dataclass
from functools import lru_cache
from pathlib import Path

import numpy as np

from costal.errors import DataError

_TAG_PIXEL_SCALE = 33550
_TAG_TIEPOINT = 33922
_TAG_GDAL_NODATA = 42113
LOLA_INT16_NODATA = 32767
LOLA_INT16_SCALE_M = 0.5  # metres per stored count in the LOLA polar DEM products


@dataclass(frozen=True, kw_only=True, eq=False)
class Raster:
    """A georeferenced single-band raster.

    Args:
        values: `(rows, cols)` float64, NaN where the file holds nodata.
        x0, y0: projected metres of the upper-left corner of the upper-left pixel.
        pixel_x, pixel_y: pixel size in metres (both positive; y falls with row).
        path: where it was read from.
    """

    values: np.ndarray
    x0: float
    y0: float
    pixel_x: float
    pixel_y: float
    path: Path

    @property
    def shape(self) -> tuple[int, int]:
        return self.values.shape  # type: ignore[return-value]

    def centres(self) -> tuple[np.ndarray, np.ndarray]:
        """Pixel-centre coordinates: `(cols,)` x metres and `(rows,)` y metres."""
        rows, cols = self.shape
        x = self.x0 + (np.arange(cols) + 0.5) * self.pixel_x
        y = self.y0 - (np.arange(rows) + 0.5) * self.pixel_y
        return x, y

    def same_grid(self, other: "Raster") -> bool:
        return (
            self.shape == other.shape
            and np.isclose(self.x0, other.x0)
            and np.isclose(self.y0, other.y0)
            and np.isclose(self.pixel_x, other.pixel_x)
            and np.isclose(self.pixel_y, other.pixel_y)
        )


def read_raster(path: str | Path, *, what: str, source_hint: str = "") -> Raster:
    """Read a single-band GeoTIFF.

    Args:
        path: file to read.
        what: what the file is for, used in error messages (e.g. "LAMP ratio raster").
        source_hint: where the file can be obtained, appended to the missing-file message.

    Raises:
        DataError: missing or unreadable file, missing georeferencing, no finite values.
    """
    path = Path(path).expanduser()
    if not path.is_file():
        hint = f" {source_hint}" if source_hint else ""
        raise DataError(f"{what} not found: {path}.{hint}")
    stat = path.stat()
    return _read_cached(path.resolve(), stat.st_mtime_ns, stat.st_size, what)


@lru_cache(maxsize=16)
def _read_cached(path: Path, mtime_ns: int, size: int, what: str) -> Raster:
    """Read once per (file, modification time, size) in a process; rasters are immutable."""
    import tifffile  # heavy codec stack: imported only when a raster is read

    try:
        with tifffile.TiffFile(path) as tif:
            page = tif.pages[0]
            raw = page.asarray()
            tags = {tag.code: tag.value for tag in page.tags.values()}
    except Exception as exc:  # tifffile raises many kinds; all mean "not a usable GeoTIFF"
        raise DataError(f"{what} {path} is not a readable GeoTIFF ({type(exc).__name__}: {exc})") from exc
    if raw.ndim != 2:
        raise DataError(f"{what} {path} must be a single-band 2-D raster, got shape {raw.shape}")
    if _TAG_PIXEL_SCALE not in tags or _TAG_TIEPOINT not in tags:
        raise DataError(
            f"{what} {path} has no ModelTiepoint/ModelPixelScale georeferencing; "
            "export it as a GeoTIFF with a geotransform"
        )
    values = _decode(raw, tags.get(_TAG_GDAL_NODATA))
    values.setflags(write=False)
    if not np.any(np.isfinite(values)):
        raise DataError(f"{what} {path} holds no valid (finite, non-nodata) values")
    scale = tags[_TAG_PIXEL_SCALE]
    tie = tags[_TAG_TIEPOINT]
    i, j = tie[0], tie[1]
    pixel_x, pixel_y = float(scale[0]), float(scale[1])
    return Raster(
        values=values,
        x0=float(tie[3]) - i * pixel_x,
        y0=float(tie[4]) + j * pixel_y,
        pixel_x=pixel_x,
        pixel_y=pixel_y,
        path=path,
    )


def _decode(raw: np.ndarray, gdal_nodata: object) -> np.ndarray:
    if raw.dtype == np.int16:
        values = raw.astype(float) * LOLA_INT16_SCALE_M
        values[raw == LOLA_INT16_NODATA] = np.nan
        if gdal_nodata is not None and float(str(gdal_nodata).strip("\x00 ")) != LOLA_INT16_NODATA:
            values[raw == int(float(str(gdal_nodata).strip("\x00 ")))] = np.nan
        return values
    values = raw.astype(float)
    if gdal_nodata is not None:
        text = str(gdal_nodata).strip("\x00 ")
        if text and text.lower() != "nan":
            values[raw == float(text)] = np.nan
    values[~np.isfinite(values)] = np.nan
    return values
