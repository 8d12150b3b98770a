"""``costal doctor`` reports what is present and how to install what is missing."""

import pytest

from costal import doctor
from costal.cli import main


def test_doctor_reports_every_check(capsys, lunar_dir):
    code = main(["doctor"])
    out = capsys.readouterr().out
    for name in ("python", "torch", "gpytorch", "mujoco", "gl (", "video encoder", "lunar data"):
        assert name in out
    assert "[ok  ] lunar data" in out
    assert code in (0, 1)


def test_missing_lunar_dir_says_how_to_fix(monkeypatch):
    monkeypatch.delenv("COSTAL_LUNAR_DIR")
    check = doctor.check_lunar_data()
    assert not check.ok and "COSTAL_LUNAR_DIR" in check.fix


def test_a_broken_gl_backend_names_the_packages():
    check = doctor.check_gl("no-such-backend")
    assert not check.ok and "libegl1 libegl-mesa0 libgl1-mesa-dri" in check.fix
