"""Tour planning: ``tour:M``.

At each decision the policy
1. picks `M` informative points jointly: greedily, each the candidate with the largest total grid
   variance reduction given the points already picked (rank-one updates at fixed hyperparameters,
   `models.conditioning`), so the set spreads out instead of clustering round one variance peak;
   the picks come from the `max(4 M, 24)` candidates with the largest reduction on their own;
2. orders them into the cheapest open route from the current position under the run's cost
   model (`PlanningContext.pairwise_cost`, which may be asymmetric, e.g. energy uphill and
   downhill): nearest-neighbour construction, then 2-opt (reverse any sub-sequence while that
   lowers the route's total predicted cost; first improvement, until none is left);
3. drives the first leg of the route and replans after the next fit.

2-opt on an asymmetric matrix re-prices the whole route for every reversal (`O(M)` each,
`O(M^3)` per pass), which is negligible at the tour sizes used here (M <= 20).
"""

from __future__ import annotations

from collections.abc import Sequence
from dataclasses import dataclass
from typing import TYPE_CHECKING

import numpy as np
import torch

from costal.errors import InputError
from costal.planning.context import PlanningContext, padded
from costal.planning.variance_reduction import candidate_reduction, per_cost
from costal._dist.models.conditioning import GridColumns

if TYPE_CHECKING:
    from costal.policies import CandidateView

_IMPROVEMENT_RTOL = 1e-12  # a reversal must lower the route cost by more than this, relative
_POOL_PER_POINT = 4  # joint picks choose among the 4 M candidates with the largest reduction ...
_MIN_POOL = 24  # ... and at least 24


def route_cost(order: Sequence[int], pair_cost: np.ndarray) -> float:
    """Predicted cost of visiting points `order` from the start.

    Args:
        order: a sequence of point positions `0..M-1`.
        pair_cost: `(M + 1, M)`, row 0 from the start, row `1 + i` from point `i`.
    """
    if len(order) == 0:
        return 0.0
    cols = np.asarray(order, dtype=np.intp)  # dtype: a one-point tour's empty `order[:-1]` would be float
    rows = np.concatenate([[0], cols[:-1] + 1])
    return float(np.sum(pair_cost[rows, cols]))


def nearest_neighbour(pair_cost: np.ndarray) -> list[int]:
    """Route built by always driving to the cheapest unvisited point (ties: lowest position)."""
    m = pair_cost.shape[1]
    order: list[int] = []
    left = list(range(m))
    row = 0
    while left:
        nxt = min(left, key=lambda j: (pair_cost[row, j], j))
        order.append(nxt)
        left.remove(nxt)
        row = nxt + 1
    return order


def two_opt(order: Sequence[int], pair_cost: np.ndarray) -> list[int]:
    """`order` improved by segment reversals until no reversal lowers the route cost."""
    best = list(order)
    best_cost = route_cost(best, pair_cost)
    improved = True
    while improved:
        improved = False
        for i in range(len(best) - 1):
            for j in range(i + 1, len(best)):
                trial = best[:i] + best[i:j + 1][::-1] + best[j + 1:]
                trial_cost = route_cost(trial, pair_cost)
                if trial_cost < best_cost - _IMPROVEMENT_RTOL * abs(best_cost):
                    best, best_cost, improved = trial, trial_cost, True
    return best


def order_tour(pair_cost: np.ndarray) -> list[int]:
    """The visiting order: nearest neighbour, then 2-opt (module docstring)."""
    return two_opt(nearest_neighbour(pair_cost), pair_cost)


def joint_picks(Q: torch.Tensor, C: torch.Tensor, pool: np.ndarray, noise: float, size: int) -> np.ndarray:
    """Up to `size` grid indices from `pool`, each the one removing most grid variance given the
    earlier picks (ties: lowest position).

    Args:
        Q: `(M, M)` grid sums of the pool's covariance columns (`GridColumns.pool_moments`).
        C: `(M, M)` covariance between the pool members.
        pool: `(M,)` grid indices.
        noise: observation noise variance.
        size: points to pick.
    """
    A = torch.eye(len(pool), dtype=Q.dtype)  # conditioned columns = current columns @ A (see lookahead)
    allowed = torch.ones(len(pool), dtype=torch.bool)
    picks = []
    for _ in range(min(size, len(pool))):
        CA = C @ A
        own = CA.diagonal().clamp_min(0.0) + noise
        j = int(torch.argmax(((A * (Q @ A)).sum(0) / own).masked_fill(~allowed, -torch.inf)))
        picks.append(int(pool[j]))
        allowed[j] = False
        A = A - A[:, j, None] * CA[None, j, :] / own[j]
    return np.asarray(picks, dtype=np.int64)


@dataclass(frozen=True, kw_only=True)
class TourPolicy:
    """Pick `size` informative points, route them cheaply, drive the first leg (module docstring).

    Args:
        size: tour length `M >= 1` (`M = 1` drives to the single most informative point).
    """

    size: int
    spec: str = "tour"
    cost_model: str = "euclidean"

    def __post_init__(self) -> None:
        if not isinstance(self.size, int) or isinstance(self.size, bool) or self.size < 1:
            raise InputError(f"{self.spec}: the tour length M must be a whole number >= 1, got {self.size!r}; e.g. tour:6")

    @property
    def pool_size(self) -> int:
        """Candidates, ranked by reduction alone, that the joint picks choose from."""
        return max(_POOL_PER_POINT * self.size, _MIN_POOL)

    def select_many(self, contexts: Sequence[PlanningContext], posterior: GridColumns) -> list[int]:
        pools = [c.candidates[np.lexsort((np.arange(len(r)), -r))[:self.pool_size]]
                 for c, r in zip(contexts, candidate_reduction(posterior, contexts))]
        Q, C = posterior.pool_moments(padded(pools))
        choices = []
        for b, (context, pool) in enumerate(zip(contexts, pools)):
            k = len(pool)
            points = joint_picks(Q[b, :k, :k], C[b, :k, :k], pool, float(posterior.noise[b]), self.size)
            order = order_tour(context.pairwise_cost(points))
            choices.append(int(np.searchsorted(context.candidates, points[order[0]])))
        return choices

    def select(self, view: CandidateView, cost: np.ndarray, unit_cost: float) -> int:
        """Without the grid posterior (outside the loop): the candidate with the most variance
        removed at itself per cost; the loop always calls `select_many`."""
        own = view.var**2 / (view.var + view.noise)
        return int(np.argmax(per_cost(own, cost, 1.0)))
