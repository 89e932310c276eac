"""Resource guards (efn_jax._core._resources, the solvers' ``cost``): estimates from static sizes, refused before running.

The references are the issue's reproductions (issue 12, "Resource guards"): each of them must
be refused in milliseconds with one line giving the estimate and the knob, while the sizes the
library and its tests use stay far below the budgets. Nothing here compiles a model; the
guards' callers: under ``jit`` (traced T) and with a PreparedModel the guards read shapes
only, which the jit and prepare tests of test_core.py and test_response.py exercise.
"""

import time

import numpy as np
import pytest

import efn_jax as ej
from efn_jax._core import _resources
from efn_jax._solvers import _costs, _methods

T20 = np.linspace(0.0, 20.0, 201)


def _refused(call, *texts):
    start = time.perf_counter()
    with pytest.raises(ej.ResourceError) as info:
        call()
    assert time.perf_counter() - start < 2.0  # refused up front, nothing ran
    message = str(info.value)
    assert "\n" not in message
    for text in texts:
        assert text in message, message
    return message


def test_issue_reproductions_are_refused_with_estimate_and_knob():
    big = ej.Model(tau=1e-2, zeta=0.11, n_pressure_modes=100_000)
    _refused(
        lambda: ej.response(big, ej.Step(1.0), T20),
        "would take about",
        "EFN_JAX_WORK_BUDGET",
        "lower n_pressure_modes (M=100000)",
    )
    _refused(lambda: ej.frf(big, np.linspace(0, 20, 201)), "frf with N=20, M=100000")
    model = ej.Model(tau=1e-2, zeta=0.11)
    for max_step in (1e-12, 1e-9):
        _refused(
            lambda: ej.response(model, ej.Step(1.0), T20, method="lti", max_step=max_step),
            "GB of memory",
            "EFN_JAX_MEMORY_BUDGET",
            "increase max_step",
        )
    stiff = ej.Model(tau=1e-8, zeta=0.11)  # the default N = 20, M = 200
    _refused(
        lambda: ej.response(stiff, ej.Step(1.0), T20, method="ode"),
        "too stiff for the ode solver",
        "method='closed' or 'lti'",
    )
    pde = ej.Model(tau=1e-2, zeta=0.11, n_modes=8, n_pressure_modes=32)
    _refused(
        lambda: ej.response(pde, ej.Step(1.0), T20, method="pde"),
        "method='pde' with N=8, n_grid=200 up to T = 20",
        "a smaller n_grid",
    )


def test_sizes_in_use_are_accepted():
    """The default model (N = 20, M = 200) and the sizes of the issue that are now bounded
    (1e6 output times or frequencies: chunked evaluation) pass the guards."""
    model = ej.Model(tau=1e-2, zeta=0.11)
    step = ej.Step(1.0)
    for method in ("closed", "lti", "ode", "fd"):
        _methods.check_response(model, step, T20, np.ones(3), method, {}, 4)
    _methods.check_response(model, step, np.zeros(1_000_000), np.ones(1), "closed", {}, 4)
    _costs.check_frf(model, np.zeros(1_000_000), np.ones(1), 5)
    _methods.check_response(model, step, T20, np.ones(1), "lti", {"max_step": 1e-4}, 4)
    # the slow test of the ode extremes: τ = 1e-8 with N = 5 over T = 5
    stiff = ej.Model(tau=1e-8, zeta=0.11, n_modes=5)
    _methods.check_response(stiff, step, np.linspace(0, 5, 51), np.ones(3), "ode", {}, 4)
    # the planner is bounded too (it evaluates its tails on a subset of 1024 times)
    start = time.perf_counter()
    ej.plan(model, step, np.linspace(0.0, 20.0, 1_000_000), tolerance=1e-3)
    assert time.perf_counter() - start < 20.0


def test_work_budget_is_configurable(monkeypatch):
    model = ej.Model(tau=1e-2, zeta=0.11, n_modes=20, n_pressure_modes=2000)
    step = ej.Step(1.0)
    _methods.check_response(model, step, T20, np.ones(1), "closed", {}, 4)
    monkeypatch.setenv("EFN_JAX_WORK_BUDGET", "0.01s")
    _refused(
        lambda: _methods.check_response(model, step, T20, np.ones(1), "closed", {}, 4),
        "more than the work budget of 0.01 s",
    )
    monkeypatch.setenv("EFN_JAX_WORK_BUDGET", "1e6flop")
    _refused(
        lambda: _methods.check_response(model, step, T20, np.ones(1), "closed", {}, 4),
        "flop-equivalents, more than the work budget of 1e+06",
    )
    assert _resources.work_budget() == (1e6, "flop")
    monkeypatch.setenv("EFN_JAX_WORK_BUDGET", "5min")
    assert _resources.work_budget() == (300.0, "s")
    monkeypatch.setenv("EFN_JAX_WORK_BUDGET", "fast")
    with pytest.raises(ValueError, match="EFN_JAX_WORK_BUDGET must be seconds"):
        _resources.work_budget()
    monkeypatch.setenv("EFN_JAX_MEMORY_BUDGET", "1MB")
    monkeypatch.delenv("EFN_JAX_WORK_BUDGET")
    _refused(
        lambda: _methods.check_response(model, step, T20, np.ones(1), "closed", {}, 4),
        "more than the budget of 0.001 GB (EFN_JAX_MEMORY_BUDGET)",
    )
