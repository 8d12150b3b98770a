"""The campaign store: one result file per run, written atomically, checked by checksum.

Layout of a campaign directory::

    campaign.json                     resolved config, fingerprint, surfaces, units, versions
    manifest.json                     every run's status, checksums and error; every unit's timing
    surfaces/<surface>.parquet        the grid (x1, x2, truth, elevation) for reports
    runs/<surface>/<policy>/trialNNN.parquet       tidy per-step records (costal.records.COLUMNS
                                                   without the wall-clock column fit_s)
    runs/<surface>/<policy>/trialNNN.traj.parquet  every leg's (t_s, x_m, y_m, z_m) trajectory
                                                   (and yaw_rad, for the rover)
    runs/<surface>/<policy>/trialNNN.json          sidecar: identity, metrics, error, sha256 of
                                                   both Parquet files, timing (fit_s per step)
    report/                           written by `costal report`

Why the split: the Parquet files hold only what the seed determines, so an interrupted and
resumed campaign, or one run by another executor, produces byte-identical files; wall-clock
times live in the sidecar (`read_records` puts ``fit_s`` back).

Commit protocol: each file is written to a hidden temporary name, fsynced and renamed
(`costal.rundir.atomic_write`); a run's sidecar is written last and is its commit record. A run
counts as finished only when its sidecar parses, carries this campaign's fingerprint and both
files match the recorded sha256. A kill at any moment therefore loses at most the runs in
flight; leftover temporary files are removed when the store is opened again.
"""

from __future__ import annotations

import hashlib
import io
import json
import shutil
from dataclasses import dataclass
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from costal.errors import DataError, InputError
from costal.records import COLUMNS, RunResult
from costal.rundir import atomic_write, write_json
from experiments.config import slug
from experiments.units import RunKey

FORMAT = "costal-campaign/1"
CAMPAIGN = "campaign.json"
MANIFEST = "manifest.json"
RUNS = "runs"
GRIDS = "surfaces"
REPORT = "report"
RENDER = "render"
TIMING_COLUMNS = ("fit_s",)
"""Record columns measured by the wall clock: kept out of the result files (see module docstring)."""
TRAJECTORY_COLUMNS = ("leg", "t_s", "x_m", "y_m", "z_m")
_OURS = (CAMPAIGN, MANIFEST, RUNS, GRIDS, REPORT, RENDER)


@dataclass(frozen=True)
class RunState:
    """What the store holds for one run: ``ok``, ``failed`` (finished with an error),
    ``missing`` or ``corrupt`` (with the reason)."""

    status: str
    reason: str = ""
    sidecar: dict[str, Any] | None = None

    @property
    def finished(self) -> bool:
        return self.status in ("ok", "failed")


def sha256(data: bytes) -> str:
    return hashlib.sha256(data).hexdigest()


def _parquet_bytes(frame: pd.DataFrame) -> bytes:
    buffer = io.BytesIO()
    frame.to_parquet(buffer, index=False, engine="pyarrow")
    return buffer.getvalue()


def trajectory_frame(trajectories: list[np.ndarray]) -> pd.DataFrame:
    """Legs' `(k, 4)` `(t, x, y, z)` arrays -> one long table with a ``leg`` column.

    Legs of a mover that knows the heading are `(k, 5)` (`costal.movers.base.LegResult`): the
    fifth column is kept as ``yaw_rad``.

    Raises:
        DataError: a leg is not `(k, 4)` / `(k, 5)`, or legs of one run disagree in width.
    """
    legs = [np.asarray(t, dtype=float) for t in trajectories]
    widths = {t.shape[1] for t in legs if t.ndim == 2 and len(t)}
    bad = [j for j, t in enumerate(legs) if t.ndim != 2 or t.shape[1] not in (4, 5)]
    if bad or len(widths) > 1:
        shapes = sorted({t.shape for t in legs}, key=str)
        raise DataError(f"leg trajectories must all be (k, 4) (t, x, y, z) or all (k, 5) with yaw, got shapes "
                        f"{shapes}; this is a mover bug, report it with the run id")
    width = widths.pop() if widths else 4
    columns = list(TRAJECTORY_COLUMNS) + (["yaw_rad"] if width == 5 else [])
    parts = [np.column_stack([np.full(len(t), j, dtype=float), t]) for j, t in enumerate(legs) if len(t)]
    data = np.concatenate(parts) if parts else np.zeros((0, len(columns)))
    frame = pd.DataFrame(data, columns=columns)
    return frame.astype({"leg": "int32"})


