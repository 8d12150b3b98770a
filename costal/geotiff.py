"""GeoTIFF rasters: read values, honour nodata, map pixels to projected metres.

Rasters are read with `tifffile` (LZW through `imagecodecs`). The georeferencing used is the
one the Shoemaker files carry: `ModelTiepointTag` (upper-left corner of the upper-left pixel)
and `ModelPixelScaleTag`; x grows with column, y falls with row. Two DEM encodings are
recognised for DEMs: float metres (nodata from `GDAL_NODATA`), and the LOLA int16 half-metre
encoding (value x 0.5 = metres, nodata 32767). Any other raster keeps its stored values (an int16
target is never rescaled); `Raster.stored_dtype` says what the file held, so a caller that needs
a float product (the LAMP ratio) can refuse an integer one.

Every malformed header is a one-line `DataError` naming the fix: a pixel scale that is zero,
negative or not finite, a short or non-finite tiepoint, a ``GDAL_NODATA`` tag that is not a
number, a non-numeric sample type, or a raster too large to read into memory.
"""

from __future__ import annotations

import logging
from collections.abc import Iterator
from contextlib import contextmanager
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
_MAX_PIXELS = 400_000_000  # ~3.2 GB as float64: larger rasters are refused before they are read


@dataclass(frozen=True, kw_only=True, eq=False)
class Raster:
    """A georeferenced single-band raster.

    Args:
        values: `(rows, cols)` float64, NaN where the file holds nodata.
        x0, y0: projected metres of the upper-left corner of the upper-left pixel.
        pixel_x, pixel_y: pixel size in metres (both positive; y falls with row).
        path: where it was read from.
        stored_dtype: the sample type in the file, e.g. ``"float32"`` or ``"int16"``.
    """

    values: np.ndarray
    x0: float
    y0: float
    pixel_x: float
    pixel_y: float
    path: Path
    stored_dtype: str = "float64"

    @property
    def shape(self) -> tuple[int, int]:
        rows, cols = self.values.shape
        return int(rows), int(cols)

    def centres(self) -> tuple[np.ndarray, np.ndarray]:
        """Pixel-centre coordinates: `(cols,)` x metres and `(rows,)` y metres."""
        rows, cols = self.shape
        x = self.x0 + (np.arange(cols) + 0.5) * self.pixel_x
        y = self.y0 - (np.arange(rows) + 0.5) * self.pixel_y
        return x, y

    def same_grid(self, other: "Raster") -> bool:
        return bool(
            self.shape == other.shape
            and np.isclose(self.x0, other.x0)
            and np.isclose(self.y0, other.y0)
            and np.isclose(self.pixel_x, other.pixel_x)
            and np.isclose(self.pixel_y, other.pixel_y)
        )


def read_raster(path: str | Path, *, what: str, source_hint: str = "", dem: bool = False) -> Raster:
    """Read a single-band GeoTIFF.

    Args:
        path: file to read.
        what: what the file is for, used in error messages (e.g. "LAMP ratio raster").
        source_hint: where the file can be obtained, appended to the missing-file message.
        dem: the raster is a DEM: int16 data are decoded as LOLA half-metres.

    Raises:
        DataError: missing or unreadable file, a malformed header, no finite values.
    """
    path = Path(path).expanduser()
    if path.is_dir():
        raise DataError(f"{what} {path} is a directory; give the GeoTIFF file inside it")
    if not path.is_file():
        hint = f" {source_hint}" if source_hint else ""
        raise DataError(f"{what} not found: {path}.{hint}")
    try:
        stat = path.stat()
    except OSError as exc:
        raise DataError(f"{what} {path} cannot be read ({exc.strerror}); check its permissions") from None
    return _read_cached(path.resolve(), stat.st_mtime_ns, stat.st_size, what, dem)


@contextmanager
def _tifffile_log() -> Iterator[list[str]]:
    """Collect what tifffile logs while a file is read (e.g. "invalid offset to first page" of a
    truncated file) instead of letting it reach stderr: the error names it on its one line."""
    messages: list[str] = []

    class _Collect(logging.Handler):
        def emit(self, record: logging.LogRecord) -> None:
            messages.append(record.getMessage())

    logger, handler = logging.getLogger("tifffile"), _Collect()
    propagate = logger.propagate
    logger.addHandler(handler)
    logger.propagate = False
    try:
        yield messages
    finally:
        logger.removeHandler(handler)
        logger.propagate = propagate


