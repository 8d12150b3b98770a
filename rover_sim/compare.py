"""Leg-by-leg comparison of two worlds that differ only in their solver settings.

Each task is one leg from a fresh spawn: the rover is placed at `start_m` with heading
`heading_rad`, settles, and drives to `goal_m`. Every task is driven in both worlds, one after
the other (so a change in machine load affects both alike), and the comparison reports, leg by
leg, the relative difference of electrical energy `|E_new - E_ref| / E_ref`, whether the two
legs ended for the same reason, and the CPU time per simulated second of driving in each world
(process CPU time of `drive_leg`, spawning excluded). `benchmarks/bench_rover.py --compare` and
the agreement test use it to check that the ``fast`` physics preset measures what ``reference``
measures.

The legs are chaotic: a skid-steer turn in place, a wheel slipping on a facet edge or a
stop-start near the goal amplifies any change of the floating-point path. Driven under the
``reference`` settings and under the same settings with the contact time constant changed by
1e-10 (`rounding_twin`), 345 legs of the benchmark's set differ by a median of 0.00 % but a 95th
percentile of 2.3 % and a worst leg of 12 %. That is the floor below which no change to the
solver can agree leg by leg, so `compare_worlds` can drive a third, `floor` world beside the
candidate and `Agreement.summary` reports its agreement next to the candidate's.
"""

from __future__ import annotations

import dataclasses
import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .drive import drive_leg
from .runs import DriveConfig
from .spawn import spawn
from .world import PhysicsConfig, RoverWorld

ROUNDING_CHANGE = 1e-10  # relative change of the contact time constant in `rounding_twin`


@dataclass(frozen=True, kw_only=True, eq=False)
class LegTask:
    """One leg from a fresh spawn.

    Args:
        start_m: `(2,)` spawn point, world metres.
        heading_rad: heading of the spawned rover, rad (0 along +x).
        goal_m: `(2,)` goal, world metres.
    """

    start_m: np.ndarray
    heading_rad: float
    goal_m: np.ndarray

    def __post_init__(self) -> None:
        for name in ("start_m", "goal_m"):
            value = np.asarray(getattr(self, name), dtype=float)
            if value.shape != (2,) or not np.all(np.isfinite(value)):
                raise ValueError(f"LegTask.{name} must be a finite (2,) point in metres, got {value.tolist()!r}")
            object.__setattr__(self, name, value)
        if not np.isfinite(self.heading_rad):
            raise ValueError(f"LegTask.heading_rad must be finite, got {self.heading_rad!r}")


@dataclass(frozen=True, kw_only=True)
class LegOutcome:
    """What one leg measured: electrical energy J, end reason, simulated duration s, CPU s."""

    energy_J: float
    reason: str
    duration_s: float
    cpu_s: float


def rounding_twin(physics: PhysicsConfig, relative: float = ROUNDING_CHANGE) -> PhysicsConfig:
    """`physics` with its contact time constant scaled by `1 + relative`: the same physics up to
    rounding, for measuring the leg-by-leg floor of agreement (see module docstring)."""
    time_constant, damping = physics.solref
    return dataclasses.replace(physics, solref=(time_constant * (1.0 + relative), damping))