class CampaignStore:
    """The files of one campaign directory (see module docstring)."""

    def __init__(self, root: Path) -> None:
        self.root = Path(root)

    # -- opening ---------------------------------------------------------------------------

    @classmethod
    def open(cls, root: Path, *, header: dict[str, Any], force: bool = False) -> "CampaignStore":
        """Open `root` for the campaign described by `header` (``campaign.json``'s content).

        A new or empty directory gets `header`; a directory holding the same campaign (same
        fingerprint) is resumed; anything else is refused unless `force`, which deletes this
        store's files (and only those) and starts over.

        Raises:
            InputError: the directory holds another campaign, or is not a campaign directory.
        """
        store = cls(root)
        root = store.root
        existing = None
        if force:
            store._clear()
        elif (root / CAMPAIGN).exists():
            existing = store.read_header()
            if existing.get("fingerprint") != header["fingerprint"]:
                diff = _differences(existing.get("config", {}), header["config"])
                raise InputError(
                    f"{root} holds a different campaign ({'; '.join(diff) or 'surface data or fit options differ'}); "
                    "use --force to discard it and start over, or choose another --out"
                )
        elif root.exists() and any(not _temporary(p) for p in root.iterdir()):
            raise InputError(
                f"{root} is not empty and is not a campaign directory (no {CAMPAIGN}); "
                "choose a new or empty --out directory"
            )
        root.mkdir(parents=True, exist_ok=True)
        if existing is None:
            write_json(root / CAMPAIGN, header)
        store.remove_temporaries()
        return store

    def read_header(self) -> dict[str, Any]:
        """``campaign.json``.

        Raises:
            DataError: missing or unreadable (then `--force` is the way out).
        """
        path = self.root / CAMPAIGN
        try:
            header = json.loads(path.read_text("utf-8"))
        except FileNotFoundError:
            raise DataError(f"{self.root} is not a campaign directory: {CAMPAIGN} is missing; "
                            f"create one with `costal campaign --preset quick --out {self.root}`") from None
        except (OSError, ValueError) as exc:
            raise DataError(f"{path} is unreadable ({exc}); rerun the campaign with --force to start over") from None
        if not isinstance(header, dict) or header.get("format") != FORMAT:
            raise DataError(f"{path} is not a {FORMAT} campaign file; rerun the campaign with --force to start over")
        return header

    def _clear(self) -> None:
        for name in _OURS:
            path = self.root / name
            if path.is_dir():
                shutil.rmtree(path)
            elif path.exists():
                path.unlink()

    def remove_temporaries(self) -> int:
        """Delete temporary files a killed writer left behind; returns how many."""
        count = 0
        for path in [*self.root.glob(".*.tmp"), *(self.root / RUNS).rglob(".*.tmp"), *(self.root / GRIDS).glob(".*.tmp")]:
            path.unlink(missing_ok=True)
            count += 1
        return count

    # -- per-run files ---------------------------------------------------------------------

    def run_dir(self, key: RunKey) -> Path:
        return self.root / RUNS / slug(key.surface) / slug(key.policy)

    def paths(self, key: RunKey) -> tuple[Path, Path, Path]:
        """`(records, trajectories, sidecar)` paths of run `key`."""
        stem = f"trial{key.trial:03d}"
        folder = self.run_dir(key)
        return folder / f"{stem}.parquet", folder / f"{stem}.traj.parquet", folder / f"{stem}.json"

    def write_run(self, key: RunKey, result: RunResult, *, unit: str, fingerprint: str, timing: dict[str, Any]) -> dict[str, Any]:
        """Write run `key`'s files, the sidecar last; returns the sidecar."""
        records_path, traj_path, sidecar_path = self.paths(key)
        records = result.records
        frame = records.drop(columns=[c for c in TIMING_COLUMNS if c in records.columns])
        files = {}
        for label, path, data in (
            ("records", records_path, _parquet_bytes(frame)),
            ("trajectories", traj_path, _parquet_bytes(trajectory_frame(result.trajectories))),
        ):
            atomic_write(path, lambda h, d=data: h.write(d))
            files[label] = {"name": path.name, "sha256": sha256(data), "bytes": len(data)}
        files["records"]["rows"] = len(frame)
        sidecar = {
            "format": FORMAT,
            "fingerprint": fingerprint,
            "run_id": key.run_id,
            "surface": key.surface,
            "policy": key.policy,
            "trial": key.trial,
            "unit": unit,
            "status": "ok" if result.ok else "failed",
            "error": result.error,
            "metrics": None if result.metrics is None else _json_metrics(result.metrics.as_dict()),
            "files": files,
            "timing": {**timing, "fit_s": [None if np.isnan(v) else float(v) for v in records["fit_s"].to_numpy(dtype=float)]},
        }
        write_json(sidecar_path, sidecar)
        return sidecar

    def check(self, key: RunKey, fingerprint: str) -> RunState:
        """Whether run `key` is stored complete and intact (recomputes both checksums)."""
        records_path, traj_path, sidecar_path = self.paths(key)
        if not sidecar_path.exists():
            return RunState("missing")
        try:
            sidecar = json.loads(sidecar_path.read_text("utf-8"))
            files = sidecar["files"]
        except (OSError, ValueError, KeyError, TypeError) as exc:
            return RunState("corrupt", f"unreadable sidecar ({exc})")
        if sidecar.get("fingerprint") != fingerprint or sidecar.get("run_id") != key.run_id:
            return RunState("corrupt", "sidecar belongs to another campaign or run")
        for label, path in (("records", records_path), ("trajectories", traj_path)):
            try:
                digest = sha256(path.read_bytes())
            except OSError:
                return RunState("corrupt", f"{label} file {path.name} is missing")
            if digest != files.get(label, {}).get("sha256"):
                return RunState("corrupt", f"{label} file {path.name} does not match its recorded sha256")
        return RunState(sidecar.get("status", "corrupt"), sidecar.get("error") or "", sidecar)

    def read_records(self, key: RunKey, sidecar: dict[str, Any]) -> pd.DataFrame:
        """Run `key`'s records with ``fit_s`` restored from the sidecar (all `COLUMNS`).

        Raises:
            DataError: the file does not match its recorded checksum.
        """
        path = self.paths(key)[0]
        data = _verified_bytes(path, sidecar["files"]["records"]["sha256"])
        frame = pd.read_parquet(io.BytesIO(data))
        fit_s = [np.nan if v is None else v for v in sidecar.get("timing", {}).get("fit_s", [])]
        frame["fit_s"] = np.asarray(fit_s, dtype=float) if len(fit_s) == len(frame) else np.nan
        return frame[list(COLUMNS)].astype(COLUMNS)

    def read_trajectories(self, key: RunKey, sidecar: dict[str, Any]) -> pd.DataFrame:
        """Run `key`'s long trajectory table (`TRAJECTORY_COLUMNS`), checksum verified."""
        path = self.paths(key)[1]
        return pd.read_parquet(io.BytesIO(_verified_bytes(path, sidecar["files"]["trajectories"]["sha256"])))

    # -- campaign-level files --------------------------------------------------------------

    def grid_path(self, surface: str) -> Path:
        return self.root / GRIDS / f"{slug(surface)}.parquet"

    def write_grid(self, surface: str, frame: pd.DataFrame) -> None:
        data = _parquet_bytes(frame)
        atomic_write(self.grid_path(surface), lambda h: h.write(data))

    def read_grid(self, surface: str) -> pd.DataFrame:
        path = self.grid_path(surface)
        if not path.is_file():
            raise DataError(f"{path} is missing; rerun `costal campaign` on {self.root} to restore it")
        return pd.read_parquet(path)

    def write_manifest(self, manifest: dict[str, Any]) -> None:
        write_json(self.root / MANIFEST, manifest)

    def read_manifest(self) -> dict[str, Any] | None:
        """The manifest, or None when it is missing or unreadable (it is rebuilt from sidecars)."""
        try:
            manifest = json.loads((self.root / MANIFEST).read_text("utf-8"))
        except (OSError, ValueError):
            return None
        return manifest if isinstance(manifest, dict) else None


