"""Campaign seeds as a design factor: one replicate per seed, each with its own pairs.

A campaign with ``seeds = [0, 1]`` (or ``costal campaign --seeds 0,1``) runs once per seed, each
run an ordinary campaign store in ``DIR/seed-<N>`` (`run_replicates`); ``DIR/replicates.json``
names them. A campaign with one ``seed`` (or ``seeds`` of one) is the ordinary single store,
unchanged.

``costal report DIR`` on a replicated campaign (`write_replicated_report`) writes each
replicate's own report into ``DIR/seed-<N>/report``, and into ``DIR/report``:

- the pooled pages: every replicate's pairs together (trial `t` of the replicate at position
  `k` becomes trial `k * trials + t`; pairs stay within a replicate), through the same
  statistics as a single campaign (`experiments.report.statistics`, `experiments.report.tables`);
- ``replicates.md`` / ``.csv``: every comparison's verdict in each replicate (lower, higher,
  not distinguishable, could not tell) and whether a distinguishable finding holds in every
  replicate, in only some, or in none.
"""

from __future__ import annotations

import json
import os
from collections.abc import Sequence
from dataclasses import replace
from pathlib import Path
from typing import Any

import numpy as np
import pandas as pd

from costal.errors import DataError, InputError
from costal.store.files import write_bytes
from .campaign.config import CampaignConfig
from .report.results import CampaignResults, load_results

INDEX_FILE = "replicates.json"


def replicate_dir(out: Path, seed: int) -> Path:
    """The store of the replicate of `seed`."""
    return Path(out) / f"seed-{seed}"


def replicate_config(config: CampaignConfig, seed: int) -> CampaignConfig:
    """The single campaign of one replicate."""
    return replace(config, seed=seed, seeds=())


def is_replicated(root: Path) -> bool:
    """Whether `root` holds a replicated campaign (`INDEX_FILE`)."""
    return (Path(root) / INDEX_FILE).is_file()


def read_index(root: Path) -> dict[str, Any]:
    """``replicates.json`` of `root`.

    Raises:
        DataError: unreadable or not a replicate index.
    """
    path = Path(root) / INDEX_FILE
    try:
        data = json.loads(path.read_text("utf-8"))
    except (OSError, ValueError) as exc:
        raise DataError(f"{path} cannot be read as a replicate index ({exc}); rerun `costal campaign` on {root}") from None
    if not isinstance(data, dict) or data.get("kind") != "replicates" or not isinstance(data.get("seeds"), list):
        raise DataError(f"{path} is not a costal replicate index; rerun `costal campaign` on {root}")
    return data


def _difference(existing: dict[str, Any], wanted: dict[str, Any]) -> str:
    """What the replicates in a folder differ in from those asked for, for the refusal's line."""
    if existing.get("seeds") != wanted["seeds"]:
        return f"other seeds ({existing.get('seeds')}, not {wanted['seeds']})"
    old = existing.get("config")
    new = wanted["config"]
    if not isinstance(old, dict):
        return "another campaign"
    keys = sorted(k for k in set(old) | set(new) if old.get(k) != new.get(k))
    if not keys:
        return "another campaign"
    return "another campaign (seeds alike; it differs in " + ", ".join(
        f"{k}: {old.get(k)!r} here, {new.get(k)!r} asked" if k not in ("surfaces", "fit", "mover") else k
        for k in keys) + ")"


def check_root(config: CampaignConfig, out: Path, *, force: bool = False) -> dict[str, Any]:
    """The replicate index `config` writes into `out`, after the checks of the folder that
    `run_replicates` and ``costal campaign --dry-run`` share.

    Raises:
        InputError: fewer than two seeds, `out` holds a single-seed campaign, or (without
            `force`) the replicates of another campaign.
    """
    from costal.store import HEADER

    if len(config.seeds) < 2:
        raise InputError(f"a replicated campaign needs two or more seeds, got {list(config.seeds)}")
    if (out / HEADER).exists():
        raise InputError(f"{out} holds a single-seed campaign; choose another --out for the replicates of seeds "
                         f"{list(config.seeds)}")
    index = {"kind": "replicates", "seeds": list(config.seeds), "dirs": [replicate_dir(Path(""), s).name for s in config.seeds],
             "config": config.resolved()}
    if is_replicated(out) and not force:
        existing = read_index(out)
        if existing.get("config") != index["config"]:
            raise InputError(f"{out} holds the replicates of {_difference(existing, index)}; use --force to start "
                             "over, or choose another --out")
    return index


