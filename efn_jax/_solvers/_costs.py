"""Cost estimates of the solvers: memory and work from the static sizes, before running.

:func:`check_response` and :func:`check_frf` are called once at the top of
:func:`efn_jax.response` and :func:`efn_jax.frf`; they read only shapes, mode counts and (for
the step counts of lti, ode, pde and fd) the concrete last time and options. Estimates per
method (``N`` beam modes, ``M`` pressure modes, ``Q`` quadrature nodes, ``P`` points, ``O``
output columns, ``n_T`` times, ``F`` frequencies):

* preparing a model (closed, lti, frf): the layout integrals ``j_nm`` and output operators,
  ``2NMQ + 2PMQ`` flops and ``2MQ`` sines; memory ``N·M``, ``P·M`` tables, the curvature
  ``Q·N`` and the blocked sines (``_BLOCK`` entries);
* closed / frf: the pole–residue sum, ``n_T·(M + 2N)·2O`` flops and ``n_T·(M + N)`` transcendental
  calls, chunked to ``_TABLE`` entries; memory the chunk and the ``n_T × O`` outputs;
* lti: ``G`` hold intervals (output times, inlet breakpoints and ``T[-1]/max_step``), each a
  scan step with ``M + 2N`` exponentials projected to O outputs; memory ``G·(O + 10)`` words;
* ode: the explicit beam solve takes ``~1.4 T ω_N`` Dormand–Prince-8 steps (the measured table
  of :mod:`efn_jax._ode`), each ``13`` stages of ``O(N M)``; the L-stable pressure solve is
  refused when it is stiff (below);
* pde: the coupled implicit solve (Kvaerno5, order 5 at rtol 1e-8) follows the beam's ringing:
  ``~5 T ω_N`` steps, each a Jacobian and a dense factorisation of the ``S = 2N + n_grid + 1``
  system, ``2.5 S³`` flops (N = 8, n_grid = 200, T = 20: ~12 min; issue 12 saw no result in
  150 s);
* fd: ``T/(courant ΔX²)`` explicit steps of ``O(n_grid + pressure_grid)``.

Stiffness (ode): the split formulation integrates the pressure modes with an implicit solver;
modes with ``λ_m > 1e8·max(ω_N, 1/T)`` are slaved to the inlet, the others integrated. With
``λ_m = β_m²/τ`` up to ``~4e13`` (τ = 1e-8, M = 200) the fastest integrated mode reaches
``3.9e11`` at N = 20, and the solve took 155 s at T = 20 against 6 s at τ = 1e-2 (issue 12);
at N = 5, T = 5 (``λ·T = 2.4e11``) it is a slow test of the suite. A pressure block whose
fastest integrated mode has ``λ·T_end > STIFF_LIMIT`` is refused up front, naming
``method='closed'``/``'lti'`` (exact for this linear model at any τ) and the counts to lower.
"""

from __future__ import annotations

import math

import numpy as np

from .._core._resources import (
    TRANSCENDENTAL,
    ResourceError,
    _counts,
    _evaluation,
    _knob_modes,
    check_memory,
    check_work,
    prepare_estimate,
)
from ._poles import PreparedModel

__all__ = [
    "check_frf",
    "check_modal_excitation",
    "check_pressure",
    "check_response",
]

#: ode: the pressure block is refused when λ·T_end of its fastest integrated (not slaved)
#: mode exceeds this (module docstring)
STIFF_LIMIT = 1e12


def _shape0(value, default=1) -> int:
    shape = np.shape(value)
    return int(shape[0]) if len(shape) else default


def _model_of(model):
    """The Model of a PreparedModel (which has paid its preparation), else ``model``."""
    return model.model if isinstance(model, PreparedModel) else model


def _n_fields(fields) -> int:
    if isinstance(fields, int):
        return fields
    if isinstance(fields, str):
        return 1
    try:
        return max(1, len(tuple(fields)))
    except TypeError:
        return 1


def check_frf(model, nu, X, fields=5) -> None:
    """Refuse an FRF whose memory or work exceeds the budget (module docstring).

    Args:
        model: the Model or PreparedModel; nu: frequencies (only the shape is read);
        X: output points (shape), ``None`` for the tip or the prepared points;
        fields: the number of output fields (or the fields themselves).
    """
    base = _model_of(model)
    prepared = base is not model
    n_fields = _n_fields(fields)
    P = _shape0(model.X if prepared else (1.0 if X is None else X))
    F = max(1, int(np.size(nu)))
    N, M = int(base.n_modes), int(base.n_pressure_modes)
    flops, mem = _evaluation(F, N, M, P * n_fields, complex_out=True)
    if not prepared:
        f2, m2 = prepare_estimate(base, P, n_fields)
        flops, mem = flops + f2, mem + m2
    what = f"frf with N={N}, M={M} at {F:.3g} frequencies and {P} points"
    check_memory(what, mem, f"pass fewer frequencies or points, or {_knob_modes(N, M)}")
    check_work(what, flops, f"pass fewer frequencies or points, or {_knob_modes(N, M)}")


