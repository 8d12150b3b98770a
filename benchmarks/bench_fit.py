"""Benchmark: fitting 80 replications one by one (the paper) vs. batched, gpytorch vs. fast.

B data sets of n points on the 21 x 21 grid over [-2.5, 2.5]^2, Townsend-like targets
y = -cos^2((x1 - 0.1) x2) - x1 sin(3 x1 + x2) + 0.14 U(0, 1), fitted with the paper's schedule
(Adam, lr 0.1, 100 iterations from gpytorch's defaults, float32) three ways, timed side by side
in one process:

1. sequential gpytorch: B separate B=1 fits, as the paper's scripts ran replications;
2. batched gpytorch: one `PaperExactGP` with batch_shape [B];
3. batched fast: the same model and schedule on the plain-torch backend;

plus the FAST preset, warm-started from a fit on the first n - 1 points (one AL step). Then it
checks, in float64, that the three paper-schedule fits give predictions equal within 1e-6 and
identical argmax-variance choices.

Usage:
    python benchmarks/bench_fit.py [--quick] [--device cpu|cuda] [--threads N]
"""

from __future__ import annotations

import argparse
import dataclasses
import os
import platform
import sys
import time
from collections.abc import Callable
from pathlib import Path

import numpy as np
import torch

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))

from models import (  # noqa: E402
    FAST,
    PAPER,
    FitConfig,
    FittedGP,
    GPLearner,
    configure_threads,
    fit_sequential,
)

GRID_SIDE = 21  # points per axis of the candidate grid
HALF_WIDTH = 2.5  # domain half-width, native units
NOISE = 0.14  # amplitude of the uniform observation noise, output units
TOLERANCE = 1e-6  # float64 agreement required between the three fits, output units
TARGET_SPEEDUP = 8.0  # batched vs. sequential, the goal this benchmark checks


def grid(side: int) -> np.ndarray:
    """`(side**2, 2)` regular grid on `[-2.5, 2.5]^2`."""
    axis = np.linspace(-HALF_WIDTH, HALF_WIDTH, side)
    return np.stack(np.meshgrid(axis, axis, indexing="ij"), axis=-1).reshape(-1, 2)


def townsend(X: np.ndarray, rng: np.random.Generator) -> np.ndarray:
    """Townsend-like surface at `(..., 2)` points plus `0.14 U(0, 1)` noise."""
    x1, x2 = X[..., 0], X[..., 1]
    clean = -np.cos((x1 - 0.1) * x2) ** 2 - x1 * np.sin(3 * x1 + x2)
    return clean + NOISE * rng.uniform(size=clean.shape)


