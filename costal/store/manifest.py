"""The manifest: a store's index of runs, units and sessions, typed.

``manifest.json`` is a cache for people and reports (status counts, per-unit wall and CPU time,
one entry per session): the sidecars are the truth, and a missing, unreadable, edited (its
``sha256`` no longer matches) or wrongly typed manifest is rebuilt from them by the next writer
and ignored by readers. States of a run: ``ok`` and ``failed`` (stored), ``pending`` (not
stored yet), ``error`` (its unit raised; retried by the next invocation).
"""

from __future__ import annotations

import datetime as _dt
from dataclasses import asdict, dataclass, field, fields
from typing import Any

from costal.store.files import canonical_sha256
from costal.store.runs import FORMAT, RunKey, RunState

RUN_STATUSES = ("ok", "failed", "pending", "error")


def now() -> str:
    """UTC time, seconds, ISO 8601."""
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")


@dataclass(kw_only=True)
class RunEntry:
    """One run: identity, state, error, where its sidecar is and the checksums it recorded."""

    run_id: str
    surface: str
    policy: str
    trial: int
    unit: str
    status: str
    error: str | None = None
    sidecar: str = ""
    sha256: dict[str, str] = field(default_factory=dict)

    @classmethod
    def from_state(cls, key: RunKey, state: RunState, unit: str) -> "RunEntry":
        """The entry of run `key` as `state` describes it (a corrupt or missing run is pending)."""
        sidecar = state.sidecar or {}
        return cls(run_id=key.run_id, surface=key.surface, policy=key.policy, trial=key.trial, unit=unit,
                   status=state.status if state.finished else "pending",
                   error=sidecar.get("error") if state.finished else (state.reason or None),
                   sidecar=key.relative_paths()[2].as_posix(),
                   sha256={label: info["sha256"] for label, info in sidecar.get("files", {}).items()})


@dataclass(kw_only=True)
class UnitEntry:
    """One work unit: its state, runs, and what it cost (``wall_s``, ``cpu_s``: seconds)."""

    key: str
    status: str
    runs: list[str]
    wall_s: float | None = None
    cpu_s: float | None = None
    worker: str | None = None
    error: str | None = None


@dataclass(kw_only=True)
class Session:
    """One invocation that wrote the store."""

    started: str
    host: str
    executor: str
    versions: dict[str, str] = field(default_factory=dict)
    finished: str | None = None
    wall_s: float | None = None


@dataclass(kw_only=True)
class Manifest:
    """A store's manifest (module docstring). Mutable: it is the state a writer keeps up to date."""

    fingerprint: str
    runs: dict[str, RunEntry] = field(default_factory=dict)
    units: dict[str, UnitEntry] = field(default_factory=dict)
    sessions: list[Session] = field(default_factory=list)
    updated: str = ""

    def count(self, status: str) -> int:
        return sum(1 for entry in self.runs.values() if entry.status == status)

    def counts(self) -> dict[str, int]:
        return {s: self.count(s) for s in RUN_STATUSES} | {"total": len(self.runs)}

    def set_run(self, key: RunKey, state: RunState, unit: str) -> RunEntry:
        entry = RunEntry.from_state(key, state, unit)
        self.runs[key.run_id] = entry
        return entry

    def unit_failed(self, key: str, message: str) -> None:
        """Unit `key` raised: it and its runs are ``error`` (retried by the next invocation)."""
        unit = self.units[key]
        unit.status, unit.error = "error", message
        for run_id in unit.runs:
            self.runs[run_id].status, self.runs[run_id].error = "error", message

    def unit_done(self, key: str, *, wall_s: float | None, cpu_s: float | None, worker: str | None) -> None:
        unit = self.units[key]
        unit.status, unit.wall_s, unit.cpu_s, unit.worker, unit.error = "done", wall_s, cpu_s, worker, None

    def to_json(self) -> dict[str, Any]:
        payload = {
            "format": FORMAT,
            "fingerprint": self.fingerprint,
            "runs": {k: asdict(v) for k, v in self.runs.items()},
            "units": {k: asdict(v) for k, v in self.units.items()},
            "sessions": [asdict(s) for s in self.sessions],
            "counts": self.counts(),
            "updated": self.updated,
        }
        payload["sha256"] = canonical_sha256(payload)
        return payload

    @classmethod
    def from_json(cls, data: Any) -> "Manifest | None":
        """The manifest in `data`, or None when it is not a well-formed, unedited manifest."""
        if not isinstance(data, dict) or data.get("format") != FORMAT or not isinstance(data.get("fingerprint"), str):
            return None
        if canonical_sha256({k: v for k, v in data.items() if k != "sha256"}) != data.get("sha256"):
            return None
        try:
            runs = {k: _typed(RunEntry, v) for k, v in data["runs"].items()}
            units = {k: _typed(UnitEntry, v) for k, v in data["units"].items()}
            sessions = [_typed(Session, s) for s in data["sessions"]]
        except (TypeError, AttributeError, KeyError):
            return None
        return cls(fingerprint=data["fingerprint"], runs=runs, units=units, sessions=sessions,
                   updated=str(data.get("updated", "")))


_KINDS: dict[str, tuple[type, ...]] = {
    "run_id": (str,), "surface": (str,), "policy": (str,), "trial": (int,), "unit": (str,), "status": (str,),
    "error": (str, type(None)), "sidecar": (str,), "sha256": (dict,), "key": (str,), "runs": (list,),
    "wall_s": (int, float, type(None)), "cpu_s": (int, float, type(None)), "worker": (str, type(None)),
    "started": (str,), "host": (str,), "executor": (str,), "versions": (dict,), "finished": (str, type(None)),
}


def _typed(kind: type, value: Any) -> Any:
    """`kind(**value)` after checking every field's JSON type (raises TypeError otherwise)."""
    if not isinstance(value, dict):
        raise TypeError(f"{kind.__name__} entry is {type(value).__name__}")
    names = {f.name for f in fields(kind)}
    for name, item in value.items():
        if name not in names or not isinstance(item, _KINDS[name]) or isinstance(item, bool):
            raise TypeError(f"{kind.__name__}.{name} is {type(item).__name__}")
    return kind(**value)
