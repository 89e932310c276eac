"""Resource guards: estimate memory and work from the static sizes before running anything.

A request whose working set or run time would exceed the budget is refused with one line that
gives the estimate and the knob to turn (:class:`ResourceError`, a ``ValueError``: the CLI
exits 2), instead of asking XLA for terabytes or running for hours.

* Memory: half of the machine's physical memory, or ``EFN_JAX_MEMORY_BUDGET`` (bytes, or with
  a unit: ``"2GB"``, ``"512MiB"``).
* Work: ``EFN_JAX_WORK_BUDGET`` seconds (default 300; ``"90"``, ``"90s"``, ``"5min"``,
  ``"1h"``), or flop-equivalents with the unit ``flop`` (``"1e12flop"``). Estimated run times
  are flop-equivalent counts (transcendental calls weighted ``TRANSCENDENTAL``, as in the
  planner's cost model) at ``FLOP_RATE`` per second, plus ``STEP_OVERHEAD_S`` per step of a
  sequential time loop (lti's scan, the diffrax solvers, fd). The constants are conservative
  for one loaded CPU core; on an accelerator the flop rate is ``ACCELERATOR_FLOP_RATE``.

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
import os
import re

import numpy as np

__all__ = [
    "ResourceError",
    "check_design",
    "check_frf",
    "check_memory",
    "check_modal_excitation",
    "check_prepare",
    "check_pressure",
    "check_response",
    "check_work",
    "memory_budget",
    "work_budget",
]

#: flop-equivalents per second assumed on a CPU (one loaded core; XLA's matmuls run faster,
#: its elementwise loops slower)
FLOP_RATE = 2e9
#: flop-equivalents per second assumed on a GPU/TPU
ACCELERATOR_FLOP_RATE = 2e11
#: seconds per step of a sequential loop (XLA while/scan iteration on CPU)
STEP_OVERHEAD_S = 2e-5
#: flop-equivalents of one exp/sin/cos call (the planner's weight)
TRANSCENDENTAL = 8.0
#: ode: the pressure block is refused when λ·T_end of its fastest integrated (not slaved)
#: mode exceeds this (module docstring)
STIFF_LIMIT = 1e12
_WORK_DEFAULT_S = 300.0
_TIME_UNITS = {"": 1.0, "s": 1.0, "min": 60.0, "h": 3600.0}
_BLOCK = 2**21  # entries of one blocked table (efn_jax._model, efn_jax._poles)

_UNITS = {
    "": 1,
    "b": 1,
    "kb": 1e3,
    "mb": 1e6,
    "gb": 1e9,
    "tb": 1e12,
    "kib": 2**10,
    "mib": 2**20,
    "gib": 2**30,
    "tib": 2**40,
}


class ResourceError(ValueError):
    """A computation refused before it started because it would exceed the resource budget."""


def _physical_memory() -> int:
    try:
        return int(os.sysconf("SC_PAGE_SIZE") * os.sysconf("SC_PHYS_PAGES"))
    except (ValueError, OSError, AttributeError):  # pragma: no cover - non-POSIX
        return 8 * 2**30


def memory_budget() -> int:
    """The memory budget in bytes (module docstring)."""
    text = os.environ.get("EFN_JAX_MEMORY_BUDGET", "").strip()
    if not text:
        return _physical_memory() // 2
    match = re.fullmatch(r"([0-9.eE+]+)\s*([a-zA-Z]*)", text)
    if not match or match.group(2).lower() not in _UNITS:
        raise ValueError(
            f"EFN_JAX_MEMORY_BUDGET must be a size such as 2GB or 512MiB, got {text!r}"
        )
    return int(float(match.group(1)) * _UNITS[match.group(2).lower()])


def _gb(n_bytes: float) -> str:
    return f"{n_bytes / 1e9:.3g} GB"


def check_memory(what: str, n_bytes: float, knob: str) -> None:
    """Raise :class:`ResourceError` when ``n_bytes`` exceeds :func:`memory_budget`.

    Args:
        what: the computation, e.g. ``"method='lti' on 1e12 grid points"``.
        n_bytes: its estimated working set in bytes.
        knob: what to change, e.g. ``"increase max_step"``.
    """
    budget = memory_budget()
    if n_bytes > budget:
        raise ResourceError(
            f"{what} would need about {_gb(n_bytes)} of memory, more than the budget of "
            f"{_gb(budget)} (EFN_JAX_MEMORY_BUDGET): {knob}"
        )


# -- work ------------------------------------------------------------------------------------
def flop_rate() -> float:
    """The assumed flop-equivalent rate of the default JAX backend (module docstring)."""
    try:
        import jax

        backend = jax.default_backend()
    except Exception:  # pragma: no cover - no backend at all
        backend = "cpu"
    return FLOP_RATE if backend == "cpu" else ACCELERATOR_FLOP_RATE


def work_budget() -> tuple[float, str]:
    """The work budget: ``(value, unit)`` with unit ``"s"`` or ``"flop"`` (module docstring)."""
    text = os.environ.get("EFN_JAX_WORK_BUDGET", "").strip()
    if not text:
        return _WORK_DEFAULT_S, "s"
    match = re.fullmatch(r"([0-9.eE+]+)\s*([a-zA-Z]*)", text)
    unit = match.group(2).lower() if match else ""
    if match and unit in ("flop", "flops"):
        return float(match.group(1)), "flop"
    if not match or unit not in _TIME_UNITS:
        raise ValueError(
            "EFN_JAX_WORK_BUDGET must be seconds such as 300, 90s, 5min, 1h, or flop-equivalents"
            f" such as 1e12flop, got {text!r}"
        )
    return float(match.group(1)) * _TIME_UNITS[unit], "s"


def _seconds(flops: float, steps: float = 0.0) -> float:
    return flops / flop_rate() + steps * STEP_OVERHEAD_S


def check_work(what: str, flops: float, knob: str, steps: float = 0.0) -> None:
    """Raise :class:`ResourceError` when the estimated work exceeds :func:`work_budget`.

    Args:
        what: the computation, e.g. ``"method='closed' with N=20, M=100000"``.
        flops: its flop-equivalent count (transcendental calls weighted).
        knob: what to change.
        steps: sequential loop steps (each costs ``STEP_OVERHEAD_S`` on top of its flops).
    """
    budget, unit = work_budget()
    seconds = _seconds(flops, steps)
    if unit == "flop":
        if flops > budget:
            raise ResourceError(
                f"{what} would take about {flops:.3g} flop-equivalents, more than the work "
                f"budget of {budget:.3g} (EFN_JAX_WORK_BUDGET): {knob}"
            )
        return
    if seconds > budget:
        raise ResourceError(
            f"{what} would take about {_duration(seconds)} ({flops:.3g} flop-equivalents"
            + (f", {steps:.3g} sequential steps" if steps else "")
            + f"), more than the work budget of {_duration(budget)} (EFN_JAX_WORK_BUDGET): "
            + knob
        )


def _duration(seconds: float) -> str:
    if not math.isfinite(seconds):
        return "forever"
    if seconds < 120:
        return f"{seconds:.3g} s"
    if seconds < 7200:
        return f"{seconds / 60:.3g} min"
    if seconds < 2 * 86400 * 365:
        return f"{seconds / 3600:.3g} h"
    return f"{seconds / (86400 * 365):.3g} years"


# -- estimates ---------------------------------------------------------------------------------
def _counts(model):
    """``(N, M, Q)`` of a Model: beam modes, pressure modes, quadrature nodes of its rule."""
    N, M = int(model.n_modes), int(model.n_pressure_modes)
    Q = 2 * int(model.order) * int(model.panels) * max(1, _layout_pieces(model.layout))
    return N, M, Q


def _layout_pieces(layout) -> int:
    try:
        return len(np.asarray(layout.breakpoints(), float).reshape(-1)) + 1
    except Exception:
        return 1


def _shape0(value, default=1) -> int:
    shape = np.shape(value)
    return int(shape[0]) if len(shape) else default


def prepare_estimate(model, P: int, n_fields: int) -> tuple[float, float]:
    """``(flops, bytes)`` of preparing ``model`` at P points (coupling and output operators)."""
    N, M, Q = _counts(model)
    W = TRANSCENDENTAL
    # _modes.pressure_mode_projection: 4Q√M sines by angle addition, then (N + P)·M·Q
    # multiply–adds; its tables are (2Q, √M) and blocks of the (√M, 2Q) left factor.
    root = math.sqrt(M) + 1.0
    flops = 4.0 * (N + P) * M * Q + 4.0 * W * root * Q + 2.0 * N * M * P * n_fields
    entries = (
        N * M
        + 3.0 * P * M
        + 3.0 * Q * N
        + 4.0 * P * Q  # the (P, Q) integration weights of I₂ and their blocked products
        + 4.0 * Q * root
        + 2.0 * min(2.0 * Q * root, _BLOCK)
    )
    return flops, 8.0 * entries


def _evaluation(n: int, N: int, M: int, O_cols: int, complex_out: bool = False):
    W = TRANSCENDENTAL
    flops = n * (M + 2.0 * N) * 2.0 * O_cols + W * n * (M + N)
    width = M + 2.0 * N
    entries = 3.0 * min(n * width, _BLOCK) + (6.0 if complex_out else 3.0) * n * O_cols
    return flops * (2.0 if complex_out else 1.0), 8.0 * entries


def _knob_modes(N, M):
    return (
        f"lower n_pressure_modes (M={M}) or n_modes (N={N}) — efn_jax.plan / [solver] "
        'n_modes, n_pressure_modes = "auto" choose the smallest that meet an accuracy target'
    )


def _model_of(model):
    """The Model of a PreparedModel (which has paid its preparation), else ``model``."""
    from ._poles import PreparedModel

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
    from ._modes import _eigenvalues_float64

    if getattr(model, "beam", "euler-bernoulli") == "timoshenko":
        from ._timoshenko import timoshenko_frequencies

        n = int(model.n_modes)
        return float(timoshenko_frequencies(n, model.rotary_inertia, model.shear_flexibility)[-1])
    return float(_eigenvalues_float64(int(model.n_modes))[-1]) ** 2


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


#: reverse-mode cost of one objective value and its gradient, in objective evaluations
GRADIENT_FACTOR = 4.0
#: objective evaluations per optimiser step (the L-BFGS line search tries about two)
EVALUATIONS_PER_STEP = 2.0


def check_design(
    model,
    steps: int,
    n_frequencies: int = 64,
    runs: int = 1,
    viscous: bool = False,
    verify: bool = True,
) -> None:
    """Refuse a design whose estimated work or memory exceeds the budget, before it starts.

    A viscous objective re-prepares the coupling (the layout Φ changes it, and its cost grows
    with M) at every evaluation, and differentiates it; an inviscid one (``q_n = K g_n``) costs
    O(N) per frequency, whatever M. ``verify`` adds one time response of the final model
    (the coupling at M pressure modes, once).

    Args:
        model: the starting Model (its N, M and quadrature are read).
        steps: the optimiser steps of one run; runs: how many runs (front floors × rounds,
            networks).
        n_frequencies: frequencies of the objective's grid.
        viscous: the objective uses the model's τ (``[design] regime = 'viscous'``).
        verify: the final layout is checked by a time response.

    Raises:
        ResourceError: with the estimate and the knob (lower M or N, fewer steps).
    """
    N, M, _ = _counts(model)
    F = max(1, int(n_frequencies))
    f_prep, m_prep = prepare_estimate(model, 1, 1)
    total_steps = max(1, int(steps)) * max(1, int(runs))
    if viscous:
        f_eval, m_eval = _evaluation(F, N, M, 1, complex_out=True)
        per, mem = f_prep + f_eval, GRADIENT_FACTOR * (m_prep + m_eval)
    else:
        per, mem = 2.0 * 256.0 * N * F, 8.0 * 256.0 * N
    flops = total_steps * EVALUATIONS_PER_STEP * GRADIENT_FACTOR * per
    if verify:
        flops, mem = flops + runs * f_prep, max(mem, m_prep)
    what = (
        f"the design with N={N}, M={M} over {total_steps} optimiser steps"
        + (" (viscous objective)" if viscous else "")
        + (" and its verification" if verify else "")
    )
    knob = f"lower [solver] n_pressure_modes (M={M}) or n_modes (N={N}), or [design] steps"
    if verify:
        knob += ", or set [design] verify = false"
    check_memory(what, mem, knob)
    check_work(what, flops, knob)


def check_prepare(model, P: int = 1, n_fields: int = 1, what: str = "prepare") -> None:
    """Refuse preparing ``model`` (its coupling and output operators at P points) when the
    estimate exceeds the budget: :func:`efn_jax.prepare`, :meth:`Model.coupling`.

    Raises:
        ResourceError: with the estimate and the knob.
    """
    N, M, Q = _counts(model)
    flops, mem = prepare_estimate(model, P, n_fields)
    label = f"{what} with N={N}, M={M} ({Q} quadrature nodes)" + (f" at {P} points" if P else "")
    knob = (f"pass fewer points, or {_knob_modes(N, M)}") if P else _knob_modes(N, M)
    check_memory(label, mem, knob)
    check_work(label, flops, knob)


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
