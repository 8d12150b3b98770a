"""Checks before the first run: every surface builds, the mover exists, the output is writable.

All problems are collected and raised together as one `InputError`, so a campaign that would
fail on its third surface after an hour fails now instead, with everything that needs fixing.
"""

from __future__ import annotations

import os
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from costal.errors import CostalError, InputError
from costal.surfaces.base import Surface
from experiments.config import CampaignConfig
from experiments.surfaces import surface_info


@dataclass(frozen=True, kw_only=True, eq=False)
class Prepared:
    """A validated campaign: its surfaces' facts (by campaign surface name) and fingerprint."""

    config: CampaignConfig
    surfaces: dict[str, dict[str, Any]]
    built: dict[str, Surface]
    fingerprint: str

    @property
    def digests(self) -> dict[str, str]:
        return {name: info["digest"] for name, info in self.surfaces.items()}


def prepare(config: CampaignConfig, out: Path) -> Prepared:
    """Build every surface, check budgets, the mover and `out`; fingerprint the campaign.

    Raises:
        InputError: listing every problem found.
    """
    from costal.movers import make_mover
    from costal.surfaces import get_surface

    problems: list[str] = []
    loop = config.loop_config()
    infos: dict[str, dict[str, Any]] = {}
    surfaces: dict[str, Surface] = {}
    for spec in config.surfaces:
        try:
            surface = get_surface(spec.name, **spec.options)
            infos[spec.name] = surface_info(surface, loop.budget_for(surface))
            surfaces[spec.name] = surface
        except CostalError as exc:
            problems.append(f"surface {spec.name!r}: {_one_line(exc)}")
        except (TypeError, ValueError, OSError) as exc:
            problems.append(f"surface {spec.name!r} with options {spec.options} cannot be built: {_one_line(exc)}")
    for name, surface in surfaces.items():
        try:
            make_mover(config.mover.name, surface, **config.mover.options)
        except ImportError as exc:
            problems.append(
                f"mover {config.mover.name!r} is not available here ({exc}); install what it needs "
                "or run with --mover kinematic"
            )
            break
        except (CostalError, TypeError, ValueError) as exc:
            problems.append(f"mover {config.mover.name!r} with options {config.mover.options} on {name!r}: {_one_line(exc)}")
            break
    problem = writable_problem(Path(out))
    if problem:
        problems.append(problem)
    if problems:
        raise InputError("the campaign cannot start:\n" + "\n".join(f"  - {p}" for p in problems))
    fingerprint = config.fingerprint({name: info["digest"] for name, info in infos.items()})
    return Prepared(config=config, surfaces=infos, built=surfaces, fingerprint=fingerprint)


def writable_problem(out: Path) -> str | None:
    """Why `out` cannot hold a campaign, or None."""
    out = out.expanduser()
    if out.exists() and not out.is_dir():
        return f"--out {out} exists and is not a directory; choose a directory"
    probe = out
    while not probe.exists():
        probe = probe.parent
    if not os.access(probe, os.W_OK | os.X_OK):
        return f"--out {out}: {probe} is not writable; choose a directory you can write to"
    return None


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__
