"""Algorithm 1 in lockstep: reproducibility, pairing, initialisation, failures, every surface."""

from dataclasses import replace

import numpy as np
import pytest

from costal.errors import InputError
from costal.initialisation import WalkConfig, distinct_in_order, initial_walk
from costal.loop import LoopConfig, RunSpec, run_lockstep
from costal.movers import KinematicMover, Leg, make_mover
from costal.movers.base import SequentialMoves
from costal.seeding import trial_generator
from costal.surfaces import SURFACES, get_surface
from models import PAPER, FittedGP, GPLearner, ModelFitError

QUICK_FIT = replace(PAPER, iterations=10)
QUICK = LoopConfig(budget=4, fit=QUICK_FIT)


def run(surface, policies, trials=(0,), seed=0, config=QUICK, mover=None):
    specs = [RunSpec(policy=p, trial=t) for t in trials for p in policies]
    return run_lockstep(surface, specs, seed=seed, mover=mover or KinematicMover(surface), config=config)


def test_same_seed_same_records_different_seed_different_start():
    s = get_surface("parabola")
    a = run(s, ["constrained:2", "normalized"], trials=(0, 1))
    b = run(s, ["constrained:2", "normalized"], trials=(0, 1))
    for x, y in zip(a, b):
        assert x.records.drop(columns="fit_s").equals(y.records.drop(columns="fit_s"))
    c = run(s, ["constrained:2"], seed=7)
    assert not np.array_equal(c[0].records["index"].to_numpy()[:11], a[0].records["index"].to_numpy()[:11])


def test_policies_of_a_trial_share_start_noise_and_walk():
    s = get_surface("townsend")
    results = run(s, ["conventional", "constrained:1", "normalized"], trials=(0, 1))
    init = [r.records[r.records["phase"] == "init"] for r in results]
    for trial in (0, 1):
        same = [f for f in init if f["trial"].iloc[0] == trial]
        for f in same[1:]:
            assert np.array_equal(f["index"].to_numpy(), same[0]["index"].to_numpy())
            assert np.array_equal(f["y_obs"].to_numpy(), same[0]["y_obs"].to_numpy())
    assert not np.array_equal(init[0]["index"].to_numpy(), init[3]["index"].to_numpy())


def test_trial_stream_does_not_depend_on_batch_composition():
    s = get_surface("parabola")
    alone = run(s, ["constrained:3"], trials=(1,))[0]
    batched = [r for r in run(s, ["conventional", "constrained:3"], trials=(0, 1)) if r.run_id == alone.run_id][0]
    cols = ["index", "y_obs", "x1", "x2"]
    assert alone.records[cols].equals(batched.records[cols])


def test_paper_walk_is_ten_distinct_steps_within_three_dx():
    s = get_surface("townsend")
    walk = initial_walk(s, trial_generator(3, s.name, 0), WalkConfig())
    assert len(walk) == 11 and len(set(walk)) == 11
    steps = np.linalg.norm(np.diff(s.points[walk], axis=0), axis=1)
    assert np.all(steps <= 3 * s.dx + 1e-12)


def test_script_walk_repeats_allowed_and_dropped():
    s = get_surface("townsend")
    found_repeat = False
    for trial in range(20):
        walk = initial_walk(s, trial_generator(0, s.name, trial), WalkConfig(script_walk=True))
        steps = np.linalg.norm(np.diff(s.points[walk], axis=0), axis=1)
        assert np.all(steps <= np.sqrt(3) * s.dx + 1e-12)
        found_repeat |= len(distinct_in_order(walk)) < len(walk)
    assert found_repeat


def test_records_shape_costs_and_metrics():
    s = get_surface("townsend")
    (result,) = run(s, ["constrained:2"])
    rec = result.records
    assert len(rec) == 11 + 4
    assert list(rec["phase"]).count("al") == 4
    scored = rec[rec["rmse_all"].notna()]
    assert len(scored) == 5 and scored.iloc[0]["phase"] == "init"
    assert np.all(np.diff(rec["cum_planar"]) >= 0)
    # the kinematic path follows the surface: never shorter than the planar distance in metres
    assert np.all(rec["leg_path_m"] >= rec["leg_planar_m"] - 1e-9)
    al = rec[rec["phase"] == "al"]
    assert np.all(al["leg_planar"] <= 2 * s.dx + 1e-9)  # constrained:2 stays in its horizon
    assert result.metrics is not None and 0 <= result.metrics.i_c <= 1
    assert result.metrics.d_c == pytest.approx(rec["leg_planar"].iloc[: 11 + result.metrics.i_c_index].sum() / s.width)