@lru_cache(maxsize=16)
def _read_cached(path: Path, mtime_ns: int, size: int, what: str, dem: bool) -> Raster:
    """Read once per (file, modification time, size, role) in a process; rasters are immutable."""
    import tifffile  # heavy codec stack: imported only when a raster is read

    try:
        with _tifffile_log() as logged, tifffile.TiffFile(path) as tif:
            page = tif.pages[0]
            shape = tuple(int(n) for n in page.shape)
            if int(np.prod(shape, dtype=float)) > _MAX_PIXELS:
                raise DataError(f"{what} {path} has {shape} pixels, more than the {_MAX_PIXELS} this reader holds in "
                                "memory; crop it to the area of interest (e.g. gdal_translate -projwin)")
            raw = page.asarray()
            tags = {tag.code: tag.value for tag in page.tags.values()}  # type: ignore[union-attr]  # pages, not frames
    except DataError:
        raise
    except MemoryError:
        raise DataError(f"{what} {path} does not fit in memory; crop it to the area of interest") from None
    except Exception as exc:  # tifffile raises many kinds; all mean "not a usable GeoTIFF"
        detail = "; ".join([*logged, f"{type(exc).__name__}: {exc}"])
        raise DataError(f"{what} {path} is not a readable GeoTIFF ({detail})") from exc
    if raw.ndim != 2:
        raise DataError(f"{what} {path} must be a single-band 2-D raster, got shape {raw.shape}")
    if raw.dtype.kind not in "iuf":
        raise DataError(f"{what} {path} holds {raw.dtype} samples; export it with integer or float samples")
    if _TAG_PIXEL_SCALE not in tags or _TAG_TIEPOINT not in tags:
        raise DataError(
            f"{what} {path} has no ModelTiepoint/ModelPixelScale georeferencing; "
            "export it as a GeoTIFF with a geotransform"
        )
    scale = _numbers(tags[_TAG_PIXEL_SCALE], 2)
    tie = _numbers(tags[_TAG_TIEPOINT], 6)
    if scale is None or not all(np.isfinite(scale[:2])) or min(scale[:2]) <= 0:
        raise DataError(
            f"{what} {path}: ModelPixelScale {tags[_TAG_PIXEL_SCALE]!r} must give a positive, finite pixel size "
            "in x and y; fix the georeferencing (e.g. gdal_edit.py -tr XRES YRES FILE)"
        )
    if tie is None or not all(np.isfinite(tie[:6])):
        raise DataError(
            f"{what} {path}: ModelTiepoint {tags[_TAG_TIEPOINT]!r} must hold 6 finite numbers (pixel i, j, k and "
            "x, y, z); fix the georeferencing (e.g. gdal_edit.py -a_ullr ULX ULY LRX LRY FILE)"
        )
    nodata = _nodata(tags.get(_TAG_GDAL_NODATA), what, path)
    values = _decode(raw, nodata, dem=dem)
    values.setflags(write=False)
    if not np.any(np.isfinite(values)):
        raise DataError(f"{what} {path} holds no valid (finite, non-nodata) values")
    i, j = tie[0], tie[1]
    pixel_x, pixel_y = scale[0], scale[1]
    return Raster(
        values=values,
        x0=tie[3] - i * pixel_x,
        y0=tie[4] + j * pixel_y,
        pixel_x=pixel_x,
        pixel_y=pixel_y,
        path=path,
        stored_dtype=str(raw.dtype),
    )


def _numbers(value: object, count: int) -> list[float] | None:
    """The first `count` entries of a numeric TIFF tag as floats, or None when it has fewer."""
    try:
        numbers = [float(v) for v in np.ravel(np.asarray(value, dtype=object))]
    except (TypeError, ValueError):
        return None
    return numbers if len(numbers) >= count else None


def _nodata(tag: object, what: str, path: Path) -> float | None:
    """The ``GDAL_NODATA`` value (NaN allowed), or None when the tag is absent or empty."""
    if tag is None:
        return None
    text = (tag.decode("latin-1") if isinstance(tag, bytes) else str(tag)).strip("\x00 \t\n")
    if not text:
        return None
    try:
        return float(text)
    except ValueError:
        raise DataError(
            f"{what} {path}: its GDAL_NODATA tag {text[:40]!r} is not a number; set it "
            "(gdal_edit.py -a_nodata VALUE FILE) or remove it (gdal_edit.py -unsetnodata FILE)"
        ) from None


def _decode(raw: np.ndarray, nodata: float | None, *, dem: bool) -> np.ndarray:
    values = raw.astype(float)
    if nodata is not None and np.isfinite(nodata):
        values[raw == nodata] = np.nan
    if dem and raw.dtype == np.int16:
        values *= LOLA_INT16_SCALE_M
        values[raw == LOLA_INT16_NODATA] = np.nan
    values[~np.isfinite(values)] = np.nan
    return values
