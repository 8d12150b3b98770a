"""Fit configuration and the named presets.

`PAPER` is the learner of Akins et al. (cost-aware active learning): hyperparameters refit from
gpytorch's default initialisation at every step, Adam with `lr=0.1` for exactly 100 iterations on
the exact marginal log likelihood, float32. `FAST` trades that from-scratch ritual for a warm
start from the previous step and 30 iterations; `benchmarks/bench_decision.py` measures what it
buys.
"""

from __future__ import annotations

import math
from dataclasses import dataclass
from typing import Literal, get_args

import torch

from models.errors import ModelInputError

Optimizer = Literal["adam", "lbfgs"]
DType = Literal["float32", "float64"]
Backend = Literal["gpytorch", "fast"]

_TORCH_DTYPES: dict[str, torch.dtype] = {"float32": torch.float32, "float64": torch.float64}
_DEVICE_TYPES = ("cpu", "cuda")


def _is_int(value: object) -> bool:
    return isinstance(value, int) and not isinstance(value, bool)


def _is_number(value: object) -> bool:
    return isinstance(value, (int, float)) and not isinstance(value, bool)


def _check_choice(name: str, value: object, options: tuple[str, ...]) -> None:
    if value not in options:
        raise ModelInputError(f"FitConfig.{name} must be one of {list(options)}, got {value!r}.")


@dataclass(frozen=True, kw_only=True)
class FitConfig:
    """How a GP's hyperparameters are fitted.

    Args:
        iterations: optimizer iterations per fit (the maximum when `tolerance` is set).
        lr: Adam step size in raw (softplus-inverse) parameter space; for L-BFGS the initial
            step length of the strong-Wolfe line search, where 1.0 is the usual choice.
        optimizer: "adam" (elementwise, so a batched fit equals independent fits) or "lbfgs"
            (one line search over the summed batch loss, so batch members are coupled).
        dtype: floating-point precision of the whole fit and prediction.
        warm_start: start from the `init` hyperparameters passed to `fit` (gpytorch defaults
            when none are passed) instead of always starting from the defaults.
        backend: "gpytorch" (the paper's `ExactGP` model) or "fast" (the same model in plain
            torch with closed-form gradients).
        device: torch device string; "cuda" works when available and is never required.
        tolerance: with Adam, stop a batch member once its relative loss change
            `|L_k - L_{k-1}| / max(|L_k|, |L_{k-1}|, 1)` falls to `tolerance` or below;
            `None` runs every iteration. With L-BFGS it is torch's `tolerance_change` on the
            summed batch loss, and torch's own stopping rules apply even when `None`.
        max_jitter_tries: how many times a failed Cholesky factorisation is retried with
            diagonal jitter growing tenfold (gpytorch's `cholesky_max_tries`) before the
            batch member counts as failed.
    """

    iterations: int = 100
    lr: float = 0.1
    optimizer: Optimizer = "adam"
    dtype: DType = "float32"
    warm_start: bool = False
    backend: Backend = "gpytorch"
    device: str = "cpu"
    tolerance: float | None = None
    max_jitter_tries: int = 3

    def __post_init__(self) -> None:
        if not (_is_int(self.iterations) and self.iterations >= 1):
            raise ModelInputError(
                f"FitConfig.iterations must be an int >= 1 (optimizer iterations per fit), "
                f"got {self.iterations!r}."
            )
        if not (_is_number(self.lr) and math.isfinite(self.lr) and self.lr > 0):
            raise ModelInputError(
                f"FitConfig.lr must be a finite number > 0 (0.1 for Adam, 1.0 for L-BFGS), "
                f"got {self.lr!r}."
            )
        _check_choice("optimizer", self.optimizer, get_args(Optimizer))
        _check_choice("dtype", self.dtype, get_args(DType))
        _check_choice("backend", self.backend, get_args(Backend))
        if not isinstance(self.warm_start, bool):
            raise ModelInputError(
                f"FitConfig.warm_start must be True or False, got {self.warm_start!r}."
            )
        self._check_device()
        if self.tolerance is not None and not (
            _is_number(self.tolerance) and math.isfinite(self.tolerance) and self.tolerance > 0
        ):
            raise ModelInputError(
                f"FitConfig.tolerance must be None (run every iteration) or a finite number > 0 "
                f"such as 1e-4, got {self.tolerance!r}."
            )
        if not (_is_int(self.max_jitter_tries) and self.max_jitter_tries >= 0):
            raise ModelInputError(
                f"FitConfig.max_jitter_tries must be an int >= 0 (0 disables jitter), "
                f"got {self.max_jitter_tries!r}."
            )

    def _check_device(self) -> None:
        try:
            device = torch.device(self.device)
        except (RuntimeError, TypeError) as exc:
            raise ModelInputError(
                f"FitConfig.device must be a torch device string such as 'cpu' or 'cuda:0', "
                f"got {self.device!r}."
            ) from exc
        if device.type not in _DEVICE_TYPES:
            raise ModelInputError(
                f"FitConfig.device must be on one of {list(_DEVICE_TYPES)}, got {self.device!r}."
            )

    @property
    def torch_dtype(self) -> torch.dtype:
        """The torch dtype named by `dtype`."""
        return _TORCH_DTYPES[self.dtype]

    def torch_device(self) -> torch.device:
        """The torch device named by `device`, checked to exist on this machine.

        Raises:
            ModelInputError: a CUDA device is named but torch sees no CUDA device.
        """
        device = torch.device(self.device)
        if device.type == "cuda" and not torch.cuda.is_available():
            raise ModelInputError(
                f"FitConfig.device is {self.device!r} but torch.cuda.is_available() is False "
                f"on this machine; use device='cpu'."
            )
        return device