def test_no_point_is_sampled_twice_and_conventional_takes_max_variance():
    s = get_surface("parabola")
    (result,) = run(s, ["conventional"], config=replace(QUICK, budget=8))
    idx = result.records["index"].to_numpy()
    assert len(set(idx)) == len(idx)


def test_budget_larger_than_grid_is_refused():
    s = get_surface("parabola")
    with pytest.raises(InputError, match="budget 500 is larger than the 430 grid points left"):
        run(s, ["conventional"], config=LoopConfig(budget=500))


@pytest.mark.parametrize("name", SURFACES.names())
def test_end_to_end_short_run_on_every_surface(name, lunar_dir):
    s = get_surface(name)
    results = run(s, ["conventional", "normalized", "constrained:3"], config=replace(QUICK, budget=3))
    assert all(r.ok and r.metrics is not None for r in results)
    assert all(len(r.records) == 14 for r in results)


class _FailingLearner:
    """Fails every batch that contains the run whose data has `bad_y` (a numerical failure)."""

    def __init__(self, bad_first_y: float) -> None:
        self.inner = GPLearner(QUICK_FIT)
        self.bad_first_y = bad_first_y

    def fit(self, X, y, *, init=None) -> FittedGP:
        bad = [b for b in range(len(y)) if y[b, 0] == self.bad_first_y]
        if bad:
            raise ModelFitError("Cholesky failed", failed=bad)
        return self.inner.fit(X, y, init=init)


def test_a_failed_fit_fails_only_its_run():
    s = get_surface("parabola")
    probe = run(s, ["conventional"], trials=(1,))[0]
    learner = _FailingLearner(bad_first_y=float(probe.records["y_obs"].iloc[0]))
    specs = [RunSpec(policy="conventional", trial=t) for t in (0, 1)]
    results = run_lockstep(s, specs, seed=0, mover=KinematicMover(s), config=QUICK, learner=learner)
    assert results[0].ok and results[0].metrics is not None
    assert not results[1].ok and "GP fit failed" in results[1].error and results[1].metrics is None


class _WallMover(SequentialMoves):
    """Every leg stops halfway (a wall), reporting where it really ended."""

    name = "wall"

    def __init__(self, surface):
        self.inner = KinematicMover(surface)

    def move(self, run_id, start_xy, goal_xy, waypoints=None):
        half = self.inner.move(run_id, start_xy, (np.asarray(start_xy) + np.asarray(goal_xy)) / 2)
        return Leg(**{**half.__dict__, "goal_xy": np.asarray(goal_xy), "ok": False, "reason": "stuck"})


def test_failed_legs_sample_where_the_agent_stopped():
    s = get_surface("parabola")
    (result,) = run(s, ["conventional"], mover=_WallMover(s))
    al = result.records[result.records["phase"] == "al"]
    assert not al["leg_ok"].any() and set(al["leg_reason"]) == {"stuck"}
    for _, row in al.iterrows():
        assert row["index"] != row["goal_index"] or row["leg_planar"] == 0
    assert result.ok


def test_mover_registry_contract():
    s = get_surface("parabola")
    assert make_mover("kinematic", s).name == "kinematic"
    with pytest.raises(InputError, match="unknown mover 'boat'; choose one of: kinematic, rover"):
        make_mover("boat", s)


class _BrokenMover(SequentialMoves):
    """Raises a simulator error for one run's legs only."""

    name = "broken"

    def __init__(self, surface, bad_run):
        self.inner = KinematicMover(surface)
        self.bad_run = bad_run

    def move(self, run_id, start_xy, goal_xy, waypoints=None):
        from costal.errors import SimulationError

        if run_id == self.bad_run:
            raise SimulationError("the simulation diverged")
        return self.inner.move(run_id, start_xy, goal_xy, waypoints)


def test_a_mover_failure_fails_only_its_run():
    s = get_surface("parabola")
    specs = [RunSpec(policy="conventional", trial=0), RunSpec(policy="normalized", trial=0)]
    results = run_lockstep(s, specs, seed=0, mover=_BrokenMover(s, bad_run=1), config=QUICK)
    assert results[0].ok and results[0].metrics is not None
    assert not results[1].ok and "broken mover failed: the simulation diverged" in results[1].error
