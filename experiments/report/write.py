"""``costal report DIR``: the paper's tables and figures, regenerated from stored results only.

Writes into ``DIR/report`` (or `out`) every page of `experiments.report.pages` (plug-in pages
included), then the index:

- ``runs.csv``: one tidy row per stored run (identity, status, every Section IV metric);
- ``table_<surface>.md`` / ``.csv`` and ``tables.md``: Tables IV-VI (`experiments.report.tables`);
- ``fig_*.png``: Figs. 3-9 (`experiments.report.figures`);
- ``fig_nrmse_vs_energy_<surface>.png`` (measured energy) and ``table_budget.md`` / ``.csv`` (a
  campaign with an energy budget): NRMSE against energy spent, metrics at the stop
  (`experiments.report.budget`);
- ``stats_*``, ``statistics.md``, ``findings.md``, ``fig_pareto_*.png``, ``hypotheses.md``: the
  paired statistics and what they say (`experiments.report.statistics`);
- ``provenance.md`` / ``.csv``: which runs were computed under which package versions and
  plug-in code (`experiments.report.provenance`);
- a plug-in's pages (``costal.report_pages``, `experiments.report.pages`);
- ``README.md``: what was drawn from what, and which runs were missing.

Nothing here runs a learner or reads a data file: the campaign directory is the only input.
"""

from __future__ import annotations

import os
import warnings
from collections.abc import Sequence
from pathlib import Path

from costal.errors import DataError, InputError, StorageError
from costal.store import REPORT, RunStore
from costal.store.files import is_temporary, temporaries, write_bytes
from costal.store.layout import INDEX, STAGING
from costal.store.replace import COMMIT, finish_replacement
from costal.store.lock import StoreLock
from costal.store.store import unchanged_indexed_files, write_index
from .figures import path_policies
from .pages import PageContext, write_pages
from .provenance import versions_summary
from .results import CampaignResults, load_results
from .tables import table_metrics


def write_report(root: Path, *, out: Path | None = None, paths_surface: str | None = None, paths_trial: int = 0,
                 baselines: Sequence[str] | None = None, locked: bool = False,
                 target_nrmse: float | None = None) -> list[Path]:
    """Write the report of the store in `root` (a campaign or a ``costal run`` directory).

    Writing into ``root/report`` takes the store's lock (a campaign writing `root` makes this
    refuse, rather than read runs mid-write); writing elsewhere takes it shared. Temporary files
    a killed report left in the report folder are removed first.

    Args:
        root: the store.
        out: the report folder (default ``root/report``).
        paths_surface: surface of the paths figure (default: the first).
        paths_trial: trial of the paths figure.
        baselines: the policies of the paired comparisons (None: `experiments.report.stats.DEFAULT_BASELINES`).
        locked: the caller already holds `root`'s lock (a campaign writing its own report).
        target_nrmse: the target of the cost-to-target metrics (`experiments.report.cost_to_target`).

    Returns:
        The files written (a store with runs missing is reported with a warning naming how many).

    Raises:
        DataError: not a store, nothing stored yet, a corrupt result file or grid.
        InputError: `paths_surface` / `paths_trial` / a baseline not in the campaign, `out` is a file,
            a symbolic link inside the store (writing into it).
        StoreBusy: a campaign is writing `root`.
        StorageError: the report folder cannot be written (read-only, full disk).
    """
    root = Path(root)
    if not (root / "campaign.json").is_file():
        RunStore(root).read_header()  # the one-line "not a costal store" message
    folder = Path(out) if out is not None else root / REPORT
    if folder.exists() and not folder.is_dir():
        raise InputError(f"--out {folder} exists and is not a directory; choose a directory for the report")
    if out is not None and folder.resolve() != (root / REPORT).resolve() and holds_foreign_files(folder):
        raise InputError(f"--out {folder} is not empty and holds no costal report; costal never overwrites files it "
                         "did not write, so choose a new or empty directory")
    lock = report_lock(root, folder, locked)
    try:
        inside = out is None or os.path.abspath(folder).startswith(os.path.join(os.path.abspath(root), ""))
        if inside:
            RunStore(root).refuse_links()  # writing inside the store: never through a link out of it
        if (root / STAGING / COMMIT).is_file():  # a `costal run` replacement was killed while moving in
            if not inside:
                raise DataError(f"{root} is in the middle of a replacement by `costal run` that was stopped; rerun "
                                f"`costal report {root}` without --out (or any costal writer on it) to finish it")
            finish_replacement(root)
        return _write(root, folder, paths_surface, paths_trial, baselines, target_nrmse)
    finally:
        if lock is not None:
            lock.release()


def holds_foreign_files(folder: Path) -> bool:
    """`folder` holds files but no index of a report costal wrote there (`write_index`): a folder
    a report may not write into."""
    if not folder.is_dir() or (folder / INDEX).is_file():
        return False
    return any(not is_temporary(p) for p in folder.iterdir())


def report_lock(root: Path, folder: Path, locked: bool) -> StoreLock | None:
    """The lock a report of `root` into `folder` holds (None when the caller holds it already):
    exclusive when `folder` is inside the store, shared when elsewhere.

    Raises:
        StoreBusy: a campaign is writing `root`.
        StorageError: the lock file cannot be made (the message says to write elsewhere).
    """
    if locked:
        return None
    inside = folder.resolve().is_relative_to(root.resolve())
    try:
        return StoreLock(root, shared=not inside, what="report").acquire()
    except StorageError as exc:
        raise StorageError(f"{root} cannot be written ({' '.join(str(exc).split())}); write the report elsewhere "
                           "with --out DIR") from None


