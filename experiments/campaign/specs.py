"""The tables of a campaign: its mover (``[mover]``), the learner's fit (``[fit]``) and the
render request (``[render]``), each a frozen spec whose fields declare their file form
(`costal.options`).
"""

from __future__ import annotations

from dataclasses import dataclass, field, fields, replace
from typing import TYPE_CHECKING, Any, get_args, get_type_hints

from costal.errors import InputError
from costal.limits import whole_problem
from costal.options import Option, declared_option, option, schema_of

if TYPE_CHECKING:
    from costal._dist.models import FitConfig

MOVER_OPTION = {"type": ["string", "number", "boolean", "array", "object"],
                "description": "the mover's options; a table, nested up to 64 deep, for a configuration (rover: `params`, "
                               "`terrain`, `controller`, `limits`, `physics`, `world_scale`, `workers`, "
                               "`start_tolerance_m`, `batch`, `threads`, `vector`, `engine`)"}
"""The schema of each key of a ``[mover]`` table other than ``name`` and ``options``."""


@dataclass(frozen=True, kw_only=True)
class MoverSpec:
    """The mover every run drives with: a registered mover's name, and its options (keyword
    arguments of its factory: TOML values, a table for a structured option, `costal.movers.options`)."""

    name: str = field(default="kinematic", metadata=option("the mover (`costal movers`)", type="string"))
    options: dict[str, Any] = field(default_factory=dict, metadata=option(
        "the mover's options as one `[mover.options]` table instead (e.g. `[mover.options.params]`); a key may not be set "
        "in both", type="object"))

    def __post_init__(self) -> None:
        if not isinstance(self.name, str) or not self.name.strip():
            raise InputError(f"a mover name must be a non-empty string, got {self.name!r}")
        object.__setattr__(self, "options", dict(self.options))

    def to_json(self) -> dict[str, Any]:
        return {"name": self.name, "options": dict(self.options)}


_FIT_COUNT_MAX = {"iterations": 100_000, "max_jitter_tries": 20}
"""Upper bounds of the `models.FitConfig` counts a campaign file may set (the paper uses 100
iterations): a typo such as ``iterations = 1e20`` is refused instead of running for ever."""

FIT_KEYS: dict[str, str] = {
    "iterations": "optimiser iterations",
    "lr": "Adam learning rate",
    "optimizer": "`adam`, `lbfgs` or `bfgs`",
    "dtype": "`float32` or `float64`",
    "warm_start": "start from the previous step's hyperparameters",
    "cold_restart": "with `warm_start`, refit from the defaults a member whose start cannot be factorised",
    "backend": "`gpytorch` or `fast`",
    "device": "torch device",
    "tolerance": "relative loss change that stops a member early (none: every iteration)",
    "raw_bound": "with `bfgs`, bound on every raw parameter around the default zero",
    "max_jitter_tries": "Cholesky jitter retries",
    "priors": 'hyperparameter priors (MAP fit): `"botorch"`, `"botorch-gamma"` or `"lengthscale=gamma(3,6),..."` (see '
              "[the learner's trace and priors](#the-learners-trace-and-priors))",
}
"""What each `models.FitConfig` field means in a ``[fit]`` table (its type and default are the
field's own, read from `models`); a test checks it names every field."""


@dataclass(frozen=True, kw_only=True)
class FitSpec:
    """The learner's fit options: a `models.PRESETS` name plus `FitConfig` field overrides.

    Args:
        preset: ``paper`` (the paper's learner) or ``fast``.
        overrides: `models.FitConfig` fields to replace, e.g. ``{"iterations": 10}``.
    """

    preset: str = field(default="paper", metadata=option(
        "`paper`, `faithful` or `fast`; the fields below default to the preset's", type="string", flag="--fit",
        metavar="PRESET"))
    overrides: dict[str, Any] = field(default_factory=dict)

    def __post_init__(self) -> None:
        object.__setattr__(self, "overrides", dict(self.overrides))
        self.config()  # validate now, with the error that says how to fix it

    def config(self) -> FitConfig:  # models imports torch: only when asked
        """The resolved `models.FitConfig`.

        Raises:
            InputError: unknown preset, unknown field or a value `FitConfig` rejects.
        """
        from costal._dist.models import PRESETS, FitConfig, ModelInputError

        if self.preset not in PRESETS:
            raise InputError(f"[fit] preset {self.preset!r} is unknown; choose one of: {', '.join(sorted(PRESETS))}")
        valid = [f.name for f in fields(FitConfig)]
        unknown = sorted(set(self.overrides) - set(valid))
        if unknown:
            raise InputError(f"[fit] has unknown keys {unknown}; valid keys: preset, {', '.join(valid)}")
        for key, high in _FIT_COUNT_MAX.items():
            if key in self.overrides:
                problem = whole_problem(self.overrides[key], name=f"[fit] {key}", low=0 if key == "max_jitter_tries" else 1,
                                        high=high)
                if problem:
                    raise InputError(problem)
        try:
            return replace(PRESETS[self.preset], **self.overrides)
        except ModelInputError as exc:
            raise InputError(f"[fit]: {exc}") from None

    def to_json(self) -> dict[str, Any]:
        return {"preset": self.preset, "overrides": dict(self.overrides), "resolved": self.config().as_dict()}


def fit_properties() -> dict[str, Any]:
    """The schema of a ``[fit]`` table's keys: ``preset`` and every `models.FitConfig` field, each
    with the paper preset's value as its default."""
    from costal._dist.models import PRESETS, FitConfig

    hints = get_type_hints(FitConfig)
    paper = PRESETS["paper"]
    out = {"preset": schema_of(declared_option(FitSpec, "preset"), "paper")}
    for item in fields(FitConfig):
        kinds = [k for k in get_args(hints[item.name]) or (hints[item.name],) if k is not type(None)]
        choices = tuple(str(c) for c in kinds if isinstance(c, str))
        kind = {int: "integer", float: "number", bool: "boolean"}.get(kinds[0], "string") if kinds else "string"
        declared = Option(help=FIT_KEYS[item.name], type=kind, choices=choices,
                          low=1 if item.name == "iterations" else 0 if item.name == "max_jitter_tries" else None,
                          high=_FIT_COUNT_MAX.get(item.name))
        out[item.name] = schema_of(declared, getattr(paper, item.name))
    return out


@dataclass(frozen=True, kw_only=True)
class RenderSpec:
    """A request for one traversal video and one still after the campaign (rendered later).

    Rendering does not change results, so it is left out of the fingerprint. When no renderer
    is installed the request is logged and skipped (see `experiments.render.hook`).
    """

    enabled: bool = field(default=True, metadata=option("false: no render", type="boolean"))
    surface: str | None = field(default=None, metadata=option("the surface (none: the first)", type="string"))
    policy: str | None = field(default=None, metadata=option("the policy (none: the first)", type="string"))
    trial: int = field(default=0, metadata=option("the trial", type="integer", low=0))
    video: bool = field(default=True, metadata=option("write the video", type="boolean"))
    still: bool = field(default=True, metadata=option("write the still", type="boolean"))
