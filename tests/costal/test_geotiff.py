"""GeoTIFF reading: encodings, nodata, georeferencing and bad files, on rasters made here."""

from pathlib import Path

import numpy as np
import pytest
import tifffile

from costal.errors import DataError
from costal.geotiff import read_raster
from costal.surfaces import get_surface, surface_from_geotiffs
from costal.surfaces.lunar import LAMP_FILE, STANDIN_DEM_FILE

PIXEL = 250.0
X0, Y0 = 10_000.0, 50_000.0


def write_geotiff(path: Path, data: np.ndarray, *, pixel=PIXEL, x0=X0, y0=Y0, nodata: str | None = "-9999") -> Path:
    tags = [(33550, 12, 3, (pixel, pixel, 0.0), False), (33922, 12, 6, (0.0, 0.0, 0.0, x0, y0, 0.0), False)]
    if nodata is not None:
        tags.append((42113, 2, 0, nodata, False))
    tifffile.imwrite(path, data, extratags=tags)
    return path


def smooth_field(rows=40, cols=40):
    r, c = np.mgrid[0:rows, 0:cols]
    return (1.0 + 0.2 * np.sin(r / 6.0) * np.cos(c / 5.0)).astype(np.float32)


def test_float_raster_nodata_and_centres(tmp_path):
    data = smooth_field(4, 5)
    data[1, 2] = -9999
    raster = read_raster(write_geotiff(tmp_path / "a.tif", data), what="test raster")
    assert raster.shape == (4, 5) and np.isnan(raster.values[1, 2])
    x, y = raster.centres()
    assert x[0] == X0 + PIXEL / 2 and y[0] == Y0 - PIXEL / 2


def test_lola_int16_half_metre_encoding(tmp_path):
    counts = np.array([[-7700, 100], [32767, 0]], dtype=np.int16)
    raster = read_raster(write_geotiff(tmp_path / "lola.tif", counts, nodata=None), what="DEM")
    assert raster.values[0, 0] == -3850.0 and raster.values[0, 1] == 50.0
    assert np.isnan(raster.values[1, 0])


@pytest.mark.parametrize("fill", [np.nan, np.inf, -9999.0])
def test_all_invalid_raster_is_rejected(tmp_path, fill):
    data = np.full((5, 5), fill, dtype=np.float32)
    with pytest.raises(DataError, match="holds no valid"):
        read_raster(write_geotiff(tmp_path / "bad.tif", data), what="LAMP ratio raster")


def test_not_a_tiff_and_missing_georeferencing(tmp_path):
    junk = tmp_path / "junk.tif"
    junk.write_bytes(b"this is not a tiff")
    with pytest.raises(DataError, match="not a readable GeoTIFF"):
        read_raster(junk, what="DEM")
    plain = tmp_path / "plain.tif"
    tifffile.imwrite(plain, smooth_field(4, 4))
    with pytest.raises(DataError, match="no ModelTiepoint/ModelPixelScale"):
        read_raster(plain, what="DEM")


def test_surface_from_a_pair_of_geotiffs(tmp_path):
    target = write_geotiff(tmp_path / "t.tif", smooth_field())
    dem = write_geotiff(tmp_path / "d.tif", (smooth_field() * 100).astype(np.float32))
    s = surface_from_geotiffs("mine", target=target, dem=dem, half_width_km=2.0)
    assert s.shape == (17, 17) and s.dx == 0.25 and s.budget == 289 // 4
    assert np.all(np.isfinite(s.elevation_at(s.points)))


def test_dem_on_a_finer_grid_is_interpolated(tmp_path):
    coarse = smooth_field()
    target = write_geotiff(tmp_path / "t.tif", coarse)
    fine = np.kron(coarse * 100, np.ones((5, 5))).astype(np.float32)  # 50 m pixels, same frame
    dem_fine = write_geotiff(tmp_path / "fine.tif", fine, pixel=50.0)
    dem_coarse = write_geotiff(tmp_path / "coarse.tif", (coarse * 100).astype(np.float32))
    a = surface_from_geotiffs("a", target=target, dem=dem_fine, half_width_km=2.0)
    b = surface_from_geotiffs("b", target=target, dem=dem_coarse, half_width_km=2.0)
    assert np.allclose(a.elevation_at(a.points), b.elevation_at(b.points), atol=8.0)


def test_mismatched_grids_are_reported(tmp_path):
    target = write_geotiff(tmp_path / "t.tif", smooth_field())
    elsewhere = write_geotiff(tmp_path / "d.tif", smooth_field(), x0=900_000.0)
    with pytest.raises(DataError, match="does not cover the target window.*share one projected frame"):
        surface_from_geotiffs("mine", target=target, dem=elsewhere, half_width_km=2.0)


def test_nodata_inside_window_is_reported(tmp_path):
    data = smooth_field()
    data[18:22, 18:22] = -9999
    data[5, 5] = 1.0
    target = write_geotiff(tmp_path / "t.tif", data)
    dem = write_geotiff(tmp_path / "d.tif", smooth_field())
    with pytest.raises(DataError, match="nodata target pixels"):
        surface_from_geotiffs("mine", target=target, dem=dem, half_width_km=2.0)


def test_lunar_accepts_a_lola_encoded_dem(tmp_path, lunar_dir):
    standin = read_raster(lunar_dir / STANDIN_DEM_FILE, what="DEM")
    counts = np.round(standin.values / 0.5).astype(np.int16)
    lola = write_geotiff(tmp_path / "Shoemaker_5mDEM.tif", counts, x0=standin.x0, y0=standin.y0, nodata=None)
    a = get_surface("lunar", dem=str(lola))
    b = get_surface("lunar")
    assert np.allclose(a.elevation_at(a.points), b.elevation_at(b.points), atol=0.5)
    assert "LOLA" in a.description
