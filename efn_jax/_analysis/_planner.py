"""Model selection: the cheapest model that meets a scene's accuracy target (docs/physics.md).

``plan(model, inlet, T | nu, X, tolerance)`` picks a method, names the regime, and chooses the
numbers of beam modes N and pressure modes M from a-priori estimates of the truncation error,
all relative to the scene's static scale ``S₀ = |K| max_X |I₂[Φ](X)| · max |P_in|`` (for an
FRF, per unit inlet amplitude), and the beam theory. The planner never compiles or runs a
model: every quantity is a closed form of the modal structure evaluated with numpy. By
concern:

* :mod:`efn_jax._analysis._modal_data` — the layout integrals of the modes (numpy, cached);
* :mod:`efn_jax._analysis._drives` — the modal responses to the inlet (closed forms, exact
  first-order hold);
* :mod:`efn_jax._analysis._tails` — the error model: the beam and pressure tails of every
  truncation;
* :mod:`efn_jax._analysis._plan_cost` — the cost model of every truncation;
* :mod:`efn_jax._analysis._beam_choice` — the beam theory, from the theories' spectra;
* :mod:`efn_jax._analysis._plan` — the :class:`Plan`;

and here the choice: the cheapest (N, M) whose estimate meets ``MARGIN·tolerance``, around
the caller's overrides. The cost model is deterministic, so plans are reproducible. With
``verify=True`` the plan is also checked a posteriori against ``(2N, 2M)`` (that one compiles
two models).
"""

from __future__ import annotations

import dataclasses
import math

import numpy as np

from .._core._inlets import Bump, Inlet, Step
from .._core._model import MAX_MODES, MAX_PRESSURE_MODES, Model
from .._core._modes import BeamTheory
from .._core._validate import suggest
from .._solvers._methods import METHODS
from .._solvers._solver import Solver
from ._beam_choice import beam_request, check_request, choose_beam, reference_beam
from ._drives import exponential_terms
from ._modal_data import N_MAX, modal_data
from ._plan import Plan
from ._plan_cost import cost_model, panels_for
from ._tails import Tails, scene_tails

__all__ = ["Plan", "cost_model", "panels_for", "plan"]

# Plans aim at MARGIN·tolerance: the tails are estimates, not bounds (on the test suite the
# true error is 0.3–1.2× the estimate at the chosen counts, the most for slow inlets with
# M ≤ 2, where the pressure modes' share in the beam is only approximated).
MARGIN = 0.8
REGIMES = ("inviscid", "coupled", "quasi-static")


def _regime(regime, tau, nu_max, alpha1):
    """The caller's regime (checked), else by ``τ·ν_max`` and ``τ·α₁²``."""
    if regime is not None:
        if regime not in REGIMES:
            raise ValueError(f"regime must be one of {REGIMES}, got {regime!r}")
        return regime
    if tau * nu_max < 1e-3:
        return "inviscid"
    if tau * alpha1**2 > 1e3:
        return "quasi-static"
    return "coupled"


def _method_override(method) -> tuple[str | None, dict]:
    """``(name, options)`` of the caller's method: a solver object keeps its options."""
    if method is None:
        return None, {}
    if isinstance(method, Solver):
        return method.name, method.options()
    if isinstance(method, str) and method in METHODS:
        return method, {}
    hint = suggest(method, METHODS) if isinstance(method, str) else ""
    raise ValueError(f"method must be one of {METHODS}, got {method!r}{hint}")


def _check_count(name, value, high):
    if value is None:
        return
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise TypeError(f"{name} must be an integer or None, got {value!r}")
    if not 1 <= int(value) <= high:
        raise ValueError(f"{name} must be in [1, {high}], got {int(value)}")


def _scene(inlet, T, nu, X):
    """The checked scene: ``(inlet, T, nu, X, Xe)`` (a default unit step on T ≤ 20; at most
    five points of X estimated, spread over it)."""
    X = np.atleast_1d(np.asarray(X, float))
    if X.ndim != 1 or X.size == 0 or not np.all((X >= 0) & (X <= 1)):
        raise ValueError(f"X must be points in [0, 1], got {X.tolist()!r}")
    Xe = X if X.size <= 5 else X[np.unique(np.linspace(0, X.size - 1, 5).astype(int))]
    if nu is not None:
        nu = np.atleast_1d(np.asarray(nu, float))
        if nu.ndim != 1 or nu.size == 0 or not np.all(np.isfinite(nu)):
            raise ValueError("nu must be a non-empty, finite 1-D grid")
        return inlet, None, nu, X, Xe
    T = np.linspace(0.0, 20.0, 201) if T is None else T
    inlet = Step(1.0) if inlet is None else inlet
    T = np.atleast_1d(np.asarray(T, float))
    if T.ndim != 1 or T.size == 0 or not np.all(np.isfinite(T)) or np.any(np.diff(T) < 0):
        raise ValueError("T must be a non-empty, finite, non-decreasing 1-D grid")
    return inlet, T, None, X, Xe


