"""Running a campaign: plan units, skip what is stored, run the rest, store each run as it lands.

`run_campaign(config, out)` is the whole of ``costal campaign``:

1. `experiments.preflight.prepare` checks every surface, the mover and `out` (all problems at once);
2. `CampaignStore.open` creates the directory, resumes the same campaign, or refuses another one;
3. every unit (`experiments.units.plan_units`) whose runs are all stored intact is skipped; a unit
   with any run missing or corrupt is rerun whole and all its runs rewritten;
4. the executor runs the remaining units; this process alone writes the store, unit by unit,
   and rewrites the manifest after each, so a kill loses at most the units in flight.

A unit that raises (a simulator failure, a dead worker) is recorded in the manifest as
``error`` and its runs stay missing, so the next invocation retries it; a run whose GP fit
failed is stored as ``failed`` with its error and is not retried (it would fail the same way).
"""

from __future__ import annotations

import datetime as _dt
import platform
import sys
import time
from collections.abc import Callable
from dataclasses import dataclass, field
from pathlib import Path
from typing import Any

from experiments.config import CampaignConfig
from experiments.executors import Executor, make_executor
from experiments.preflight import Prepared, prepare
from experiments.store import FORMAT, CampaignStore, RunState
from experiments.surfaces import grid_frame
from experiments.units import RunKey, UnitOutput, UnitTask, WorkUnit, plan_units, run_unit

Log = Callable[[str], None]


@dataclass(frozen=True, kw_only=True)
class CampaignSummary:
    """What one invocation did.

    Args:
        out: the campaign directory.
        total: runs in the campaign.
        skipped: runs already stored intact.
        ran: runs computed now.
        ok, failed: stored runs without / with an error, over the whole campaign.
        errors: runs of units that raised (not stored; the next invocation retries them).
        wall_s: wall time of this invocation, seconds.
        failures: ``run_id: error`` lines.
    """

    out: Path
    total: int
    skipped: int
    ran: int
    ok: int
    failed: int
    errors: int
    wall_s: float
    failures: list[str] = field(default_factory=list)

    @property
    def complete(self) -> bool:
        return self.ok + self.failed == self.total


def header(prepared: Prepared, units: list[WorkUnit]) -> dict[str, Any]:
    """The content of ``campaign.json``."""
    from costal.provenance import versions

    return {
        "format": FORMAT,
        "fingerprint": prepared.fingerprint,
        "config": prepared.config.resolved(),
        "surfaces": prepared.surfaces,
        "units": [{"key": u.key, "surface": u.surface, "trials": list(u.trials), "runs": len(u.runs())} for u in units],
        "versions": versions(),
        "created": _now(),
    }


def run_campaign(
    config: CampaignConfig,
    out: str | Path,
    *,
    executor: Executor | None = None,
    force: bool = False,
    progress: bool = True,
    log: Log | None = None,
) -> CampaignSummary:
    """Run (or resume) `config` into directory `out`.

    Args:
        config: the resolved campaign.
        out: campaign directory (created if needed).
        executor: where units run (default: one local process per core).
        force: discard whatever campaign `out` holds and start over.
        progress: show a tqdm bar of runs done, ETA and failures.
        log: where notes go (default: stderr, above the progress bar).

    Raises:
        InputError: preflight problems, or `out` holds another campaign and not `force`.
    """
    from tqdm import tqdm

    start = time.perf_counter()
    log = log or (lambda message: tqdm.write(message, file=sys.stderr))
    out = Path(out).expanduser()
    prepared = prepare(config, out)
    units = plan_units(config)
    store = CampaignStore.open(out, header=header(prepared, units), force=force)
    for name, surface in prepared.built.items():
        store.write_grid(name, grid_frame(surface))
    executor = executor or make_executor()
    manifest = _start_manifest(store, prepared, executor_label=executor.describe())
    todo: list[WorkUnit] = []
    for unit in units:
        keys = {key.run_id: key for key in unit.runs()}
        states = {run_id: store.check(key, prepared.fingerprint) for run_id, key in keys.items()}
        manifest["units"][unit.key] = {"status": "done", "runs": list(states)}
        for run_id, state in states.items():
            manifest["runs"][run_id] = _run_entry(store, keys[run_id], state, unit.key)
        bad = {run_id: s for run_id, s in states.items() if not s.finished}
        if not bad:  # keep the timing of a unit stored by an earlier session
            timing = (next(iter(states.values())).sidecar or {}).get("timing", {})
            manifest["units"][unit.key].update(wall_s=timing.get("unit_wall_s"), cpu_s=timing.get("unit_cpu_s"),
                                               worker=timing.get("worker"))
        if bad:
            todo.append(unit)
            manifest["units"][unit.key]["status"] = "pending"
            for run_id, state in bad.items():
                if state.status == "corrupt":
                    log(f"{run_id}: {state.reason}; rerunning unit {unit.key}")
    skipped = sum(len(u.runs()) for u in units) - sum(len(u.runs()) for u in todo)
    store.write_manifest(_counted(manifest))
    if todo:
        log(f"{config.name}: {len(todo)} of {len(units)} unit(s) to run on {executor.describe()}"
            + (f"; {skipped} run(s) already stored" if skipped else ""))
    errors = 0
    # Longest units first (grid points x budget x runs): the last units to finish are short
    # ones, so workers run out of work together. Order never changes a unit's results.
    todo.sort(key=lambda u: -_cost(prepared, u))
    tasks = [UnitTask(unit=u, config=config, digest=prepared.digests[u.surface]) for u in todo]
    with tqdm(total=config.run_count, initial=skipped, unit="run", desc=config.name, disable=not progress,
              file=sys.stderr, dynamic_ncols=True) as bar:
        bar.set_postfix(failed=_count(manifest, "failed"))
        for task, outcome in executor.run(run_unit, tasks):
            errors += _store_unit(store, prepared, manifest, task.unit, outcome, log)
            store.write_manifest(_counted(manifest))
            bar.update(len(task.unit.runs()))
            bar.set_postfix(failed=_count(manifest, "failed"), errors=errors)
    manifest["sessions"][-1]["finished"] = _now()
    manifest["sessions"][-1]["wall_s"] = time.perf_counter() - start
    store.write_manifest(_counted(manifest))
    from experiments.render_hook import run_render_hook

    run_render_hook(config, store, log)
    runs = manifest["runs"].values()
    return CampaignSummary(
        out=out, total=config.run_count, skipped=skipped, ran=sum(len(u.runs()) for u in todo) - errors,
        ok=_count(manifest, "ok"), failed=_count(manifest, "failed"), errors=errors,
        wall_s=time.perf_counter() - start,
        failures=[f"{r['run_id']}: {r['error']}" for r in runs if r["status"] in ("failed", "error")],
    )


