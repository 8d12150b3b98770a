import numpy as np
import pytest

from costal.metrics import (
    is_converged,
    legacy_step_lengths,
    paper_convergence,
    rmse,
    run_metrics,
    settling_index,
    step_lengths,
)


def test_three_four_five_step_is_five_and_legacy_twenty_five():
    xy = np.array([[0.0, 0.0], [3.0, 4.0]])
    assert step_lengths(xy) == pytest.approx([5.0])
    assert legacy_step_lengths(xy) == pytest.approx([25.0])


def test_rmse_with_mask():
    pred = np.array([1.0, 2.0, 3.0])
    target = np.array([1.0, 2.0, 6.0])
    assert rmse(pred, target) == pytest.approx(np.sqrt(3.0))
    assert rmse(pred, target, np.array([True, True, False])) == 0.0
    assert np.isnan(rmse(pred, target, np.zeros(3, dtype=bool)))


def test_paper_convergence_band_and_argmin():
    trace = np.array([1.0, 0.6, 0.3, 0.12, 0.1, 0.1])
    conv = paper_convergence(trace)
    assert conv.e_0 == 1.0 and conv.e_f == 0.1
    assert conv.e_c == pytest.approx(0.1 + 0.02 * 0.9)  # Eq. 9-10
    assert conv.index == 3  # |0.12 - 0.118| is the smallest


def test_settling_rule_needs_ten_points_below_band():
    assert settling_index(np.linspace(1.0, 0.0, 8)) is None
    trace = np.concatenate([np.linspace(1.0, 0.1, 10), np.full(15, 0.1)])
    # below 1 - 0.95 * 0.9 = 0.145: index 9 onwards; the tail from 9 is flat
    assert settling_index(trace) == 9


def test_run_metrics_on_hand_made_trace():
    trace = np.array([1.0, 0.5, 0.2, 0.1])
    planar = np.array([0.3, 0.1, 0.2, 0.4])
    legacy = planar**2
    metrics = run_metrics(
        trace, planar_steps=planar, legacy_steps=legacy, path_m=planar * 10, energy_J=planar * 100,
        width=2.0, normalising_range=2.0, i_max=3, energy_scale_J=200.0,
    )
    e_c = 0.1 + 0.02 * 0.9
    assert metrics.e_c == pytest.approx(e_c)
    assert metrics.i_c_index == 3
    assert metrics.i_c == pytest.approx(1.0)
    assert metrics.e_n == pytest.approx(e_c / 2.0)
    assert metrics.d_c == pytest.approx(1.0 / 2.0)
    assert metrics.d_c_legacy == pytest.approx(np.sum(legacy) / 2.0)
    assert metrics.e_dc == pytest.approx(metrics.e_n * metrics.d_c)
    assert metrics.e_ic == pytest.approx(metrics.e_n * metrics.i_c)
    assert metrics.path_c_m == pytest.approx(10.0)
    assert metrics.energy_c_J == pytest.approx(100.0)
    assert metrics.e_energy == pytest.approx(metrics.e_n * 100.0 / 200.0)
    # Still falling at the last iteration: Eq. 12 lands on the end of the budget.
    assert metrics.converged is False


def _metrics(trace, settling=False):
    trace = np.asarray(trace, dtype=float)
    ones = np.ones_like(trace)
    return run_metrics(trace, planar_steps=ones, legacy_steps=ones, path_m=ones, energy_J=ones, width=1.0,
                       normalising_range=1.0, i_max=trace.size - 1, settling=settling)


def test_a_trace_that_settles_before_the_budget_ends_converged():
    metrics = _metrics([1.0, 0.4, 0.11, 0.1, 0.1, 0.1])
    # e_c = 0.1 + 0.02 * 0.9 = 0.118: index 2 is nearest, well before the end.
    assert metrics.i_c_index == 2
    assert metrics.converged is True


def test_convergence_index_at_the_end_of_the_budget_is_not_convergence():
    metrics = _metrics([1.0, 0.9, 0.8, 0.7, 0.6, 0.5])
    assert metrics.i_c_index == 5
    assert metrics.converged is False
    # The metrics are still those of the index Eq. 12 gives.
    assert metrics.i_c == pytest.approx(1.0)
    assert metrics.d_c == pytest.approx(6.0)


def test_final_error_not_below_initial_error_is_not_convergence():
    # Eq. 12 picks index 1 (e_c = e_f = 1.0 when e_0 == e_f), but nothing was learned.
    metrics = _metrics([1.0, 1.0, 1.3, 1.1, 1.0])
    assert metrics.i_c_index == 0
    assert metrics.converged is False
    assert _metrics([1.0, 2.0, 1.5, 1.2, 1.2]).converged is False


def test_is_converged_rules():
    assert is_converged(index=3, last_index=10, e_0=1.0, e_f=0.5)
    assert not is_converged(index=10, last_index=10, e_0=1.0, e_f=0.5)
    assert not is_converged(index=3, last_index=10, e_0=0.5, e_f=0.5)
    assert not is_converged(index=None, last_index=10, e_0=1.0, e_f=0.5)


def test_settling_rule_without_settling_is_not_convergence():
    assert _metrics([1.0, 0.9, 0.8, 0.7, 0.6, 0.5], settling=True).converged is False


def test_run_metrics_rejects_mismatched_cost_arrays():
    with pytest.raises(ValueError, match="planar_steps must have the trace's shape"):
        run_metrics(np.ones(3), planar_steps=np.ones(2), legacy_steps=np.ones(3), path_m=np.ones(3),
                    energy_J=np.ones(3), width=1.0, normalising_range=1.0, i_max=2)
