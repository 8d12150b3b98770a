"""Fixtures of the campaign tests: one tiny real campaign, run once per session, read-only."""

from __future__ import annotations

from pathlib import Path

import pytest

from tests.experiments.campaign_helpers import run, tiny


@pytest.fixture(scope="session")
def reference(tmp_path_factory: pytest.TempPathFactory) -> Path:
    """The tiny campaign run uninterrupted, in-process. Tests must not modify it: copy it."""
    out = tmp_path_factory.mktemp("reference") / "campaign"
    summary = run(tiny(), out)
    assert summary.complete and summary.ok == 4
    return out
