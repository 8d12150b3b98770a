"""``python -m costal ...``: the ``costal`` console script (see `costal.cli.main`)."""

from costal.cli import main

# Guarded: spawned worker processes import this module as ``__mp_main__`` and must not run it.
if __name__ == "__main__":
    raise SystemExit(main())