def _end_time(T) -> float | None:
    try:
        T_np = np.asarray(T, float)
    except Exception:  # traced
        return None
    if T_np.size == 0 or not np.all(np.isfinite(T_np)):
        return None
    return float(np.max(T_np))


def _positive(value) -> float | None:
    try:
        v = float(value)
    except (TypeError, ValueError):
        return None
    return v if math.isfinite(v) and v > 0 else None


def check_response(model, inlet, T, X, method: str, options: dict, fields=4) -> None:
    """Refuse a time response whose memory or work exceeds the budget (module docstring).

    Reads shapes, the mode counts and, for the stepping methods, the concrete ``T[-1]`` and
    the options; anything it cannot read (a traced T, a bad option) is left to the solver's
    own checks.
    """
    base = _model_of(model)
    prepared = base is not model
    n_fields = _n_fields(fields)
    P = _shape0(model.X if prepared else (1.0 if X is None else X))
    n_T = max(1, int(np.size(T)))
    # Only the mode counts: the quadrature size (layout breakpoints) matters to preparing.
    N, M = int(base.n_modes), int(base.n_pressure_modes)
    # The horizon matters only where it sets a step count (a host copy of T otherwise).
    needs_end = method != "closed" and not (method == "lti" and "max_step" not in options)
    end = _end_time(T) if needs_end else None
    what = f"method={method!r} with N={N}, M={M}, {n_T:.3g} output times and {P} points"
    if method in ("closed", "lti"):
        O_cols = P * n_fields
        flops, mem = (0.0, 0.0) if prepared else prepare_estimate(base, P, n_fields)
        steps = 0.0
        if method == "closed":
            f2, m2 = _evaluation(n_T, N, M, O_cols)
            knob = f"pass fewer output times or points, or {_knob_modes(N, M)}"
        else:
            G = float(n_T) + 2.0
            samples = getattr(inlet, "times", None)
            if samples is not None:
                G += float(np.size(samples))
            max_step = _positive(options.get("max_step"))
            if max_step is not None and end is not None:
                G += math.ceil(end / max_step) + 1.0 if end / max_step < 1e300 else math.inf
            W = TRANSCENDENTAL
            f2 = G * ((M + 2.0 * N) * (2.0 * O_cols + 4.0) + W * (M + N))
            m2 = 8.0 * G * (O_cols + 10.0) + 16.0 * (M + 2.0 * N) * 64
            steps = G
            what = (
                f"method='lti' on about {G:.3g} hold intervals"
                + (f" (T[-1] = {end:.3g}, max_step = {max_step:.3g})" if max_step else "")
                + f" with N={N}, M={M}"
            )
            knob = "increase max_step (or pass fewer output times)"
        check_memory(what, mem + m2, knob)
        check_work(what, flops + f2, knob, steps)
    elif method == "ode":
        _check_ode(base, end, what, options)
    elif method == "pde":
        _check_pde(base, end, what, options)
    elif method == "fd":
        _check_fd(base, end, n_T, options)


def _omega_max(model) -> float:
    """``ω_N``, the highest frequency of the model's beam theory (numpy float64)."""
    return float(model.beam.frequencies(int(model.n_modes))[-1])


