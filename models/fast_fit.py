"""Fitting for the fast backend: the paper's optimizer schedule on `models/fast_gp.py`, plus
torch's L-BFGS, and a per-member BFGS started from the Fisher information."""

from __future__ import annotations

import math
import time

import numpy as np
import torch

from models.config import FitConfig
from models.errors import ModelFitError
from models.fast_gp import FastPosterior, evaluate
from models.fitted import FittedGP
from models.hyperparameters import Hyperparameters
from models.optim import PackedAdam, settled
from models.parametrisation import (
    default_theta,
    hyperparameters_from_theta,
    theta_from_hyperparameters,
)


class _ClosureFailure(Exception):
    """Raised inside an L-BFGS closure to abandon the step; carries the failed mask."""

    def __init__(self, failed: torch.Tensor) -> None:
        super().__init__()
        self.failed = failed


def _failed_indices(mask: torch.Tensor) -> list[int]:
    return [int(i) for i in torch.nonzero(mask).flatten().tolist()]


def _adam(
    theta: torch.Tensor, X: torch.Tensor, y: torch.Tensor, config: FitConfig
) -> tuple[torch.Tensor, np.ndarray, torch.Tensor]:
    """Masked batched Adam; members stop on failure or, with a tolerance, once settled."""
    batch = X.shape[0]
    optimizer = PackedAdam(theta, lr=config.lr)
    failed = torch.zeros(batch, dtype=torch.bool, device=X.device)
    active = torch.ones(batch, dtype=torch.bool, device=X.device)
    steps = torch.zeros(batch, dtype=torch.int64, device=X.device)
    previous: torch.Tensor | None = None
    for _ in range(config.iterations):
        ev = evaluate(
            theta, X, y, max_jitter_tries=config.max_jitter_tries, with_grad=True, skip=failed
        )
        failed = failed | ev.failed
        active = active & ~failed
        if config.tolerance is not None and previous is not None:
            active = active & ~settled(previous, ev.loss, config.tolerance)
        if not bool(active.any()):
            break
        assert ev.grad is not None
        theta = optimizer.step(theta, ev.grad, active)
        steps += active
        previous = ev.loss
    return theta, steps.cpu().numpy(), failed


def _lbfgs(
    theta: torch.Tensor, X: torch.Tensor, y: torch.Tensor, config: FitConfig
) -> tuple[torch.Tensor, np.ndarray, torch.Tensor]:
    """torch's L-BFGS with strong-Wolfe line search on the summed batch loss."""
    leaf = theta.clone().requires_grad_(True)
    extra = {} if config.tolerance is None else {"tolerance_change": config.tolerance}
    optimizer = torch.optim.LBFGS(
        [leaf], lr=config.lr, max_iter=config.iterations, line_search_fn="strong_wolfe", **extra
    )

    def closure() -> torch.Tensor:
        ev = evaluate(
            leaf.detach(), X, y, max_jitter_tries=config.max_jitter_tries, with_grad=True
        )
        if bool(ev.failed.any()):
            raise _ClosureFailure(ev.failed)
        leaf.grad = ev.grad
        return ev.loss.sum()

    try:
        optimizer.step(closure)
    except _ClosureFailure as failure:
        return leaf.detach(), np.zeros(X.shape[0], dtype=np.int64), failure.failed
    n_iter = int(optimizer.state[leaf].get("n_iter", 0))
    no_failures = torch.zeros(X.shape[0], dtype=torch.bool, device=X.device)
    return leaf.detach(), np.full(X.shape[0], n_iter, dtype=np.int64), no_failures


_INITIAL_DAMPING = 1e-3  # relative diagonal damping of the Fisher information BFGS starts from
_MAX_LOG_STEP = 1.0  # largest change of log(parameter) one step may make: e-fold
_RAW_FLOOR = -20.0  # lowest raw value of a positive parameter (softplus 2.1e-9)
_ARMIJO = 1e-4  # sufficient-decrease constant of the backtracking line search
_MIN_STEP_LENGTH = 2.0**-10  # a member that needs a shorter step has converged


