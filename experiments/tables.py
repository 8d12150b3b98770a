"""Tables IV-VI: per surface, the mean and standard deviation over trials of each metric.

Rows are the campaign's policies in its order; columns are the Section IV metrics `e_c`
(Eq. 10), `i_c` (Eq. 12), `d_c` (Eq. 13), `e_dc` (Eq. 14) and `e_ic` (Eq. 15), the reference
scripts' squared-step `d_c_legacy`, and, where the rover mover measured them, path length and
energy to convergence. The standard deviation is the sample one (`ddof = 1`) over the runs
that finished; `n` counts them and `failed` counts runs whose GP fit failed.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from costal.rundir import atomic_write
from experiments.config import slug
from experiments.results import CampaignResults

PAPER_METRICS = ("e_c", "i_c", "d_c", "e_dc", "e_ic", "d_c_legacy")
ROVER_METRICS = ("path_c_m", "energy_c_J", "e_energy")
_LABELS = {
    "e_c": "e_c", "i_c": "i_c", "d_c": "d_c", "e_dc": "e_dc", "e_ic": "e_ic", "d_c_legacy": "d_c (legacy)",
    "path_c_m": "path to conv. (m)", "energy_c_J": "energy to conv. (J)", "e_energy": "e_energy",
}


def table_metrics(results: CampaignResults) -> tuple[str, ...]:
    """The metric columns of this campaign's tables (rover costs only with the rover mover)."""
    return PAPER_METRICS + (ROVER_METRICS if results.mover == "rover" else ())


def metric_table(results: CampaignResults, surface: str) -> pd.DataFrame:
    """One surface's table: index = policy; columns ``n``, ``failed``, ``<metric>_mean``, ``<metric>_std``."""
    metrics = table_metrics(results)
    frame = results.metrics[results.metrics["surface"] == surface]
    rows = []
    for policy in results.policies:
        runs = frame[frame["policy"] == policy]
        done = runs[runs["status"] == "ok"]
        row: dict[str, float | int | str] = {"policy": policy, "n": len(done), "failed": int((runs["status"] == "failed").sum())}
        for name in metrics:
            values = done[name].to_numpy(dtype=float)
            row[f"{name}_mean"] = float(np.mean(values)) if values.size else np.nan
            row[f"{name}_std"] = float(np.std(values, ddof=1)) if values.size > 1 else np.nan
        rows.append(row)
    return pd.DataFrame(rows).set_index("policy")


def _cell(mean: float, std: float) -> str:
    if not np.isfinite(mean):
        return "—"
    return f"{mean:.4g} ± {std:.2g}" if np.isfinite(std) else f"{mean:.4g}"


def markdown_table(table: pd.DataFrame, metrics: tuple[str, ...], title: str) -> str:
    """A GitHub-flavoured Markdown rendering of `metric_table`'s output (mean ± std)."""
    header = ["policy", "n", *(_LABELS.get(m, m) for m in metrics)]
    lines = [f"### {title}", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for policy, row in table.iterrows():
        n = f"{int(row['n'])}" + (f" ({int(row['failed'])} failed)" if row["failed"] else "")
        cells = [str(policy), n, *(_cell(row[f"{m}_mean"], row[f"{m}_std"]) for m in metrics)]
        lines.append("| " + " | ".join(cells) + " |")
    return "\n".join(lines) + "\n"


def write_tables(results: CampaignResults, out: Path) -> list[Path]:
    """Write ``table_<surface>.md`` / ``.csv`` per surface and ``tables.md`` with them all."""
    metrics = table_metrics(results)
    written: list[Path] = []
    sections = []
    for surface in results.surfaces:
        table = metric_table(results, surface)
        title = f"{surface}: mean ± std over trials (Tables IV-VI equivalent)"
        text = markdown_table(table, metrics, title)
        sections.append(text)
        csv = table.reset_index().assign(surface=surface).to_csv(index=False, float_format="%.10g")
        for path, content in ((out / f"table_{slug(surface)}.md", text), (out / f"table_{slug(surface)}.csv", csv)):
            atomic_write(path, lambda h, c=content: h.write(c.encode("utf-8")))
            written.append(path)
    combined = out / "tables.md"
    atomic_write(combined, lambda h: h.write("\n".join(sections).encode("utf-8")))
    written.append(combined)
    return written
