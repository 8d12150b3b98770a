"""Errors raised by the off-screen renderer; each message says how to fix the problem."""

from __future__ import annotations


class RenderError(RuntimeError):
    """Base class of every rendering error raised on purpose."""


class GLBackendError(RenderError):
    """No OpenGL backend could create an off-screen context (missing system libraries, bad MUJOCO_GL)."""


class RenderInputError(RenderError, ValueError):
    """A rendering input (trajectory, field, option) has the wrong shape or value."""