@dataclass(frozen=True, kw_only=True, eq=False)
class Agreement:
    """The same tasks driven in a reference and a candidate world (and optionally a floor world).

    Args:
        reference: one outcome per task in the reference world.
        candidate: one outcome per task in the candidate world, same order.
        floor: one outcome per task in the reference's `rounding_twin`, same order, or None.
    """

    reference: tuple[LegOutcome, ...]
    candidate: tuple[LegOutcome, ...]
    floor: tuple[LegOutcome, ...] | None = None

    def __post_init__(self) -> None:
        lengths = {len(self.reference), len(self.candidate)} | ({len(self.floor)} if self.floor is not None else set())
        if len(lengths) != 1 or not self.reference:
            raise ValueError(
                f"Agreement needs the same non-zero number of legs in every world, got "
                f"{len(self.reference)}, {len(self.candidate)}"
                + (f" and {len(self.floor)}" if self.floor is not None else "")
            )

    @property
    def energy_error(self) -> np.ndarray:
        """`(n,)` relative electrical-energy difference of each leg, `|E_new - E_ref| / E_ref`."""
        return _energy_error(self.reference, self.candidate)

    @property
    def floor_energy_error(self) -> np.ndarray | None:
        """`(n,)` the same for the floor world, or None without one."""
        return None if self.floor is None else _energy_error(self.reference, self.floor)

    @property
    def same_outcome(self) -> np.ndarray:
        """`(n,)` True where both legs ended for the same reason."""
        return np.array([r.reason == c.reason for r, c in zip(self.reference, self.candidate)])

    @property
    def outcome_agreement(self) -> float:
        """Fraction of legs with the same end reason."""
        return float(np.mean(self.same_outcome))

    def cpu_per_sim_s(self, which: str) -> float:
        """CPU seconds per simulated second of driving in ``"reference"`` or ``"candidate"``."""
        outcomes = {"reference": self.reference, "candidate": self.candidate}[which]
        return sum(o.cpu_s for o in outcomes) / sum(o.duration_s for o in outcomes)

    @property
    def speed_ratio(self) -> float:
        """Reference CPU time per simulated second over the candidate's (> 1: candidate faster)."""
        return self.cpu_per_sim_s("reference") / self.cpu_per_sim_s("candidate")

    def summary(self) -> dict[str, float]:
        """Median, 95th percentile and worst energy error, outcome agreement, speed ratio; with a
        floor world, the same agreement figures for it under ``floor_`` keys."""
        row = {"legs": float(len(self.reference)), **_spread(self.energy_error),
               "outcome_agreement": self.outcome_agreement,
               "reference_ms_per_sim_s": 1e3 * self.cpu_per_sim_s("reference"),
               "candidate_ms_per_sim_s": 1e3 * self.cpu_per_sim_s("candidate"),
               "speed_ratio": self.speed_ratio}
        if self.floor is not None:
            floor_error = _energy_error(self.reference, self.floor)
            row.update({f"floor_{key}": value for key, value in _spread(floor_error).items()})
            row["floor_outcome_agreement"] = float(np.mean([r.reason == f.reason for r, f in zip(self.reference, self.floor)]))
        return row


def _energy_error(reference: Sequence[LegOutcome], other: Sequence[LegOutcome]) -> np.ndarray:
    ref = np.array([o.energy_J for o in reference])
    return np.abs(np.array([o.energy_J for o in other]) - ref) / ref


def _spread(error: np.ndarray) -> dict[str, float]:
    return {"energy_median": float(np.median(error)), "energy_p95": float(np.quantile(error, 0.95)),
            "energy_worst": float(np.max(error))}


def drive_task(world: RoverWorld, task: LegTask, drive: DriveConfig | None = None) -> LegOutcome:
    """Spawn the rover for `task` in a fresh `MjData` of `world` and drive the leg.

    Raises:
        ValueError: a start off the heightfield.
        SimulationDiverged: see `rover_sim.drive.drive_leg`.
    """
    drive = drive or DriveConfig()
    data = world.new_data()
    spawn(world, data, task.start_m, task.heading_rad, drive.spawn_settle_s)
    start = time.process_time()
    leg = drive_leg(world, data, task.goal_m, drive.controller, drive.limits)
    cpu = time.process_time() - start
    return LegOutcome(energy_J=leg.energy.electrical_J, reason=leg.reason, duration_s=leg.duration_s, cpu_s=cpu)


def compare_worlds(
    reference: RoverWorld, candidate: RoverWorld, tasks: Sequence[LegTask], drive: DriveConfig | None = None,
    floor: RoverWorld | None = None,
) -> Agreement:
    """Drive every task in each world, alternating, and compare them (see module docstring).

    Args:
        reference: the world whose legs are the reference.
        candidate: the world compared with it.
        tasks: the legs.
        drive: controller and leg limits (default `DriveConfig()`).
        floor: a third world to drive beside them, normally one with the reference's
            `rounding_twin` physics, or None.

    Raises:
        ValueError: worlds on different terrains, or no tasks.
    """
    for other in (candidate, floor):
        if other is not None and reference.terrain is not other.terrain and not np.array_equal(
            reference.terrain.heights_m, other.terrain.heights_m
        ):
            raise ValueError("compare_worlds needs worlds built from the same terrain; only the physics may differ")
    if not tasks:
        raise ValueError("compare_worlds needs at least one LegTask")
    ref, new, low = [], [], []
    for task in tasks:
        ref.append(drive_task(reference, task, drive))
        new.append(drive_task(candidate, task, drive))
        if floor is not None:
            low.append(drive_task(floor, task, drive))
    return Agreement(reference=tuple(ref), candidate=tuple(new), floor=tuple(low) if floor is not None else None)
