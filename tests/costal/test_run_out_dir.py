"""``costal run --out``: checked before any computing (issue 12, cause 8), and a run directory is a
store that ``costal report`` and ``costal render`` read like a campaign (issue 13)."""

from __future__ import annotations

import os
from pathlib import Path

import pytest

import costal.loop
from costal.cli import main

RUN = ["run", "--surface", "parabola", "--policy", "constrained:2", "--budget", "2", "--fit", "fast"]


@pytest.fixture
def never_computes(monkeypatch: pytest.MonkeyPatch) -> None:
    monkeypatch.setattr(costal.loop, "run_lockstep", lambda *a, **k: pytest.fail("computed before checking --out"))


def _error(capsys: pytest.CaptureFixture[str]) -> str:
    lines = capsys.readouterr().err.strip().splitlines()
    assert len(lines) == 1 and lines[0].startswith("costal: error:"), lines
    return lines[0]


def _cases(tmp_path: Path) -> dict[str, tuple[str, str]]:
    (tmp_path / "file").write_text("x")
    (tmp_path / "dangling").symlink_to(tmp_path / "nowhere")
    (tmp_path / "loop").symlink_to(tmp_path / "loop")
    (tmp_path / "busy").mkdir()
    (tmp_path / "busy" / "notes.txt").write_text("mine")
    return {
        "existing file": (str(tmp_path / "file"), "exists and is not a directory"),
        "device": ("/dev/null", "exists and is not a directory"),
        "under a file": (str(tmp_path / "file" / "run"), "which is a file"),
        "long name": (str(tmp_path / ("r" * 300)), "over the file system's limit"),
        "dangling link": (str(tmp_path / "dangling"), "does not exist (or loops)"),
        "looping link": (str(tmp_path / "loop" / "x"), "does not exist (or loops)"),
        "empty": ("", "--out must name a directory, got ''"),
        "foreign files": (str(tmp_path / "busy"), "holds no costal run"),
    }


@pytest.mark.parametrize("case", ["existing file", "device", "under a file", "long name", "dangling link",
                                  "looping link", "empty", "foreign files"])
def test_a_bad_out_is_refused_before_computing(tmp_path: Path, never_computes: None,
                                               capsys: pytest.CaptureFixture[str], case: str):
    out, message = _cases(tmp_path)[case]
    assert main([*RUN, "--out", out]) == 2
    assert message in _error(capsys)
    assert (tmp_path / "busy" / "notes.txt").read_text() == "mine"


@pytest.mark.parametrize("flag, path, message", [
    ("--still", "x.txt", "--still '{d}/x.txt': give a file path ending in .png"),
    ("--video", "x.png", "--video '{d}/x.png': give a file path ending in .mp4"),
    ("--still", "folder.png", "--still {d}/folder.png is a directory"),
    ("--video", "file/x.mp4", "--video {d}/file/x.mp4 is under {d}/file, which is not a directory"),
])
def test_a_bad_render_path_is_refused_before_computing(tmp_path: Path, never_computes: None,
                                                       capsys: pytest.CaptureFixture[str], flag: str, path: str,
                                                       message: str):
    (tmp_path / "file").write_text("x")
    (tmp_path / "folder.png").mkdir()
    assert main([*RUN, flag, str(tmp_path / path), "--out", str(tmp_path / "run")]) == 2
    assert message.format(d=tmp_path) in _error(capsys)
    assert not (tmp_path / "run").exists() and (tmp_path / "file").read_text() == "x"


@pytest.mark.parametrize("flag, free, message", [(os.ST_RDONLY, 10**9, "is on a read-only file system"),
                                                   (0, 0, "no space left on the device")])
def test_a_read_only_or_full_out_is_an_environment_fault(tmp_path: Path, never_computes: None,
                                                         monkeypatch: pytest.MonkeyPatch,
                                                         capsys: pytest.CaptureFixture[str], flag: int, free: int,
                                                         message: str):
    class Full:
        f_flag, f_bavail, f_frsize = flag, free, 1

    monkeypatch.setattr(os, "statvfs", lambda path: Full())
    assert main([*RUN, "--out", str(tmp_path / "ro" / "run")]) == 3
    assert message in _error(capsys)
    assert not (tmp_path / "ro").exists()


@pytest.mark.skipif(os.geteuid() == 0, reason="root writes into read-only directories")
def test_an_unwritable_out_is_an_environment_fault(tmp_path: Path, never_computes: None,
                                                   capsys: pytest.CaptureFixture[str]):
    locked = tmp_path / "locked"
    locked.mkdir(mode=0o555)
    assert main([*RUN, "--out", str(locked / "run")]) == 3
    assert "Permission denied" in _error(capsys)


def test_a_campaign_directory_is_never_overwritten_by_a_run(tmp_path: Path, never_computes: None,
                                                            capsys: pytest.CaptureFixture[str]):
    from costal.store import RunStore
    from costal.store.runs import FORMAT

    out = tmp_path / "c"
    header = {"format": FORMAT, "kind": "campaign", "fingerprint": "f", "surfaces": {}, "grids": {},
              "config": {"surfaces": [{"name": "parabola", "options": {}}], "policies": ["normalized"], "trials": 1}}
    RunStore.open(out, header=header).close()
    assert main([*RUN, "--out", str(out)]) == 2
    assert "holds a costal campaign" in _error(capsys)


def test_a_run_directory_is_a_store_that_report_reads_and_a_rerun_replaces(tmp_path: Path,
                                                                         capsys: pytest.CaptureFixture[str]):
    from costal.store import RunStore

    out = tmp_path / "run"
    assert main([*RUN, "--policy", "normalized", "--trials", "2", "--out", str(out)]) == 0
    assert main(["report", str(out)]) == 0
    assert (out / "report" / "table_parabola.md").is_file()
    (out / "report" / "mine.txt").write_text("mine")
    capsys.readouterr()
    assert main([*RUN, "--out", str(out)]) == 0  # one policy, one trial now
    header = RunStore(out).read_header()
    assert header["config"]["policies"] == ["constrained:2"] and header["config"]["trials"] == 1
    assert sorted(p.name for p in (out / "runs" / "parabola").iterdir()) == ["constrained-2"]
    assert (out / "report" / "mine.txt").read_text() == "mine"  # not costal's: kept
    assert not (out / "report" / "table_parabola.md").exists()  # costal's report of the old run: removed
