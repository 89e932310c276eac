"""Cost estimates: memory and work from the static sizes, before anything runs.

Every estimate is a :class:`Cost` — bytes of working set, flop-equivalents (transcendental
calls weighted, :data:`efn_jax._core._resources.TRANSCENDENTAL`) and sequential loop steps —
that :meth:`Cost.check` holds against the budgets of :mod:`efn_jax._core._resources`,
refusing with one line that gives the estimate and the knob to turn. The time-response
solvers estimate themselves (``Solver.cost`` in :mod:`efn_jax._solvers._closed`,
``_lti``, ``_ode``, ``_pde``, ``_fd``, read by :func:`efn_jax.response`); this module holds
what they share and the estimates of the other entry points (:func:`efn_jax.frf`,
:func:`efn_jax.modal_excitation`, :func:`efn_jax.pressure`). Estimates read only shapes, mode
counts and, where a step count depends on it, the concrete last time; anything they cannot
read (a traced T) is left to the solver's own checks.

Sizes: ``N`` beam modes, ``M`` pressure modes, ``Q`` quadrature nodes, ``P`` points, ``O``
output columns, ``n_T`` times, ``F`` frequencies. Preparing a model (closed, lti, frf) costs
the layout integrals ``j_nm`` and output operators, ``2NMQ + 2PMQ`` flops and ``2MQ`` sines;
evaluating a pole–residue sum ``n·(M + 2N)·2O`` flops and ``n·(M + N)`` transcendental calls
(:func:`efn_jax._core._resources.prepare_estimate`, ``_evaluation``).
"""

from __future__ import annotations

import math
from collections.abc import Iterable
from typing import NamedTuple, TypeAlias

import numpy as np
from jax.typing import ArrayLike

from .._core._model import Model
from .._core._resources import (
    TRANSCENDENTAL,
    _counts,
    _evaluation,
    _knob_modes,
    check_memory,
    check_work,
    prepare_estimate,
)
from .._core._solution import TimeGrid
from ._poles import PreparedModel

#: What the solvers take as a model, as output times and as fields.
AnyModel: TypeAlias = Model | PreparedModel
Times: TypeAlias = ArrayLike | TimeGrid
Fields: TypeAlias = str | Iterable[str]

__all__ = [
    "Cost",
    "check_frf",
    "check_modal_excitation",
    "check_pressure",
    "end_time",
    "frf_cost",
    "highest_frequency",
]


class Cost(NamedTuple):
    """An estimate of one computation, before it runs.

    Attributes:
        what: the computation, for the refusal (``"frf with N=20, M=200 at 201 frequencies"``).
        memory: its working set, bytes.
        flops: its flop-equivalents (transcendental calls weighted).
        steps: sequential loop steps (each costs ``STEP_OVERHEAD_S`` on top of its flops).
        knob: what to change when it is refused.
    """

    what: str
    memory: float = 0.0
    flops: float = 0.0
    steps: float = 0.0
    knob: str = ""

    def check(self) -> None:
        """Raise :class:`~efn_jax.ResourceError` when the estimate exceeds a budget."""
        check_memory(self.what, self.memory, self.knob)
        check_work(self.what, self.flops, self.knob, self.steps)


def shape0(value: ArrayLike, default: int = 1) -> int:
    """The leading dimension of ``value`` (``default`` for a scalar)."""
    shape = np.shape(value)
    return int(shape[0]) if len(shape) else default


def model_of(model: AnyModel) -> Model:
    """The Model of a PreparedModel (which has paid its preparation), else ``model``."""
    return model.model if isinstance(model, PreparedModel) else model


def n_fields(fields: Fields | int) -> int:
    """The number of output fields (``fields`` may be the count itself)."""
    if isinstance(fields, int):
        return fields
    if isinstance(fields, str):
        return 1
    try:
        return max(1, len(tuple(fields)))
    except TypeError:
        return 1


