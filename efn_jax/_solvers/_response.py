"""Time responses: one entry point, several methods.

``response(model, inlet, T, X, method=...)`` returns the total deflection ``D(X, T)``, its parts
``D_e`` (elastic, modal) and ``D_p`` (quasi-static, ``−K I₂[ΦP]``) and the pressure ``P(X, T)``.

| method | what | inlets |
| --- | --- | --- |
| ``closed`` | exact modal superposition (:mod:`efn_jax._system`) | Step, SmoothedStep, Sine, Release |
| ``lti`` | exact first-order-hold propagation on a time grid | any (exact for Samples) |
| ``ode`` | the modal ODEs integrated by diffrax | any |
| ``pde`` | pressure PDE (13) by the method of lines + beam modes, diffrax | any |
| ``fd`` | the paper's appendix finite differences, stencil and BCs corrected | any |

Conventions: the actuator is at rest at ``T = 0`` in the steady state of
``inlet.initial_level`` (zero except for ``Release``); outputs at ``T = 0`` are that state, so
``D(X, 0) = 0`` for a step. For ``T > 0`` the inlet acts.
"""

from __future__ import annotations

import functools
import importlib

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._core._inlets import Inlet, Release, Samples, Sine, SmoothedRelease, SmoothedStep, Step
from .._core._model import Model
from .._core._resources import check_memory
from .._core._solution import (
    Response,
    TimeGrid,
    as_times,
    inlet_values,
    prepare_points,
    prepare_times,
)
from .._core._validate import check_range, check_time_grid, is_concrete
from ._costs import check_response
from ._poles import (
    FIELDS,
    PreparedModel,
    _prepare,
    build_prepared,
    check_fields,
    closed_columns,
    evaluate_hold,
    response_from_columns,
)

__all__ = ["METHODS", "Response", "inlet_values", "prepare_points", "pressure", "response"]

METHODS = ("closed", "lti", "ode", "pde", "fd")
# Solvers by name: the modal ones here, the integrators in their own modules, imported on
# first use (diffrax is not needed to evaluate a closed form).
_SOLVERS = {
    "closed": "_solve_closed",
    "lti": "_solve_lti",
    "ode": ("._ode", "ode_response"),
    "pde": ("._ode", "pde_response"),
    "fd": ("._fd", "fd_response"),
}


def _check_model_inlet(model, inlet):
    if not isinstance(model, Model | PreparedModel):
        raise TypeError(
            f"model must be an efn_jax.Model or PreparedModel, got {type(model).__name__}"
        )
    if not isinstance(inlet, Inlet):
        raise TypeError(f"inlet must be an efn_jax inlet (Step, Sine, ...), got {inlet!r}")


def _points_for(model, X):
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
    model, inlet: Inlet, T, X=None, method: str = "closed", *, fields=FIELDS, **options
) -> Response:
    """Time response of the actuator to an inlet pressure.

    Solves the coupled beam–channel problem (module docstring of :mod:`efn_jax._model`) from
    rest and returns ``D(X, T)``, ``D_e``, ``D_p`` and ``P(X, T)``. The closed form and the
    first-order hold evaluate a pole–residue sum (:mod:`efn_jax._poles`): ``O(n_T·(M + 2N)·P)``
    per call after the model is prepared; pass a :class:`PreparedModel` (from
    :func:`efn_jax.prepare`) to prepare it once for many calls.

    Works under ``jax.jit`` (T and X may be traced), ``jax.vmap`` (over models and inlets) and
    ``jax.grad``. Shapes are checked when traced; values are checked when concrete, and by
    :func:`equinox.error_if` at run time otherwise.

    Args:
        model: the :class:`Model` (τ, ζ, K, layout, mode counts), or a :class:`PreparedModel`.
        inlet: the inlet pressure ``P_in(T)`` (``Step``, ``SmoothedStep``, ``Release``, ``Sine``,
            ``Bump``, ``Samples``).
        T: output times ``(n_T,)``, non-negative and non-decreasing (beam time ``Ωt``), or a
            :class:`TimeGrid` (equally spaced times, recognised as such even under jit).
        X: output points in ``[0, 1]``, scalar or ``(P,)``; default the tip (with a
            PreparedModel: its prepared points, and X must not be given).
        method: ``"closed"``, ``"lti"``, ``"ode"``, ``"pde"`` or ``"fd"`` (table above).
        fields: the output fields to compute (``closed`` and ``lti``), a subset of
            ``("deflection", "elastic", "quasi_static", "pressure")``; the others are ``None``.
        **options: method options (``lti``: ``max_step``; ``ode``/``pde``/``fd``: see their
            modules).

    Returns:
        A :class:`Response`.

    Example:
        >>> import jax.numpy as jnp, efn_jax
        >>> model = efn_jax.Model(tau=1e-2, zeta=0.11, gain=1.0)
        >>> r = efn_jax.response(model, efn_jax.Step(1.0), jnp.linspace(0, 20, 5))
        >>> r.tip.shape
        (5,)
    """
    _check_model_inlet(model, inlet)
    inlet = inlet.checked()
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    with jax.ensure_compile_time_eval():  # concrete points stay concrete under jax.jit
        X = _points_for(model, X)
    grid, T = (T, T.times()) if isinstance(T, TimeGrid) else (None, T)
    check_response(model, inlet, T, X, method, options, fields)  # memory and work (_budget)
    solver = _SOLVERS[method]
    if isinstance(solver, str):
        fields = check_fields(fields, FIELDS)
        if method == "closed" and grid is not None:
            T = grid  # known to be equally spaced even when traced
        return globals()[solver](model, inlet, T, X, fields, **options)
    if isinstance(model, PreparedModel):
        model = model.model
    T_np = check_time_grid("T", T)
    # fd, ode and pde build their step grids from concrete times (and read X): under the
    # caller's jax.jit a jnp array made here would be a staged tracer, not a constant.
    with jax.ensure_compile_time_eval():
        T = jnp.asarray(T_np, dtype=jnp.result_type(float))
    module, name = solver
    try:
        return getattr(importlib.import_module(module, __package__), name)(
            model, inlet, T, X, **options
        )
    except TypeError as err:
        if "forward-mode autodiff" not in str(err):
            raise
        # diffrax's checkpointed adjoint is a custom_vjp: reverse mode only (README table).
        raise TypeError(
            f"method={method!r} supports reverse-mode derivatives only (jax.grad, jax.vjp), "
            "not forward mode (jax.jvp, jax.jacfwd, jax.hessian): use jax.grad, or method="
            "'closed' or 'lti', which support both"
        ) from None