def _fixed(grid, value, cap=None):
    """The candidates that stand for a given count: the largest examined one not above it
    (the error does not grow with the count, so its estimate stays an upper estimate)."""
    if value is None:
        return np.ones(grid.size, bool)
    if cap is not None:
        return grid == min(int(value), cap)
    below = grid[grid <= int(value)]
    return grid == (below[-1] if below.size else grid[0])


def _select(tails: Tails, tolerance, n_modes, n_pressure_modes, P):
    """The cheapest ``(i, k)`` of ``(N_grid, M_grid)`` that meets ``MARGIN·tolerance``, else the
    most accurate: ``(N, M, i, k, estimate, note for the reason)`` (N, M the given ones when
    given)."""
    N_grid = np.arange(1, N_MAX + 1)
    M_grid = tails.M_grid
    total = tails.beam[:, None] + tails.pressure
    fixed = _fixed(N_grid, n_modes, N_MAX)[:, None] & _fixed(M_grid, n_pressure_modes)[None, :]
    ok = (total <= MARGIN * tolerance) & fixed
    if np.any(ok):
        cost = cost_model(N_grid[:, None], M_grid[None, :], max(tails.n_eval, 1), P)
        i, k = np.unravel_index(np.argmin(np.where(ok, cost, np.inf)), ok.shape)
        note = ""
    else:
        i, k = np.unravel_index(np.argmin(np.where(fixed, total, np.inf)), total.shape)
        note = " (target not reached within the examined or given counts; most accurate shown)"
    N = int(n_modes) if n_modes is not None else int(N_grid[i])
    M = int(n_pressure_modes) if n_pressure_modes is not None else int(M_grid[k])
    return N, M, int(i), int(k), float(total[i, k]), note


def plan(
    model: Model,
    inlet: Inlet | None = None,
    T=None,
    nu=None,
    X=1.0,
    tolerance: float = 1e-4,
    outputs=("deflection",),
    *,
    method: str | Solver | None = None,
    regime: str | None = None,
    n_modes: int | None = None,
    n_pressure_modes: int | None = None,
    beam: BeamTheory | str = "auto",
    rotary_inertia: float | None = None,
    shear_flexibility: float | None = None,
    verify: bool = False,
) -> Plan:
    """Choose the cheapest (method, N, M) whose estimated error meets ``tolerance``.

    No model is compiled or run (module docstring): a plan costs milliseconds.

    Args:
        model: the :class:`Model` (its τ, ζ, K, layout; its N and M are ignored).
        inlet: the inlet of a time response (default ``Step(1)`` when ``T`` is given).
        T: output times of a time response. Without ``T`` and ``nu`` the scene is a unit step
            observed on ``linspace(0, 20, 201)``.
        nu: frequencies of an FRF (takes precedence over ``T``).
        X: output points.
        tolerance: target for ``max |D − D_∞|`` relative to the static scale S₀ (the plan's
            estimate meets ``MARGIN·tolerance``).
        outputs: requested outputs (``"deflection"``, ``"tip"``, ``"pressure"``): only the
            deflection is estimated; ``"pressure"`` only asks for at least the same M.
        method: override of the method (one of :data:`efn_jax.METHODS`, or a solver object,
            whose options the plan keeps); the rest is chosen around the overrides.
        regime: override of the regime (``"inviscid"``, ``"coupled"`` or ``"quasi-static"``).
        n_modes: override of N.
        n_pressure_modes: override of M (with ``n_modes`` also given, the plan is the
            estimate of that model).
        beam: ``"auto"`` (default), a beam theory (:class:`~efn_jax.BeamTheory`) or its name
            (``"euler-bernoulli"``, ``"timoshenko"``; :mod:`efn_jax._analysis._beam_choice`).
            ``"auto"`` chooses Timoshenko when the estimated error of an Euler–Bernoulli
            model of the real beam (:func:`efn_jax.beam_theory_error_estimate` of the model
            with the planned N, over the horizon ``T[-1]`` — or, for an FRF, the band —
            counting the modes with ``ω_n ≤ ν_max``) exceeds ``tolerance``; otherwise
            Euler–Bernoulli, the cheaper basis. Without ``r²``, ``s²`` (below, or a Timoshenko
            ``model``) there is nothing to estimate and ``"auto"`` keeps Euler–Bernoulli.
        rotary_inertia: ``r²`` of the real beam, in ``[0, 1]``
            (:meth:`Actuator.beam_parameters`); default the model's own when it is a
            Timoshenko model.
        shear_flexibility: ``s²`` of the real beam, in ``[0, 1]``; default as for
            ``rotary_inertia``.
        verify: compare the chosen model with ``(2N, 2M)`` (compiles two models).

    Returns:
        A :class:`Plan`.

    Example:
        >>> import numpy as np, efn_jax
        >>> model = efn_jax.Model(tau=1e-2, zeta=0.11)
        >>> p = efn_jax.plan(model, efn_jax.Step(1.0), np.linspace(0, 20, 41), tolerance=1e-3)
        >>> p.estimated_error <= 1e-3
        True
    """
    _check_arguments(model, inlet, tolerance, n_modes, n_pressure_modes)
    request, (method, method_options) = beam_request(beam), _method_override(method)
    reference = reference_beam(model, rotary_inertia, shear_flexibility)
    check_request(request, reference)
    inlet, T, nu, X, Xe = _scene(inlet, T, nu, X)
    tau, zeta, K = float(model.tau), float(model.zeta), float(model.gain)
    data = modal_data(model.layout, float(model.length_ratio), Xe)
    terms = None if nu is not None else exponential_terms(inlet)
    tails = scene_tails(data, tau, zeta, K, inlet, terms, T, nu)
    alpha1 = math.sqrt(data.omega[0])
    chosen_regime = _regime(regime, tau, tails.nu_max, alpha1)
    N, M, i, k, estimate, note = _select(tails, tolerance, n_modes, n_pressure_modes, X.size)
    horizon = math.inf if nu is not None else float(T[-1])
    beam_fields = choose_beam(request, reference, data, N, K, zeta, horizon, tails, tolerance)
    chosen_method, options = _planned_method(method, method_options, nu, terms, inlet)
    cost = float(cost_model(N, M, max(tails.n_eval, 1), X.size))
    result = Plan(
        method=chosen_method,
        regime=chosen_regime,
        n_modes=N,
        n_pressure_modes=M,
        estimated_error=estimate,
        reason=f"τ={tau:.3g}, ζ={zeta:.3g}; {_content(tau, tails.nu_max, alpha1)} → "
        f"{chosen_regime}. {_tail_text(tails, i, k, N, M)}; target {tolerance:.1e}{note}. "
        f"Cost model {cost:.3g} flops.",
        options=options,
        cost=cost,
        n_panels=panels_for(M),
        beam_tail=float(tails.beam[i]),
        pressure_tail=float(tails.pressure[i, k]),
        scale=tails.scale,
        **beam_fields,
    )
    return _verify(result, model, inlet, T, nu, X, tails.scale) if verify else result


