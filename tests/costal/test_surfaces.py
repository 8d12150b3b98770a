"""Every registered surface builds with its documented grid, range and budget."""

import numpy as np
import pytest

from costal.errors import DataError, InputError
from costal.surfaces import SURFACES, get_surface, register_surface, surface_from_function
from costal.surfaces.lunar import LAMP_FILE, STANDIN_DEM_FILE

DOCUMENTED = {
    # name: (shape, dx, normalising range, true range on grid, budget, bounds)
    "parabola": ((21, 21), 0.1, 2.00, 2.00, 110, (-1.0, 1.0)),
    "townsend": ((21, 21), 0.25, 5.59, 5.59, 110, (-2.5, 2.5)),
    "lunar": ((25, 25), 0.25, 0.50, 0.504, 156, (-3.0, 3.0)),
}


def test_every_registered_surface_is_documented_here():
    assert set(SURFACES.names()) == set(DOCUMENTED)


@pytest.mark.parametrize("name", SURFACES.names())
def test_surface_builds_as_documented(name, lunar_dir):
    shape, dx, norm, value_range, budget, (lo, hi) = DOCUMENTED[name]
    s = get_surface(name)
    assert s.shape == shape and s.size == shape[0] * shape[1]
    assert s.dx == pytest.approx(dx)
    assert s.normalising_range == pytest.approx(norm)
    assert s.value_range == pytest.approx(value_range, abs=0.005)
    assert s.budget == budget
    assert s.bounds == pytest.approx((lo, hi, lo, hi))
    # row-major with x1 fastest, spacing dx everywhere
    assert np.allclose(np.diff(s.points[: shape[1], 0]), dx)
    assert np.allclose(s.points[shape[1], 1] - s.points[0, 1], dx)
    z = s.elevation_at(s.points)
    assert z.shape == (s.size,) and np.all(np.isfinite(z))


def test_townsend_squares_the_cosine():
    s = get_surface("townsend")
    x1, x2 = s.points[:, 0], s.points[:, 1]
    assert np.allclose(s.truth, -np.cos((x1 - 0.1) * x2) ** 2 - x1 * np.sin(3 * x1 + x2))


def test_observed_noise_is_uniform_positive_and_seeded():
    s = get_surface("parabola")
    a = s.observe(np.random.default_rng(1))
    b = s.observe(np.random.default_rng(1))
    noise = a - s.truth
    assert np.array_equal(a, b)
    assert noise.min() >= 0 and noise.max() <= np.sqrt(0.02)
    assert noise.mean() == pytest.approx(np.sqrt(0.02) / 2, rel=0.1)


def test_lunar_window_and_stand_in_dem(lunar_dir):
    s = get_surface("lunar")
    z = s.elevation_at(s.points)
    # the window lies on the flat floor: about 128 m of relief, near -3.85 km
    assert 100 < z.max() - z.min() < 160
    assert -4000 < z.mean() < -3700
    assert "stand-in" in s.description


def test_lunar_paths_from_options(lunar_dir, monkeypatch):
    monkeypatch.delenv("COSTAL_LUNAR_DIR")
    s = get_surface("lunar", lamp=str(lunar_dir / LAMP_FILE), dem=str(lunar_dir / STANDIN_DEM_FILE))
    assert s.size == 625


def test_lunar_missing_data_names_file_and_source(monkeypatch, tmp_path):
    monkeypatch.delenv("COSTAL_LUNAR_DIR")
    with pytest.raises(DataError, match="needs the LAMP raster Shoemaker_250mLAMP-OnOffRatio.tif.*COSTAL_LUNAR_DIR"):
        get_surface("lunar")
    with pytest.raises(DataError, match="not found: .*nothere.tif.*Action_Cost_AL"):
        get_surface("lunar", lamp=str(tmp_path / "nothere.tif"), dem=str(tmp_path / "dem.tif"))


def test_user_surface_from_callable_registers_and_builds():
    def factory():
        return surface_from_function("bowl", lambda a, b: np.hypot(a, b), lo=0.0, hi=1.0, dx=0.25)

    register_surface("bowl-test", factory)
    try:
        s = get_surface("bowl-test")
        assert s.size == 25 and s.budget == 6
        assert s.normalising_range == pytest.approx(np.sqrt(2))
    finally:
        SURFACES.unregister("bowl-test")


def test_surface_from_module_spec():
    s = get_surface("tests.costal.user_surfaces:tilted_plane")
    assert s.name == "tilted-plane" and s.size == 121


def test_bad_callable_is_reported():
    with pytest.raises(InputError, match="one value per point"):
        surface_from_function("bad", lambda a, b: np.zeros(3), lo=0.0, hi=1.0, dx=0.5)
    with pytest.raises(InputError, match="non-finite"):
        surface_from_function("bad", lambda a, b: np.full_like(a, np.nan), lo=0.0, hi=1.0, dx=0.5)


def test_registry_contract():
    with pytest.raises(InputError, match="already registered"):
        register_surface("parabola", lambda: None)
    with pytest.raises(InputError, match="unknown surface 'mars'; choose one of: lunar, parabola, townsend"):
        get_surface("mars")
