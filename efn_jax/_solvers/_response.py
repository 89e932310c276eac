"""Time responses: one entry point, several methods.

``response(model, inlet, T, X, method=...)`` returns the total deflection ``D(X, T)``, its parts
``D_e`` (elastic, modal) and ``D_p`` (quasi-static, ``−K I₂[ΦP]``) and the pressure ``P(X, T)``.
A method is a solver object (:mod:`efn_jax._solvers._solver`), or its name with keyword
options, parsed once here (:func:`efn_jax._solvers._methods.as_solver`):

| method | solver | what | inlets |
| --- | --- | --- | --- |
| ``closed`` | :class:`~efn_jax.Closed` | exact modal superposition (:mod:`efn_jax._poles`) | Step, SmoothedStep, Sine, Release |
| ``lti`` | :class:`~efn_jax.LTI` | exact first-order-hold propagation on a time grid | any (exact for Samples) |
| ``ode`` | :class:`~efn_jax.ODE` | the modal ODEs integrated by diffrax | any |
| ``pde`` | :class:`~efn_jax.PDE` | pressure PDE (13) by the method of lines + beam modes, diffrax | any |
| ``fd`` | :class:`~efn_jax.FD` | the paper's appendix finite differences, stencil and BCs corrected | any |

The entry reads the solver's :attr:`~efn_jax.Solver.supports` (traced times, forward mode) to
refuse what it cannot do with one clear line, and holds its :meth:`~efn_jax.Solver.cost`
against the resource budget before anything runs.

Conventions: the actuator is at rest at ``T = 0`` in the steady state of
``inlet.initial_level`` (zero except for ``Release``); outputs at ``T = 0`` are that state, so
``D(X, 0) = 0`` for a step. For ``T > 0`` the inlet acts.
"""

from __future__ import annotations

from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
from jax.typing import ArrayLike

from .._core._inlets import Inlet, Release, Sine, SmoothedRelease, SmoothedStep, Step
from .._core._model import Model
from .._core._solution import (
    Response,
    TimeGrid,
    as_times,
    inlet_values,
    prepare_points,
    prepare_times,
)
from .._core._validate import is_concrete
from ._closed import _closed as _closed
from ._costs import AnyModel, Fields, Times
from ._lti import _hold_grid as _hold_grid
from ._lti import _lti as _lti
from ._methods import METHODS, as_solver
from ._poles import FIELDS, PreparedModel
from ._solver import Solver, concrete_times

__all__ = ["METHODS", "Response", "inlet_values", "prepare_points", "pressure", "response"]


def _check_inlet(inlet: object) -> None:
    if not isinstance(inlet, Inlet):
        raise TypeError(f"inlet must be an efn_jax inlet (Step, Sine, ...), got {inlet!r}")


def _points_for(model: AnyModel, X: ArrayLike | None) -> jax.Array:
    """Output points: X for a Model (default the tip), the prepared points for a PreparedModel."""
    if isinstance(model, PreparedModel):
        if X is not None:
            raise ValueError(
                "X cannot be given with a PreparedModel: it was prepared at fixed points "
                "(prepare it again with efn_jax.prepare(model, X))"
            )
        return model.X
    return prepare_points(1.0 if X is None else X)


def response(
    model: AnyModel,
    inlet: Inlet,
    T: Times,
    X: ArrayLike | None = None,
    method: str | Solver | type[Solver] | None = None,
    *,
    fields: Fields = FIELDS,
    **options: Any,
) -> Response:
    """Time response of the actuator to an inlet pressure.

    Solves the coupled beam–channel problem (module docstring of :mod:`efn_jax._model`) from
    rest and returns ``D(X, T)``, ``D_e``, ``D_p`` and ``P(X, T)``. The closed form and the
    first-order hold evaluate a pole–residue sum (:mod:`efn_jax._poles`): ``O(n_T·(M + 2N)·P)``
    per call after the model is prepared; pass a :class:`PreparedModel` (from
    :func:`efn_jax.prepare`) to prepare it once for many calls.

    With ``closed`` it works under ``jax.jit`` (T and X may be traced), ``jax.vmap`` (over
    models and inlets) and ``jax.grad``; what each method supports is its ``supports``
    (``ej.ODE.supports``: reverse-mode derivatives only), and the call is refused with a clear
    message otherwise. Shapes are checked when traced; values are checked when concrete, and
    by :func:`equinox.error_if` at run time otherwise. The cost is estimated and held against
    the resource budget before anything runs.

    Args:
        model: the :class:`Model` (τ, ζ, K, layout, mode counts), or a :class:`PreparedModel`.
        inlet: the inlet pressure ``P_in(T)`` (``Step``, ``SmoothedStep``, ``Release``, ``Sine``,
            ``Bump``, ``Samples``).
        T: output times ``(n_T,)``, non-negative and non-decreasing (beam time ``Ωt``), or a
            :class:`TimeGrid` (equally spaced times, recognised as such even under jit).
        X: output points in ``[0, 1]``, scalar or ``(P,)``; default the tip (with a
            PreparedModel: its prepared points, and X must not be given).
        method: a solver — :class:`~efn_jax.Closed` (default), :class:`~efn_jax.LTI`,
            :class:`~efn_jax.ODE`, :class:`~efn_jax.PDE`, :class:`~efn_jax.FD` — or its name
            ``"closed"``, ``"lti"``, ``"ode"``, ``"pde"``, ``"fd"`` (table above).
        fields: the output fields to compute (``closed`` and ``lti``), a subset of
            ``("deflection", "elastic", "quasi_static", "pressure")``; the others are ``None``.
        **options: the options of a method given by name (the solver's fields: ``lti``:
            ``max_step``; ``ode``: ``solver``, ``rtol``, ...): ``method="ode", rtol=1e-9`` is
            ``method=ej.ODE(rtol=1e-9)``.

    Returns:
        A :class:`Response`.

    Example:
        >>> import jax.numpy as jnp, efn_jax
        >>> model = efn_jax.Model(tau=1e-2, zeta=0.11, gain=1.0)
        >>> r = efn_jax.response(model, efn_jax.Step(1.0), jnp.linspace(0, 20, 5))
        >>> r.tip.shape
        (5,)
    """
    solver = as_solver(method, options, model)  # the edge: a name and options become the object
    solver.check_model(model)
    _check_inlet(inlet)
    inlet = inlet.checked()
    with jax.ensure_compile_time_eval():  # concrete points stay concrete under jax.jit
        X = _points_for(model, X)
    times = T.times() if isinstance(T, TimeGrid) else T
    if not solver.supports.jit:
        if not is_concrete(times):
            raise TypeError(
                f"method={solver.name!r} builds its time grid from the values of T, so T "
                "cannot be traced; use method='closed' under jit, or call response outside jit"
            )
        T = times = concrete_times(times)
    solver.check_budget(model, inlet, times, X, fields)  # memory and work, before running
    if solver.supports.jvp:
        return solver.solve(model, inlet, T, X, fields)
    try:
        return solver.solve(model, inlet, T, X, fields)
    except TypeError as err:
        if "forward-mode autodiff" not in str(err):
            raise
        # diffrax's checkpointed adjoint is a custom_vjp: reverse mode only (README table).
        raise TypeError(
            f"method={solver.name!r} supports reverse-mode derivatives only (jax.grad, "
            "jax.vjp), not forward mode (jax.jvp, jax.jacfwd, jax.hessian): use jax.grad, or "
            "method='closed' or 'lti', which support both"
        ) from None


