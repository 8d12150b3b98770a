"""A user surface defined outside the package, loaded by a module:callable spec."""

import numpy as np

from costal.surfaces import surface_from_function


def tilted_plane():
    return surface_from_function("tilted-plane", lambda a, b: 0.3 * a + 0.1 * b, lo=0.0, hi=1.0, dx=0.1)