def _solve_closed(model, inlet, T, X, fields, **options):
    if not inlet.is_exponential:
        raise ValueError(
            f"method='closed' needs an inlet that is a sum of exponentials (Step, "
            f"SmoothedStep, Sine, Release); got {type(inlet).__name__}: use method='lti' "
            "or method='ode'"
        )
    if options:
        raise TypeError(f"method='closed' takes no options, got {sorted(options)}")
    T, uniform = prepare_times(T)
    if isinstance(model, PreparedModel):
        _check_prepared_fields(model, fields)
        return _closed_prepared(model, inlet, T, uniform)
    # Two compiled calls, not one fused one: fused, XLA hoists the per-block quadrature of the
    # coupling out of its loops (M = 5000 then peaks at 2.8 GB instead of 0.5 GB).
    return _closed_prepared(
        _prepare(model, X, fields, model.needs_run_time_checks()), inlet, T, uniform
    )


def _check_prepared_fields(prepared, fields):
    missing = [f for f in fields if f not in prepared.fields]
    if missing:
        raise ValueError(
            f"this PreparedModel was prepared without the fields {missing}: prepare it with "
            f"fields={fields!r} or ask for fewer fields"
        )


# jax.jit rather than eqx.filter_jit: every argument is a pytree of arrays (static
# configuration lives in the treedefs), and the plain dispatch costs ~0.8 ms less per call.
@functools.partial(jax.jit, static_argnums=3)
def _closed_prepared(prepared, inlet, T, uniform):
    columns = closed_columns(prepared, inlet, T, uniform)
    return response_from_columns(prepared, T, columns, "closed")


@eqx.filter_jit
def _closed_model(model, inlet, T, X, fields, uniform):
    prepared = build_prepared(model, X, fields)
    columns = closed_columns(prepared, inlet, T, uniform)
    return response_from_columns(prepared, T, columns, "closed")


@eqx.filter_jit
def _closed(model, inlet, T, X):
    """Jit-safe closed form of every field (for callers that already checked their inputs)."""
    return _closed_model(model, inlet, T, X, FIELDS, False)


def _solve_lti(model, inlet, T, X, fields, max_step=None, **options):
    if options:
        raise TypeError(f"method='lti' got unknown options {sorted(options)}")
    if not is_concrete(T):
        raise TypeError(
            "method='lti' builds its time grid from the values of T, so T cannot be traced; "
            "use method='closed' under jit, or call response outside jit"
        )
    T_np = check_time_grid("T", T)
    prepared = model if isinstance(model, PreparedModel) else None
    base = model.model if prepared is not None else model
    grid, keep = _hold_grid(inlet, T_np, max_step)
    width = base.n_pressure_modes + 2 * base.n_modes
    outputs = 4 * X.shape[0]
    check_memory(
        f"method='lti' on {grid.size:.3g} grid points",
        8.0 * grid.size * (outputs + 4) + 16.0 * width * 64,
        "increase max_step (or pass fewer output times)",
    )
    dtype = jnp.result_type(float)
    T = jnp.asarray(T_np, dtype)
    grid, keep = jnp.asarray(grid, dtype), jnp.asarray(keep)
    if prepared is None:
        prepared = _prepare(model, X, fields, model.needs_run_time_checks())
    _check_prepared_fields(prepared, fields)
    return _lti_prepared(prepared, inlet, grid, keep, T)


