"""A DEM whose slopes the rover cannot climb: legs fail with a reason, the run still completes."""

from __future__ import annotations

import dataclasses
import math

import numpy as np
import pytest

import models
from costal.loop import LoopConfig, RunSpec, run_lockstep
from costal.movers import make_mover
from costal.surfaces import surface_from_function
from rover_sim.scale import WorldScale

_SLOPE_DEG = 45.0  # steeper than the wheel-regolith friction angle (atan 0.8 = 39 deg)
_FAILED = {"stuck", "tilt", "timeout"}


def _wall() -> object:
    """7 x 7 points over 6 m x 6 m: flat for x1 < -1 m, then a 45-degree ramp rising along +x1."""
    rise = math.tan(math.radians(_SLOPE_DEG))
    return surface_from_function(
        "wall",
        lambda x1, x2: np.sin(x1) + 0.5 * np.cos(x2),
        lo=-3.0, hi=3.0, dx=1.0,
        elevation=lambda x1, x2: rise * np.maximum(x1 + 1.0, 0.0),
        world_scale=WorldScale(horizontal_m=1.0, vertical_m=1.0),
        description="a 45-degree wall the rover cannot climb",
    )


@pytest.mark.parametrize("physics", ["reference", "fast"])
def test_legs_up_an_unclimbable_slope_fail_and_the_run_completes(physics: str) -> None:
    pytest.importorskip("mujoco")
    surface = _wall()
    config = LoopConfig(fit=dataclasses.replace(models.PAPER, iterations=5), budget=3)
    [result] = run_lockstep(surface, [RunSpec(policy="normalized", trial=0)], seed=1,
                            mover=make_mover("rover", surface, physics=physics), config=config)
    assert result.ok, result.error
    legs = result.records.dropna(subset=["leg_reason"])
    legs = legs[legs["leg_reason"] != ""]
    failed = legs[~legs["leg_ok"].astype(bool)]
    assert len(failed) >= 1, f"every leg arrived: {legs['leg_reason'].tolist()}"
    assert set(failed["leg_reason"]) <= _FAILED
    assert result.metrics is not None
    assert np.isfinite(result.metrics.as_dict()["d_c"])
    assert len(result.records) == config.walk.steps + 1 + 3
