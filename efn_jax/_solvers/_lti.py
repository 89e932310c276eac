"""``method="lti"``: exact first-order-hold propagation on a time grid, for any inlet.

The inlet is held linear between the points of a grid — the output times, the inlet's
breakpoints (the samples of ``Samples``) and, with ``max_step``, a uniform grid — and the
modal system is propagated exactly across each interval in the eigen-coordinates of
:mod:`efn_jax._solvers._poles` (a ``lax.scan``, projected to the outputs inside the scan so that
memory is ``O(G·O)``). Exact for piecewise-linear inlets (``Samples``); others converge as the
square of the hold interval.
"""

from __future__ import annotations

import math
from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from .._core._inlets import Inlet, Samples
from .._core._model import Model
from .._core._resources import TRANSCENDENTAL, check_memory, prepare_estimate
from .._core._solution import Response, inlet_values
from .._core._validate import check_range, check_time_grid, static_float
from ._closed import check_prepared_fields
from ._costs import AnyModel, Cost, Fields, Times, end_time, model_of, n_fields, output_points
from ._poles import (
    FIELDS,
    PreparedModel,
    _prepare,
    build_prepared,
    check_fields,
    evaluate_hold,
    response_from_columns,
)
from ._solver import Solver, Supports

__all__ = ["LTI"]


def _optional_step(value: object) -> float | None:
    return None if value is None else static_float(value)


class LTI(Solver):
    """Exact first-order hold on the grid of output times, inlet breakpoints and ``max_step``.

    Supports ``jax.vmap``, ``jax.grad``, ``jax.jvp`` and a :class:`~efn_jax.PreparedModel`;
    the times must be concrete (the hold grid is built from them).

    Attributes:
        max_step: the largest hold interval in beam time (``None``: the output times and the
            inlet's breakpoints only; exact for ``Samples``, second order in the interval for
            smooth inlets).

    Example:
        >>> import numpy as np, efn_jax as ej
        >>> model = ej.Model(tau=1e-2, zeta=0.11)
        >>> r = ej.response(model, ej.Bump(1.0, 0.5), np.linspace(0, 5, 6), method=ej.LTI(0.01))
        >>> r.method
        'lti'
    """

    max_step: float | None = eqx.field(static=True, default=None, converter=_optional_step)

    name: ClassVar[str] = "lti"
    supports: ClassVar[Supports] = Supports(jit=False, vmap=True, grad=True, jvp=True)

    def __check_init__(self) -> None:
        if self.max_step is not None:
            check_range("max_step", self.max_step, 0.0, np.inf, closed_low=False, closed_high=False)

    def solve(
        self, model: AnyModel, inlet: Inlet, T: Times, X: jax.Array, fields: Fields
    ) -> Response:
        fields = check_fields(fields, FIELDS)
        T_np = check_time_grid("T", T)
        base = model_of(model)
        grid, keep = _hold_grid(inlet, T_np, self.max_step)
        width = base.n_pressure_modes + 2 * base.n_modes
        outputs = 4 * X.shape[0]
        check_memory(
            f"method='lti' on {grid.size:.3g} grid points",
            8.0 * grid.size * (outputs + 4) + 16.0 * width * 64,
            "increase max_step (or pass fewer output times)",
        )
        dtype = jnp.result_type(float)
        if isinstance(model, PreparedModel):
            prepared = model
        else:
            prepared = _prepare(model, X, fields, model.needs_run_time_checks())
        check_prepared_fields(prepared, fields)
        times = jnp.asarray(T_np, dtype)
        return _lti_prepared(prepared, inlet, jnp.asarray(grid, dtype), jnp.asarray(keep), times)

    def cost(
        self, model: AnyModel, inlet: Inlet, T: ArrayLike, X: ArrayLike | None, fields: Fields | int
    ) -> Cost:
        """Preparing (unless prepared) and ``G`` hold intervals, each a scan step with
        ``M + 2N`` exponentials projected to O outputs; memory ``G·(O + 10)`` words."""
        base = model_of(model)
        P, count = output_points(model, X), n_fields(fields)
        n_T = max(1, int(np.size(T)))
        N, M = int(base.n_modes), int(base.n_pressure_modes)
        O_cols = P * count
        flops, mem = (0.0, 0.0) if base is not model else prepare_estimate(base, P, count)
        G = float(n_T) + 2.0
        samples = getattr(inlet, "times", None)
        if samples is not None:
            G += float(np.size(samples))
        max_step = self.max_step
        # The horizon matters only where it sets a step count (a host copy of T otherwise).
        end = end_time(T) if max_step is not None else None
        if max_step is not None and end is not None:
            G += math.ceil(end / max_step) + 1.0 if end / max_step < 1e300 else math.inf
        W = TRANSCENDENTAL
        f2 = G * ((M + 2.0 * N) * (2.0 * O_cols + 4.0) + W * (M + N))
        m2 = 8.0 * G * (O_cols + 10.0) + 16.0 * (M + 2.0 * N) * 64
        what = (
            f"method='lti' on about {G:.3g} hold intervals"
            + (f" (T[-1] = {end:.3g}, max_step = {max_step:.3g})" if max_step else "")
            + f" with N={N}, M={M}"
        )
        return Cost(what, mem + m2, flops + f2, G, "increase max_step (or pass fewer output times)")


def _hold_grid(
    inlet: Inlet, T: np.ndarray, max_step: float | None
) -> tuple[np.ndarray, np.ndarray]:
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


def _hold_inputs(inlet: Inlet, grid: jax.Array) -> jax.Array:
    # At a doubled point the first copy holds the left limit (the rest level at T = 0, zero
    # before a late first sample), the second the value the inlet jumps to.
    left_copy = jnp.concatenate([grid[1:] == grid[:-1], jnp.zeros(1, bool)])
    left_value = jnp.where(grid == 0, inlet.initial_level, 0.0)
    return jnp.where(left_copy, left_value, inlet(grid))


def _lti_columns(
    prepared: PreparedModel, inlet: Inlet, grid: jax.Array, keep: jax.Array, T: jax.Array
) -> jax.Array:
    columns = evaluate_hold(prepared, grid, _hold_inputs(inlet, grid))[keep]
    # The output at a kept time uses the inlet value there (rest convention at T = 0).
    u_hold = _hold_inputs(inlet, grid)[keep]
    u = inlet_values(inlet, T)
    return columns + (u - u_hold)[:, None] * prepared.direct[None, :]


@eqx.filter_jit
def _lti_prepared(
    prepared: PreparedModel, inlet: Inlet, grid: jax.Array, keep: jax.Array, T: jax.Array
) -> Response:
    return response_from_columns(prepared, T, _lti_columns(prepared, inlet, grid, keep, T), "lti")


@eqx.filter_jit
def _lti_model(
    model: Model,
    inlet: Inlet,
    grid: jax.Array,
    keep: jax.Array,
    T: jax.Array,
    X: jax.Array,
    fields: tuple[str, ...],
) -> Response:
    prepared = build_prepared(model, X, fields)
    return response_from_columns(prepared, T, _lti_columns(prepared, inlet, grid, keep, T), "lti")


@eqx.filter_jit
def _lti(
    model: Model, inlet: Inlet, grid: jax.Array, keep: jax.Array, T: jax.Array, X: jax.Array
) -> Response:
    """Jit-safe first-order hold of every field (inputs already checked)."""
    return _lti_model(model, inlet, grid, keep, T, X, FIELDS)