def _hold_grid(inlet, T, max_step):
    """Union of output times, inlet breakpoints and (optionally) a maximum step.

    Every point where the inlet may jump (``T = 0``; the first sample of a ``Samples`` inlet)
    appears twice: a zero-length interval that carries the jump. Returns the grid and, for
    each output time, the index of its (first) copy.
    """
    end = float(T[-1])
    points = [np.asarray(T, float), np.zeros(1)]
    jumps = [0.0]
    if isinstance(inlet, Samples):
        times = np.asarray(inlet.times, float)
        points.append(times[times <= end])
        if 0.0 < times[0] <= end:
            jumps.append(float(times[0]))
    if max_step is not None:
        check_range("max_step", max_step, 0.0, np.inf, closed_low=False, closed_high=False)
        n = max(int(np.ceil(end / float(max_step))), 1)
        points.append(np.linspace(0.0, end, n + 1))
    grid = np.sort(np.concatenate([np.unique(np.concatenate(points)), jumps]))
    keep = np.searchsorted(grid, T, side="left")
    return grid, keep


def _hold_inputs(inlet, grid):
    # At a doubled point the first copy holds the left limit (the rest level at T = 0, zero
    # before a late first sample), the second the value the inlet jumps to.
    left_copy = jnp.concatenate([grid[1:] == grid[:-1], jnp.zeros(1, bool)])
    left_value = jnp.where(grid == 0, inlet.initial_level, 0.0)
    return jnp.where(left_copy, left_value, inlet(grid))


def _lti_columns(prepared, inlet, grid, keep, T):
    columns = evaluate_hold(prepared, grid, _hold_inputs(inlet, grid))[keep]
    # The output at a kept time uses the inlet value there (rest convention at T = 0).
    u_hold = _hold_inputs(inlet, grid)[keep]
    u = inlet_values(inlet, T)
    return columns + (u - u_hold)[:, None] * prepared.direct[None, :]


@eqx.filter_jit
def _lti_prepared(prepared, inlet, grid, keep, T):
    return response_from_columns(prepared, T, _lti_columns(prepared, inlet, grid, keep, T), "lti")


@eqx.filter_jit
def _lti_model(model, inlet, grid, keep, T, X, fields):
    prepared = build_prepared(model, X, fields)
    return response_from_columns(prepared, T, _lti_columns(prepared, inlet, grid, keep, T), "lti")


@eqx.filter_jit
def _lti(model, inlet, grid, keep, T, X):
    """Jit-safe first-order hold of every field (inputs already checked)."""
    return _lti_model(model, inlet, grid, keep, T, X, FIELDS)


def pressure(model, inlet: Inlet, T, X=1.0) -> jax.Array:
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
    _check_model_inlet(model, inlet)
    inlet = inlet.checked()
    if isinstance(model, PreparedModel):
        model = model.model
    X = prepare_points(X)
    T = as_times(T)
    exact = isinstance(inlet, Step | Release | SmoothedStep | SmoothedRelease) or (
        isinstance(inlet, Sine) and is_concrete(inlet.phase) and float(inlet.phase) == 0.0
    )
    if not exact:
        field = response(model, inlet, T, X, method="lti", fields="pressure").pressure
        assert field is not None  # requested above
        return field
    T, _ = prepare_times(T)
    from ._costs import check_pressure

    check_pressure(int(T.shape[0]), int(X.shape[0]))
    return _exact_pressure(model, inlet, T, X)


@eqx.filter_jit
def _exact_pressure(model, inlet, T, X):
    from .._core import _pressure as fields

    X_f = model.channel_coordinate(X)[None, :]
    Tc = T[:, None]
    if isinstance(inlet, Step):
        return inlet.amplitude * fields._step_pressure(X_f, Tc, model.tau)
    if isinstance(inlet, Release):
        return inlet.amplitude * fields._release_pressure(X_f, Tc, model.tau)
    if isinstance(inlet, SmoothedStep):
        return inlet.amplitude * fields._smoothed_step_pressure(X_f, Tc, model.tau, inlet.delta)
    if isinstance(inlet, SmoothedRelease):
        # Linearity: held steady level minus the smoothed step that starts at T = 0.
        smoothed = fields._smoothed_step_pressure(X_f, Tc, model.tau, inlet.delta)
        return inlet.amplitude * jnp.where(Tc > 0, 1.0 - smoothed, 1.0)
    return inlet.amplitude * fields._sine_pressure(X_f, Tc, model.tau, inlet.frequency)
