"""``costal report DIR``: the paper's tables and figures, regenerated from stored results only.

Writes into ``DIR/report`` (or `out`):

- ``runs.csv``: one tidy row per stored run (identity, status, every Section IV metric);
- ``table_<surface>.md`` / ``.csv`` and ``tables.md``: Tables IV-VI (`experiments.tables`);
- ``fig_*.png``: Figs. 3-9 (`experiments.figures`);
- ``stats_*``, ``statistics.md``, ``findings.md``, ``fig_pareto_*.png``, ``hypotheses.md``: the
  paired statistics and what they say (`experiments.report_stats`);
- ``README.md``: what was drawn from what, and which runs were missing.

Nothing here runs a learner or reads a data file: the campaign directory is the only input.
"""

from __future__ import annotations

from collections.abc import Sequence
from pathlib import Path

from costal.errors import DataError, InputError
from costal.rundir import atomic_write
from experiments.figures import path_policies, write_figures
from experiments.report_stats import write_statistics
from experiments.results import CampaignResults, load_results
from experiments.store import REPORT
from experiments.tables import table_metrics, write_tables


def write_report(root: Path, *, out: Path | None = None, paths_surface: str | None = None, paths_trial: int = 0,
                 baselines: Sequence[str] | None = None) -> list[Path]:
    """Write the report of the campaign stored in `root`; returns the files written.

    Args:
        baselines: the policies of the paired comparisons (None: `experiments.stats.DEFAULT_BASELINES`).

    Raises:
        DataError: not a campaign directory, nothing stored yet, or a corrupt result file.
        InputError: `paths_surface` / `paths_trial` / a baseline not in the campaign.
    """
    results = load_results(root)
    if results.metrics.empty:
        raise DataError(f"{root} holds no stored runs yet; run `costal campaign ... --out {root}` first")
    if paths_surface is not None and paths_surface not in results.surfaces:
        raise InputError(f"--paths-surface {paths_surface!r} is not in this campaign; choose one of: {', '.join(results.surfaces)}")
    trials = int(results.config["trials"])
    if not 0 <= paths_trial < trials:
        raise InputError(f"--paths-trial must be in 0..{trials - 1}, got {paths_trial}")
    out = Path(out) if out is not None else results.root / REPORT
    out.mkdir(parents=True, exist_ok=True)
    runs_csv = out / "runs.csv"
    text = results.metrics.to_csv(index=False, float_format="%.10g")
    atomic_write(runs_csv, lambda h: h.write(text.encode("utf-8")))
    written = [runs_csv, *write_tables(results, out)]
    written += write_figures(results, out, paths_surface=paths_surface, paths_trial=paths_trial)
    written += write_statistics(results, out, baselines=baselines)
    readme = out / "README.md"
    index = _index(results, written, paths_surface or results.surfaces[0], paths_trial)
    atomic_write(readme, lambda h: h.write(index.encode("utf-8")))
    return [*written, readme]


def _timing(results: CampaignResults) -> list[str]:
    """Compute spent, from the manifest: per-unit worker time and per-session wall time."""
    from experiments.store import CampaignStore

    manifest = CampaignStore(results.root).read_manifest() or {}
    units = [u for u in manifest.get("units", {}).values() if u.get("wall_s") is not None]
    lines = []
    if units:
        total = sum(float(u["wall_s"]) for u in units)
        cpu = sum(float(u.get("cpu_s") or 0.0) for u in units)
        runs = max(1, sum(len(u.get("runs", [])) for u in units))
        lines.append(f"- {len(units)} unit(s) timed: {total:.0f} s of worker wall time ({total / runs:.2f} s per run), "
                     f"{cpu:.0f} s of worker CPU time")
    for session in manifest.get("sessions", []):
        if "wall_s" in session:
            lines.append(f"- session {session['started']} on {session.get('host')}: {session['wall_s']:.0f} s wall, "
                         f"{session.get('executor')}")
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
        f"Metrics use `{results.rmse_column}`; table columns: {', '.join(table_metrics(results))}.",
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
    lines += ["", "## Versions", "", *(f"- {k}: {v}" for k, v in sorted(versions.items()))]
    return "\n".join(lines) + "\n"
