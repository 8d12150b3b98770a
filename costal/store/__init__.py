"""The run store: one format for every stored run, written by ``costal run`` and campaigns alike.

- `costal.store.files`: atomic writes that honour the umask, file-system faults as one line;
- `costal.store.runs`: a run's identity (`RunKey`, `run_id`), its files and their checks;
- `costal.store.manifest`: the typed `Manifest` (runs, units, sessions);
- `costal.store.lock`: one writer per directory (`StoreLock`, an `fcntl.flock`);
- `costal.store.layout`, `costal.store.checks`: file names, and what is checked before any work;
- `costal.store.store`: `RunStore`, the directory (header, grids, runs, ownership).

Readers (reports, renders) read stores only through these modules, so every number they read
has been checked against a recorded sha256.
"""

from costal.store.files import atomic_write, write_json
from costal.store.lock import StoreLock
from costal.store.manifest import Manifest, RunEntry, Session, UnitEntry
from costal.store.runs import RunKey, RunState, run_id, slug, trajectory_frame, trajectory_legs
from costal.store.store import GRIDS, HEADER, MANIFEST, RENDER, REPORT, RUNS, RunStore, header_runs

__all__ = [
    "GRIDS", "HEADER", "MANIFEST", "RENDER", "REPORT", "RUNS", "Manifest", "RunEntry", "RunKey", "RunState",
    "RunStore", "Session", "StoreLock", "UnitEntry", "atomic_write", "header_runs", "run_id", "slug",
    "trajectory_frame", "trajectory_legs", "write_json",
]