PAPER = FitConfig()
"""The paper's learner: gpytorch, defaults every step, Adam lr=0.1, 100 iterations, float32."""

FAST = FitConfig(backend="fast", warm_start=True, iterations=30)
"""The paper's model and Adam schedule on the fast backend, warm-started, 30 iterations.

Chosen by measurement on Townsend active-learning runs (16 seeds, max-variance sampling from
n = 11 to 155 on the 21 x 21 grid, 2320 decisions, each compared with the paper's fit of the
same data): warm Adam with 30 iterations reached a median loss 0.002 below the paper's
100 cold iterations (p90 0.006 above), and its choice kept on average 94% of the largest
posterior variance under the paper's model (62% picked the identical point). Fewer iterations
(10, 20), a smaller lr (0.03) or an early stop (tolerance 1e-3, 1e-4) were as fast or faster
but left worse tails (down to 18-34% of the variance in the worst 5%); warm or cold L-BFGS
failed its float32 Cholesky on most late steps (line-search probes near the noise floor); cold
Adam with tolerance 1e-5 stayed closest to the paper but still ran 85 iterations. One decision
at n = 155, m = 625 takes about a quarter of the paper's time (`benchmarks/bench_decision.py`).
Without `init` (the first step) it starts from gpytorch's defaults with only 30 iterations.
"""

FAITHFUL = FitConfig(backend="fast")
"""The paper's learner exactly (defaults every step, Adam lr=0.1, 100 iterations, float32) on the
fast backend: the same model, parametrisation, loss and optimiser as `PAPER`, equal to it within
rounding (about 1e-13 in float64, 2e-4 in the float32 mean after 100 steps), without gpytorch's
per-iteration overhead. Campaigns use it to reproduce the paper at speed."""

PRESETS: dict[str, FitConfig] = {"paper": PAPER, "faithful": FAITHFUL, "fast": FAST}


def preset(name: str) -> FitConfig:
    """Look up a named preset.

    Raises:
        ModelInputError: the name is unknown; the message lists the known names.
    """
    try:
        return PRESETS[name]
    except KeyError:
        raise ModelInputError(
            f"Unknown fit preset {name!r}; choose one of {sorted(PRESETS)}."
        ) from None