def _store_unit(store: CampaignStore, prepared: Prepared, manifest: dict[str, Any], unit: WorkUnit,
                outcome: UnitOutput | BaseException, log: Log) -> int:
    """Write a finished unit's runs (or record its error); returns the runs lost to an error."""
    keys = unit.runs()
    if not isinstance(outcome, BaseException) and len(outcome.results) != len(keys):
        outcome = RuntimeError(f"unit {unit.key} returned {len(outcome.results)} results for {len(keys)} runs")
    if isinstance(outcome, BaseException):
        message = f"{type(outcome).__name__}: {' '.join(str(outcome).split())}"
        log(f"unit {unit.key} failed ({message}); its {len(keys)} runs are not stored, rerun the command to retry")
        manifest["units"][unit.key].update(status="error", error=message)
        for key in keys:
            manifest["runs"][key.run_id].update(status="error", error=message)
        return len(keys)
    timing = {"unit_wall_s": outcome.wall_s, "unit_cpu_s": outcome.cpu_s, "worker": outcome.worker}
    for key, result in zip(keys, outcome.results):
        sidecar = store.write_run(key, result, unit=unit.key, fingerprint=prepared.fingerprint, timing=timing)
        manifest["runs"][key.run_id] = _run_entry(store, key, RunState(sidecar["status"], sidecar["error"] or "", sidecar), unit.key)
        if not result.ok:
            log(f"{key.run_id} failed: {result.error}")
    manifest["units"][unit.key].update(status="done", wall_s=outcome.wall_s, cpu_s=outcome.cpu_s, worker=outcome.worker,
                                       error=None)
    return 0


def _cost(prepared: Prepared, unit: WorkUnit) -> float:
    info = prepared.surfaces[unit.surface]
    return float(info["size"]) * float(info["budget"]) * len(unit.runs())


def _start_manifest(store: CampaignStore, prepared: Prepared, *, executor_label: str) -> dict[str, Any]:
    from costal.provenance import versions

    previous = store.read_manifest() or {}
    sessions = previous.get("sessions", []) if previous.get("fingerprint") == prepared.fingerprint else []
    sessions.append({"started": _now(), "host": platform.node(), "executor": executor_label, "versions": versions()})
    return {"format": FORMAT, "fingerprint": prepared.fingerprint, "runs": {}, "units": {}, "sessions": sessions}


def _run_entry(store: CampaignStore, key: RunKey, state: RunState, unit: str) -> dict[str, Any]:
    sidecar = state.sidecar or {}
    files = sidecar.get("files", {})
    return {
        "surface": key.surface,
        "policy": key.policy,
        "trial": key.trial,
        "unit": unit,
        "status": state.status if state.finished else "pending",
        "error": sidecar.get("error") if state.finished else (state.reason or None),
        "sidecar": store.paths(key)[2].relative_to(store.root).as_posix(),
        "sha256": {label: info.get("sha256") for label, info in files.items()},
    }


def _counted(manifest: dict[str, Any]) -> dict[str, Any]:
    for run_id, entry in manifest["runs"].items():
        entry["run_id"] = run_id
    statuses = [entry["status"] for entry in manifest["runs"].values()]
    manifest["counts"] = {s: statuses.count(s) for s in ("ok", "failed", "pending", "error")} | {"total": len(statuses)}
    manifest["updated"] = _now()
    return manifest


def _count(manifest: dict[str, Any], status: str) -> int:
    return sum(1 for entry in manifest["runs"].values() if entry["status"] == status)


def _now() -> str:
    return _dt.datetime.now(_dt.timezone.utc).isoformat(timespec="seconds")