def end_time(T: ArrayLike) -> float | None:
    """The last time of a concrete, finite grid; ``None`` when T is traced or not finite."""
    try:
        T_np = np.asarray(T, float)
    except Exception:  # traced
        return None
    if T_np.size == 0 or not np.all(np.isfinite(T_np)):
        return None
    return float(np.max(T_np))


def positive(value: ArrayLike | None) -> float | None:
    """``value`` as a positive finite float, else ``None``."""
    if value is None:
        return None
    try:
        v = float(np.asarray(value))
    except (TypeError, ValueError):  # traced, or not a real number
        return None
    return v if math.isfinite(v) and v > 0 else None


def highest_frequency(model: Model) -> float:
    """``ω_N``: the highest frequency of the model's beam theory (numpy float64, no JAX)."""
    return float(model.beam.frequencies(int(model.n_modes))[-1])


def output_points(model: AnyModel, X: ArrayLike | None) -> int:
    """``P``: the prepared points of a PreparedModel, else ``X`` (``None``: the tip)."""
    return shape0(model.X if isinstance(model, PreparedModel) else (1.0 if X is None else X))


def frf_cost(model: AnyModel, nu: ArrayLike, X: ArrayLike | None, fields: Fields | int = 5) -> Cost:
    """The cost of :func:`efn_jax.frf` (preparing, unless prepared, and ``F`` evaluations).

    Args:
        model: the Model or PreparedModel; nu: frequencies (only the shape is read);
        X: output points (shape), ``None`` for the tip or the prepared points;
        fields: the number of output fields (or the fields themselves).
    """
    base = model_of(model)
    count = n_fields(fields)
    P = output_points(model, X)
    F = max(1, int(np.size(nu)))
    N, M = int(base.n_modes), int(base.n_pressure_modes)
    flops, mem = _evaluation(F, N, M, P * count, complex_out=True)
    if base is model:
        f2, m2 = prepare_estimate(base, P, count)
        flops, mem = flops + f2, mem + m2
    return Cost(
        f"frf with N={N}, M={M} at {F:.3g} frequencies and {P} points",
        mem,
        flops,
        knob=f"pass fewer frequencies or points, or {_knob_modes(N, M)}",
    )


def check_frf(
    model: AnyModel, nu: ArrayLike, X: ArrayLike | None, fields: Fields | int = 5
) -> None:
    """Refuse an FRF whose memory or work exceeds the budget (:func:`frf_cost`)."""
    frf_cost(model, nu, X, fields).check()


def check_modal_excitation(model: AnyModel, nu: ArrayLike) -> None:
    """Refuse :func:`efn_jax.modal_excitation` (and the leakage built on it) over budget.

    The coupling is prepared once; each frequency then needs the ``(F, M)`` pressure-mode
    response and its product with the ``(M, N)`` coupling (complex).
    """
    base = model_of(model)
    N, M, _ = _counts(base)
    F = max(1, int(np.size(nu)))
    flops, mem = (0.0, 0.0) if base is not model else prepare_estimate(base, 1, 1)
    flops += 8.0 * F * M * N + TRANSCENDENTAL * F * M
    mem += 16.0 * (F * M + F * N)
    what = f"modal_excitation with N={N}, M={M} at {F:.3g} frequencies"
    Cost(what, mem, flops, knob=f"pass fewer frequencies, or {_knob_modes(N, M)}").check()


#: entries per (time, point) of the exact channel pressure (64 modal terms, 8 image terms,
#: their intermediates; measured: 74.4 GB at 1e6 times × 100 points)
PRESSURE_TERMS = 96.0


def check_pressure(n_times: int, n_points: int) -> None:
    """Refuse the exact channel pressure ``P(X, T)`` of :func:`efn_jax.pressure` over budget."""
    entries = PRESSURE_TERMS * max(1, int(n_times)) * max(1, int(n_points))
    Cost(
        f"pressure at {n_times:.3g} times and {n_points} points",
        8.0 * entries,
        TRANSCENDENTAL * entries,
        knob="pass fewer times or points (or call it in chunks of T)",
    ).check()
