"""A recorded traversal and how video frames sample it in time.

`Traversal` holds a run's legs (world-frame trajectories) and its sample points. `frame_schedule`
spreads video frames over the legs: one frame of the start, then for leg `j` of duration `d_j`
seconds `n_j` frames at times `d_j (i + 1) / n_j` (so each leg's last frame shows the arrival and
the sample taken), then `hold_s` seconds of the final state. `n_j = ceil(d_j fps / speedup)`,
at least 1, at most `max_frames_per_leg` (a leg where the rover got stuck for a minute does not
take a minute of video). A total `duration_s` instead shares its frames among the legs in
proportion to their durations; without it, a traversal longer than `max_duration_s` at the
requested speed-up is compressed to `max_duration_s`.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np

from ..render.errors import RenderInputError
from ..render.pose import headings


@dataclass(frozen=True, kw_only=True, eq=False)
class Traversal:
    """One run's motion, world frame.

    Args:
        legs: per leg a `(k, 4)` `(t_s, x_m, y_m, z_m)` or `(k, 5)` `(..., yaw_rad)` array, `k >= 1`,
            `t_s` from the leg's start.
        samples_xy_m: `(n, 2)` planar positions of the sampled points, in the order taken.
        sample_legs: `(n,)` number of legs completed when each sample was taken (0: the start).
        z_is_chassis: True when `z_m` is the chassis centre (rover mover); False when it is the
            ground (kinematic mover), in which case the rover is drawn standing on the terrain.
    """

    legs: tuple[np.ndarray, ...]
    samples_xy_m: np.ndarray
    sample_legs: np.ndarray
    z_is_chassis: bool = False

    def __post_init__(self) -> None:
        legs = []
        for j, leg in enumerate(self.legs):
            leg = np.asarray(leg, dtype=float)
            if leg.ndim != 2 or leg.shape[1] not in (4, 5) or len(leg) < 1 or not np.all(np.isfinite(leg)):
                raise RenderInputError(
                    f"leg {j} must be a finite (k >= 1, 4) (t, x, y, z) or (k, 5) (t, x, y, z, yaw) array, got {leg.shape}"
                )
            if np.any(np.diff(leg[:, 0]) < 0):
                raise RenderInputError(f"leg {j}: its times must not decrease")
            leg.setflags(write=False)
            legs.append(leg)
        if not legs:
            raise RenderInputError("a traversal needs at least one leg; this run never moved")
        samples = np.asarray(self.samples_xy_m, dtype=float).reshape(-1, 2)
        sample_legs = np.asarray(self.sample_legs, dtype=int)
        if sample_legs.shape != (len(samples),) or np.any(sample_legs < 0) or np.any(sample_legs > len(legs)):
            raise RenderInputError(
                f"sample_legs must be ({len(samples)},) counts in [0, {len(legs)}], got shape {sample_legs.shape}"
            )
        object.__setattr__(self, "legs", tuple(legs))
        # Headings are found over the whole path, so a leg's first samples look ahead across legs.
        path_yaw = headings(np.concatenate([leg[:, 1:3] for leg in legs]))
        ends = np.cumsum([len(leg) for leg in legs])[:-1]
        yaws = [leg[:, 4] if leg.shape[1] == 5 else part for leg, part in zip(legs, np.split(path_yaw, ends))]
        object.__setattr__(self, "_yaws", tuple(yaws))
        object.__setattr__(self, "samples_xy_m", samples)
        object.__setattr__(self, "sample_legs", sample_legs)

    @property
    def durations_s(self) -> np.ndarray:
        """`(L,)` leg durations, seconds."""
        return np.array([leg[-1, 0] - leg[0, 0] for leg in self.legs])

    def path(self) -> tuple[np.ndarray, np.ndarray]:
        """The whole path: `(P, 3)` positions, metres, and `(P,)` completed-leg clock (leg + fraction)."""
        xyz, clock = [], []
        for j, leg in enumerate(self.legs):
            span = leg[-1, 0] - leg[0, 0]
            xyz.append(leg[:, 1:4])
            clock.append(j + ((leg[:, 0] - leg[0, 0]) / span if span > 0 else np.ones(len(leg))))
        return np.concatenate(xyz), np.concatenate(clock)

    def yaw(self, j: int) -> np.ndarray:
        """`(k,)` headings along leg `j`: recorded, or the direction of travel."""
        return self._yaws[j]  # type: ignore[attr-defined]

    def pose(self, j: int, t_s: float) -> tuple[np.ndarray, float, float]:
        """Position `(3,)`, heading (rad) and leg progress in [0, 1] at time `t_s` into leg `j`."""
        leg = self.legs[j]
        t = leg[:, 0] - leg[0, 0]
        yaw = self.yaw(j)
        i = int(np.clip(np.searchsorted(t, t_s, side="right") - 1, 0, len(leg) - 1))
        if i + 1 < len(leg) and t[i + 1] > t[i]:
            w = (t_s - t[i]) / (t[i + 1] - t[i])
            xyz = leg[i, 1:4] * (1 - w) + leg[i + 1, 1:4] * w
        else:
            xyz = leg[i, 1:4]
        span = t[-1]
        return xyz.copy(), float(yaw[i]), float(min(t_s / span, 1.0)) if span > 0 else 1.0


MAX_VIDEO_FRAMES = 1_000_000
"""Most frames a video may have: the frame schedule is held in memory, and a day of video at 30
frames/s (an absurd ``--duration``) would exhaust it before the first frame."""


@dataclass(frozen=True, kw_only=True)
class VideoTiming:
    """How video time maps to traversal time (module docstring).

    Args:
        fps: frames per second of the video.
        speedup: traversal seconds per video second.
        duration_s: total video length, seconds (start and hold frames included); overrides
            `speedup`.
        max_duration_s: longest video `speedup` may produce before it is compressed, seconds.
        max_frames_per_leg: most frames any one leg gets (speed-up mode).
        hold_s: how long the final state stays on screen, seconds.
    """

    fps: float = 30.0
    speedup: float = 10.0
    duration_s: float | None = None
    max_duration_s: float = 30.0
    max_frames_per_leg: int = 90
    hold_s: float = 1.0

    def __post_init__(self) -> None:
        for name in ("fps", "speedup", "max_duration_s"):
            value = getattr(self, name)
            if not (isinstance(value, (int, float)) and math.isfinite(value) and value > 0):
                raise RenderInputError(f"VideoTiming.{name} must be a positive number, got {value!r}")
        if self.duration_s is not None and not (math.isfinite(self.duration_s) and self.duration_s > 0):
            raise RenderInputError(f"VideoTiming.duration_s must be None or > 0 seconds, got {self.duration_s!r}")
        if not (isinstance(self.max_frames_per_leg, int) and self.max_frames_per_leg >= 1):
            raise RenderInputError(f"VideoTiming.max_frames_per_leg must be an int >= 1, got {self.max_frames_per_leg!r}")
        if not (math.isfinite(self.hold_s) and self.hold_s >= 0):
            raise RenderInputError(f"VideoTiming.hold_s must be >= 0 seconds, got {self.hold_s!r}")
        # The frames a schedule holds: the whole duration when it is given, else the final hold plus
        # at most `max_frames_per_leg` per leg (bounded by the run, not by these options).
        fixed_s = (self.duration_s or 0.0) + self.hold_s
        if fixed_s * self.fps > MAX_VIDEO_FRAMES:
            raise RenderInputError(
                f"a {fixed_s:g} s video at {self.fps:g} frames/s is {fixed_s * self.fps:.3g} frames; costal renders "
                f"at most {MAX_VIDEO_FRAMES:,} (about {MAX_VIDEO_FRAMES / 30 / 3600:.0f} h at 30 frames/s): give a "
                "shorter --duration or a lower --fps")


@dataclass(frozen=True, kw_only=True, eq=False)
class FrameSchedule:
    """Which moment each frame shows.

    Args:
        leg: `(F,)` leg index of each frame.
        t_s: `(F,)` time into that leg, seconds.
        completed: `(F,)` legs completed at that moment (the side panel's state).
    """

    leg: np.ndarray
    t_s: np.ndarray
    completed: np.ndarray

    def __len__(self) -> int:
        return len(self.leg)


def frames_per_leg(durations_s: np.ndarray, timing: VideoTiming) -> np.ndarray:
    """`(L,)` frames given to each leg (module docstring)."""
    durations = np.maximum(np.asarray(durations_s, dtype=float), 0.0)
    fixed = 1 + int(round(timing.hold_s * timing.fps))
    duration = timing.duration_s
    if duration is None:
        counts = np.clip(np.ceil(durations * timing.fps / timing.speedup - 1e-9), 1, timing.max_frames_per_leg)
        if counts.sum() + fixed <= timing.max_duration_s * timing.fps:
            return counts.astype(int)
        duration = timing.max_duration_s
    budget = int(round(duration * timing.fps)) - fixed
    if budget < len(durations):
        raise RenderInputError(
            f"a {duration:g} s video at {timing.fps:g} frames/s has {budget} frames for {len(durations)} legs; "
            f"give at least {math.ceil((len(durations) + fixed) / timing.fps)} s (--duration) or a higher --fps"
        )
    total = durations.sum()
    share = durations / total * (budget - len(durations)) if total > 0 else np.zeros(len(durations))
    counts = 1 + np.floor(share).astype(int)
    rest = budget - int(counts.sum())
    counts[np.argsort(-(share - np.floor(share)), kind="stable")[:rest]] += 1  # largest remainders
    return counts


def frame_schedule(traversal: Traversal, timing: VideoTiming) -> FrameSchedule:
    """Frame times for `traversal` (module docstring)."""
    durations = traversal.durations_s
    counts = frames_per_leg(durations, timing)
    legs, times, completed = [0], [0.0], [0]
    for j, (n, d) in enumerate(zip(counts, durations)):
        legs += [j] * n
        times += list(d * (np.arange(1, n + 1) / n))
        completed += [j] * (n - 1) + [j + 1]
    hold = int(round(timing.hold_s * timing.fps))
    last = len(durations) - 1
    legs += [last] * hold
    times += [float(durations[-1])] * hold
    completed += [last + 1] * hold
    return FrameSchedule(leg=np.array(legs), t_s=np.array(times), completed=np.array(completed))
