"""Computing what a scene asks for: its time response, pressure, FRF and snapshots.

:func:`execute` runs a built :class:`efn_jax._app._scene.Scene` with the library's solvers and
returns numpy arrays (nothing is written: :mod:`efn_jax._app._runs` hands them to
:mod:`efn_jax._io`). A ``closed`` run traces every output together and compiles one function of
the model; the truncation-error estimate is the planner's a-priori bound, so it compiles
nothing.
"""

from __future__ import annotations

import time
from typing import Any

import numpy as np

from .._core._validate import checked_inputs
from .._solvers import _frf as _frfs
from .._solvers import _response as _responses
from ._scene import Scene

__all__ = ["execute", "linearity_method"]


def _truncation_estimate(plan, frequency: bool, computed) -> dict:
    """A-priori truncation error of the run's own model (N, M), from the planner's modal tails.

    Numpy only: no second model is compiled or run (:mod:`efn_jax._planner`). ``estimate`` is
    relative to the static scale ``S₀`` (``static_scale``, units of D); ``relative_to_max_abs``
    rescales it by the largest |D| the run computed.
    """
    from .._analysis._planner import plan as plan_model

    counts = {"n_modes": plan.model.n_modes, "n_pressure_modes": plan.model.n_pressure_modes}
    accuracy = plan.tables["solver"]["accuracy"]
    if frequency:
        p = plan_model(plan.model, nu=plan.nu, X=plan.X, tolerance=accuracy, **counts)
    else:
        p = plan_model(plan.model, plan.inlet, T=plan.T, X=plan.X, tolerance=accuracy, **counts)
    largest = float(np.max(np.abs(computed))) if np.size(computed) else 0.0
    return {
        "estimate": p.estimated_error,
        "beam_tail": p.beam_tail,
        "pressure_tail": p.pressure_tail,
        "static_scale": p.scale,
        "relative_to_max_abs": p.estimated_error * p.scale / largest if largest > 0 else None,
        "target": accuracy,
        "how": "a-priori modal tails of the planner (no second model run)",
    }


def linearity_method(plan: Scene) -> str | None:
    """How the run's linearity report is made: ``"closed"`` or ``"lti"`` (the method of its
    response over the horizon), ``"static"`` (an FRF-only scene: the static numbers at the
    inlet's peak pressure), or ``None`` (no report: ``[output] linearity = "off"``, or a
    nondimensional scene, which has no ``h/L`` or ``A_P``).
    """
    if plan.tables["output"].get("linearity", "warn") == "off" or plan.actuator is None:
        return None
    if plan.T is None:
        return "static"
    method = plan.method if plan.method in ("closed", "lti") else "lti"
    if method == "closed" and not plan.inlet.is_exponential:
        method = "lti"
    return method


def _outputs(
    model, inlet, T, T_pressure, nu, X, snapshots, method, options, pressure_model, linearity
):
    """Every requested output of a run, for one trace.

    Returns:
        ``(response, pressure, frf, snapshots, linearity)``; ``linearity`` is the deflection
        on ``linearity = (T, points)`` that the linearity report reads (``None`` if not asked).
        Where the report's horizon is the response's, both come from one evaluation.
    """
    r = p = f = s = lin = None
    if linearity is not None:
        T_lin, X_lin = linearity
        if T is not None and T_lin is T:
            both = np.concatenate([np.asarray(X, float), X_lin])
            D = _responses.response(model, inlet, T, both, method=method, **options).deflection
            r, lin = D[:, : len(X)], D[:, len(X) :]
        else:
            lin = _responses.response(
                model, inlet, T_lin, X_lin, method=method, **options
            ).deflection
    if T is not None and r is None:
        r = _responses.response(model, inlet, T, X, method=method, **options).deflection
    if T_pressure is not None:
        p = _responses.pressure(model, inlet, T_pressure, X)
    if snapshots is not None:
        s = _responses.response(model, inlet, snapshots[0], snapshots[1], method=method, **options)
        s = s.deflection
    if nu is not None:
        f = _frfs.frf(model, nu, X, pressure=pressure_model).deflection
    return r, p, f, s, lin


def execute(plan: Scene) -> dict:
    """Compute what the plan asks for.

    The time response, pressure, FRF and snapshots of a ``closed`` run are traced
    together and compiled as one function of the model (one compilation per run, which a
    persistent JAX cache then serves); the truncation-error estimate is the planner's a-priori
    bound for the run's own N and M, so it compiles nothing either.

    Returns:
        A dict with numpy arrays ``response`` (``(n_T, P)`` deflection), ``pressure``,
        ``frf`` (complex ``(F, P)``), ``snapshots`` (``(n_S, Q)`` on ``snapshot_X``), where
        requested; ``errors`` (truncation-error estimates) and ``wall_s`` (seconds per stage).
    """
    import equinox as eqx

    out = plan.tables["output"]
    estimate = plan.tables["solver"]["error_estimate"]
    res: dict[str, Any] = {"errors": {}, "wall_s": {}}
    T = plan.T if out["time_response"] else None
    nu = plan.nu if out["frf"] else None
    snapshots = None
    if plan.snapshot_times is not None:
        Xs = np.linspace(0.0, 1.0, out["n_snapshot_points"])
        snapshots = (plan.snapshot_times, Xs)
        res["snapshot_X"] = Xs
    T_pressure = plan.T if out["pressure"] else None
    args = (plan.inlet, T, T_pressure, nu, plan.X, snapshots, plan.method, dict(plan.options))
    pressure_model = plan.tables["solver"]["frf_pressure"]
    linearity = None
    if plan.method == "closed" and linearity_method(plan) == "closed":
        # The report's response rides in the same compiled program (its points appended).
        from .._analysis._validity import linearity_points

        linearity = (plan.T, linearity_points())

    t0 = time.perf_counter()
    if plan.method == "closed":
        # The grids are closed over (concrete, as the solvers' checks need them); the model
        # is the one traced argument. (lti builds its hold grid from concrete inlet samples,
        # which an outer trace would hide.)
        # The model was checked when the scene was built, and checked_inputs() leaves the
        # run-time checks out: a program with their host callbacks is never written to the
        # persistent compilation cache, and the next run would compile it again.
        plan.model.checked()
        fused = eqx.filter_jit(lambda model: _outputs(model, *args, pressure_model, linearity))
        with checked_inputs():
            computed = fused(plan.model)
    else:  # lti / ode / pde / fd: their own grids, solvers and step control
        computed = _outputs(plan.model, *args, pressure_model, None)
    r, p, f, s, lin = (None if v is None else np.asarray(v) for v in computed)
    if lin is not None:
        res["linearity_deflection"] = lin
    res["wall_s"]["compute"] = time.perf_counter() - t0
    if r is not None:
        res["response"] = r
    if p is not None:
        res["pressure"] = p
    if f is not None:
        res["frf"] = f
    if s is not None:
        res["snapshots"] = s
    if estimate:
        t0 = time.perf_counter()
        if r is not None:
            res["errors"]["time_response"] = _truncation_estimate(plan, False, r)
        if f is not None:
            res["errors"]["frf"] = _truncation_estimate(plan, True, f)
        res["wall_s"]["error_estimate"] = time.perf_counter() - t0
    return res