def _planned_method(method, options, nu, terms, inlet) -> tuple[str, dict]:
    """The method (the override, else ``closed`` for a sum of exponentials and ``lti``
    otherwise, ``frf`` for an FRF) and its options (a bump's hold step: 64 per width)."""
    if nu is not None:
        return method or "frf", dict(options)
    chosen = method or ("closed" if terms is not None else "lti")
    options = dict(options)
    if chosen == "lti" and isinstance(inlet, Bump) and not options.get("max_step"):
        options["max_step"] = float(inlet.width) / 64.0
    return chosen, options


def _check_arguments(model, inlet, tolerance, n_modes, n_pressure_modes) -> None:
    """The model, inlet, tolerance and mode counts given to :func:`plan`."""
    if not isinstance(model, Model):
        raise TypeError(f"model must be an efn_jax.Model, got {type(model).__name__}")
    if not (np.isfinite(tolerance) and tolerance > 0):
        raise ValueError(f"tolerance must be finite and > 0, got {tolerance!r}")
    if inlet is not None and not isinstance(inlet, Inlet):
        raise TypeError(f"inlet must be an efn_jax inlet (Step, Sine, ...), got {inlet!r}")
    _check_count("n_modes", n_modes, MAX_MODES)
    _check_count("n_pressure_modes", n_pressure_modes, MAX_PRESSURE_MODES)


def _content(tau, nu_max, alpha1) -> str:
    return (
        f"frequency content ν_max≈{nu_max:.3g} (τ·ν_max={tau * nu_max:.3g}, "
        f"τ·α₁²={tau * alpha1**2:.3g})"
    )


def _tail_text(tails: Tails, i, k, N, M) -> str:
    return (
        f"Beam tail beyond N={N}: {tails.beam[i]:.2e}; pressure tail beyond M={M}: "
        f"{tails.pressure[i, k]:.2e} (relative to S₀={tails.scale:.3g})"
    )


def _verify(result, model, inlet, T, nu, X, scale):
    from .._solvers._frf import frf
    from .._solvers._response import response

    small = result.apply(model)
    big = dataclasses.replace(
        result,
        n_modes=2 * result.n_modes,
        n_pressure_modes=2 * result.n_pressure_modes,
        n_panels=panels_for(2 * result.n_pressure_modes),
    ).apply(model)
    if nu is not None:
        a, b = frf(small, nu, X).deflection, frf(big, nu, X).deflection
    else:
        a = response(small, inlet, T, X, method=result.method, **result.options).deflection
        b = response(big, inlet, T, X, method=result.method, **result.options).deflection
    err = float(np.max(np.abs(np.asarray(a) - np.asarray(b)))) / scale
    return dataclasses.replace(result, verified_error=err)
