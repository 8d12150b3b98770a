"""A short plain-text summary of finished runs, printed by ``costal run``."""

from __future__ import annotations

from collections.abc import Sequence

from costal.records import RunResult

_COLUMNS = ("e_c", "e_n", "i_c", "d_c", "d_c_legacy", "path_c_m", "energy_c_J")


def format_summary(results: Sequence[RunResult]) -> str:
    """One line per run: policy, trial and the Section IV metrics (or the error)."""
    header = f"{'policy':16s} {'trial':>5s} " + " ".join(f"{c:>10s}" for c in _COLUMNS)
    lines = [header]
    for r in results:
        first = r.records.iloc[0]
        label = f"{str(first['policy']):16s} {int(first['trial']):5d} "
        if r.metrics is None:
            lines.append(label + f"FAILED: {r.error}")
            continue
        values = r.metrics.as_dict()
        lines.append(label + " ".join(f"{float(values[c]):10.4g}" for c in _COLUMNS))
    return "\n".join(lines)
