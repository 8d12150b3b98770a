"""Benchmark: latency of one interactive decision, FAST preset vs. the paper's learner.

One decision of the active-learning loop at n=155 samples: fit the GP (FAST warm-starts from
the previous step's hyperparameters, here the paper schedule's fit at n=154), predict over the
25 x 25 = 625-point grid, and take the argmax of the variance. Reports the median over repeats,
in milliseconds, for the FAST preset, for the paper preset (gpytorch, 100 Adam iterations from
defaults), and for the paper's schedule on the fast backend; and how close FAST's fit and
choice come to the paper's on the same data.

Usage:
    python benchmarks/bench_decision.py [--quick] [--device cpu|cuda] [--threads N]
"""

from __future__ import annotations

import argparse
import dataclasses
import sys
import time
from pathlib import Path

import numpy as np

sys.path.insert(0, str(Path(__file__).resolve().parent))
sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from bench_fit import machine_info, townsend_batch  # noqa: E402

from models import (  # noqa: E402
    FAST,
    PAPER,
    FitConfig,
    GPLearner,
    Hyperparameters,
    configure_threads,
)

N_SAMPLES = 155  # training points at the decision
GRID_SIDE = 25  # 625 candidates
TARGET_MS = 50.0  # interactive budget for one decision, milliseconds
PLAN_RUNS = 40  # runs of the lockstep batch deciding together
PLAN_TARGET_MS = 1000.0  # budget for one planning decision of the whole batch, milliseconds


def decide(
    config: FitConfig, X: np.ndarray, y: np.ndarray, Xc: np.ndarray, init: Hyperparameters | None
) -> tuple[int, float, float]:
    """One decision; returns the chosen candidate index, the fit's loss and seconds taken."""
    start = time.perf_counter()
    fit = GPLearner(config).fit(X, y, init=init if config.warm_start else None)
    choice = int(np.argmax(fit.predict(Xc).var[0]))
    return choice, float(fit.final_loss[0]), time.perf_counter() - start


def median_ms(config: FitConfig, X, y, Xc, init, repeats: int) -> tuple[float, int, float]:
    runs = [decide(config, X, y, Xc, init) for _ in range(repeats + 1)][1:]  # first is warm-up
    return float(np.median([r[2] for r in runs]) * 1e3), runs[0][0], runs[0][1]


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--quick", action="store_true", help="few repeats: a smoke run in seconds")
    parser.add_argument("--device", default="cpu", help="torch device, e.g. cpu or cuda")
    parser.add_argument(
        "--threads", type=int, default=None, help="torch CPU threads (default: torch's)"
    )
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.threads is not None:
        configure_threads(args.threads)
    fast = dataclasses.replace(FAST, device=args.device)
    paper = dataclasses.replace(PAPER, device=args.device)
    paper_on_fast = dataclasses.replace(paper, backend="fast")
    repeats_fast, repeats_paper = (3, 1) if args.quick else (30, 7)

    print(machine_info(args.device))
    X, y, Xc = townsend_batch(np.random.default_rng(args.seed), 1, N_SAMPLES, side=GRID_SIDE)
    print(f"\none decision: n={N_SAMPLES}, m={Xc.shape[1]} candidates, B=1")
    previous = GPLearner(paper_on_fast).fit(X[:, :-1], y[:, :-1]).hyperparameters

    ms_fast, choice_fast, loss_fast = median_ms(fast, X, y, Xc, previous, repeats_fast)
    ms_ref, choice_ref, loss_ref = median_ms(paper_on_fast, X, y, Xc, None, repeats_paper)
    ms_paper, choice_paper, loss_paper = median_ms(paper, X, y, Xc, None, repeats_paper)

    print("\nmedian decision latency (fit + predict + argmax):")
    print(f"  FAST preset            {ms_fast:8.1f} ms   {fast}")
    print(f"  paper schedule, fast   {ms_ref:8.1f} ms   "
          f"({ms_paper / ms_ref:.1f}x faster than paper)")
    print(f"  paper preset           {ms_paper:8.1f} ms   "
          f"({ms_paper / ms_fast:.1f}x slower than FAST)")
    print(f"  target: FAST < {TARGET_MS:.0f} ms -> {'PASS' if ms_fast < TARGET_MS else 'FAIL'}")
    print("\nfit quality on this data (loss = -MLL / n, lower is better):")
    print(f"  paper {loss_paper:+.4f}   paper schedule on fast {loss_ref:+.4f}   "
          f"FAST {loss_fast:+.4f}")
    print(f"  chosen candidate: paper {choice_paper}, paper schedule on fast {choice_ref}, "
          f"FAST {choice_fast}")
    plan_report(args.seed, repeats=1 if args.quick else 5)
    return 0


class _BenchRun:
    """The loop state `costal.planning.plan_runs` reads (`costal.planning.context.RunState`)."""

    def __init__(self, k: int, policy: object, cost_model: object, samples: np.ndarray, hyper: Hyperparameters,
                 size: int) -> None:
        self.k, self.policy, self.cost_model, self.hyper = k, policy, cost_model, hyper
        self.samples = [int(i) for i in samples]
        self.sampled = np.zeros(size, dtype=bool)
        self.sampled[self.samples] = True
        self.blocked = np.zeros(size, dtype=bool)
        self.position = None


def plan_report(seed: int, repeats: int) -> None:
    """Median latency of one planning decision for `PLAN_RUNS` runs at n = `N_SAMPLES`."""
    from bench_fit import grid, townsend

    from costal.costs import EuclideanCost
    from costal.planning import plan_runs
    from costal.policies import make_policy

    rng = np.random.default_rng(seed + 1)
    G = grid(GRID_SIDE)
    samples = np.stack([rng.choice(len(G), N_SAMPLES, replace=False) for _ in range(PLAN_RUNS)])
    X = G[samples]
    hyper = GPLearner(FAST).fit(X, townsend(X, rng)).hyperparameters
    cost = EuclideanCost(_GridSurface(dx=float(np.diff(np.unique(G[:, 0]))[0])))
    print(f"\nplanning decision: {PLAN_RUNS} runs in lockstep, n={N_SAMPLES}, N={len(G)} grid points, "
          "Euclidean cost, fitted hyperparameters (fit not timed)")
    for spec in ("lookahead:3", "lookahead:5", "variance-reduction", "tour:6"):
        policy = make_policy(spec)
        runs = [_BenchRun(b, policy, cost, samples[b], hyper.take([b]), len(G)) for b in range(PLAN_RUNS)]
        for run in runs:
            run.position = G[run.samples[-1]]
        times = []
        for _ in range(repeats + 1):  # first is warm-up
            start = time.perf_counter()
            chosen = plan_runs(G, runs)
            times.append(time.perf_counter() - start)
        assert len(chosen) == PLAN_RUNS and all(not runs[k].sampled[i] for k, i in chosen.items())
        ms = float(np.median(times[1:])) * 1e3
        verdict = f"target < {PLAN_TARGET_MS:.0f} ms -> {'PASS' if ms < PLAN_TARGET_MS else 'FAIL'}"
        print(f"  {spec:20s} {ms:8.1f} ms   {verdict if spec.startswith('lookahead') else ''}")


class _GridSurface:
    """The one attribute `EuclideanCost` reads of a surface."""

    def __init__(self, dx: float) -> None:
        self.dx = dx


if __name__ == "__main__":
    raise SystemExit(main())
