"""A small named registry shared by surfaces, policies, cost models and movers.

One contract holds for every registry: a duplicate name raises, an unknown name lists the
options. Tests run over every entry of every registry.
"""

from __future__ import annotations

from collections.abc import Callable, Iterator
from dataclasses import dataclass
from typing import Generic, TypeVar

from costal.errors import InputError

T = TypeVar("T")


@dataclass(frozen=True)
class Entry(Generic[T]):
    """One registered factory and the one-line summary shown by the CLI."""

    name: str
    factory: Callable[..., T]
    summary: str
    example: str = ""


class Registry(Generic[T]):
    """Named factories of one kind (`kind` is used in error messages, e.g. "surface")."""

    def __init__(self, kind: str) -> None:
        self.kind = kind
        self._entries: dict[str, Entry[T]] = {}

    def register(self, name: str, factory: Callable[..., T], summary: str, example: str = "") -> None:
        """Add `factory` under `name` (`example`: a valid spec using it, default `name`).

        Raises:
            InputError: if `name` is empty or already registered.
        """
        if not name or not name.strip():
            raise InputError(f"a {self.kind} name must be a non-empty string")
        if name in self._entries:
            raise InputError(
                f"{self.kind} {name!r} is already registered; choose another name "
                f"(registered: {', '.join(self.names())})"
            )
        self._entries[name] = Entry(name=name, factory=factory, summary=summary, example=example or name)

    def unregister(self, name: str) -> None:
        """Remove `name` (used by tests and by users replacing an entry)."""
        self.get(name)
        del self._entries[name]

    def get(self, name: str) -> Entry[T]:
        """The entry called `name`.

        Raises:
            InputError: naming the valid options when `name` is unknown.
        """
        try:
            return self._entries[name]
        except KeyError:
            raise InputError(
                f"unknown {self.kind} {name!r}; choose one of: {', '.join(self.names())}"
            ) from None

    def names(self) -> list[str]:
        return sorted(self._entries)

    def __contains__(self, name: object) -> bool:
        return name in self._entries

    def __iter__(self) -> Iterator[Entry[T]]:
        return iter(self._entries[name] for name in self.names())
