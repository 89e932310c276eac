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

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._inlets import Inlet, Release, Samples, Sine, SmoothedRelease, SmoothedStep, Step
from ._model import Model
from ._system import DiagonalSystem, assemble_outputs
from ._validate import check_range, check_time_grid

__all__ = ["METHODS", "Response", "inlet_values", "prepare_points", "pressure", "response"]

METHODS = ("closed", "lti", "ode", "pde", "fd")


class Response(eqx.Module):
    """A time response at points X.

    Attributes:
        T: times, shape ``(n_T,)`` (beam time ``Ωt``).
        X: beam points, shape ``(P,)``.
        deflection: ``D(X, T) = d/h``, shape ``(n_T, P)``.
        elastic: ``D_e``, shape ``(n_T, P)``.
        quasi_static: ``D_p``, shape ``(n_T, P)``.
        pressure: ``P(X, T) = p/E`` at the beam points, shape ``(n_T, P)``.
        method: the method that produced it.
    """

    T: jax.Array
    X: jax.Array
    deflection: jax.Array
    elastic: jax.Array
    quasi_static: jax.Array
    pressure: jax.Array
    method: str = eqx.field(static=True, default="closed")

    @property
    def tip(self) -> jax.Array:
        """``D`` at the last output point (the tip for the default ``X = 1``), shape ``(n_T,)``."""
        return self.deflection[:, -1]


def inlet_values(inlet: Inlet, T):
    """``P_in`` at T with the rest convention: ``initial_level`` at ``T ≤ 0``."""
    T = jnp.asarray(T)
    return jnp.where(T > 0, inlet(jnp.where(T > 0, T, 1.0)), inlet.initial_level)


def prepare_points(X):
    """Check output points X (scalar or 1-D, in [0, 1]); return a 1-D float array."""
    array = np.asarray(X, dtype=float)
    if array.ndim == 0:
        array = array[None]
    if array.ndim != 1 or array.size == 0:
        raise ValueError(f"X must be a scalar or a non-empty 1-D array, got shape {array.shape}")
    check_range("X", array, 0.0, 1.0, shape=None)
    return jnp.asarray(array, dtype=jnp.result_type(float))


def _check_model_inlet(model, inlet):
    if not isinstance(model, Model):
        raise TypeError(f"model must be an efn_jax.Model, got {type(model).__name__}")
    if not isinstance(inlet, Inlet):
        raise TypeError(f"inlet must be an efn_jax inlet (Step, Sine, ...), got {inlet!r}")


def response(model: Model, inlet: Inlet, T, X=1.0, method: str = "closed", **options) -> Response:
    """Time response of the actuator to an inlet pressure.

    Solves the coupled beam–channel problem (module docstring of :mod:`efn_jax._model`) from
    rest and returns ``D(X, T)``, ``D_e``, ``D_p`` and ``P(X, T)``.

    Args:
        model: the :class:`Model` (τ, ζ, K, layout, mode counts).
        inlet: the inlet pressure ``P_in(T)`` (``Step``, ``SmoothedStep``, ``Release``, ``Sine``,
            ``Bump``, ``Samples``).
        T: output times ``(n_T,)``, non-negative and non-decreasing (beam time ``Ωt``).
        X: output points in ``[0, 1]``, scalar or ``(P,)``; default the tip.
        method: ``"closed"``, ``"lti"``, ``"ode"``, ``"pde"`` or ``"fd"`` (table above).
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
    if method not in METHODS:
        raise ValueError(f"method must be one of {METHODS}, got {method!r}")
    T_np = check_time_grid("T", T)
    X = prepare_points(X)
    T = jnp.asarray(T_np, dtype=jnp.result_type(float))
    if method == "closed":
        if inlet.exponential_terms() is None:
            raise ValueError(
                f"method='closed' needs an inlet that is a sum of exponentials (Step, "
                f"SmoothedStep, Sine, Release); got {type(inlet).__name__}: use method='lti' "
                "or method='ode'"
            )
        if options:
            raise TypeError(f"method='closed' takes no options, got {sorted(options)}")
        return _closed(model, inlet, T, X)
    if method == "lti":
        grid, keep = _hold_grid(inlet, T_np, options.pop("max_step", None))
        if options:
            raise TypeError(f"method='lti' got unknown options {sorted(options)}")
        return _lti(model, inlet, jnp.asarray(grid, T.dtype), jnp.asarray(keep), T, X)
    if method == "ode":
        from ._ode import ode_response

        return ode_response(model, inlet, T, X, **options)
    if method == "pde":
        from ._ode import pde_response

        return pde_response(model, inlet, T, X, **options)
    from ._fd import fd_response

    return fd_response(model, inlet, T, X, **options)


@eqx.filter_jit
def _closed(model, inlet, T, X):
    system = DiagonalSystem.from_model(model)
    a, b = system.closed(inlet.exponential_terms(), inlet.initial_level, T)
    u = inlet_values(inlet, T)
    outputs = assemble_outputs(system, model.output_operators(X), a, b, u)
    return Response(T, X, *outputs, method="closed")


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


@eqx.filter_jit
def _lti(model, inlet, grid, keep, T, X):
    system = DiagonalSystem.from_model(model)
    # At a doubled point the first copy holds the left limit (the rest level at T = 0, zero
    # before a late first sample), the second the value the inlet jumps to.
    left_copy = jnp.concatenate([grid[1:] == grid[:-1], jnp.zeros(1, bool)])
    left_value = jnp.where(grid == 0, inlet.initial_level, 0.0)
    u_grid = jnp.where(left_copy, left_value, inlet(grid))
    a, b = system.hold(grid, u_grid)
    a, b = a[keep], b[keep]
    u = inlet_values(inlet, T)
    outputs = assemble_outputs(system, model.output_operators(X), a, b, u)
    return Response(T, X, *outputs, method="lti")


def pressure(model: Model, inlet: Inlet, T, X=1.0) -> jax.Array:
    """Pressure ``P(X, T) = p/E`` along the beam, from the exact field where one is known.

    For ``Step``, ``Release``, ``SmoothedStep``, ``SmoothedRelease`` and ``Sine`` (zero phase) the field is the
    method-of-images / modal series of :mod:`efn_jax._pressure`, switched by time so that it is
    accurate to ~1e-8 absolute for ``T/τ`` from 1e-8 to 1e3; other inlets use the M-mode
    series propagated exactly (``method="lti"``).

    Args:
        model: the :class:`Model` (τ and the channel coordinate ``X_f(X)``).
        inlet: the inlet.
        T: times ``(n_T,)``, ``≥ 0``, non-decreasing.
        X: beam points, scalar or ``(P,)``.

    Returns:
        Array ``(n_T, P)``.

    Example:
        >>> import jax.numpy as jnp, efn_jax
        >>> model = efn_jax.Model(tau=1.0, zeta=0.1)
        >>> efn_jax.pressure(model, efn_jax.Step(1.0), jnp.array([0.0, 1e3]), X=0.5).shape
        (2, 1)
    """
    _check_model_inlet(model, inlet)
    T = jnp.asarray(check_time_grid("T", T), dtype=jnp.result_type(float))
    X = prepare_points(X)
    exact = isinstance(inlet, Step | Release | SmoothedStep | SmoothedRelease) or (
        isinstance(inlet, Sine) and float(inlet.phase) == 0.0
    )
    if not exact:
        return response(model, inlet, T, X, method="lti").pressure
    return _exact_pressure(model, inlet, T, X)


@eqx.filter_jit
def _exact_pressure(model, inlet, T, X):
    from . import _pressure as fields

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
