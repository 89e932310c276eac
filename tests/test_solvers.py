"""Solvers as objects (efn_jax._solvers._solver, _methods): names and options parsed once.

References: ``method="name", **options`` against the solver object it names (the same
computation, so the same numbers bit for bit); the solvers' cost estimates against the
formulas of the resource guards they replaced (efn_jax._core._resources); the refusals a
solver's ``supports`` implies; and a solver registered in a test, which must need nothing but
its class and its table entry.
"""

from typing import ClassVar

import jax
import jax.numpy as jnp
import numpy as np
import pytest

import efn_jax as ej
from efn_jax._core._resources import _evaluation, prepare_estimate
from efn_jax._solvers import _methods
from efn_jax._solvers._closed import Closed

T = np.linspace(0.0, 2.0, 11)
X = np.array([0.5, 1.0])


def _model(**kw):
    return ej.Model(tau=1e-2, zeta=0.11, n_modes=4, n_pressure_modes=8, **kw)


@pytest.mark.parametrize(
    ("name", "options", "solver"),
    [
        ("closed", {}, ej.Closed()),
        ("lti", {"max_step": 0.05}, ej.LTI(max_step=0.05)),
        ("fd", {"n_grid": 16, "courant": 0.4}, ej.FD(n_grid=16, courant=0.4)),
    ],
)
def test_a_name_with_options_is_its_solver_object(name, options, solver):
    assert _methods.as_solver(name, options) == solver
    by_name = ej.response(_model(), ej.Step(1.0), T, X, method=name, **options)
    by_object = ej.response(_model(), ej.Step(1.0), T, X, method=solver)
    assert by_name.method == by_object.method == name
    for field in ("deflection", "elastic", "quasi_static", "pressure"):
        np.testing.assert_array_equal(
            np.asarray(getattr(by_name, field)), np.asarray(getattr(by_object, field))
        )


def test_defaults_live_on_the_solver_classes():
    assert ej.ODE() == ej.ODE(solver="dopri8", rtol=1e-8, atol=1e-10, max_steps=200_000)
    assert ej.PDE().n_grid == 200 and ej.PDE().solver == "kvaerno5"
    assert (ej.FD().n_grid, ej.FD().courant, ej.FD().max_steps) == (64, 0.5, 10_000_000)
    assert ej.LTI().max_step is None and ej.Closed().options() == {}
    assert ej.METHODS == ("closed", "lti", "ode", "pde", "fd") == tuple(_methods.SOLVERS)
    assert hash(ej.ODE(rtol=1e-9)) == hash(ej.ODE(rtol=1e-9))
    assert ej.ODE.supports == ej.Supports(jit=False, vmap=True, grad=True, jvp=False)
    assert ej.Closed.supports.jit and ej.FD.supports.jvp


def test_bad_methods_and_options_are_refused_by_name():
    model = _model()
    with pytest.raises(ValueError, match=r"method must be one of \('closed', 'lti'"):
        ej.response(model, ej.Step(1.0), T, method="closd")
    with pytest.raises(TypeError, match=r"method='closed' takes no options, got \['rtol'\]"):
        ej.response(model, ej.Step(1.0), T, method="closed", rtol=1e-3)
    with pytest.raises(TypeError, match=r"method='ode' is a solver object: give its options"):
        ej.response(model, ej.Step(1.0), T, method=ej.ODE(), rtol=1e-3)
    with pytest.raises(ValueError, match="rtol must be finite and in"):
        ej.ODE(rtol=2.0)
    with pytest.raises(ValueError, match=r"solver must be one of \('kvaerno3'"):
        ej.PDE(solver="dopri8")
    with pytest.raises(ValueError, match="courant"):
        ej.FD(courant=0.6)
    with pytest.raises(ValueError, match=r"max_step must be finite and in \(0.0, inf\)"):
        ej.LTI(max_step=0.0)
    thick = _model(beam=ej.Timoshenko(3e-4, 1.05e-3))
    with pytest.raises(ValueError, match="method='fd' solves the Euler–Bernoulli beam only"):
        ej.response(thick, ej.Step(1.0), T, method=ej.FD(n_grid=16))


