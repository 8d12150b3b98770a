"""Subcommands contributed by other packages, attached to the ``costal`` parser.

The data flow is one-way: `costal` never imports `experiments` (or any other consumer). A
package contributes commands through the ``costal.commands`` entry-point group; each entry is a
callable ``add_parser(subparsers)`` that adds its subcommand and handler. Heavy imports happen
in the handler, so listing commands stays cheap.
"""

from __future__ import annotations

import argparse
import sys
from importlib.metadata import entry_points

GROUP = "costal.commands"


def add_plugin_commands(subparsers: argparse._SubParsersAction) -> None:
    """Add every installed plugin command; one that cannot be imported is reported and skipped."""
    for ep in sorted(entry_points(group=GROUP), key=lambda e: e.name):
        try:
            add_parser = ep.load()
        except ImportError as exc:
            print(f"costal: command {ep.name!r} is unavailable ({exc}); reinstall with `pip install -e .`", file=sys.stderr)
            continue
        add_parser(subparsers)
