"""The ``[render]`` hook: one traversal video and one still of a stored run, after a campaign.

Rendering belongs to `rover_sim` (off-screen MuJoCo renderer) and ``costal render``. This hook
only chooses the run and hands it over. It expects, once rendering lands::

    rover_sim.render.render_campaign_run(
        *, records: pandas.DataFrame,          # the run's tidy records (costal.records.COLUMNS)
        trajectories: pandas.DataFrame,        # leg, t_s, x_m, y_m, z_m (experiments.store)
        surface: costal.surfaces.Surface,      # rebuilt from the campaign's surface options
        out_dir: pathlib.Path,                 # <campaign>/render/
        video: bool, still: bool,
    ) -> list[pathlib.Path]

Until that function exists the request is skipped with a logged note and recorded in
``render/request.json``, so a later ``costal render`` can pick it up. Rendering never changes
results, so the request is not part of the campaign's fingerprint.
"""

from __future__ import annotations

import importlib
from collections.abc import Callable
from typing import Any

from costal.rundir import write_json
from experiments.config import CampaignConfig
from experiments.store import RENDER, CampaignStore
from experiments.units import RunKey

RENDERER = "rover_sim.render:render_campaign_run"


def render_request(config: CampaignConfig) -> dict[str, Any] | None:
    """The run to render and what to write, or None when no rendering was asked for."""
    spec = config.render
    if spec is None or not spec.enabled or not (spec.video or spec.still):
        return None
    surface = spec.surface or config.surfaces[0].name
    policy = spec.policy or config.policies[0]
    return {"surface": surface, "policy": policy, "trial": spec.trial, "video": spec.video, "still": spec.still,
            "mover": config.mover.name}


def _renderer() -> Callable[..., Any] | None:
    module, _, attr = RENDERER.partition(":")
    try:
        return getattr(importlib.import_module(module), attr)
    except (ImportError, AttributeError):
        return None


def run_render_hook(config: CampaignConfig, store: CampaignStore, log: Callable[[str], None]) -> list[str]:
    """Render the requested run if a renderer is installed; returns the files written."""
    request = render_request(config)
    if request is None:
        return []
    out_dir = store.root / RENDER
    write_json(out_dir / "request.json", request)
    render = _renderer()
    if render is None:
        log(f"[render] skipped: no renderer ({RENDERER}) is installed yet; the request is saved in "
            f"{out_dir / 'request.json'}")
        return []
    key = RunKey(surface=request["surface"], policy=request["policy"], trial=request["trial"])
    state = store.check(key, store.read_header()["fingerprint"])
    if state.sidecar is None or not state.finished:
        log(f"[render] skipped: run {key.run_id} is not stored ({state.status})")
        return []
    from costal.surfaces import get_surface

    spec = config.surface(key.surface)
    written = render(records=store.read_records(key, state.sidecar), trajectories=store.read_trajectories(key, state.sidecar),
                     surface=get_surface(spec.name, **spec.options), out_dir=out_dir,
                     video=request["video"], still=request["still"])
    return [str(p) for p in written]
