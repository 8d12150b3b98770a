"""The campaign ``[render]`` hook's entry point (`experiments.render_hook.RENDERER`).

The hook looks for ``rover_sim.render:render_campaign_run``. Turning a campaign's stored records
and surface into a scene needs costal (surfaces, records), which `rover_sim` must not import at
module level, so this forwards to `experiments.render.render_campaign_run`, imported on call.
"""

from __future__ import annotations

from pathlib import Path
from typing import Any


def render_campaign_run(*, records: Any, trajectories: Any, surface: Any, out_dir: Path, video: bool, still: bool,
                        **options: Any) -> list[Path]:
    """Render one stored campaign run; see `experiments.render.render_campaign_run`."""
    from experiments.render import render_campaign_run as render

    return render(records=records, trajectories=trajectories, surface=surface, out_dir=out_dir, video=video,
                  still=still, **options)
