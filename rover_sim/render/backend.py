"""OpenGL backends for off-screen rendering: EGL by default, OSMesa as the documented fallback.

MuJoCo reads ``MUJOCO_GL`` once, when `mujoco` is first imported, to choose `mujoco.GLContext`.
This module does not use that choice: `create_context` imports the context class of the backend
``MUJOCO_GL`` names (``egl`` when unset) each time it is called, so rendering works whatever
imported `mujoco` first (e.g. `rover_sim.world`), and no module sets the variable. Backends:

- ``egl`` (default): headless EGL. Works on GPUs (NVIDIA driver) and on CPUs through Mesa's
  software rasteriser (packages ``libegl1 libegl-mesa0 libgl1-mesa-dri``).
- ``osmesa``: pure-software OSMesa (package ``libosmesa6``); set ``MUJOCO_GL=osmesa`` before
  starting Python. Slower than EGL on Mesa.
- ``glfw``: a hidden window; needs a display server, so not for servers or CI.

Each process owns its own context: a worker process (``spawn`` start method) creates one when its
renderer opens. A failed EGL/OSMesa initialisation can abort the process that tries it, so
`probe_gl` tries in a child process.
"""

from __future__ import annotations

import functools
import os
import subprocess
import sys
from typing import Any

from ..render.errors import GLBackendError

DEFAULT_BACKEND = "egl"
BACKENDS = ("egl", "osmesa", "glfw")
GL_FIX = (
    "install Mesa's EGL (software rendering, no GPU needed): "
    "sudo apt-get install libegl1 libegl-mesa0 libgl1-mesa-dri; "
    "or use OSMesa: sudo apt-get install libosmesa6 and start Python with MUJOCO_GL=osmesa"
)
_PROBE_TIMEOUT_S = 60.0
_PROBE = (
    "from rover_sim.render.backend import create_context\n"
    "context = create_context(64, 64)\n"
    "context.make_current()\n"
    "context.free()\n"
    "print('gl-ok')\n"
)


def selected_backend() -> str:
    """The backend ``MUJOCO_GL`` names (``egl`` when unset), lower-cased."""
    return (os.environ.get("MUJOCO_GL") or DEFAULT_BACKEND).strip().lower()


def _context_class(backend: str) -> type:
    if backend not in BACKENDS:
        raise GLBackendError(
            f"MUJOCO_GL={backend!r} is not an off-screen backend this renderer supports; "
            f"set MUJOCO_GL to one of {', '.join(BACKENDS)} (egl for servers and CI)"
        )
    try:
        if backend == "egl":
            from mujoco.egl import GLContext
        elif backend == "osmesa":
            from mujoco.osmesa import GLContext
        else:
            from mujoco.glfw import GLContext
    except (ImportError, OSError, AttributeError) as exc:
        raise GLBackendError(
            f"cannot load the {backend} OpenGL backend ({type(exc).__name__}: {exc}); {GL_FIX}. "
            "If PYOPENGL_PLATFORM is set, it must match MUJOCO_GL or be unset"
        ) from exc
    return GLContext


def create_context(width: int, height: int, backend: str | None = None) -> Any:
    """Create (not yet current) an off-screen OpenGL context of at least `width` x `height` pixels.

    Args:
        width: framebuffer width, pixels.
        height: framebuffer height, pixels.
        backend: ``egl``, ``osmesa`` or ``glfw``; defaults to ``MUJOCO_GL`` (``egl`` when unset).

    Returns:
        A MuJoCo ``GLContext`` with ``make_current()``, ``as_current()`` and ``free()``.

    Raises:
        GLBackendError: the backend is unknown, its libraries are missing, or no context could be
            created; the message names the system packages to install.
    """
    backend = backend or selected_backend()
    cls = _context_class(backend)
    try:
        return cls(width, height)
    except Exception as exc:  # each backend raises its own types (RuntimeError, GLError, ...)
        raise GLBackendError(
            f"could not create an off-screen OpenGL context with MUJOCO_GL={backend!r} "
            f"({type(exc).__name__}: {exc}); {GL_FIX}"
        ) from exc


@functools.lru_cache(maxsize=len(BACKENDS) + 1)
def probe_gl(backend: str | None = None, timeout_s: float = _PROBE_TIMEOUT_S) -> str | None:
    """Try to create a context in a child process.

    Args:
        backend: the backend to try; defaults to ``MUJOCO_GL`` (``egl`` when unset).
        timeout_s: how long the child may take, seconds.

    Returns:
        None when a context could be created, else why not (with the fix), one line.
    """
    backend = backend or selected_backend()
    env = dict(os.environ, MUJOCO_GL=backend)
    if backend in ("egl", "osmesa"):
        env["PYOPENGL_PLATFORM"] = backend
    try:
        out = subprocess.run([sys.executable, "-c", _PROBE], env=env, capture_output=True, text=True, timeout=timeout_s)
    except subprocess.TimeoutExpired:
        return f"MUJOCO_GL={backend}: creating a GL context took more than {timeout_s:g} s; {GL_FIX}"
    if out.returncode == 0 and "gl-ok" in out.stdout:
        return None
    lines = out.stderr.strip().splitlines() or [f"exit status {out.returncode}"]
    last = lines[-1]
    return last if GL_FIX in last else f"MUJOCO_GL={backend}: {last}; {GL_FIX}"
