"""Mover options as data: nested tables of TOML values, from a campaign file or the command line.

A mover's options are keyword arguments of its factory. A structured option is a table of its
fields: the rover's ``params`` (`RoverParams`), ``terrain``, ``physics``, ``controller``,
``limits`` and ``world_scale``, e.g. ``[mover.params] chassis_mass_kg = 30`` in a campaign file,
or ``--mover-option params.chassis_mass_kg=30`` on the command line. A value is a TOML scalar
(string, number, boolean), an array of them, or a table; tables nest up to `MAX_DEPTH` (64) deep.

`parse_assignment` reads one ``KEY=VALUE`` (``KEY`` dotted into nested tables, ``VALUE`` parsed
as a TOML value, a bare word such as ``reference`` taken as a string); `set_option` merges it into
an options mapping; `option_problems` checks a parsed tree and names the dotted key of each bad
value, one line each.
"""

from __future__ import annotations

import re
import tomllib
from collections.abc import Mapping
from typing import Any

from costal.errors import InputError

_SCALARS = (str, int, float, bool)
_KEY = re.compile(r"^[A-Za-z_][A-Za-z0-9_-]*$")
MAX_DEPTH = 64
"""Most tables an option may nest (a rover option nests two); deeper is a mistake, not a configuration."""


def parse_value(text: str) -> Any:
    """`text` as a TOML value (``30``, ``1e3``, ``true``, ``"a b"``, ``[0.8, 0.005, 0.0001]``,
    ``{ horizontal_m = 20.0, vertical_m = 1.0 }``); text that is no TOML value is the string itself."""
    try:
        return tomllib.loads(f"value = {text}")["value"]
    except tomllib.TOMLDecodeError:
        return text
    except RecursionError:
        raise InputError(f"the option value {text[:40]!r}... nests arrays or tables too deeply to read") from None


def parse_assignment(text: str, *, flag: str = "--mover-option") -> tuple[tuple[str, ...], Any]:
    """``KEY=VALUE`` as `(key path, value)`.

    Raises:
        InputError: no ``=``, a key part that is not a name (letters, digits, ``_``, ``-``), or
            more than `MAX_DEPTH` parts.
    """
    key, sep, value = text.partition("=")
    parts = tuple(p.strip() for p in key.split("."))
    if not sep or not all(_KEY.match(p) for p in parts):
        raise InputError(f"{flag} {text!r} is not KEY=VALUE with KEY a name or dotted names (e.g. physics=reference "
                         "or params.chassis_mass_kg=30)")
    if len(parts) > MAX_DEPTH:
        raise InputError(f"{flag} {key[:40]}...: KEY has {len(parts)} dotted parts, more than the {MAX_DEPTH} an "
                         "option may nest")
    try:
        return parts, parse_value(value.strip())
    except InputError as exc:
        raise InputError(f"{flag} {key[:40]}: {exc}") from None


def set_option(options: Mapping[str, Any], path: tuple[str, ...], value: Any, *, flag: str = "--mover-option") -> dict[str, Any]:
    """A copy of `options` with `value` set at the nested key `path` (tables created as needed).

    Raises:
        InputError: a part of `path` already holds a value that is not a table.
    """
    out = _copy(options)
    node = out
    for depth, part in enumerate(path[:-1]):
        child = node.setdefault(part, {})
        if not isinstance(child, dict):
            raise InputError(f"{flag} {'.'.join(path)}: {'.'.join(path[:depth + 1])} is already set to {child!r}, "
                             "not a table; set one or the other")
        node = child
    node[path[-1]] = value
    return out


def apply_assignments(options: Mapping[str, Any], assignments: list[str] | None, *,
                      flag: str = "--mover-option") -> dict[str, Any]:
    """`options` with every ``KEY=VALUE`` of `assignments` applied in order (later ones win)."""
    out = _copy(options)
    for text in assignments or ():
        path, value = parse_assignment(text, flag=flag)
        out = set_option(out, path, value, flag=flag)
    problems = option_problems(out)
    if problems:
        raise InputError(problems[0].replace("mover.", f"{flag} ", 1))
    return out


def option_problems(options: Mapping[str, Any], prefix: str = "mover", _depth: int = 0) -> list[str]:
    """One line per value that is no TOML scalar, array of scalars or table, naming its dotted key
    (and one for tables nested more than `MAX_DEPTH` deep)."""
    if _depth >= MAX_DEPTH:
        return [f"{prefix[:60]}... nests tables more than {MAX_DEPTH} deep; no mover option goes that deep"]
    problems = []
    for key, value in options.items():
        where = f"{prefix}.{key}"
        if isinstance(value, Mapping):
            problems += option_problems(value, where, _depth + 1)
        elif isinstance(value, (list, tuple)):
            bad = [v for v in value if not isinstance(v, _SCALARS)]
            if bad:
                problems.append(f"{where} must be an array of strings, numbers or booleans, got {bad[0]!r} in it")
        elif not isinstance(value, _SCALARS):
            problems.append(f"{where} must be a string, number, boolean, array or table, got {value!r}")
    return problems


def _copy(options: Mapping[str, Any]) -> dict[str, Any]:
    return {k: _copy(v) if isinstance(v, Mapping) else v for k, v in options.items()}


__all__ = ["apply_assignments", "option_problems", "parse_assignment", "parse_value", "set_option"]
