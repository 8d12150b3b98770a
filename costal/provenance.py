"""What produced a result: package versions and the machine, saved beside every output."""

from __future__ import annotations

import platform
import sys
from importlib.metadata import PackageNotFoundError, version

_PACKAGES = ("costal", "numpy", "scipy", "torch", "gpytorch", "mujoco", "pandas", "pyarrow", "dask", "distributed")


def versions() -> dict[str, str]:
    """Installed versions of the packages that shape results (``"absent"`` if not installed)."""
    found = {"python": sys.version.split()[0], "platform": platform.platform(), "machine": platform.machine()}
    for name in _PACKAGES:
        try:
            found[name] = version(name)
        except PackageNotFoundError:
            found[name] = "absent"
    return found
