"""Tables IV-VI: per surface, the mean and standard deviation over trials of each metric.

Rows are the campaign's policies in its order; columns are the metrics placed in the tables
(`experiments.report.metric_registry.table_metrics`): the Section IV metrics `e_c` (Eq. 10), `i_c`
(Eq. 12), `d_c` (Eq. 13), `e_dc` (Eq. 14) and `e_ic` (Eq. 15), the reference scripts'
squared-step `d_c_legacy`, where the mover declares measured energy (the rover;
`costal.movers.MoverTraits.energy`) path length and energy to convergence, then any plug-in
metric placed there. The standard deviation is the sample one (`ddof = 1`) over the runs
that finished; `n` counts them, `failed` counts runs whose GP fit failed and `converged` the
runs that converged within the budget (`experiments.report.metric_registry.converged_flags`: a run
whose Eq. 12 index is the end of the budget, or whose error did not fall, has not). Means and standard
deviations are over all finished runs, converged or not, as in the paper; the paired
comparisons (`stats_markdown`) leave non-converged runs out of convergence-based metrics.
"""

from __future__ import annotations

from pathlib import Path

import numpy as np
import pandas as pd

from costal.store.files import write_bytes
from ..campaign.config import slug
from .metric_registry import Metric, better_phrase, converged_flags, metric_frame
from .metric_registry import table_metrics as registered_table_metrics
from .results import CampaignResults
from .power import pairs_text


def table_metrics(results: CampaignResults) -> tuple[Metric, ...]:
    """The metric columns of this campaign's tables (energy costs where the mover measures energy)."""
    return registered_table_metrics(energy=results.traits.energy)


def metric_table(results: CampaignResults, surface: str) -> pd.DataFrame:
    """One surface's table: index = policy; columns ``n``, ``failed``, ``converged``, ``<metric>_mean``, ``<metric>_std``."""
    metrics = [m.key for m in table_metrics(results)]
    flags = converged_flags(results)
    frame = metric_frame(results)
    frame = frame[frame["surface"] == surface]
    rows = []
    for policy in results.policies:
        runs = frame[frame["policy"] == policy]
        done = runs[runs["status"] == "ok"]
        row: dict[str, float | int | str] = {"policy": policy, "n": len(done), "failed": int((runs["status"] == "failed").sum()),
                                             "converged": int(flags.loc[done.index].sum())}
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


def markdown_table(table: pd.DataFrame, metrics: tuple[Metric, ...], title: str) -> str:
    """A GitHub-flavoured Markdown rendering of `metric_table`'s output (mean ± std)."""
    header = ["policy", "n", "converged", *(m.header for m in metrics)]
    lines = [f"### {title}", "", "| " + " | ".join(header) + " |", "|" + "---|" * len(header)]
    for policy, row in table.iterrows():
        n = f"{int(row['n'])}" + (f" ({int(row['failed'])} failed)" if row["failed"] else "")
        cells = [str(policy), n, f"{int(row['converged'])}/{int(row['n'])}",
                 *(_cell(row[f"{m.key}_mean"], row[f"{m.key}_std"]) for m in metrics)]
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
            write_bytes(path, content.encode("utf-8"))
            written.append(path)
    from .budget_check import warning_block

    combined = out / "tables.md"
    warning = "\n".join(warning_block(results))
    write_bytes(combined, ((warning + "\n") if warning else "").encode("utf-8") + "\n".join(sections).encode("utf-8"))
    written.append(combined)
    return written


def _num(value: float, scale: float = 1.0) -> str:
    return "—" if not np.isfinite(value) else f"{value * scale:.4g}"


def _interval(value: float, low: float, high: float, scale: float = 1.0) -> str:
    if not np.isfinite(value):
        return "—"
    if not (np.isfinite(low) and np.isfinite(high)):
        return f"{value * scale:.3g}"
    return f"{value * scale:.3g} [{low * scale:.3g}, {high * scale:.3g}]"


def _p(value: float) -> str:
    return "—" if not np.isfinite(value) else ("<0.0001" if value < 1e-4 else f"{value:.4f}")


def stats_markdown(frame: pd.DataFrame, surface: str, defs: tuple[Metric, ...]) -> str:
    """One surface's paired comparisons (`experiments.report.stats.comparison_table` rows) as Markdown.

    Args:
        frame: the comparison rows of `surface`.
        surface: its name (the title).
        defs: the compared metrics (`experiments.report.stats.metric_defs`), for labels, units and scales.
    """
    lines = [f"### {surface}: paired comparisons against the baselines", "",
             f"Differences are policy − baseline ({better_phrase(defs)}); ratio = mean(policy) / mean(baseline); "
             "[95% paired bootstrap CI]; p: Wilcoxon signed-rank, two-sided; Holm: adjusted over the policies compared "
             "with one baseline on one metric; * = distinguishable (Holm p < 0.05 and CI excluding 0). pairs: used (non-converged excluded, "
             "failed or missing). min p: the smallest Holm p the pairs allow (the design cannot decide when it is not "
             "below 0.05); 80%: paired trials for 80% power at the observed effect (`experiments.report.power`).", ""]
    for metric in defs:
        rows = frame[frame["metric"] == metric.key]
        if rows.empty:
            continue
        unit = f" ({metric.unit})" if metric.unit else ""
        lines += [f"#### {metric.label}{unit}", "",
                  "| policy | baseline | pairs | policy mean | baseline mean | difference [CI] | ratio [CI] | p | Holm p | min p | 80% |",
                  "|---|---|---|---|---|---|---|---|---|---|---|"]
        for row in rows.itertuples(index=False):
            used = f"{row.n}" + (f" ({row.excluded} excl.)" if row.excluded else "") + (f" ({row.missing} missing)" if row.missing else "")
            mark = " *" if row.distinguishable else ""
            note = f" ({row.note})" if row.note else ""
            lines.append(f"| {row.policy} | {row.baseline} | {used} | {_num(row.mean_policy, metric.scale)} | "
                         f"{_num(row.mean_baseline, metric.scale)} | {_interval(row.diff, row.diff_lo, row.diff_hi, metric.scale)}{mark} | "
                         f"{_interval(row.ratio, row.ratio_lo, row.ratio_hi)} | {_p(row.p)}{note} | {_p(row.p_holm)} | "
                         f"{_p(getattr(row, 'min_p', float('nan')))} | {pairs_text(getattr(row, 'pairs_80', float('nan')))} |")
        lines.append("")
    return "\n".join(lines)