def _check_ode(model, end, what, options) -> None:
    if end is None:
        return
    N, M, _ = _counts(model)
    tau = _positive(getattr(model, "tau", None))
    omega = _omega_max(model)
    if tau is not None and end > 0:
        # the modes the solver does not slave to the inlet (efn_jax._ode._SLAVED)
        beta = math.pi * (np.arange(1, M + 1) - 0.5)
        lam = beta**2 / tau
        free = lam[lam <= 1e8 * max(omega, 1.0 / end)]
        stiffness = float(free[-1]) * end if free.size else 0.0
        if stiffness > STIFF_LIMIT:
            raise ResourceError(
                f"{what}: the pressure block is too stiff for the ode solver (λ·T = "
                f"{stiffness:.3g} > {STIFF_LIMIT:.0e} for its fastest integrated mode at "
                f"τ = {tau:.3g}; the implicit solve then takes minutes to hours): use "
                "method='closed' or 'lti' (exact for this linear model at any τ), or fewer "
                "pressure modes M, a shorter horizon or a larger τ"
            )
    solver = options.get("solver", "dopri8")
    if solver not in ("dopri8", "tsit5", "dopri5"):
        return  # the coupled implicit solve: its own max_steps bounds it
    steps = (1.4 if solver == "dopri8" else 5.0) * end * omega
    if end * omega / 3.0 > options.get("max_steps", 200_000):
        return  # ode's own max_steps check (efn_jax._ode) names its options
    stages = 13.0 if solver == "dopri8" else 7.0
    flops = steps * stages * (8.0 * N + 4.0)
    check_work(
        f"{what} ({steps:.3g} explicit steps: the beam rings at ω_N = {omega:.4g} up to T = "
        f"{end:.4g})",
        flops,
        "use method='closed' or 'lti', fewer beam modes N or a shorter horizon",
        steps,
    )


def _check_pde(model, end, what, options) -> None:
    if end is None:
        return
    N = int(model.n_modes)
    n_grid = options.get("n_grid", 200)
    if isinstance(n_grid, bool) or not isinstance(n_grid, int | np.integer):
        return
    S = 2.0 * N + int(n_grid) + 1.0
    omega = _omega_max(model)
    steps = 5.0 * end * omega + 50.0
    flops = steps * (2.5 * S**3 + 30.0 * S**2)
    check_work(
        f"method='pde' with N={N}, n_grid={n_grid} up to T = {end:.4g} (about {steps:.3g} "
        f"implicit steps, each factorising a dense {int(S)}² system; the beam rings at "
        f"ω_N = {omega:.4g})",
        flops,
        "use method='closed' or 'lti', fewer beam modes N, a smaller n_grid or a shorter horizon",
        steps,
    )


def _check_fd(model, end, n_T, options) -> None:
    if end is None:
        return
    n_grid = options.get("n_grid", 64)
    courant = _positive(options.get("courant", 0.5))
    if courant is None or isinstance(n_grid, bool) or not isinstance(n_grid, int | np.integer):
        return
    n_p = options.get("pressure_grid") or n_grid
    if isinstance(n_p, bool) or not isinstance(n_p, int | np.integer):
        return
    steps = end / (courant / float(n_grid) ** 2) + 1.0
    if steps > options.get("max_steps", 10_000_000):
        return  # fd's own max_steps check names its options
    per_step = 60.0 * n_grid + (2.0 * n_p * n_p if n_p <= 96 else 20.0 * n_p)
    check_work(
        f"method='fd' with n_grid={n_grid} up to T = {end:.4g} ({steps:.3g} explicit steps)",
        steps * per_step,
        "use a coarser n_grid, a shorter horizon or method='closed'/'lti'",
        steps,
    )


def check_modal_excitation(model, nu) -> None:
    """Refuse :func:`efn_jax.modal_excitation` (and the leakage built on it) over budget.

    The coupling is prepared once; each frequency then needs the ``(F, M)`` pressure-mode
    response and its product with the ``(M, N)`` coupling (complex).
    """
    base = _model_of(model)
    N, M, _ = _counts(base)
    F = max(1, int(np.size(nu)))
    flops, mem = (0.0, 0.0) if base is not model else prepare_estimate(base, 1, 1)
    flops += 8.0 * F * M * N + TRANSCENDENTAL * F * M
    mem += 16.0 * (F * M + F * N)
    what = f"modal_excitation with N={N}, M={M} at {F:.3g} frequencies"
    knob = f"pass fewer frequencies, or {_knob_modes(N, M)}"
    check_memory(what, mem, knob)
    check_work(what, flops, knob)


#: entries per (time, point) of the exact channel pressure (64 modal terms, 8 image terms,
#: their intermediates; measured: 74.4 GB at 1e6 times × 100 points)
PRESSURE_TERMS = 96.0


def check_pressure(n_times: int, n_points: int) -> None:
    """Refuse the exact channel pressure ``P(X, T)`` of :func:`efn_jax.pressure` over budget."""
    entries = PRESSURE_TERMS * max(1, int(n_times)) * max(1, int(n_points))
    what = f"pressure at {n_times:.3g} times and {n_points} points"
    knob = "pass fewer times or points (or call it in chunks of T)"
    check_memory(what, 8.0 * entries, knob)
    check_work(what, TRANSCENDENTAL * entries, knob)
