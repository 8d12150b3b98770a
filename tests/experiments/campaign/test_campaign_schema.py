"""The campaign file's JSON Schema (``costal schema``), the loader and the README table are one
declaration (`experiments.campaign.config` fields, `costal.options`), so they cannot drift.

The schema is valid draft 2020-12 and every shipped preset validates against it; the README table
is exactly the one made from the schema; the loader refuses, with one line each, what the schema
refuses; every documented default is the configuration's own; and the README example loads.
"""

from __future__ import annotations

import json
import re
import tomllib
from dataclasses import fields
from importlib import resources
from pathlib import Path

import pytest

jsonschema = pytest.importorskip("jsonschema")

from costal.errors import InputError  # noqa: E402
from costal.initialisation import WalkConfig  # noqa: E402
from costal.options import declared  # noqa: E402
from experiments.campaign.schema import campaign_schema, markdown  # noqa: E402
from experiments.cli import main  # noqa: E402
from experiments.campaign.config import CampaignConfig, RenderSpec  # noqa: E402
from experiments.campaign.loading import PRESET_PACKAGE, campaign_from_mapping, preset_names  # noqa: E402
from experiments.campaign.specs import FIT_KEYS  # noqa: E402
from models import PRESETS, FitConfig  # noqa: E402

README = Path(__file__).resolve().parents[3] / "README.md"
VALID = {"seed": 3, "seeds": [0, 1], "trials": 2, "chunk_trials": 1, "budget": 5, "name": "n", "description": "d",
         "policies": ["normalized"], "surfaces": {"parabola": {}}, "mover": "kinematic", "compat": ["sqrt-horizon"],
         "walk": {}, "fit": {}, "render": {}, "report": {}, "energy_budget": "2kWh", "unit_timeout_s": 60}
SAMPLES = {"string": "s", "integer": 7, "number": 2.5, "array": ["a"], "object": {"a": 1}, "boolean": True}
"""A value of each JSON type: the one of a type a key does not take must be refused."""


def _readme_block() -> str:
    text = README.read_text(encoding="utf-8")
    return text.split("<!-- campaign-schema -->\n", 1)[1].split("<!-- /campaign-schema -->", 1)[0]


def _preset(name: str) -> dict[str, object]:
    return tomllib.loads(resources.files(PRESET_PACKAGE).joinpath(f"{name}.toml").read_text("utf-8"))


def test_the_schema_is_valid_draft_2020_12() -> None:
    schema = campaign_schema()
    assert schema["$schema"] == "https://json-schema.org/draft/2020-12/schema"
    jsonschema.Draft202012Validator.check_schema(schema)


@pytest.mark.parametrize("name", preset_names())
def test_every_preset_validates_against_the_schema(name: str) -> None:
    jsonschema.Draft202012Validator(campaign_schema()).validate(_preset(name))


def test_the_schema_refuses_what_the_loader_refuses() -> None:
    validator = jsonschema.Draft202012Validator(campaign_schema())
    assert not list(validator.iter_errors(VALID))
    for key, sub in campaign_schema()["properties"].items():
        kinds = [sub["type"]] if isinstance(sub["type"], str) else sub["type"]
        bad = next(v for k, v in SAMPLES.items() if k not in kinds and not (k == "integer" and "number" in kinds))
        data = {**VALID, key: bad}
        assert list(validator.iter_errors(data)), key
        with pytest.raises(InputError) as info:
            campaign_from_mapping(data, label="t")
        assert f"{key} must be" in str(info.value), key
    for data, problem in (({**VALID, "budgt": 5}, "unknown keys ['budgt']"), ({**VALID, "walk": {"step": 1}}, "[walk] has "
                          "unknown key 'step'"), ({**VALID, "fit": {"iteratoins": 1}}, "[fit] has unknown keys")):
        assert list(validator.iter_errors(data))
        with pytest.raises(InputError, match=re.escape(problem)):
            campaign_from_mapping(data, label="t")
    without = {k: v for k, v in VALID.items() if k != "trials"}
    assert list(validator.iter_errors(without))
    with pytest.raises(InputError, match="'trials' is required"):
        campaign_from_mapping(without, label="t")


def test_the_readme_table_is_the_schemas() -> None:
    assert _readme_block() == markdown()


def test_schema_command_prints_the_schema_and_the_table(capsys: pytest.CaptureFixture[str]) -> None:
    assert main(["schema"]) == 0
    assert json.loads(capsys.readouterr().out) == campaign_schema()
    assert main(["schema", "--markdown"]) == 0
    assert capsys.readouterr().out == markdown()


def test_every_option_declares_its_help_and_type() -> None:
    for cls in (CampaignConfig, WalkConfig, RenderSpec):
        for item, found in declared(cls):
            assert found.help and found.types, f"{cls.__name__}.{item.name}"
    assert {f.name for f in fields(CampaignConfig)} == {item.name for item, _ in declared(CampaignConfig)}
    assert set(FIT_KEYS) == {f.name for f in fields(FitConfig)}


def test_each_default_is_the_configurations() -> None:
    props = campaign_schema()["properties"]
    for item, _ in declared(CampaignConfig):
        if "default" in props[item.name] and item.name != "mover":
            value = item.default
            assert props[item.name]["default"] == (list(value) if isinstance(value, tuple) else value), item.name
    assert props["mover"]["default"] == "kinematic" == props["mover"]["properties"]["name"]["default"]
    assert {k: v["default"] for k, v in props["walk"]["properties"].items()} == {"steps": 10, "radius_dx": 3.0,
                                                                                "script_walk": False}
    paper = PRESETS["paper"]
    for name, sub in props["fit"]["properties"].items():
        assert sub["default"] == ("paper" if name == "preset" else getattr(paper, name)), name
    assert {k: v["default"] for k, v in props["render"]["properties"].items()} == {
        f.name: f.default for f in fields(RenderSpec)}
    assert set(campaign_schema()["required"]) == {"trials", "policies", "surfaces"}


def test_the_example_loads_into_what_it_says() -> None:
    text = README.read_text(encoding="utf-8").split("<!-- /campaign-schema -->", 1)[1]
    example = tomllib.loads(re.search(r"```toml\n(.*?)```", text, re.S).group(1))
    jsonschema.Draft202012Validator(campaign_schema()).validate(example)
    config = campaign_from_mapping(example, label="README example")
    assert (config.name, config.seed, config.trials, config.chunk_trials, config.budget) == ("mine", 7, 3, 1, 20)
    assert [s.name for s in config.surfaces] == ["townsend", "parabola"]
    assert config.policies == ("constrained:2", "normalized", "energy-normalized@terrain")
    assert config.walk.steps == 8 and config.fit.config().iterations == 50 and config.fit.preset == "fast"
    assert config.render is not None and (config.render.surface, config.render.video) == ("townsend", False)


def test_the_schema_names_every_option_of_the_rover_mover() -> None:
    """The ``[mover]`` key description lists each keyword `RoverMover` takes (a key added to the
    mover and not to the schema's text would be an option nobody can find)."""
    import inspect
    import re

    from costal.movers.rover import RoverMover
    from experiments.campaign.specs import MOVER_OPTION

    keywords = [name for name in inspect.signature(RoverMover).parameters if name != "surface"]
    listed = re.findall(r"`(\w+)`", MOVER_OPTION["description"].split("rover:", 1)[1])
    assert listed == keywords
