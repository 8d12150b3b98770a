"""Cost-model specs: a registered name with optional options, ``NAME`` or ``NAME(KEY=VALUE,...)``.

A policy spec names its cost model after ``@`` (``energy-normalized@learned(min_legs=4)``), so
cost-model options travel with the policy spec into campaign files, run ids and records. Values
are whole numbers, decimals, or ``true``/``false``; keys are the model factory's keyword options
(``min_legs`` of ``learned``, ``refine`` of ``route``). `canonical` writes a spec back with keys
sorted and no spaces: the form a policy's `spec` and `cost_model` carry. Every character of a
spec maps to a file name through `costal.store.slug` (``learned-min_legs-4``).
"""

from __future__ import annotations

import re
from typing import Any

from costal.errors import InputError

_SPEC = re.compile(r"^\s*([A-Za-z0-9_.-]+)\s*(?:\((.*)\))?\s*$")
_KEY = re.compile(r"^[A-Za-z_][A-Za-z0-9_]*$")
_RESERVED = ("drive",)  # bound from the run's mover, never from a spec


def parse_cost_spec(spec: str) -> tuple[str, dict[str, Any]]:
    """``"learned(min_legs=4)"`` -> ``("learned", {"min_legs": 4})``.

    Raises:
        InputError: a malformed spec, a repeated or reserved key, or a value that is not a number
            or boolean.
    """
    match = _SPEC.match(spec) if isinstance(spec, str) else None
    if match is None:
        raise InputError(f"cost model spec {spec!r} is not NAME or NAME(KEY=VALUE,...), e.g. learned(min_legs=4)")
    name, body = match.group(1), match.group(2)
    options: dict[str, Any] = {}
    if body is None:
        return name, options
    for item in body.split(","):
        key, eq, text = (part.strip() for part in item.partition("="))
        if not eq or not _KEY.match(key) or not text:
            raise InputError(f"cost model spec {spec!r}: option {item.strip()!r} is not KEY=VALUE, e.g. min_legs=4")
        if key in options or key in _RESERVED:
            raise InputError(f"cost model spec {spec!r}: option {key!r} is {'repeated' if key in options else 'set by the mover'}")
        options[key] = _value(spec, key, text)
    return name, options


def canonical(name: str, options: dict[str, Any]) -> str:
    """The spec of `name` with `options`: keys sorted, no spaces (``learned(min_legs=4)``)."""
    if not options:
        return name
    return f"{name}({','.join(f'{k}={_text(options[k])}' for k in sorted(options))})"


def _value(spec: str, key: str, text: str) -> Any:
    lowered = text.lower()
    if lowered in ("true", "false"):
        return lowered == "true"
    for kind in (int, float):
        try:
            return kind(text)
        except ValueError:
            continue
    raise InputError(f"cost model spec {spec!r}: option {key}={text!r} must be a number or true/false")


def _text(value: Any) -> str:
    return str(value).lower() if isinstance(value, bool) else repr(value)
