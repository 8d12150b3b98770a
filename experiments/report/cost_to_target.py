"""Cost to reach a target map error: energy (or distance) each run spent until its NRMSE first fell
to a target, with the runs that never did kept as censored observations.

No convergence rule is involved. Each run's stored trace (`experiments.report.stats.cost_traces`) gives
its NRMSE after every sample and the cumulative cost at that sample: measured energy where the
mover measured it for every run, else planar distance in grid widths (native distance / the
surface's width, as `d_c`). A run *reaches* the target at the first sample whose NRMSE is at or
below it; its cost to target is the cumulative cost there. A run that never reaches it is
right-censored at its total cost: it needs more than it spent, how much more is unknown. Such
runs are counted and kept, never dropped.

The target (`resolve_targets`), per surface, in order of precedence: ``costal report
--target-nrmse X``; the campaign file's ``[report] target_nrmse = X``; else the default, the
median final NRMSE of the first baseline's runs on that surface (an error the baseline reaches
by the end of its budget in half of its runs; with no baseline in the campaign, the median over
every run). The report states which applied.

Per policy and surface: the runs that reached the target, and the Kaplan-Meier median cost to
target with its 95% CI (`scipy.stats.ecdf` on `scipy.stats.CensoredData`, log-log pointwise
band; the median's CI is where that band crosses 0.5, so its upper end is unbounded when the
upper band never falls to 0.5). Against each baseline:

- a paired test that treats censoring conservatively (Gehan's scoring of a pair): the policy
  *wins* a trial when it reached the target at a cost below the baseline's (the baseline's cost
  being its reach cost, or its total when censored: it needed more than that); it *loses* in the
  mirror case; a pair whose order censoring hides (both censored, or one reached beyond the
  other's censoring point) counts as a tie and is dropped. The p-value is the exact two-sided
  binomial sign test over the pairs whose order is known (`scipy.stats.binomtest`); ties only
  lose power, they never create a difference. Holm-adjusted over the policies compared with one
  baseline on one surface; *distinguishable* when the adjusted p is below 0.05.
- the log-rank test of the two policies' censored costs (`scipy.stats.logrank`, two-sided),
  which ignores the pairing, as a check.
- the smallest p the known-order pairs allow and the pairs 80% power needs
  (`experiments.report.power.sign_pairs_needed`).

(`lifelines` offers the same estimators; it pins pandas below 3, which this project uses, so
the scipy implementations are used.)
"""

from __future__ import annotations

import warnings
from collections.abc import Sequence
from dataclasses import dataclass
from typing import Any

import numpy as np
import pandas as pd
from scipy import stats as sps

from costal.errors import InputError
from ..campaign.design import check_target
from .power import ALPHA, SIGN_POWER_METHOD, min_p_holm, pairs_text, sign_pairs_needed
from .results import CampaignResults
from .paired_tests import holm
from .stats import cost_kind, cost_traces

CONFIDENCE = 0.95


@dataclass(frozen=True, kw_only=True)
class Target:
    """The target NRMSE of one surface and where it came from."""

    surface: str
    nrmse: float
    source: str

    def __post_init__(self) -> None:
        if not (np.isfinite(self.nrmse) and self.nrmse > 0):
            raise InputError(f"a target NRMSE must be a positive number, got {self.nrmse!r} for {self.surface}")


def final_nrmse(results: CampaignResults, surface: str, policies: Sequence[str]) -> np.ndarray:
    """The last NRMSE of every stored trace of `policies` on `surface`."""
    traces = cost_traces(results, surface)
    return np.array([nrmse[-1] for (p, _), (_, nrmse) in sorted(traces.items()) if p in policies], dtype=float)


def resolve_targets(results: CampaignResults, baselines: Sequence[str], override: float | None = None) -> dict[str, Target]:
    """The target of every surface (module docstring: command line, campaign file, default)."""
    if override is not None:
        value = check_target(override, name="--target-nrmse")
        return {s: Target(surface=s, nrmse=value, source="set with --target-nrmse") for s in results.surfaces}
    stored = (results.config.get("report") or {}).get("target_nrmse")
    if stored is not None:
        value = check_target(stored, name="[report] target_nrmse")
        return {s: Target(surface=s, nrmse=value, source="set in the campaign file ([report] target_nrmse)")
                for s in results.surfaces}
    targets = {}
    for surface in results.surfaces:
        reference = list(baselines[:1]) or list(results.policies)
        finals = final_nrmse(results, surface, reference)
        if finals.size == 0:
            continue
        who = f"{reference[0]}'s" if baselines else "every run's"
        targets[surface] = Target(surface=surface, nrmse=float(np.median(finals)),
                                  source=f"default: the median final NRMSE of {who} runs on {surface}")
    return targets


def reach(cost: np.ndarray, nrmse: np.ndarray, target: float) -> tuple[float, bool]:
    """`(cost, reached)`: the cost at the first sample with NRMSE <= `target`, or the total cost
    and False when the trace never gets there (censored)."""
    hit = np.flatnonzero(np.asarray(nrmse, dtype=float) <= target)
    if hit.size:
        return float(cost[hit[0]]), True
    return float(cost[-1]), False