def townsend_batch(
    rng: np.random.Generator, B: int, n: int, side: int = GRID_SIDE
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """`B` data sets of `n` distinct grid points: `(B, n, 2)` inputs, `(B, n)` targets, and the
    `(B, side**2, 2)` candidate grid."""
    G = grid(side)
    X = np.stack([G[rng.choice(len(G), n, replace=False)] for _ in range(B)])
    return X, townsend(X, rng), np.broadcast_to(G, (B, len(G), 2))


def machine_info(device: str) -> str:
    """One block of text describing where the numbers were measured."""
    lines = [
        f"python {platform.python_version()}  torch {torch.__version__}  "
        f"gpytorch {__import__('gpytorch').__version__}  numpy {np.__version__}",
        f"cpu: {platform.processor() or platform.machine()}  cores visible: {os.cpu_count()}  "
        f"torch threads: {torch.get_num_threads()}  mkl: {torch.backends.mkl.is_available()}",
    ]
    if device.startswith("cuda"):
        lines.append(f"device: {device} ({torch.cuda.get_device_name(torch.device(device))})")
    else:
        lines.append(f"device: {device}")
    return "\n".join(lines)


def timed(fn: Callable[[], FittedGP]) -> tuple[FittedGP, float]:
    """Run `fn`, returning its result and wall-clock seconds."""
    start = time.perf_counter()
    out = fn()
    return out, time.perf_counter() - start


def verify_float64(X: np.ndarray, y: np.ndarray, Xc: np.ndarray, config: FitConfig) -> bool:
    """Sequential gpytorch, batched gpytorch and batched fast agree in float64."""
    config64 = dataclasses.replace(config, dtype="float64")
    fits = {
        "sequential gpytorch": fit_sequential(X, y, config=config64),
        "batched gpytorch": GPLearner(config64).fit(X, y),
        "batched fast": GPLearner(dataclasses.replace(config64, backend="fast")).fit(X, y),
    }
    preds = {name: fit.predict(Xc) for name, fit in fits.items()}
    ref = preds["sequential gpytorch"]
    ok = True
    print(f"\nfloat64 agreement with sequential gpytorch (B={X.shape[0]}, m={Xc.shape[1]}):")
    for name, pred in preds.items():
        if name == "sequential gpytorch":
            continue
        d_mean = float(np.max(np.abs(pred.mean - ref.mean)))
        d_var = float(np.max(np.abs(pred.var - ref.var)))
        same_argmax = bool(np.array_equal(pred.var.argmax(1), ref.var.argmax(1)))
        passed = d_mean <= TOLERANCE and d_var <= TOLERANCE and same_argmax
        ok = ok and passed
        print(f"  {name:20s} max|d mean| {d_mean:.2e}  max|d var| {d_var:.2e}  "
              f"same argmax: {same_argmax}  -> {'PASS' if passed else 'FAIL'}")
    return ok


def main(argv: list[str] | None = None) -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument(
        "--quick", action="store_true", help="B=4, 10 iterations: a smoke run in seconds"
    )
    parser.add_argument("--device", default="cpu", help="torch device, e.g. cpu or cuda")
    parser.add_argument(
        "--threads", type=int, default=None, help="torch CPU threads (default: torch's)"
    )
    parser.add_argument("--B", type=int, default=None, help="data sets (default 80, quick 4)")
    parser.add_argument("--n", type=int, default=110, help="training points per data set")
    parser.add_argument("--seed", type=int, default=0)
    args = parser.parse_args(argv)
    if args.threads is not None:
        configure_threads(args.threads)
    B = args.B or (4 if args.quick else 80)
    iterations = 10 if args.quick else PAPER.iterations
    paper = dataclasses.replace(PAPER, iterations=iterations, device=args.device)
    fast_backend = dataclasses.replace(paper, backend="fast")
    fast_preset = dataclasses.replace(FAST, device=args.device)

    print(machine_info(args.device))
    X, y, Xc = townsend_batch(np.random.default_rng(args.seed), B, args.n)
    print(f"\nB={B} data sets, n={args.n} points, d=2, m={Xc.shape[1]} candidates, "
          f"{iterations} Adam iterations, float32")

    # Warm-up: one-time costs (allocator, MKL, lazy imports) are not part of any fit.
    for config in (paper, fast_backend):
        GPLearner(dataclasses.replace(config, iterations=2)).fit(X[:2], y[:2])

    seq, t_seq = timed(lambda: fit_sequential(X, y, config=paper))
    bat, t_bat = timed(lambda: GPLearner(paper).fit(X, y))
    fst, t_fst = timed(lambda: GPLearner(fast_backend).fit(X, y))
    previous = GPLearner(fast_preset).fit(X[:, :-1], y[:, :-1])
    pre, t_pre = timed(lambda: GPLearner(fast_preset).fit(X, y, init=previous.hyperparameters))

    print("\nwall-clock seconds (same process, same data):")
    print(f"  sequential gpytorch  {t_seq:8.2f} s   ({t_seq / B * 1e3:.0f} ms per fit)")
    print(f"  batched gpytorch     {t_bat:8.2f} s   speed-up vs sequential {t_seq / t_bat:5.1f}x")
    print(f"  batched fast         {t_fst:8.2f} s   speed-up vs sequential {t_seq / t_fst:5.1f}x"
          f"  (vs batched gpytorch {t_bat / t_fst:.1f}x)")
    print(f"  FAST preset (warm)   {t_pre:8.2f} s   speed-up vs sequential {t_seq / t_pre:5.1f}x"
          f"  (median {np.median(pre.iterations):.0f} iterations)")
    if args.quick:
        print(f"  target: batched >= {TARGET_SPEEDUP:.0f}x applies to the full run (B=80), "
              f"not --quick")
    else:
        print(f"  target: batched >= {TARGET_SPEEDUP:.0f}x faster than sequential -> "
              f"gpytorch {'PASS' if t_seq / t_bat >= TARGET_SPEEDUP else 'FAIL'}, "
              f"fast {'PASS' if t_seq / t_fst >= TARGET_SPEEDUP else 'FAIL'}")

    p_seq, p_bat, p_fst = seq.predict(Xc), bat.predict(Xc), fst.predict(Xc)
    print(f"\nfloat32 differences from sequential gpytorch (rounding, carried through {iterations} "
          f"Adam steps):")
    for name, p in (("batched gpytorch", p_bat), ("batched fast", p_fst)):
        agree = float(np.mean(p.var.argmax(1) == p_seq.var.argmax(1)))
        print(f"  {name:20s} max|d mean| {np.max(np.abs(p.mean - p_seq.mean)):.2e}  "
              f"argmax agreement {agree:.2f}")

    ok = verify_float64(X, y, Xc, paper)
    return 0 if ok else 1


if __name__ == "__main__":
    raise SystemExit(main())
