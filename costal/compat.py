"""Named compatibility options: the paper's reference scripts where they differ from the paper.

The paper's definitions are the default. Each flag here reproduces one documented behaviour of
the published scripts, so published numbers can be reproduced and explained:

- ``sqrt-horizon``: a "K dx" movement horizon is a radius of `sqrt(K) dx`, not `K dx`.
- ``width-score``: the normalized policy scores `4 * std / distance` (the width of the 2-sigma
  region of the predictive distribution, noise included) instead of `variance / distance` (Eq. 5).
- ``script-walk``: the initial random walk steps to any grid point within `sqrt(3) dx` of the
  previous one (repeats possible, duplicates dropped) instead of unsampled points within `3 dx`.
- ``unsampled-rmse``: metrics use RMSE over not-yet-sampled points against the noisy observed
  field instead of RMSE over all points against the truth.
- ``settling``: convergence by the scripts' settling-time rule instead of Eq. 12.
- ``rank-index``: the conventional policy visits the grid point whose *grid index* equals the
  max-variance point's *position in the list of unsampled points* (the conventional script
  appends that list position where a grid index belongs), instead of the max-variance point
  itself; see `costal.policies.MaxVariance`.

``scripts`` turns all of them on.
"""

from __future__ import annotations

from dataclasses import dataclass, fields

from costal.errors import InputError

_FLAG_NAMES = {
    "sqrt-horizon": "sqrt_horizon",
    "width-score": "width_score",
    "script-walk": "script_walk",
    "unsampled-rmse": "unsampled_rmse",
    "settling": "settling",
    "rank-index": "rank_index",
}


@dataclass(frozen=True, kw_only=True)
class Compat:
    """Which reference-script behaviours to reproduce (all off: the paper's definitions)."""

    sqrt_horizon: bool = False
    width_score: bool = False
    script_walk: bool = False
    unsampled_rmse: bool = False
    settling: bool = False
    rank_index: bool = False

    @classmethod
    def parse(cls, names: str | list[str] | tuple[str, ...] | None) -> "Compat":
        """From CLI names (a comma-separated string or a list), e.g. ``"sqrt-horizon,settling"``.

        Raises:
            InputError: on an unknown name, listing the valid ones.
        """
        if not names:
            return cls()
        items = names.split(",") if isinstance(names, str) else [p for n in names for p in n.split(",")]
        chosen: dict[str, bool] = {}
        for raw in items:
            name = raw.strip()
            if not name:
                continue
            if name == "scripts":
                chosen.update({attr: True for attr in _FLAG_NAMES.values()})
            elif name in _FLAG_NAMES:
                chosen[_FLAG_NAMES[name]] = True
            else:
                raise InputError(
                    f"unknown compatibility option {name!r}; choose from: scripts, {', '.join(_FLAG_NAMES)}"
                )
        return cls(**chosen)

    def names(self) -> list[str]:
        """The CLI names of the flags that are on."""
        return [cli for cli, attr in _FLAG_NAMES.items() if getattr(self, attr)]

    def as_dict(self) -> dict[str, bool]:
        return {f.name: getattr(self, f.name) for f in fields(self)}