def cost_unit(results: CampaignResults) -> tuple[str, str, float]:
    """`(label, unit, display scale)` of the cost: energy in kJ, or distance in grid widths."""
    return ("energy", "kJ", 1e-3) if cost_kind(results) == "energy" else ("distance", "grid widths", 1.0)


def reach_table(results: CampaignResults, surface: str, target: float) -> pd.DataFrame:
    """One row per stored trace of `surface`: policy, trial, cost (J, or grid widths), reached."""
    widths = 1.0 if cost_kind(results) == "energy" else float(results.surface_info(surface).get("width", 1.0))
    rows = []
    for (policy, trial), (cost, nrmse) in sorted(cost_traces(results, surface).items()):
        spent, reached = reach(cost / widths, nrmse, target)
        rows.append({"surface": surface, "policy": policy, "trial": trial, "cost": spent, "reached": reached})
    return pd.DataFrame(rows, columns=["surface", "policy", "trial", "cost", "reached"])


def _censored(cost: np.ndarray, reached: np.ndarray) -> sps.CensoredData:
    return sps.CensoredData(uncensored=cost[reached], right=cost[~reached])


def km_median(cost: np.ndarray, reached: np.ndarray) -> tuple[float, float, float]:
    """Kaplan-Meier median cost to target and its 95% CI (inf: not reached by the estimate or
    its band; NaN: no runs)."""
    cost, reached = np.asarray(cost, dtype=float), np.asarray(reached, dtype=bool)
    if cost.size == 0:
        return float("nan"), float("nan"), float("nan")
    if not reached.any():
        return float("inf"), float("inf"), float("inf")
    sf = sps.ecdf(_censored(cost, reached)).sf
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")  # the band is NaN where the estimate is 0 or 1
        low, high = sf.confidence_interval(CONFIDENCE, method="log-log")

    def first_below(probabilities: np.ndarray) -> float:
        below = np.flatnonzero(np.nan_to_num(probabilities, nan=1.0) <= 0.5)
        return float(sf.quantiles[below[0]]) if below.size else float("inf")

    return first_below(sf.probabilities), first_below(low.probabilities), first_below(high.probabilities)


def logrank_p(a: tuple[np.ndarray, np.ndarray], b: tuple[np.ndarray, np.ndarray]) -> float:
    """Two-sided log-rank p of two censored samples `(cost, reached)`; NaN when no run reached."""
    if not (np.any(a[1]) or np.any(b[1])) or a[0].size == 0 or b[0].size == 0:
        return float("nan")
    with warnings.catch_warnings():
        warnings.simplefilter("ignore")
        return float(sps.logrank(_censored(*a), _censored(*b), alternative="two-sided").pvalue)


def pair_order(x: float, rx: bool, y: float, ry: bool) -> int:
    """-1 when the first run certainly needed less cost than the second, +1 when more, 0 when
    censoring hides the order (Gehan's scoring)."""
    if rx and ry:
        return int(np.sign(x - y))
    if rx and x < y:  # the second needed more than its total y
        return -1
    if ry and y < x:
        return 1
    return 0


def paired_sign(orders: Sequence[int]) -> tuple[int, int, int, float]:
    """`(wins, losses, ties, p)`: wins are pairs the policy needed less for (order -1); `p` the
    exact two-sided sign test over wins and losses (1 when none, NaN with no pairs)."""
    wins, losses = sum(1 for o in orders if o < 0), sum(1 for o in orders if o > 0)
    ties = len(orders) - wins - losses
    if not orders:
        return 0, 0, 0, float("nan")
    p = 1.0 if wins + losses == 0 else float(sps.binomtest(wins, wins + losses, 0.5).pvalue)
    return wins, losses, ties, p


