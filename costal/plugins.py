"""Subcommands contributed by other packages, attached to the ``costal`` parser.

The data flow is one-way: `costal` never imports `experiments` (or any other consumer). A
package contributes commands through the ``costal.commands`` entry-point group; each entry is a
callable ``add_parser(subparsers)`` that adds its subcommand and handler. Heavy imports happen
in the handler, so listing commands stays cheap.
"""

from __future__ import annotations

import argparse
from importlib.metadata import entry_points

GROUP = "costal.commands"


def add_plugin_commands(subparsers: argparse._SubParsersAction) -> None:  # type: ignore[type-arg]
    for ep in sorted(entry_points(group=GROUP), key=lambda e: e.name):
        ep.load()(subparsers)
