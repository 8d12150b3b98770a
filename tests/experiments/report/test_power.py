"""What a paired design can decide: the smallest p of n pairs and the pairs 80% power needs."""

from __future__ import annotations

import math

import numpy as np
import pytest
from scipy import stats as sps

from experiments.report import findings_text, power
from experiments.report.power import (
    decidable,
    min_p,
    min_p_holm,
    min_pairs,
    pairs_needed,
    sign_pairs_needed,
)


def test_the_smallest_p_of_n_pairs_is_two_over_two_to_the_n() -> None:
    assert min_p(3) == 0.25
    assert min_p(5) == 0.0625
    assert min_p(10) == pytest.approx(2 / 1024)
    assert min_p(0) == 1.0
    # It is what the exact test gives when every difference has one sign.
    for n in (3, 5, 8):
        assert sps.wilcoxon(np.arange(1.0, n + 1), method="exact").pvalue == pytest.approx(min_p(n))
    # Holm multiplies the smallest p of a family by its size.
    assert min_p_holm(10, 7) == pytest.approx(7 * 2 / 1024)
    assert min_p_holm(3, 2) == 0.5


def test_six_pairs_are_the_fewest_that_can_decide_alone() -> None:
    assert min_pairs() == 6 and not decidable(5) and decidable(6)
    assert min_pairs(family=2) == 7  # 2 x 2/64 = 0.0625; 2 x 2/128 < 0.05
    assert not decidable(3, family=1)


def test_pairs_needed_give_about_80_percent_power_to_the_signed_rank_test() -> None:
    rng = np.random.default_rng(7)
    differences = rng.normal(0.5, 1.0, 40)
    n = int(pairs_needed(differences))
    effect = float(np.mean(differences) / np.std(differences, ddof=1))
    z = sps.norm.ppf(0.975) + sps.norm.ppf(0.8)
    assert n == math.ceil((z / effect) ** 2 * math.pi / 3)
    # Simulated: the signed-rank test at n pairs of that effect rejects about 80% of the time.
    sims = rng.normal(effect, 1.0, (1500, n))
    power = np.mean([sps.wilcoxon(row, method="approx").pvalue < 0.05 for row in sims])
    assert 0.74 < power < 0.86


def test_pairs_needed_has_a_floor_and_no_answer_without_an_effect() -> None:
    assert pairs_needed(np.full(4, 2.0)) == 6  # a constant shift: the exact test's floor
    assert np.isnan(pairs_needed(np.array([1.0, -1.0])))  # no mean difference
    assert np.isnan(pairs_needed(np.array([1.0])))


def test_sign_test_pairs_give_about_80_percent_power() -> None:
    n = int(sign_pairs_needed(8, 2, 10))
    power = sum(sps.binom.pmf(k, n, 0.8) for k in range(n + 1) if sps.binomtest(k, n, 0.5).pvalue < 0.05)
    assert n == 20 and power == pytest.approx(0.804, abs=0.01)
    # Half the pairs of unknown order: twice the pairs.
    assert sign_pairs_needed(8, 2, 20) == 39
    assert np.isnan(sign_pairs_needed(3, 3, 6)) and np.isnan(sign_pairs_needed(0, 0, 5))


def test_a_negligible_effect_is_printed_as_more_than_the_planning_limit() -> None:
    rng = np.random.default_rng(5)
    tiny = rng.normal(0.0, 1.0, 40)
    tiny = tiny - tiny.mean() + 1e-4  # mean 1e-4 against a spread near 1: d_z near 1e-4
    needed = power.pairs_needed(tiny)
    assert needed > power.PLANNING_LIMIT  # the formula's count stays in the data
    assert power.pairs_text(needed) == "more than 10,000"
    assert findings_text.needs_text(needed) == "; 80% power needs more than 10,000 pairs"
    assert power.pairs_text(1234.0) == "1,234"
    assert findings_text.needs_text(12.0) == "; 80% power needs about 12 pairs"
    assert power.pairs_text(float("nan")) == "—" and findings_text.needs_text(float("nan")) == ""
