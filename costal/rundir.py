"""A run directory: what `costal run` writes, and what `costal render` and reports read.

Layout:
- ``records.parquet``: the tidy per-sample table of every run (`costal.records.COLUMNS`);
- ``metrics.json``: one object per run: identity, Section IV metrics, error if any;
- ``trajectories.npz``: every leg's `(k, 4)` world-frame trajectory, keyed ``RUNINDEX_LEG``;
- ``config.json``: the resolved options and package versions.

Files are written to a temporary name and renamed, so a reader never sees a partial file.
"""

from __future__ import annotations

import json
import os
import tempfile
from collections.abc import Callable, Sequence
from pathlib import Path
from typing import Any, IO

import numpy as np
import pandas as pd

from costal.errors import DataError
from costal.records import RunResult

RECORDS = "records.parquet"
METRICS = "metrics.json"
TRAJECTORIES = "trajectories.npz"
CONFIG = "config.json"


def atomic_write(path: Path, write: Callable[[IO[bytes]], None]) -> None:
    """Write `path` through `write(handle)` into a temporary file, fsync, then rename."""
    path.parent.mkdir(parents=True, exist_ok=True)
    fd, tmp = tempfile.mkstemp(prefix=f".{path.name}.", suffix=".tmp", dir=path.parent)
    try:
        with os.fdopen(fd, "wb") as handle:
            write(handle)
            handle.flush()
            os.fsync(handle.fileno())
        os.replace(tmp, path)
    except BaseException:
        Path(tmp).unlink(missing_ok=True)
        raise


def write_json(path: Path, payload: Any) -> None:
    text = json.dumps(payload, indent=2, sort_keys=True, default=_jsonable).encode("utf-8")
    atomic_write(path, lambda h: h.write(text))


def _jsonable(value: Any) -> Any:
    if isinstance(value, np.generic):
        return value.item()
    if isinstance(value, Path):
        return str(value)
    raise TypeError(f"cannot write {type(value).__name__} to JSON")


def metrics_rows(results: Sequence[RunResult]) -> list[dict[str, Any]]:
    """One JSON-ready object per run: identity, metrics (None when failed) and error."""
    rows = []
    for result in results:
        first = result.records.iloc[0] if len(result.records) else None
        identity = {
            "run_id": result.run_id,
            "surface": None if first is None else str(first["surface"]),
            "policy": None if first is None else str(first["policy"]),
            "trial": None if first is None else int(first["trial"]),
        }
        rows.append({**identity, "metrics": None if result.metrics is None else result.metrics.as_dict(), "error": result.error})
    return rows


def write_run_dir(out: Path, results: Sequence[RunResult], config: dict[str, Any]) -> None:
    """Write the run directory layout (module docstring) for `results`."""
    out = Path(out)
    frame = pd.concat([r.records for r in results], ignore_index=True)
    atomic_write(out / RECORDS, lambda h: frame.to_parquet(h, index=False))
    arrays = {f"{k:04d}_{j:04d}": t for k, r in enumerate(results) for j, t in enumerate(r.trajectories)}
    atomic_write(out / TRAJECTORIES, lambda h: np.savez_compressed(h, **arrays))
    write_json(out / METRICS, metrics_rows(results))
    write_json(out / CONFIG, config)


def read_run_dir(out: Path) -> tuple[pd.DataFrame, list[dict[str, Any]], dict[str, list[np.ndarray]], dict[str, Any]]:
    """Read a run directory: records, metrics rows, trajectories by run id, config.

    Raises:
        DataError: when a file is missing (naming the command that writes it).
    """
    out = Path(out)
    for name in (RECORDS, METRICS, CONFIG):
        if not (out / name).is_file():
            raise DataError(f"{out} is not a run directory: {name} is missing; create one with `costal run ... --out {out}`")
    records = pd.read_parquet(out / RECORDS)
    metrics = json.loads((out / METRICS).read_text())
    config = json.loads((out / CONFIG).read_text())
    trajectories: dict[str, list[np.ndarray]] = {m["run_id"]: [] for m in metrics}
    if (out / TRAJECTORIES).is_file():
        with np.load(out / TRAJECTORIES) as data:
            for key in sorted(data.files):
                k = int(key.split("_")[0])
                trajectories[metrics[k]["run_id"]].append(data[key])
    return records, metrics, trajectories, config
