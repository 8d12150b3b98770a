"""One plug-in story for every registry: `register_*`, entry-point groups, listings, policy objects."""

from __future__ import annotations

import sys
import textwrap
from dataclasses import replace
from pathlib import Path

import numpy as np
import pytest

import costal
from costal.cli import main
from costal.costs import COST_MODELS, EuclideanCost
from costal.errors import EnvironmentFault, InputError
from costal.loop import LoopConfig, RunSpec, run_lockstep
from costal.movers import MOVERS, KinematicMover
from costal.policies import POLICIES, CandidateView, PricedPolicy, QueryPolicy, make_policy
from costal.registry import Registry
from costal.surfaces import SURFACES, get_surface
from models import PAPER

QUICK = LoopConfig(budget=4, fit=replace(PAPER, iterations=10))
REGISTRIES: tuple[Registry, ...] = (SURFACES, POLICIES, COST_MODELS, MOVERS)


@pytest.fixture
def registries():
    """Every registry as it was, after the test (entries and whether plug-ins were loaded)."""
    saved = [(r, dict(r._entries), r._plugins_loaded) for r in REGISTRIES]
    yield
    for registry, entries, loaded in saved:
        registry._entries.clear()
        registry._entries.update(entries)
        registry._plugins_loaded = loaded


class PlainMaxVariance:
    """Not a dataclass: only the QueryPolicy protocol."""

    def __init__(self, spec: str = "plain-max") -> None:
        self.spec = spec
        self.cost_model = "euclidean"

    def select(self, view: CandidateView, cost: np.ndarray, unit_cost: float) -> int:
        return int(np.argmax(view.var))


def _records(results):
    return [r.records.drop(columns=["fit_s"]) for r in results]


def test_a_plain_class_policy_registered_from_python_runs_like_the_builtin_it_copies(registries) -> None:
    costal.register_policy("plain-max", lambda param: PlainMaxVariance(), "argmax variance, a plain class")
    surface = get_surface("townsend")
    mine = run_lockstep(surface, [RunSpec(policy="plain-max", trial=t) for t in (0, 1)], seed=2,
                        mover=KinematicMover(surface), config=QUICK)
    builtin = run_lockstep(surface, [RunSpec(policy="conventional", trial=t) for t in (0, 1)], seed=2,
                           mover=KinematicMover(surface), config=QUICK)
    for a, b in zip(_records(mine), _records(builtin)):
        assert a["index"].tolist() == b["index"].tolist()
        assert np.array_equal(a["rmse_all"].to_numpy(), b["rmse_all"].to_numpy(), equal_nan=True)
    assert set(mine[0].records["policy"]) == {"plain-max"}
    assert POLICIES.get("plain-max").origin == "python"


def test_run_spec_takes_a_policy_object_and_names_runs_by_its_spec() -> None:
    surface = get_surface("parabola")
    by_object = run_lockstep(surface, [RunSpec(policy=PlainMaxVariance("mine"), trial=0)], seed=1,
                             mover=KinematicMover(surface), config=QUICK)
    by_spec = run_lockstep(surface, [RunSpec(policy="conventional", trial=0)], seed=1,
                           mover=KinematicMover(surface), config=QUICK)
    assert set(by_object[0].records["policy"]) == {"mine"} and "mine" in by_object[0].records["run_id"].iloc[0]
    assert _records(by_object)[0]["index"].tolist() == _records(by_spec)[0]["index"].tolist()


@pytest.mark.parametrize("bad, message", [
    (object(), "or an object following costal.policies.QueryPolicy"),
    (PlainMaxVariance(spec=""), "spec must be a non-empty string"),
])
def test_run_spec_rejects_an_object_that_does_not_follow_the_protocol(bad: object, message: str) -> None:
    with pytest.raises(InputError, match=message):
        RunSpec(policy=bad, trial=0)  # type: ignore[arg-type]


def test_cost_suffix_works_on_a_policy_that_is_not_a_dataclass(registries) -> None:
    costal.register_policy("plain-max", lambda param: PlainMaxVariance())
    policy = make_policy("plain-max@terrain")
    assert isinstance(policy, PricedPolicy) and isinstance(policy, QueryPolicy)
    assert (policy.spec, policy.cost_model) == ("plain-max@terrain", "terrain")
    view = CandidateView(mean=np.zeros(3), var=np.array([0.1, 0.5, 0.2]), noise=0.01, xy=np.zeros((3, 2)),
                         position=np.zeros(2))
    assert policy.select(view, np.ones(3), 1.0) == 1
    assert make_policy("constrained:2@terrain").spec == "constrained:2@terrain"  # dataclasses still copied