def test_traced_times_are_refused_by_the_solvers_that_step_on_them():
    model = _model()
    for method in ("lti", "ode", "pde", "fd"):
        assert not _methods.SOLVERS[method].supports.jit
        with pytest.raises(TypeError, match=f"method='{method}' builds its time grid"):
            jax.jit(lambda t, m=method: ej.response(model, ej.Step(1.0), t, method=m).tip)(T)


def test_costs_are_the_guards_estimates():
    model, step = _model(), ej.Step(1.0)
    n_T, P, fields, N, M = T.size, X.size, 4, 4, 8
    cost = ej.Closed().cost(model, step, T, X, fields)
    flops, mem = prepare_estimate(model, P, fields)
    f2, m2 = _evaluation(n_T, N, M, P * fields)
    assert (cost.flops, cost.memory, cost.steps) == (flops + f2, mem + m2, 0.0)
    prepared = ej.prepare(model, X)
    assert ej.Closed().cost(prepared, step, T, None, fields).flops == f2  # paid already
    lti = ej.LTI(max_step=0.01).cost(model, step, T, X, fields)
    assert lti.steps == n_T + 2.0 + np.ceil(2.0 / 0.01) + 1.0
    pde = ej.PDE(n_grid=50).cost(model, step, np.linspace(0, 20, 3), X, fields)
    omega_N = float(ej.cantilever_eigenvalues(N)[-1]) ** 2
    assert pde.steps == pytest.approx(5.0 * 20 * omega_N + 50.0, rel=1e-15)
    assert pde.flops == pytest.approx(pde.steps * (2.5 * 59.0**3 + 30.0 * 59.0**2), rel=1e-15)
    fd = ej.FD(n_grid=16).cost(model, step, T, X, fields)
    assert fd.steps == 2.0 / (0.5 / 16**2) + 1.0
    assert ej.ODE().cost(model, step, jnp.asarray(T), X, fields) is not None
    assert ej.ODE(solver="kvaerno5").cost(model, step, T, X, fields) is None  # own max_steps


class ClosedTwice(ej.Solver):
    """A solver for the test: the closed form, doubled (any linear map of it would do)."""

    name: ClassVar[str] = "closed-twice"
    supports: ClassVar[ej.Supports] = ej.Supports(jit=True, vmap=True, grad=True, jvp=True)

    def solve(self, model, inlet, T, X, fields):
        r = Closed().solve(model, inlet, T, X, fields)
        return ej.Response(r.T, r.X, 2 * r.deflection, 2 * r.elastic, 2 * r.quasi_static, 2 * r.pressure, method=self.name)  # fmt: skip

    def cost(self, model, inlet, T, X, fields):
        return Closed().cost(model, inlet, T, X, fields)


def test_a_new_solver_is_one_class_and_its_table_entry(monkeypatch):
    monkeypatch.setitem(_methods.SOLVERS, ClosedTwice.name, ClosedTwice)
    model = _model()
    twice = ej.response(model, ej.Sine(1.0, 2.0), T, X, method="closed-twice")
    once = ej.response(model, ej.Sine(1.0, 2.0), T, X)
    assert twice.method == "closed-twice"
    np.testing.assert_array_equal(np.asarray(twice.deflection), 2 * np.asarray(once.deflection))
    # and the budget reads its cost
    monkeypatch.setenv("EFN_JAX_WORK_BUDGET", "1flop")
    with pytest.raises(ej.ResourceError, match="method='closed' with N=4, M=8"):
        ej.response(model, ej.Sine(1.0, 2.0), T, X, method=ClosedTwice())


def test_the_planner_keeps_a_solver_objects_options():
    model = _model()
    p = ej.plan(model, ej.Bump(1.0, 0.3), T, method=ej.LTI(max_step=0.01), tolerance=1e-3)
    assert p.method == "lti" and p.options == {"max_step": 0.01}
    assert p.solver == ej.LTI(max_step=0.01)
    q = ej.plan(model, ej.Bump(1.0, 0.3), T, tolerance=1e-3)
    assert q.method == "lti" and q.solver == ej.LTI(max_step=0.3 / 64)
    assert ej.plan(model, nu=np.linspace(0, 10, 11)).solver is None
