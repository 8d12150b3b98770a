"""Campaign seeds as a design factor: replicates that agree or disagree, pooling, the config and
command line, and a real replicated campaign whose replicate is the single campaign of its seed."""

from __future__ import annotations

import json
from pathlib import Path

import pytest

from costal.errors import InputError
from experiments.cli import main
from experiments.campaign.loading import campaign_from_mapping
from experiments.replicates import agreement, pooled, replicate_tables

from .campaign_helpers import TINY, TINY_TOML, assert_same_results, tiny
from .synthetic_study import decay, study

BASE = decay(0.1, 6.0, 100.0)


def _replicate(tmp: Path, noisy_tau: float, twin_tau: float):
    design = {"constrained:2": BASE, "dominated": decay(0.1, 6.0, 200.0), "noisy": decay(0.1, noisy_tau, 100.0),
              "twin": decay(0.1, twin_tau, 100.0)}
    return study(tmp, design, trials=10)


@pytest.fixture(scope="module")
def replicates(tmp_path_factory: pytest.TempPathFactory):
    tmp = tmp_path_factory.mktemp("reps")
    # Seed 0: noisy learns faster, twin too; seed 1: noisy slower, twin the baseline exactly.
    return [(0, _replicate(tmp, 4.0, 5.0)), (1, _replicate(tmp, 8.0, 6.0))]


def test_findings_that_hold_in_every_replicate_in_some_or_conflict(replicates) -> None:
    frame = agreement({s: replicate_tables(r, ["constrained:2"], 0.2) for s, r in replicates}).set_index(
        ["metric", "policy"])
    dominated = frame.loc[("cost_to_target", "dominated")]
    assert (dominated["seed 0"], dominated["seed 1"], dominated["agreement"]) == ("higher", "higher", "every replicate")
    noisy = frame.loc[("nrmse_common", "noisy")]
    assert (noisy["seed 0"], noisy["seed 1"], noisy["agreement"]) == ("lower", "higher", "conflicting")
    twin = frame.loc[("nrmse_common", "twin")]
    assert (twin["seed 0"], twin["seed 1"], twin["agreement"]) == ("lower", "not distinguishable", "some replicates")
    # The twin of seed 1 reaches the target at the baseline's cost in every pair: equal is a verdict.
    assert frame.loc[("cost_to_target", "twin")]["seed 1"] == "not distinguishable"


def test_pooling_keeps_pairs_within_a_replicate(replicates) -> None:
    together = pooled(replicates)
    assert together.config["trials"] == 20 and together.config["seeds"] == [0, 1]
    assert sorted(set(together.metrics["trial"])) == list(range(20))
    assert together.metrics["run_id"].iloc[0].startswith("seed-0/")
    assert len(together.records) == sum(len(r.records) for _, r in replicates)


def test_seeds_in_the_campaign_file() -> None:
    config = campaign_from_mapping({**{k: v for k, v in TINY.items() if k != "seed"}, "seeds": [3, 4]})
    assert config.seeds == (3, 4) and config.resolved()["seeds"] == [3, 4]
    # One seed is the single campaign of that seed: the same configuration and fingerprint.
    one = campaign_from_mapping({**{k: v for k, v in TINY.items() if k != "seed"}, "seeds": [3]})
    assert one.seeds == () and one.resolved() == tiny().resolved()
    assert one.fingerprint({"townsend": "x"}) == tiny().fingerprint({"townsend": "x"})
    with pytest.raises(InputError, match="give either seed = N"):
        campaign_from_mapping({**TINY, "seeds": [0, 1]})
    with pytest.raises(InputError, match=r"seeds \[1\] are listed more than once"):
        campaign_from_mapping({**{k: v for k, v in TINY.items() if k != "seed"}, "seeds": [1, 1]})
    # [report] settings never change results: not in the fingerprint.
    with_target = campaign_from_mapping({**TINY, "report": {"target_nrmse": 0.05}})
    assert with_target.resolved()["report"] == {"target_nrmse": 0.05}
    assert with_target.fingerprint({"townsend": "x"}) == tiny().fingerprint({"townsend": "x"})
    with pytest.raises(InputError, match=r"\[report\] target_nrmse must be a positive number"):
        campaign_from_mapping({**TINY, "report": {"target_nrmse": 0}})


