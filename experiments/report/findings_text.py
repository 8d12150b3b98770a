"""The wording that the findings' sentences share (`experiments.report.findings`,
`experiments.report.findings_target`): p-values, the pairs power needs, and the verdict clauses of a
policy-against-baseline sentence."""

from __future__ import annotations

import numpy as np

from .power import ALPHA, pairs_text


def p_text(p: float) -> str:
    """A p-value as the findings print it (``n/a``, ``< 0.0001`` or two significant digits)."""
    return "n/a" if not np.isfinite(p) else ("< 0.0001" if p < 1e-4 else f"{p:.2g}")


def needs_text(pairs_80: float) -> str:
    """``; 80% power needs about N pairs`` (empty where the power analysis gave no number; "more than
    10,000" where the observed effect is negligible beside its spread, `power.pairs_text`)."""
    if not np.isfinite(pairs_80):
        return ""
    text = pairs_text(pairs_80)
    return f"; 80% power needs {text} pairs" if text.startswith("more") else f"; 80% power needs about {text} pairs"


def verdict_clauses(*, words: tuple[str, str], below: list[str], above: list[str], same: list[str],
                    untold: list[str], smallest: float) -> str:
    """The clauses of one sentence against a baseline, joined with ``; ``.

    Args:
        words: what the distinguishable differences are called (``("lower", "higher")``,
            ``("less", "more")``).
        below, above: the policies distinguishably below / above the baseline, each described.
        same: those not distinguishable from noise.
        untold: those the design could not tell, each described.
        smallest: the smallest p the untold policies' pairs allow.
    """
    parts = []
    if below:
        parts.append(f"distinguishably {words[0]} for " + "; ".join(below))
    if above:
        parts.append(f"distinguishably {words[1]} for " + "; ".join(above))
    if same:
        parts.append("not distinguishable from noise for " + ", ".join(same))
    if untold:
        parts.append("the design could not tell for " + ", ".join(untold)
                     + f": the smallest p those pairs allow is {smallest:.3g}, not below {ALPHA}")
    return "; ".join(parts)