def _box(theta: torch.Tensor, raw_bound: float | None) -> tuple[torch.Tensor, torch.Tensor]:
    """`(1, p)` lowest and highest raw values BFGS may visit.

    No positive parameter's raw value goes below `_RAW_FLOOR`: there softplus is 2e-9, the
    smallest excess over the noise bound that float32 still tells apart from the bound, so a
    fit on the constraint returns values a warm start can start from. `raw_bound` (see
    `FitConfig`) boxes every raw value, the mean included, to `[-raw_bound, raw_bound]`.
    """
    p = theta.shape[1]
    kw = {"dtype": torch.float64, "device": theta.device}
    lower = torch.full((1, p), -math.inf, **kw)
    lower[:, 1:] = _RAW_FLOOR
    upper = torch.full((1, p), math.inf, **kw)
    if raw_bound is not None:
        lower = lower.clamp_min(-raw_bound)
        upper = upper.clamp_max(raw_bound)
    return lower, upper


def _step_bounds(theta: torch.Tensor, box: tuple[torch.Tensor, torch.Tensor]) -> tuple[torch.Tensor, torch.Tensor]:
    """`(b, p)` lower and upper bounds on one raw step, per coordinate.

    A step may change a positive parameter `softplus(raw)` by at most a factor e
    (`d log softplus / d raw = sigmoid / softplus`, so the bound grows where softplus is linear
    and a parameter running off to a flat asymptote gets there in a few steps), and the mean by
    at most `max(1, sqrt(outputscale))`; and it never leaves `box`.
    """
    full = theta.double()
    raw = full[:, 1:]
    positive = torch.nn.functional.softplus(raw)
    limit = (_MAX_LOG_STEP * positive / torch.sigmoid(raw)).clamp_min(_MAX_LOG_STEP)
    limit = torch.cat([positive[:, -2:-1].sqrt().clamp_min(1.0), limit], dim=1)
    below = torch.minimum(limit, (full - box[0]).clamp_min(0.0))
    above = torch.minimum(limit, (box[1] - full).clamp_min(0.0))
    return -below, above


def _shrink_within(direction: torch.Tensor, bounds: tuple[torch.Tensor, torch.Tensor]) -> torch.Tensor:
    """Scale each member's direction down uniformly until every component is within `bounds`
    (scaling rather than clipping keeps a descent direction a descent direction)."""
    lower, upper = bounds
    limit = torch.where(direction < 0, -lower, upper)
    ratio = (direction.abs() / limit.clamp_min(1e-300)).amax(-1, keepdim=True)
    return torch.where(ratio > 1, direction / ratio.clamp_min(1e-300), direction)


def _newton_direction(hessian: torch.Tensor, grad: torch.Tensor, blocked: torch.Tensor) -> torch.Tensor:
    """`-B_ff^-1 g_f` on the free coordinates and zero on the `blocked` ones: the blocked rows
    and columns of `B` become identity rows and the blocked gradient entries zero."""
    free = ~blocked
    pair = free[:, :, None] & free[:, None, :]
    eye = torch.eye(hessian.shape[-1], dtype=hessian.dtype, device=hessian.device)
    system = torch.where(pair, hessian, eye)
    rhs = torch.where(free, grad, torch.zeros_like(grad))
    step, info = torch.linalg.solve_ex(system, -rhs[..., None])
    step = step[..., 0]
    usable = (info == 0)[:, None] & torch.isfinite(step)
    return torch.where(usable, step, -rhs)


def _boxed_direction(
    hessian: torch.Tensor, grad: torch.Tensor, bounds: tuple[torch.Tensor, torch.Tensor]
) -> tuple[torch.Tensor, torch.Tensor]:
    """The quasi-Newton direction within the box, and the coordinates it holds.

    Coordinates on the box whose gradient points out of it are held first; then, as long as
    the direction on the free ones still points out of the box somewhere (the estimate's
    coupling can do that), those coordinates are held too and the direction solved again.
    """
    at_lower, at_upper = bounds[0] >= 0, bounds[1] <= 0
    blocked = (at_lower & (grad > 0)) | (at_upper & (grad < 0))
    for _ in range(grad.shape[-1]):
        direction = _newton_direction(hessian, grad, blocked)
        leaving = ((at_lower & (direction < 0)) | (at_upper & (direction > 0))) & ~blocked
        if not bool(leaving.any()):
            break
        blocked = blocked | leaving
    return _shrink_within(direction, bounds), blocked