def run_replicates(config: CampaignConfig, out: str | Path, **kwargs: Any) -> tuple[list[Any], list[Path]]:
    """Run every replicate of `config` (``seeds``) into ``out/seed-<N>``; returns each
    `experiments.pipeline.CampaignSummary` and the report files. `kwargs` go to
    `experiments.pipeline.run_campaign`; with ``report=True`` the replicated report
    (`write_replicated_report`) is written when every replicate is complete.

    Raises:
        InputError: `config` has no replicate seeds, or `out` holds another campaign.
    """
    from .pipeline import run_campaign

    out = Path(out).expanduser()
    index = check_root(config, out, force=bool(kwargs.get("force")))
    out.mkdir(parents=True, exist_ok=True)
    write_bytes(out / INDEX_FILE, (json.dumps(index, indent=2, sort_keys=True) + "\n").encode("utf-8"))
    report = bool(kwargs.pop("report", False))
    # Each replicate's own report is written with the replicated one, once every replicate is stored.
    summaries = [run_campaign(replicate_config(config, s), replicate_dir(out, s), report=False, **kwargs)
                 for s in config.seeds]
    written = write_replicated_report(out) if report and all(s.complete for s in summaries) else []
    return summaries, written


def pooled(replicates: Sequence[tuple[int, CampaignResults]]) -> CampaignResults:
    """Every replicate's runs in one `CampaignResults`, trials renumbered (module docstring).

    Raises:
        DataError: the replicates do not share their surfaces (then they cannot be pooled).
    """
    first = replicates[0][1]
    trials = int(first.config["trials"])
    for seed, results in replicates[1:]:
        if results.header["surfaces"] != first.header["surfaces"] or results.policies != first.policies:
            raise DataError(f"replicate seed {seed} has other surfaces or policies than seed {replicates[0][0]}; "
                            "they cannot be pooled")
    metrics, records, missing = [], [], []
    for k, (seed, results) in enumerate(replicates):
        metrics.append(results.metrics.assign(trial=results.metrics["trial"] + k * trials,
                                              run_id=f"seed-{seed}/" + results.metrics["run_id"].astype(str)))
        if not results.records.empty:
            records.append(results.records.assign(trial=results.records["trial"] + k * trials))
        missing += [f"seed-{seed}/{m}" for m in results.missing]
    config = dict(first.config, trials=trials * len(replicates), seeds=[s for s, _ in replicates])
    header = {k: v for k, v in first.header.items() if k != "fingerprint"} | {"config": config}
    return CampaignResults(root=first.root.parent, header=header, metrics=pd.concat(metrics, ignore_index=True),
                           records=pd.concat(records, ignore_index=True) if records else pd.DataFrame(), missing=missing)


def verdict(row: Any, *, censored: bool = False) -> str:
    """One comparison row's verdict: ``lower``, ``higher``, ``not distinguishable`` or ``could not tell``."""
    if row["distinguishable"]:
        lower = row["wins"] > row["losses"] if censored else row["diff"] < 0
        return "lower" if lower else "higher"
    return "not distinguishable" if row["decidable"] else "could not tell"


def agreement(tables: dict[int, pd.DataFrame]) -> pd.DataFrame:
    """Per comparison (surface, metric, policy, baseline): each replicate's verdict and
    ``agreement``: ``every replicate`` (one distinguishable verdict in all), ``some replicates``
    (distinguishable in some only), ``conflicting`` (lower in one, higher in another) or ``none``."""
    keys = ["surface", "metric", "policy", "baseline"]
    merged: pd.DataFrame | None = None
    for seed, table in tables.items():
        rows = table[keys].assign(**{f"seed {seed}": [verdict(r, censored=r["metric"] == "cost_to_target")
                                                     for _, r in table.iterrows()]})
        merged = rows if merged is None else merged.merge(rows, on=keys, how="outer")
    assert merged is not None
    columns = [f"seed {s}" for s in tables]

    def agree(values: list[str]) -> str:
        found = {v for v in values if v in ("lower", "higher")}
        if len(found) > 1:
            return "conflicting"
        if found and all(v in found for v in values):
            return "every replicate"
        return "some replicates" if found else "none"

    merged["agreement"] = [agree([str(v) for v in row]) for row in merged[columns].itertuples(index=False)]
    return merged


def replicate_tables(results: CampaignResults, baselines: Sequence[str] | None, target_nrmse: float | None) -> pd.DataFrame:
    """One replicate's comparisons: the paired statistics and the cost to target (as metric
    ``cost_to_target``), with the columns `verdict` reads."""
    from .report.cost_to_target import resolve_targets, target_comparisons
    from .report.stats import baselines_for, comparison_table

    chosen = baselines_for(results, baselines)
    table = comparison_table(results, chosen)
    reach = target_comparisons(results, chosen, resolve_targets(results, chosen, target_nrmse))
    reach = reach.assign(metric="cost_to_target", diff=np.nan)
    cols = ["surface", "metric", "policy", "baseline", "distinguishable", "decidable", "diff", "wins", "losses"]
    return pd.concat([table.assign(wins=0, losses=0)[cols], reach[cols]], ignore_index=True)