def pressure(model: AnyModel, inlet: Inlet, T: Times, X: ArrayLike = 1.0) -> jax.Array:
    """Pressure ``P(X, T) = p/E`` along the beam, from the exact field where one is known.

    For ``Step``, ``Release``, ``SmoothedStep``, ``SmoothedRelease`` and ``Sine`` (zero phase) the field is the
    method-of-images / modal series of :mod:`efn_jax._pressure`, switched by time so that it is
    accurate to ~1e-8 absolute for ``T/τ`` from 1e-8 to 1e3; other inlets use the M-mode
    series propagated exactly (``method="lti"``).

    Args:
        model: the :class:`Model` (τ and the channel coordinate ``X_f(X)``).
        inlet: the inlet.
        T: times ``(n_T,)``, ``≥ 0``, non-decreasing (may be traced for the exact fields).
        X: beam points, scalar or ``(P,)`` (may be traced).

    Returns:
        Array ``(n_T, P)``.

    Example:
        >>> import jax.numpy as jnp, efn_jax
        >>> model = efn_jax.Model(tau=1.0, zeta=0.1)
        >>> efn_jax.pressure(model, efn_jax.Step(1.0), jnp.array([0.0, 1e3]), X=0.5).shape
        (2, 1)
    """
    as_solver(None, model=model).check_model(model)
    _check_inlet(inlet)
    inlet = inlet.checked()
    if isinstance(model, PreparedModel):
        model = model.model
    X = prepare_points(X)
    times = as_times(T)
    exact = isinstance(inlet, Step | Release | SmoothedStep | SmoothedRelease) or (
        isinstance(inlet, Sine) and is_concrete(inlet.phase) and float(inlet.phase) == 0.0
    )
    if not exact:
        field = response(model, inlet, times, X, method="lti", fields="pressure").pressure
        assert field is not None  # requested above
        return field
    grid, _ = prepare_times(times)
    from ._costs import check_pressure

    check_pressure(int(grid.shape[0]), int(X.shape[0]))
    return _exact_pressure(model, inlet, grid, X)


@eqx.filter_jit
def _exact_pressure(model: Model, inlet: Inlet, T: jax.Array, X: jax.Array) -> jax.Array:
    from .._core import _pressure as fields

    X_f = model.channel_coordinate(X)[None, :]
    Tc = T[:, None]
    field: jax.Array
    if isinstance(inlet, Step):
        field = inlet.amplitude * fields._step_pressure(X_f, Tc, model.tau)
    elif isinstance(inlet, Release):
        field = inlet.amplitude * fields._release_pressure(X_f, Tc, model.tau)
    elif isinstance(inlet, SmoothedStep):
        field = inlet.amplitude * fields._smoothed_step_pressure(X_f, Tc, model.tau, inlet.delta)
    elif isinstance(inlet, SmoothedRelease):
        # Linearity: held steady level minus the smoothed step that starts at T = 0.
        smoothed = fields._smoothed_step_pressure(X_f, Tc, model.tau, inlet.delta)
        field = inlet.amplitude * jnp.where(Tc > 0, 1.0 - smoothed, 1.0)
    else:
        assert isinstance(inlet, Sine)  # the exact fields only (pressure() chose them)
        field = inlet.amplitude * fields._sine_pressure(X_f, Tc, model.tau, inlet.frequency)
    return field