def _bfgs(
    theta: torch.Tensor, X: torch.Tensor, y: torch.Tensor, config: FitConfig
) -> tuple[torch.Tensor, np.ndarray, torch.Tensor]:
    """BFGS per batch member, started from the Fisher information, within a box.

    Every member keeps its own Hessian estimate, step length and stopping state, so no member's
    numbers depend on another's. The first estimate is the (slightly damped) Fisher information
    at the start (one extra Fisher evaluation), which already has the loss's scaling, so a
    warm-started member typically accepts the full quasi-Newton step at once. Coordinates on
    the box whose gradient points out of it are held (an active set), and the step solves the
    estimate restricted to the free ones. A step is accepted under the Armijo condition,
    otherwise its length is halved (a proposal whose covariance cannot be factorised is a
    rejected step, not a failure). The BFGS update is skipped when the curvature `s.y` is not
    positive, which keeps the estimate positive definite; a non-descent step (rounding) resets
    it to the starting Fisher information. A member stops once the predicted decrease of its
    full step (`-g.d / 2`) or the actual change of an accepted step falls to `tolerance`
    (relative, see `settled`) or below, or once its step length falls below 2^-10.
    `iterations` counts loss evaluations per member; only members still running are evaluated.
    """
    batch, p = theta.shape
    box = _box(theta, config.raw_bound)
    theta = torch.maximum(torch.minimum(theta.double(), box[1]), box[0]).to(theta.dtype)
    kwargs = {"max_jitter_tries": config.max_jitter_tries, "with_grad": True}
    ev = evaluate(theta, X, y, with_fisher=True, **kwargs)
    assert ev.grad is not None and ev.fisher is not None
    theta, loss, grad, failed = theta.clone(), ev.loss.clone(), ev.grad.clone(), ev.failed
    fisher = ev.fisher.double()
    eye = torch.eye(p, dtype=torch.float64, device=X.device)
    initial = fisher + torch.diag_embed(_INITIAL_DAMPING * fisher.diagonal(dim1=-2, dim2=-1) + 1e-10)
    initial = torch.where(torch.isfinite(initial).all(-1, keepdim=True).all(-2, keepdim=True), initial, eye)
    hessian = initial.clone()
    length = torch.ones(batch, dtype=torch.float64, device=X.device)
    active = ~failed
    steps = torch.zeros(batch, dtype=torch.int64, device=X.device)
    for _ in range(config.iterations):
        idx = torch.nonzero(active).flatten()
        g = grad[idx].double()
        bounds = _step_bounds(theta[idx], box)
        direction, blocked = _boxed_direction(hessian[idx], g, bounds)
        slope = (g * direction).sum(-1)
        restart = ~(slope < 0) & (g.abs() * ~blocked).amax(-1).gt(0)
        if bool(restart.any()):
            hessian[idx[restart]] = initial[idx[restart]]
            fresh, _ = _boxed_direction(initial[idx], g, bounds)
            direction = torch.where(restart[:, None], fresh, direction)
            slope = (g * direction).sum(-1)
        # Predicted decrease of the full step too small to matter (or nothing free to move):
        # converged without spending an evaluation.
        scale = loss[idx].double().abs().clamp_min(1.0)
        small = ~(slope < 0)
        if config.tolerance is not None:
            small |= -0.5 * slope <= config.tolerance * scale
        active[idx[small]] = False
        keep = ~small
        idx, g, direction, slope, scale = idx[keep], g[keep], direction[keep], slope[keep], scale[keep]
        if idx.numel() == 0:
            break
        proposal = theta[idx] + (length[idx, None] * direction).to(theta.dtype)
        trial = evaluate(proposal, X[idx], y[idx], **kwargs)
        assert trial.grad is not None
        steps[idx] += 1
        bound = loss[idx].double() + _ARMIJO * length[idx] * slope
        better = ~trial.failed & (trial.loss.double() <= bound)
        done = ~better & (length[idx] / 2 < _MIN_STEP_LENGTH)
        if config.tolerance is not None:
            done |= better & settled(loss[idx], trial.loss, config.tolerance)
            # A rejected step whose halved successor promises too little decrease: converged.
            done |= ~better & (-0.25 * length[idx] * slope <= config.tolerance * scale)
        # BFGS update of the Hessian estimate for accepted members with positive curvature.
        s_vec = (proposal - theta[idx]).double()
        y_vec = trial.grad.double() - g
        curvature = (s_vec * y_vec).sum(-1)
        b_s = (hessian[idx] @ s_vec[..., None])[..., 0]
        s_b_s = (s_vec * b_s).sum(-1)
        update = better & (curvature > 1e-12 * s_vec.norm(dim=-1) * y_vec.norm(dim=-1)) & (s_b_s > 0)
        safe_c = torch.where(update, curvature, torch.ones_like(curvature))
        safe_sbs = torch.where(update, s_b_s, torch.ones_like(s_b_s))
        updated = (hessian[idx] - b_s[:, :, None] * b_s[:, None, :] / safe_sbs[:, None, None]
                   + y_vec[:, :, None] * y_vec[:, None, :] / safe_c[:, None, None])
        hessian[idx] = torch.where(update[:, None, None], updated, hessian[idx])
        kept = idx[better]
        theta[kept] = proposal[better]
        loss[kept], grad[kept] = trial.loss[better], trial.grad[better]
        length[idx] = torch.where(better, 1.0, length[idx] / 2)
        active[idx[done]] = False
    return theta, steps.cpu().numpy(), failed