def _write(root: Path, folder: Path, paths_surface: str | None, paths_trial: int,
           baselines: Sequence[str] | None, target_nrmse: float | None = None) -> list[Path]:
    results = load_results(root)
    if results.metrics.empty:
        raise DataError(f"{root} holds no stored runs yet; run `costal campaign ... --out {root}` first")
    if results.missing:  # tabled, but never silently: a subset reads as the whole
        total = len(results.missing) + len(results.metrics)
        warnings.warn(f"{root}: {len(results.missing)} of {total} runs are not stored intact (no sidecar or manifest "
                      f"entry; e.g. {results.missing[0]}); the report tables the {len(results.metrics)} stored ones. "
                      "Rerun the command that wrote it to complete the store", stacklevel=2)
    if paths_surface is not None and paths_surface not in results.surfaces:
        raise InputError(f"--paths-surface {paths_surface!r} is not in this campaign; choose one of: {', '.join(results.surfaces)}")
    trials = int(results.config["trials"])
    if not 0 <= paths_trial < trials:
        raise InputError(f"--paths-trial must be in 0..{trials - 1}, got {paths_trial}")
    try:
        folder.mkdir(parents=True, exist_ok=True)
    except OSError as exc:
        from costal.store.files import storage_error

        raise storage_error(exc, folder, "creating") from None
    for stale in temporaries([folder]):
        stale.unlink(missing_ok=True)
    written = write_pages(PageContext(results=results, out=folder, paths_surface=paths_surface, paths_trial=paths_trial,
                                      baselines=baselines, target_nrmse=target_nrmse))
    readme = folder / "README.md"
    write_bytes(readme, _index(results, written, paths_surface or results.surfaces[0], paths_trial).encode("utf-8"))
    current = {p.name for p in [*written, readme]}
    # An earlier report's files this one does not write (another store's, ...), where they are
    # still what costal wrote; a file edited or replaced since is left alone.
    for stale in unchanged_indexed_files(folder):
        if stale.name not in current:
            try:
                stale.unlink(missing_ok=True)
            except OSError as exc:
                from costal.store.files import storage_error

                raise storage_error(exc, stale, "removing") from None
    write_index(folder, [*written, readme], replace=True)
    return [*written, readme]


def _timing(results: CampaignResults) -> list[str]:
    """Compute spent, from the manifest: per-unit worker time and per-session wall time."""
    manifest = RunStore(results.root).read_manifest()
    if manifest is None:
        return ["- no timings recorded (the manifest is missing or was modified; the next campaign run rebuilds it)"]
    units = [u for u in manifest.units.values() if u.wall_s is not None]
    lines = []
    if units:
        total = sum(float(u.wall_s or 0.0) for u in units)
        cpu = sum(float(u.cpu_s or 0.0) for u in units)
        runs = max(1, sum(len(u.runs) for u in units))
        lines.append(f"- {len(units)} unit(s) timed: {total:.0f} s of worker wall time ({total / runs:.2f} s per run), "
                     f"{cpu:.0f} s of worker CPU time")
    for session in manifest.sessions:
        if session.wall_s is not None:
            lines.append(f"- session {session.started} on {session.host}: {session.wall_s:.0f} s wall, "
                         f"{session.executor}")
    return lines or ["- no timings recorded"]


def _index(results: CampaignResults, written: list[Path], paths_surface: str, paths_trial: int) -> str:
    config = results.config
    counts = results.metrics["status"].value_counts().to_dict()
    lines = [
        f"# Report: campaign {config['name']!r}",
        "",
        f"{len(results.surfaces)} surface(s) x {len(results.policies)} policies x {config['trials']} trial(s); "
        f"mover {results.mover}; fit {config['fit']['preset']}{' ' + str(config['fit']['overrides']) if config['fit']['overrides'] else ''}; "
        f"seed {config['seed']}.",
        f"Stored runs: {counts.get('ok', 0)} ok, {counts.get('failed', 0)} failed (GP fit), {len(results.missing)} missing.",
        f"Metrics use `{results.rmse_column}`; table columns: {', '.join(m.key for m in table_metrics(results))}.",
        f"Paths figure: {paths_surface}, trial {paths_trial}, policies {', '.join(path_policies(results))}.",
        "",
        "## Files",
        "",
        *(f"- [{p.name}]({p.name})" for p in written),
    ]
    if results.missing:
        lines += ["", "## Missing runs (not stored yet; rerun `costal campaign` to finish)", "",
                  *(f"- {run_id}" for run_id in results.missing[:50])]
        if len(results.missing) > 50:
            lines.append(f"- ... and {len(results.missing) - 50} more")
    lines += ["", "## Timing", "", *_timing(results)]
    versions = results.header.get("versions", {})
    lines += ["", "## Versions", "", *versions_summary(results), "",
              "The store was created under:", "", *(f"- {k}: {v}" for k, v in sorted(versions.items()))]
    return "\n".join(lines) + "\n"
