"""The command line: listings, a short run, and one-line errors for bad input."""

import json

import pandas as pd
import pytest

from costal.cli import main


def test_surfaces_and_policies_listings(capsys, lunar_dir):
    assert main(["surfaces"]) == 0
    out = capsys.readouterr().out
    assert "townsend" in out and "range=5.593" in out and "625 points" in out
    assert main(["policies"]) == 0
    assert "constrained:10" in capsys.readouterr().out


def test_short_run_writes_a_one_unit_store(tmp_path, capsys):
    from costal.store import RunStore, header_runs

    out = tmp_path / "run"
    code = main(["run", "--surface", "parabola", "--policy", "constrained:2", "--policy", "normalized",
                 "--trials", "2", "--budget", "3", "--out", str(out), "--fit", "fast"])
    assert code == 0
    store = RunStore(out)
    header = store.read_header()
    assert header["kind"] == "run" and header["config"]["fit"]["preset"] == "fast" and "torch" in header["versions"]
    keys = header_runs(header["config"])
    assert [k.run_id for k in keys] == ["parabola/constrained:2/trial000", "parabola/normalized/trial000",
                                        "parabola/constrained:2/trial001", "parabola/normalized/trial001"]
    for key in keys:
        state = store.check(key, header["fingerprint"])
        assert state.status == "ok" and state.sidecar["metrics"]["d_c"] > 0
        records = store.read_records(key, state.sidecar)
        assert len(records) == 11 + 3 and set(records["policy"]) == {key.policy}
        assert records["fit_s"].notna().sum() == 3 + 1  # wall-clock times come back from the sidecar
    assert store.read_grid("parabola").shape == (441, 4)
    manifest = store.read_manifest()
    assert manifest is not None and manifest.counts()["ok"] == 4
    assert "normalized" in capsys.readouterr().out


@pytest.mark.parametrize("argv, message", [
    (["--surface", "mars"], "unknown surface 'mars'; choose one of: lunar, parabola, townsend"),
    (["--policy", "greedy"], "unknown policy 'greedy'"),
    (["--policy", "constrained:0"], "horizon K must be a positive number"),
    (["--policy", "constrained:-1"], "horizon K must be a positive number"),
    (["--policy", "constrained:x"], "must be a number"),
    (["--budget", "1000"], "budget 1000 is larger than the 430 grid points left"),
    (["--budget", "0"], "--budget must be a positive number"),
    (["--fit", "slow"], "unknown fitting preset 'slow'; choose one of: faithful, fast, paper"),
    (["--mover", "boat"], "unknown mover 'boat'"),
    (["--compat", "sqrt"], "unknown compatibility option 'sqrt'"),
    (["--trials", "0"], "--trials must be >= 1"),
])
def test_bad_input_is_one_line_without_traceback(tmp_path, capsys, argv, message):
    code = main(["run", "--surface", "parabola", "--out", str(tmp_path / "x"), *argv])
    err = capsys.readouterr().err
    assert code == 2
    assert message in err
    assert "Traceback" not in err and len(err.strip().splitlines()) == 1


def test_malformed_geotiff_is_one_line(tmp_path, capsys, lunar_dir):
    junk = tmp_path / "lamp.tif"
    junk.write_bytes(b"\x00" * 64)
    code = main(["run", "--surface", "lunar", "--lamp", str(junk), "--out", str(tmp_path / "x")])
    err = capsys.readouterr().err
    assert code == 2 and "is not a readable GeoTIFF" in err and "Traceback" not in err


def test_horizon_below_one_step_warns_on_one_line(tmp_path, capsys):
    code = main(["run", "--surface", "parabola", "--policy", "constrained:0.5", "--budget", "2",
                 "--fit", "fast", "--out", str(tmp_path / "w")])
    err = capsys.readouterr().err
    assert code == 0
    assert "costal: warning: constrained:0.5: a horizon of 0.5 grid steps holds no neighbour" in err
    assert "Traceback" not in err


@pytest.mark.gl
def test_run_with_rover_renders_video_and_still(tmp_path, capsys):
    import imageio.v3 as iio

    from rover_sim.render import probe_gl

    problem = probe_gl()
    if problem is not None:
        pytest.skip(f"no OpenGL backend for off-screen rendering: {problem}")
    out = tmp_path / "r"
    code = main(["run", "--surface", "parabola", "--policy", "constrained:2", "--budget", "2", "--fit", "fast",
                 "--mover", "rover", "--out", str(out), "--video", str(tmp_path / "v.mp4"), "--still", str(tmp_path / "s.png")])
    assert code == 0
    frames = iio.imread(tmp_path / "v.mp4")
    assert frames.ndim == 4 and frames.shape[0] > 10
    assert iio.imread(tmp_path / "s.png").std() > 10


@pytest.mark.parametrize("argv, message", [
    (["run", "--budget", "x"], "argument --budget: invalid int value: 'x'"),
    (["run", "--surface", "parabola"], "the following arguments are required: --out"),
    (["launch"], "invalid choice: 'launch'"),
])
def test_argument_errors_are_one_line(capsys, argv, message):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert message in err and len(err.strip().splitlines()) == 1 and "usage:" not in err