def _temporary(path: Path) -> bool:
    """A file `atomic_write` had not yet renamed into place when its writer died."""
    return path.name.startswith(".") and path.name.endswith(".tmp")


def _json_metrics(metrics: dict[str, Any]) -> dict[str, Any]:
    """NaN (e.g. energy under the kinematic mover) becomes null: the sidecar stays strict JSON."""
    return {k: None if isinstance(v, float) and np.isnan(v) else v for k, v in metrics.items()}


def _verified_bytes(path: Path, expected: str) -> bytes:
    try:
        data = path.read_bytes()
    except OSError as exc:
        raise DataError(f"{path} is missing ({exc}); rerun `costal campaign` on its directory to repair it") from None
    if sha256(data) != expected:
        raise DataError(f"{path} does not match its recorded sha256 (truncated or corrupt); "
                        "rerun `costal campaign` on its directory to repair it")
    return data


def _differences(old: dict[str, Any], new: dict[str, Any], prefix: str = "") -> list[str]:
    """Human-readable `key: old -> new` lines between two resolved configurations."""
    lines = []
    for key in sorted(set(old) | set(new)):
        a, b = old.get(key), new.get(key)
        if isinstance(a, dict) and isinstance(b, dict):
            lines.extend(_differences(a, b, f"{prefix}{key}."))
        elif a != b and not (prefix == "" and key in ("name", "description", "render")):
            lines.append(f"{prefix}{key}: {json.dumps(a)} -> {json.dumps(b)}")
    return lines