def test_seed_and_seeds_together_on_the_command_line_is_one_line(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    toml = tmp_path / "tiny.toml"
    toml.write_text(TINY_TOML)
    assert main(["campaign", str(toml), "--out", str(tmp_path / "x"), "--seed", "1", "--seeds", "1,2", "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert "give either --seed N (one campaign) or --seeds N,M (replicates), not both" in err and err.count("\n") == 1


def test_a_replicated_campaign_stores_each_seed_as_its_own_campaign(reference: Path, tmp_path: Path,
                                                                    capsys: pytest.CaptureFixture[str]) -> None:
    toml = tmp_path / "tiny.toml"
    toml.write_text(TINY_TOML)
    out = tmp_path / "reps"
    assert main(["campaign", str(toml), "--out", str(out), "--seeds", "3,4", "--workers", "0", "--no-progress"]) == 0
    # The replicate of seed 3 is, file for file, the single campaign of seed 3 (the reference).
    assert_same_results(reference, out / "seed-3")
    index = json.loads((out / "replicates.json").read_text())
    assert index["seeds"] == [3, 4] and index["dirs"] == ["seed-3", "seed-4"]
    for name in ("replicates.md", "findings.md", "aggregate.md", "cost_to_target.md", "tables.md"):
        assert (out / "report" / name).stat().st_size > 0
    assert (out / "seed-4" / "report" / "findings.md").is_file()
    pooled_findings = (out / "report" / "findings.md").read_text()
    assert "4 paired trial(s) per policy" in pooled_findings
    page = (out / "report" / "replicates.md").read_text()
    assert page.startswith("# Findings across replicates (campaign seeds)") and "| seed 3 | seed 4 |" in page
    capsys.readouterr()
    assert main(["report", str(out), "--target-nrmse", "0.5"]) == 0
    assert "Target NRMSE 0.5 (set with --target-nrmse)" in (out / "report" / "cost_to_target.md").read_text()
    assert main(["report", str(out), "--target-nrmse", "-2"]) == 2
    assert "--target-nrmse must be a positive number" in capsys.readouterr().err
    # --out leaves the stores as they are: every page, the replicates' too, goes under it.
    stored = {p: p.read_bytes() for p in sorted(out.glob("seed-*/report/*"))}
    stamps = {p: p.stat().st_mtime_ns for p in stored}
    elsewhere = tmp_path / "elsewhere"
    assert main(["report", str(out), "--out", str(elsewhere)]) == 0
    assert {p: p.read_bytes() for p in sorted(out.glob("seed-*/report/*"))} == stored
    assert {p: p.stat().st_mtime_ns for p in stored} == stamps
    for name in ("seed-3/findings.md", "seed-4/findings.md", "replicates.md", "findings.md"):
        assert (elsewhere / name).stat().st_size > 0
    assert "`seed-3`, `seed-4`" in (elsewhere / "README.md").read_text()
    # A campaign still writing one replicate: refused before anything is written, in one line.
    from costal.store import StoreLock

    late = tmp_path / "late"
    capsys.readouterr()
    with StoreLock(out / "seed-4", what="campaign"):
        assert main(["report", str(out), "--out", str(late)]) == 75
        assert main(["report", str(out)]) == 75
    err = capsys.readouterr().err
    assert err.count("\n") == 2 and "seed-4 is in use by another costal process" in err
    assert not late.exists()
    assert {p: p.stat().st_mtime_ns for p in stored} == stamps
    # Rerunning with the same seeds but another campaign names what differs, not "other replicates (seeds [3, 4])".
    base = ["campaign", str(toml), "--out", str(out), "--workers", "0", "--no-progress"]
    assert main(base + ["--seeds", "3,4", "--trials", "3"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "another campaign (seeds alike; it differs in trials: 2 here, 3 asked)" in err
    assert main(base + ["--seeds", "3,5"]) == 2
    assert "holds the replicates of other seeds ([3, 4], not [3, 5])" in capsys.readouterr().err


def test_dry_run_of_replicates_refuses_what_the_campaign_refuses(tmp_path: Path, capsys: pytest.CaptureFixture[str]) -> None:
    from costal.store import HEADER

    toml = tmp_path / "tiny.toml"
    toml.write_text(TINY_TOML)
    single = tmp_path / "single"
    single.mkdir()
    (single / HEADER).write_text("{}")  # a single-seed store's header: the campaign refuses before reading it
    assert main(["campaign", str(toml), "--out", str(single), "--seeds", "1,2", "--dry-run"]) == 2
    err = capsys.readouterr().err
    assert err.count("\n") == 1 and "holds a single-seed campaign" in err
    assert sorted(p.name for p in single.iterdir()) == [HEADER]  # the dry run wrote nothing
