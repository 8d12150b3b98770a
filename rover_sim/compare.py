"""Leg-by-leg comparison of two worlds that differ only in their solver settings.

Each task is one leg from a fresh spawn: the rover is placed at `start_m` with heading
`heading_rad`, settles, and drives to `goal_m`. Every task is driven in both worlds, one after
the other (so a change in machine load affects both alike), and the comparison reports, leg by
leg, the relative difference of electrical energy `|E_new - E_ref| / E_ref`, whether the two
legs ended for the same reason, and the CPU time per simulated second of driving in each world
(process CPU time of `drive_leg`, spawning excluded). `benchmarks/bench_rover.py --compare` and
the agreement test use it to check that the ``fast`` physics preset measures what ``reference``
measures.
"""

from __future__ import annotations

import time
from collections.abc import Sequence
from dataclasses import dataclass

import numpy as np

from .drive import drive_leg
from .runs import DriveConfig
from .spawn import spawn
from .world import RoverWorld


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


@dataclass(frozen=True, kw_only=True, eq=False)
class Agreement:
    """The same tasks driven in a reference and a candidate world.

    Args:
        reference: one outcome per task in the reference world.
        candidate: one outcome per task in the candidate world, same order.
    """

    reference: tuple[LegOutcome, ...]
    candidate: tuple[LegOutcome, ...]

    def __post_init__(self) -> None:
        if len(self.reference) != len(self.candidate) or not self.reference:
            raise ValueError(
                f"Agreement needs the same non-zero number of legs in both worlds, got "
                f"{len(self.reference)} and {len(self.candidate)}"
            )

    @property
    def energy_error(self) -> np.ndarray:
        """`(n,)` relative electrical-energy difference of each leg, `|E_new - E_ref| / E_ref`."""
        ref = np.array([o.energy_J for o in self.reference])
        new = np.array([o.energy_J for o in self.candidate])
        return np.abs(new - ref) / ref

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
        """Median, 95th percentile and worst energy error, outcome agreement, speed ratio."""
        error = self.energy_error
        return {
            "legs": float(len(error)),
            "energy_median": float(np.median(error)),
            "energy_p95": float(np.quantile(error, 0.95)),
            "energy_worst": float(np.max(error)),
            "outcome_agreement": self.outcome_agreement,
            "reference_ms_per_sim_s": 1e3 * self.cpu_per_sim_s("reference"),
            "candidate_ms_per_sim_s": 1e3 * self.cpu_per_sim_s("candidate"),
            "speed_ratio": self.speed_ratio,
        }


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
    reference: RoverWorld, candidate: RoverWorld, tasks: Sequence[LegTask], drive: DriveConfig | None = None
) -> Agreement:
    """Drive every task in both worlds, alternating, and compare them (see module docstring).

    Raises:
        ValueError: worlds on different terrains, or no tasks.
    """
    if reference.terrain is not candidate.terrain and not np.array_equal(
        reference.terrain.heights_m, candidate.terrain.heights_m
    ):
        raise ValueError("compare_worlds needs two worlds built from the same terrain; only the physics may differ")
    if not tasks:
        raise ValueError("compare_worlds needs at least one LegTask")
    ref, new = [], []
    for task in tasks:
        ref.append(drive_task(reference, task, drive))
        new.append(drive_task(candidate, task, drive))
    return Agreement(reference=tuple(ref), candidate=tuple(new))
