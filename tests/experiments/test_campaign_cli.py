"""``costal campaign`` / ``costal report`` through their handlers (`python -m experiments`)."""

from __future__ import annotations

from importlib.metadata import entry_points
from pathlib import Path

import pytest

from experiments.cli import main
from tests.experiments.campaign_helpers import TINY_TOML


def test_dry_run_of_the_paper_preset(tmp_path: Path, capsys: pytest.CaptureFixture[str], lunar_dir: Path):
    # `lunar_dir` skips, with its reason, when the lunar rasters are absent: the preset has a lunar surface.
    assert main(["campaign", "--preset", "paper", "--out", str(tmp_path / "p"), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "3 surface(s) x 8 policies x 10 trial(s) = 240 runs in 6 unit(s)" in out
    assert "lunar: 625 points, budget 156" in out
    assert not (tmp_path / "p").exists()


def test_dry_run_refuses_an_out_holding_files_costal_did_not_write(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    toml = tmp_path / "tiny.toml"
    toml.write_text(TINY_TOML)
    mine = tmp_path / "mine"
    mine.mkdir()
    (mine / "notes.txt").write_text("mine")
    assert main(["campaign", str(toml), "--out", str(mine), "--dry-run"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "is not empty and holds no costal store" in err[0]
    assert sorted(p.name for p in mine.iterdir()) == ["notes.txt"]


def test_dry_run_refuses_an_out_holding_a_different_campaign_as_the_campaign_does(tmp_path: Path,
                                                                                 capsys: pytest.CaptureFixture[str]):
    toml = tmp_path / "tiny.toml"
    toml.write_text(TINY_TOML)
    out = tmp_path / "c"
    tiny = ["campaign", str(toml), "--out", str(out), "--workers", "0", "--no-progress", "--no-report"]
    assert main([*tiny, "--budget", "2", "--trials", "1"]) == 0
    stored = sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file())
    capsys.readouterr()
    assert main([*tiny, "--budget", "3", "--trials", "1", "--dry-run"]) == 2
    err = capsys.readouterr().err.strip().splitlines()
    assert len(err) == 1 and "holds a different campaign (budget: 2 -> 3)" in err[0] and "--force" in err[0]
    assert main([*tiny, "--budget", "3", "--trials", "1"]) == 2  # what the campaign itself says
    assert "holds a different campaign (budget: 2 -> 3)" in capsys.readouterr().err
    assert main([*tiny, "--budget", "2", "--trials", "1", "--dry-run"]) == 0  # the same campaign: resumes
    assert main([*tiny, "--budget", "3", "--trials", "1", "--dry-run", "--force"]) == 0  # would start over
    assert sorted(p.relative_to(out).as_posix() for p in out.rglob("*") if p.is_file()) == stored  # nothing touched


def test_overrides_on_the_command_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    argv = ["campaign", "--preset", "quick", "--mover", "kinematic", "--trials", "1", "--surfaces", "parabola",
            "--policies", "conventional,normalized", "--out", str(tmp_path / "q"), "--dry-run"]
    assert main(argv) == 0
    out = capsys.readouterr().out
    assert "1 surface(s) x 2 policies x 1 trial(s) = 2 runs" in out and "mover kinematic" in out


def test_policies_with_cost_model_options_on_the_command_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    base = ["campaign", "--preset", "quick", "--mover", "kinematic", "--trials", "1", "--surfaces", "parabola", "--dry-run"]
    assert main([*base, "--policies", "conventional,energy-normalized@learned(min_legs=4)", "--out", str(tmp_path / "a")]) == 0
    assert "1 surface(s) x 2 policies x 1 trial(s) = 2 runs" in capsys.readouterr().out
    # A comma inside the parentheses separates options, not policies: the spec reaches the cost model whole.
    assert main([*base, "--policies", "conventional,energy-normalized@learned(min_legs=4,warmup=2)", "--out", str(tmp_path / "b")]) == 2
    assert "cost model 'learned' has no option(s) ['warmup']; its options: min_legs" in capsys.readouterr().err


def test_fit_override_replaces_the_preset_and_its_overrides(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    toml = tmp_path / "tiny.toml"
    toml.write_text(TINY_TOML)  # [fit] preset = "paper" with iterations = 10
    assert main(["campaign", str(toml), "--out", str(tmp_path / "a"), "--dry-run"]) == 0
    assert "fit paper {'iterations': 10}" in capsys.readouterr().out
    assert main(["campaign", str(toml), "--fit", "fast", "--out", str(tmp_path / "b"), "--dry-run"]) == 0
    out = capsys.readouterr().out
    assert "fit fast" in out and "iterations" not in out
    assert main(["campaign", str(toml), "--fit", "slowest", "--out", str(tmp_path / "c"), "--dry-run"]) == 2
    assert "[fit] preset 'slowest' is unknown; choose one of: faithful, fast, paper" in capsys.readouterr().err


@pytest.mark.parametrize("argv, message", [
    (["campaign", "--out", "x"], "exactly one of CONFIG.toml or --preset"),
    (["campaign", "--preset", "paper", "--out", "x", "--policies", "warp:9"], "unknown policy 'warp'"),
    (["campaign", "--preset", "paper", "--out", "x", "--workers", "-1"], "--workers must be >= 0"),
    (["report", "does-not-exist"], "is not a costal store"),
])
def test_bad_input_is_one_line_and_exit_2(argv: list[str], message: str, capsys: pytest.CaptureFixture[str]):
    assert main(argv) == 2
    err = capsys.readouterr().err
    assert err.startswith("costal: error:") and message in err and err.count("\n") == 1


def test_campaign_then_report(tmp_path: Path, capsys: pytest.CaptureFixture[str]):
    toml = tmp_path / "tiny.toml"
    toml.write_text(TINY_TOML.replace("trials = 2", "trials = 1"))
    out = tmp_path / "c"
    assert main(["campaign", str(toml), "--out", str(out), "--workers", "0", "--no-progress"]) == 0
    assert "2/2 runs stored" in capsys.readouterr().out
    assert main(["campaign", str(toml), "--out", str(out), "--workers", "0", "--no-progress"]) == 0
    assert "0 run now, 2 already stored" in capsys.readouterr().out
    assert main(["campaign", str(toml), "--out", str(out), "--trials", "2", "--workers", "0"]) == 2
    assert "different campaign" in capsys.readouterr().err
    assert main(["report", str(out)]) == 0
    assert (out / "report" / "table_townsend.md").is_file()


def test_the_costal_cli_lists_the_commands_when_installed():
    names = {ep.name for ep in entry_points(group="costal.commands")}
    if "campaign" not in names:
        pytest.skip("the package is not installed (pip install -e .), so entry points are not registered")
    from costal.commands import build_parser

    choices = build_parser()._subparsers._group_actions[0].choices  # type: ignore[union-attr]
    assert {"campaign", "report"} <= set(choices)