def replicates_markdown(frame: pd.DataFrame, seeds: Sequence[int]) -> str:
    """``replicates.md``: the summary and every comparison's verdicts."""
    lines = ["# Findings across replicates (campaign seeds)", "",
             f"Seeds {', '.join(map(str, seeds))}: each replicate's own pairs, tested as in its own `findings.md` "
             "(cost_to_target: the censored paired sign test; other metrics: Wilcoxon signed-rank with a bootstrap "
             "CI; Holm per baseline, metric and surface). A finding holds in every replicate when each one calls the "
             "difference distinguishable in the same direction.", ""]
    titles = {"every replicate": "Holds in every replicate", "some replicates": "Distinguishable in only some replicates",
              "conflicting": "Conflicting (lower in one replicate, higher in another)"}
    for label, title in titles.items():
        rows = frame[frame["agreement"] == label]
        lines.append(f"- **{title}** ({len(rows)}): " + ("; ".join(
            f"{r.surface} {r.metric}: {r.policy} vs {r.baseline}" for r in rows.itertuples()) if len(rows) else "none") + ".")
    columns = [f"seed {s}" for s in seeds]
    lines += ["", "| surface | metric | policy | baseline | " + " | ".join(columns) + " | agreement |",
              "|---|---|---|---|" + "---|" * len(columns) + "---|"]
    for row in frame.itertuples(index=False):
        values = list(row)
        lines.append("| " + " | ".join(str(v) for v in values) + " |")
    return "\n".join(lines) + "\n"


def write_replicated_report(root: Path, *, out: Path | None = None, baselines: Sequence[str] | None = None,
                            target_nrmse: float | None = None) -> list[Path]:
    """Each replicate's report, then the pooled pages and ``replicates.md``; returns the files
    of the pooled folder.

    Without `out` each replicate's report goes into its store (``root/seed-<N>/report``) and the
    pooled pages into ``root/report``. With `out` nothing inside the stores changes: the pooled
    pages go into `out` and each replicate's report into ``out/seed-<N>``. Every replicate's
    lock is taken before anything is written (exclusive for a report inside it, shared for one
    elsewhere), so a campaign still writing one of them is refused with nothing written.

    Raises:
        StoreBusy: a campaign is writing one of the replicates.
        InputError: `out` is a file, or a folder holding files no costal report wrote.
    """
    from costal.store.store import write_index
    from .report.write import holds_foreign_files, report_lock, write_report
    from .report.statistics import write_statistics
    from .report.tables import write_tables

    root = Path(root)
    index = read_index(root)
    seeds = [int(s) for s in index["seeds"]]
    folder = Path(out) if out is not None else root / "report"
    if folder.exists() and not folder.is_dir():
        raise InputError(f"--out {folder} exists and is not a directory; choose a directory for the report")
    if out is not None and holds_foreign_files(folder):
        raise InputError(f"--out {folder} is not empty and holds no costal report; costal never overwrites files it "
                         "did not write, so choose a new or empty directory")
    stores = {seed: replicate_dir(root, seed) for seed in seeds}
    reports = {seed: store / "report" if out is None else folder / store.name for seed, store in stores.items()}
    locks = []
    try:
        for seed, store in stores.items():
            locks.append(report_lock(store, reports[seed], locked=False))
        for seed, store in stores.items():
            write_report(store, out=None if out is None else reports[seed], baselines=baselines,
                         target_nrmse=target_nrmse, locked=True)
        loaded = [(s, load_results(stores[s])) for s in seeds]
        folder.mkdir(parents=True, exist_ok=True)
        frame = agreement({s: replicate_tables(r, baselines, target_nrmse) for s, r in loaded})
        page, csv = folder / "replicates.md", folder / "replicates.csv"
        write_bytes(page, replicates_markdown(frame, seeds).encode("utf-8"))
        write_bytes(csv, frame.to_csv(index=False).encode("utf-8"))
        written = [page, csv]
        together = pooled(loaded)
        written += write_tables(together, folder)
        written += write_statistics(together, folder, baselines=baselines, target_nrmse=target_nrmse)
    finally:
        for lock in locks:
            if lock is not None:
                lock.release()
    links = [os.path.relpath(reports[s], folder).replace(os.sep, "/") for s in seeds]
    readme = folder / "README.md"
    write_bytes(readme, ("# Report: replicated campaign\n\n" + f"Seeds {seeds}; each replicate's own report is in "
                         + ", ".join(f"`{link}`" for link in links)
                         + ". Here: the pooled pages (every replicate's pairs together) and `replicates.md`.\n\n"
                         + "\n".join(f"- [{p.name}]({p.name})" for p in written) + "\n").encode("utf-8"))
    write_index(folder, [*written, readme], replace=True)
    return [*written, readme]