_OPTIMIZERS = {"adam": _adam, "lbfgs": _lbfgs, "bfgs": _bfgs}


def fit_fast(
    X: torch.Tensor, y: torch.Tensor, *, config: FitConfig, init: Hyperparameters | None
) -> FittedGP:
    """Fit `B` independent GPs with the fast backend.

    Args:
        X: `(B, n, d)` validated training inputs, in the config's dtype and device.
        y: `(B, n)` validated training targets.
        config: the fit configuration (`backend="fast"`).
        init: starting hyperparameters, or `None` for gpytorch's defaults.

    Raises:
        ModelFitError: some members' covariance could not be factorised or their loss was not
            finite; `.failed` lists them. With Adam the healthy members finish first, so every
            failure is reported; with L-BFGS the fit stops at the first failing evaluation;
            with BFGS only a member whose starting point fails counts (a failing trial point
            is a rejected step).
    """
    start = time.perf_counter()
    batch, _, dim = X.shape
    if init is None:
        theta = default_theta(batch, dim, dtype=X.dtype, device=X.device)
    else:
        theta = theta_from_hyperparameters(init, dtype=X.dtype, device=X.device)
    theta, iterations, failed = _OPTIMIZERS[config.optimizer](theta, X, y, config)
    final = evaluate(
        theta, X, y, max_jitter_tries=config.max_jitter_tries, with_grad=False, skip=failed
    )
    failed = failed | final.failed
    if bool(failed.any()):
        raise ModelFitError(
            f"Fast-backend GP fit ({config.optimizer}, {config.dtype}) failed numerically: the "
            f"training covariance was not positive definite after {config.max_jitter_tries} "
            f"jitter tries, or the loss was not finite. Drop or retry those runs, raise "
            f"max_jitter_tries, or fit in float64.",
            failed=_failed_indices(failed),
        )
    hyperparameters = hyperparameters_from_theta(theta)
    final_loss = final.loss.cpu().numpy()
    return FittedGP(
        hyperparameters=hyperparameters,
        fit_seconds=time.perf_counter() - start,
        final_loss=final_loss,
        iterations=iterations,
        posterior=FastPosterior(X, theta, final.chol, final.alpha),
    )