def target_comparisons(results: CampaignResults, baselines: Sequence[str], targets: dict[str, Target]) -> pd.DataFrame:
    """Every (surface, policy, baseline) comparison of cost to target (module docstring)."""
    rows: list[dict[str, Any]] = []
    for surface, target in targets.items():
        table = reach_table(results, surface, target.nrmse)
        by = {(r.policy, int(r.trial)): (float(r.cost), bool(r.reached)) for r in table.itertuples(index=False)}
        for baseline in baselines:
            start = len(rows)
            for policy in results.policies:
                if policy == baseline:
                    continue
                trials = sorted(t for (p, t) in by if p == policy and (baseline, t) in by)
                orders = [pair_order(*by[(policy, t)], *by[(baseline, t)]) for t in trials]
                wins, losses, ties, p = paired_sign(orders)
                # Pairs that both reached the target at the same cost: a known order (equal).
                equal = sum(1 for t in trials if by[(policy, t)][1] and by[(baseline, t)][1]
                            and by[(policy, t)][0] == by[(baseline, t)][0])
                a = table[table["policy"] == policy]
                b = table[table["policy"] == baseline]
                ca, ra = a["cost"].to_numpy(dtype=float), a["reached"].to_numpy(dtype=bool)
                cb, rb = b["cost"].to_numpy(dtype=float), b["reached"].to_numpy(dtype=bool)
                med_a, med_b = km_median(ca, ra)[0], km_median(cb, rb)[0]
                rows.append({"surface": surface, "target_nrmse": target.nrmse, "policy": policy, "baseline": baseline,
                             "pairs": len(trials), "reached_policy": int(ra.sum()), "runs_policy": int(ra.size),
                             "reached_baseline": int(rb.sum()), "runs_baseline": int(rb.size),
                             "median_policy": med_a, "median_baseline": med_b, "wins": wins, "losses": losses,
                             "ties": ties, "p": p, "logrank_p": logrank_p((ca, ra), (cb, rb)),
                             "pairs_80": sign_pairs_needed(wins, losses, len(trials)), "equal": equal})
            family = rows[start:]
            m = sum(1 for r in family if np.isfinite(r["p"]))
            for row, adjusted in zip(family, holm([r["p"] for r in family])):
                row["p_holm"] = float(adjusted)
                # As for the signed-rank test: pairs that are all equal show no difference, and decide.
                row["min_p"] = min_p_holm(row["wins"] + row["losses"] or row.pop("equal"), m)
                row.pop("equal", None)
                row["decidable"] = bool(row["min_p"] < ALPHA)
                row["distinguishable"] = bool(np.isfinite(adjusted) and adjusted < ALPHA)
    columns = ["surface", "target_nrmse", "policy", "baseline", "pairs", "reached_policy", "runs_policy",
               "reached_baseline", "runs_baseline", "median_policy", "median_baseline", "wins", "losses", "ties",
               "p", "p_holm", "logrank_p", "min_p", "decidable", "pairs_80", "distinguishable"]
    return pd.DataFrame(rows, columns=columns)


def policy_medians(results: CampaignResults, surface: str, target: float) -> list[dict[str, Any]]:
    """Per policy: runs, runs that reached the target, and the KM median with its CI."""
    table = reach_table(results, surface, target)
    out = []
    for policy in results.policies:
        runs = table[table["policy"] == policy]
        median, low, high = km_median(runs["cost"].to_numpy(dtype=float), runs["reached"].to_numpy(dtype=bool))
        out.append({"policy": policy, "runs": len(runs), "reached": int(runs["reached"].sum()),
                    "median": median, "low": low, "high": high})
    return out


def fmt_cost(value: float, scale: float) -> str:
    if not np.isfinite(value):
        return "not reached" if value == float("inf") else "n/a"
    return f"{value * scale:.3g}"


def fmt_interval(low: float, high: float, scale: float) -> str:
    return f"95% CI {fmt_cost(low, scale)} to {'unbounded' if high == float('inf') else fmt_cost(high, scale)}"


def _p(p: float) -> str:
    return "n/a" if not np.isfinite(p) else ("< 0.0001" if p < 1e-4 else f"{p:.2g}")


def target_markdown(results: CampaignResults, targets: dict[str, Target], table: pd.DataFrame) -> str:
    """``cost_to_target.md``: per surface the target, each policy's reach count and KM median,
    and every paired comparison."""
    what, unit, scale = cost_unit(results)
    lines = [f"# {what.capitalize()} to reach a target NRMSE (censored; no convergence rule)", "",
             f"Each run's {what} ({unit}) until its NRMSE first fell to the target; a run that never reached it is "
             f"censored at its total {what}. Medians are Kaplan-Meier with 95% CIs (log-log band). Paired test: "
             "sign test over the trials whose order censoring does not hide (wins / losses; ties: order unknown), "
             "Holm-adjusted over the policies compared with one baseline; log-rank ignores the pairing. "
             f"min p: the smallest Holm-adjusted p the known-order pairs allow. pairs for 80%: {SIGN_POWER_METHOD}.", ""]
    for surface, target in targets.items():
        lines += [f"## {surface}", "", f"Target NRMSE {target.nrmse:.4g} ({target.source}).", "",
                  f"| policy | reached | median {what} ({unit}) [95% CI] |", "|---|---|---|"]
        for row in policy_medians(results, surface, target.nrmse):
            interval = fmt_interval(row["low"], row["high"], scale) if np.isfinite(row["median"]) else ""
            lines.append(f"| {row['policy']} | {row['reached']}/{row['runs']} | {fmt_cost(row['median'], scale)}"
                         + (f" [{interval[len('95% CI '):]}]" if interval else "") + " |")
        rows = table[table["surface"] == surface]
        if not rows.empty:
            lines += ["", "| policy | baseline | pairs | wins / losses / ties | sign p | Holm p | log-rank p | min p | pairs for 80% |",
                      "|---|---|---|---|---|---|---|---|---|"]
            for r in rows.itertuples(index=False):
                mark = " *" if r.distinguishable else ""
                need = pairs_text(r.pairs_80)
                lines.append(f"| {r.policy} | {r.baseline} | {r.pairs} | {r.wins} / {r.losses} / {r.ties} | {_p(r.p)} | "
                             f"{_p(r.p_holm)}{mark} | {_p(r.logrank_p)} | {_p(r.min_p)} | {need} |")
        lines.append("")
    return "\n".join(lines)
