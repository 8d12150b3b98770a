"""What a paired design can decide: the smallest p its pairs allow, and the pairs 80% power needs.

Smallest p (`min_p`): with `n` non-zero paired differences the exact two-sided Wilcoxon
signed-rank test (and the exact sign test) reaches its smallest p when every difference has the
same sign: `2 / 2^n`. Holm multiplies the smallest p of a family of `m` tests by `m`, so the
smallest adjusted p is `min(1, m 2 / 2^n)` (`min_p_holm`). When that is not below `ALPHA` the
design cannot call any difference distinguishable, whatever the data: the findings say "the
design could not tell" rather than "not distinguishable from noise". Three pairs give 0.25;
six are the fewest that can reach p < 0.05 alone.

Pairs for 80% power (`pairs_needed`), the standard sample-size formula of the signed-rank test:
the paired t test's normal approximation `n_t = ((z_{1-a/2} + z_{0.8}) / d_z)^2`, with `d_z` the
observed mean paired difference over its standard deviation (Cohen's d_z), divided by the
asymptotic relative efficiency of the signed-rank test against the t test under normality,
`3 / pi` (Lehmann, Nonparametrics, 1975). The result is rounded up and never fewer than the
pairs the exact test needs to reach `a` at all (`min_pairs`). `a` is the per-comparison 0.05,
before Holm: the number is a planning figure for one comparison, stated as such.

For censored paired comparisons (`experiments.report.cost_to_target`) the test is a sign test over the
pairs whose order is known; `sign_pairs_needed` is Noether's (1987) normal-approximation sample
size of the sign test, `n = (z_{1-a/2} / 2 + z_{0.8} sqrt(p (1 - p)))^2 / (p - 1/2)^2`, with `p`
the observed share of known-order pairs won by the policy, divided by the observed share of
pairs whose order is known.
"""

from __future__ import annotations

import math

import numpy as np
from scipy import stats as sps

ALPHA = 0.05
POWER = 0.8
ARE_SIGNED_RANK = 3.0 / math.pi
"""Asymptotic relative efficiency of the Wilcoxon signed-rank test against the t test (normal data)."""
POWER_METHOD = ("signed-rank sample size: paired-t normal approximation ((z_0.975 + z_0.8) / d_z)^2 divided by "
                "the ARE 3/pi, alpha 0.05 two-sided per comparison")
SIGN_POWER_METHOD = ("sign-test sample size (Noether 1987, normal approximation), alpha 0.05 two-sided, divided by the "
                     "share of pairs whose order is known")


def min_p(n: int) -> float:
    """Smallest two-sided p of an exact signed-rank (or sign) test on `n` non-zero pairs (1 for none)."""
    return 1.0 if n <= 0 else min(1.0, 2.0 / 2.0 ** n)


def min_p_holm(n: int, family: int) -> float:
    """Smallest Holm-adjusted p the design allows: `family` tests, each on `n` non-zero pairs."""
    return min(1.0, max(1, family) * min_p(n))


def min_pairs(alpha: float = ALPHA, family: int = 1) -> int:
    """Fewest non-zero pairs whose smallest (Holm-adjusted) p can be below `alpha`."""
    n = 1
    while min_p_holm(n, family) >= alpha:
        n += 1
    return n


def decidable(n: int, family: int = 1, alpha: float = ALPHA) -> bool:
    """Whether any outcome of `n` pairs could be called distinguishable."""
    return min_p_holm(n, family) < alpha


def pairs_needed(differences: np.ndarray, *, alpha: float = ALPHA, power: float = POWER) -> float:
    """Paired trials for the signed-rank test to detect the observed mean difference (see module).

    Returns:
        A whole number of pairs; NaN when it cannot be estimated (fewer than 2 differences or a
        zero mean difference); `min_pairs()` when every difference is the same non-zero value.
    """
    d = np.asarray(differences, dtype=float)
    d = d[np.isfinite(d)]
    if d.size < 2 or float(np.mean(d)) == 0.0:
        return float("nan")
    sd = float(np.std(d, ddof=1))
    floor = min_pairs(alpha)
    if sd == 0.0:
        return float(floor)
    effect = abs(float(np.mean(d))) / sd
    z = sps.norm.ppf(1.0 - alpha / 2.0) + sps.norm.ppf(power)
    return float(max(floor, math.ceil((z / effect) ** 2 / ARE_SIGNED_RANK)))


def sign_pairs_needed(wins: int, losses: int, pairs: int, *, alpha: float = ALPHA, power: float = POWER) -> float:
    """Pairs for the sign test to detect the observed share of wins (see module); NaN when
    the order of no pair is known or wins equal losses."""
    known = wins + losses
    if known == 0 or wins == losses or pairs <= 0:
        return float("nan")
    p = wins / known
    floor = min_pairs(alpha)
    if p in (0.0, 1.0):
        return float(math.ceil(floor * pairs / known))
    za, zb = sps.norm.ppf(1.0 - alpha / 2.0), sps.norm.ppf(power)
    n_known = (za / 2.0 + zb * math.sqrt(p * (1.0 - p))) ** 2 / (p - 0.5) ** 2
    return float(max(floor, math.ceil(n_known * pairs / known)))


PLANNING_LIMIT = 10_000
"""Above this many pairs a power figure is printed as "more than 10,000": the observed effect is
negligible beside its spread, and the exact count (which the formula still gives, and the tables'
data keep) would read as a plan nobody can run."""


def pairs_text(pairs_80: float) -> str:
    """A pairs-for-80%-power figure as the pages print it: ``—`` where there is none, thousands
    separated, and ``more than 10,000`` above `PLANNING_LIMIT`."""
    if not math.isfinite(pairs_80):
        return "—"
    if pairs_80 > PLANNING_LIMIT:
        return f"more than {PLANNING_LIMIT:,}"
    return f"{int(pairs_80):,}"


def could_not_tell(n: int, family: int, alpha: float = ALPHA) -> str:
    """The findings' clause for a design too small to decide, or "" when it can."""
    if decidable(n, family, alpha):
        return ""
    smallest = min_p_holm(n, family)
    return (f"the design could not tell: with {n} pair(s) in a family of {family}, the smallest p it allows is "
            f"{smallest:.3g} >= {alpha}")