def test_register_cost_model_and_mover_are_public_and_say_where_they_came_from(registries, capsys) -> None:
    costal.register_cost_model("doubled", lambda surface: EuclideanCost(surface), "twice nothing")
    costal.register_mover("walker", lambda surface, **o: KinematicMover(surface), "a kinematic copy")
    with pytest.raises(InputError, match="already registered"):
        costal.register_mover("walker", lambda surface: KinematicMover(surface))
    assert main(["cost-models"]) == 0 and main(["movers"]) == 0
    out = capsys.readouterr().out
    assert "doubled" in out and "walker" in out and "[python]" in out and "euclidean" in out and "[builtin]" in out


def _fake_distribution(root: Path, entry_points: str, module: str) -> None:
    """An installed distribution `fakeplug 0.3` on a path entry: metadata, entry points, a module."""
    info = root / "fakeplug-0.3.dist-info"
    info.mkdir(parents=True)
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: fakeplug\nVersion: 0.3\n", encoding="utf-8")
    (info / "entry_points.txt").write_text(textwrap.dedent(entry_points), encoding="utf-8")
    (root / "fakeplug.py").write_text(textwrap.dedent(module), encoding="utf-8")


FAKE_MODULE = """\
import numpy as np
from costal.costs import EuclideanCost
from costal.movers import KinematicMover
from costal.surfaces import surface_from_function

class Plain:
    def __init__(self, spec):
        self.spec, self.cost_model = spec, "euclidean"
    def select(self, view, cost, unit_cost):
        return int(np.argmax(view.var))

def policy(param):
    "argmax variance, from an entry point"
    return Plain("fake-max" if param is None else f"fake-max:{param}")

def cost(surface, **options):
    return EuclideanCost(surface)

def mover(surface, **options):
    return KinematicMover(surface)

def surface():
    return surface_from_function("fake-plane", lambda a, b: a + 0.5 * b, lo=-1.0, hi=1.0, dx=0.25)
"""


def _reload_plugins(monkeypatch, root: Path) -> None:
    monkeypatch.syspath_prepend(str(root))
    monkeypatch.delitem(sys.modules, "fakeplug", raising=False)
    for registry in REGISTRIES:
        registry._plugins_loaded = False


def test_every_entry_point_group_registers_on_first_lookup_and_lists_its_distribution(registries, monkeypatch,
                                                                                       tmp_path: Path, capsys) -> None:
    _fake_distribution(tmp_path, """\
        [costal.policies]
        fake-max = fakeplug:policy
        [costal.cost_models]
        fake-cost = fakeplug:cost
        [costal.movers]
        fake-mover = fakeplug:mover
        [costal.surfaces]
        fake-plane = fakeplug:surface
        """, FAKE_MODULE)
    _reload_plugins(monkeypatch, tmp_path)
    policy = make_policy("fake-max:1@fake-cost")
    assert (policy.spec, policy.cost_model) == ("fake-max:1@fake-cost", "fake-cost")
    surface = get_surface("fake-plane")
    assert surface.size == 81
    assert isinstance(MOVERS.get("fake-mover").factory(surface), KinematicMover)
    for registry, name in zip(REGISTRIES, ("fake-plane", "fake-max", "fake-cost", "fake-mover")):
        assert registry.get(name).origin == "fakeplug 0.3 (entry point)"
    assert main(["policies"]) == 0
    line = next(l for l in capsys.readouterr().out.splitlines() if l.startswith("fake-max"))
    assert "argmax variance, from an entry point" in line and "[fakeplug 0.3 (entry point)]" in line


def test_a_plugin_that_cannot_load_is_one_line_naming_its_distribution(registries, monkeypatch, tmp_path: Path,
                                                                      capsys) -> None:
    _fake_distribution(tmp_path, "[costal.policies]\nbroken = fakeplug:policy\n", "raise ImportError('no numpy here')\n")
    _reload_plugins(monkeypatch, tmp_path)
    with pytest.raises(EnvironmentFault, match=r"policy plug-in 'broken' \(fakeplug:policy, from fakeplug 0.3\)"):
        make_policy("nothing-like-this")
    POLICIES._plugins_loaded = False
    assert main(["run", "--policy", "broken", "--out", str(tmp_path / "out")]) == 3
    err = capsys.readouterr().err
    assert len(err.strip().splitlines()) == 1 and "reinstall or uninstall" in err
