"""Optimizer pieces shared by both backends: Adam on packed parameters and the early stop."""

from __future__ import annotations

import torch

_BETA1 = 0.9  # torch.optim.Adam default, as in the paper's training loop
_BETA2 = 0.999  # torch.optim.Adam default
_EPS = 1e-8  # torch.optim.Adam default


class PackedAdam:
    """`torch.optim.Adam` (defaults, no weight decay) on one `(B, p)` tensor, per-row masked.

    The arithmetic follows torch's single-tensor Adam operation for operation, so the fast
    backend's trajectory matches the gpytorch backend's up to the rounding of the gradients.
    Rows outside `active` keep their values; a frozen row never resumes, so its moment
    estimates need no care.

    Args:
        like: `(B, p)` tensor whose shape, dtype and device the moments take.
        lr: step size.
    """

    def __init__(self, like: torch.Tensor, *, lr: float) -> None:
        self._lr = lr
        self._step = 0
        self._exp_avg = torch.zeros_like(like)
        self._exp_avg_sq = torch.zeros_like(like)

    def step(self, theta: torch.Tensor, grad: torch.Tensor, active: torch.Tensor) -> torch.Tensor:
        """One Adam step.

        Args:
            theta: `(B, p)` parameters.
            grad: `(B, p)` gradient of the loss at `theta`.
            active: `(B,)` bool, rows to update.

        Returns:
            `(B, p)` updated parameters (a new tensor).
        """
        self._step += 1
        self._exp_avg.lerp_(grad, 1 - _BETA1)
        self._exp_avg_sq.mul_(_BETA2).addcmul_(grad, grad, value=1 - _BETA2)
        step_size = self._lr / (1 - _BETA1**self._step)
        bias_correction2_sqrt = (1 - _BETA2**self._step) ** 0.5
        denom = (self._exp_avg_sq.sqrt() / bias_correction2_sqrt).add_(_EPS)
        moved = torch.addcdiv(theta, self._exp_avg, denom, value=-step_size)
        return torch.where(active[:, None], moved, theta)


def settled(previous: torch.Tensor, current: torch.Tensor, tolerance: float) -> torch.Tensor:
    """`(B,)` bool: relative loss change at or below `tolerance`.

    The change is scaled by `max(|previous|, |current|, 1)`, as scipy's L-BFGS-B `ftol` test
    does, so a loss that crosses zero (the per-point negative log likelihood often does) never
    divides by a vanishing number.
    """
    scale = torch.maximum(torch.maximum(previous.abs(), current.abs()), torch.ones_like(current))
    return (current - previous).abs() <= tolerance * scale
