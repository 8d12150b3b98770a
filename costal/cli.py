"""The ``costal`` command line.

Subcommands: ``run`` (Algorithm 1 for one surface, several policies and trials in lockstep),
``surfaces`` and ``policies`` (list the registries). Campaign, report, render and doctor
commands live with the packages that implement them and are loaded when used, so the core
stays free of their dependencies (see `costal.commands`).

Every `CostalError` becomes a one-line message on stderr and its `exit_status` (2 for bad input,
74 for a storage fault, 75 for a busy store); no traceback.
"""

from __future__ import annotations

import argparse
import sys
import time
import warnings
from collections.abc import Sequence

from costal.errors import CostalError

EXIT_USAGE = 2


def main(argv: Sequence[str] | None = None) -> int:
    """Entry point of the ``costal`` console script."""
    from costal.commands import build_parser

    return run_command(build_parser(), argv)


def run_command(parser: argparse.ArgumentParser, argv: Sequence[str] | None) -> int:
    """Parse `argv`, run the chosen handler, and turn `CostalError`s into one-line messages.

    Shared by ``costal`` and ``python -m experiments`` so both report errors the same way.
    """
    warnings.showwarning = _show_warning
    start = time.perf_counter()
    try:
        args = parser.parse_args(argv)
        if not hasattr(args, "handler"):
            parser.print_help()
            return EXIT_USAGE
        code = args.handler(args)
    except CostalError as exc:
        print(f"costal: error: {_one_line(exc)}", file=sys.stderr)
        return int(getattr(exc, "exit_status", EXIT_USAGE))
    except KeyboardInterrupt:
        print("costal: interrupted; rerun the same command to resume a campaign", file=sys.stderr)
        return 130
    if code == 0 and getattr(args, "command", None) == "run":
        print(f"wall time {time.perf_counter() - start:.1f} s")
    return int(code or 0)


def _show_warning(message, category, filename, lineno, file=None, line=None) -> None:  # noqa: ANN001
    """Warnings on the command line: one line, no source excerpt."""
    print(f"costal: warning: {_one_line(message) if isinstance(message, BaseException) else message}", file=sys.stderr)


def _one_line(exc: BaseException) -> str:
    return " ".join(str(exc).split()) or type(exc).__name__


if __name__ == "__main__":  # pragma: no cover
    raise SystemExit(main())
