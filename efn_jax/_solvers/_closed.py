"""``method="closed"``: exact modal superposition for inlets that are sums of exponentials.

The response is the pole–residue sum of :mod:`efn_jax._solvers._poles` evaluated at the
output times: ``O(n_T·(M + 2N)·P)`` per call once the model is prepared (its coupling, output
operators and residues, :func:`efn_jax.prepare`). Exact for ``Step``, ``SmoothedStep``,
``Sine``, ``Release`` (any τ, any stiffness); the times may be traced.
"""

from __future__ import annotations

import functools
from typing import ClassVar

import equinox as eqx
import jax
import numpy as np
from jax.typing import ArrayLike

from .._core._inlets import Inlet
from .._core._model import Model
from .._core._resources import _evaluation, _knob_modes, prepare_estimate
from .._core._solution import Response, prepare_times
from ._costs import AnyModel, Cost, Fields, Times, model_of, n_fields, output_points
from ._poles import (
    FIELDS,
    PreparedModel,
    _prepare,
    build_prepared,
    check_fields,
    closed_columns,
    response_from_columns,
)
from ._solver import Solver, Supports

__all__ = ["Closed"]


class Closed(Solver):
    """Exact modal superposition (the pole–residue sum); no options.

    Supports traced times under ``jax.jit``, ``jax.vmap``, ``jax.grad`` and ``jax.jvp``, and a
    :class:`~efn_jax.PreparedModel`.

    Example:
        >>> import jax.numpy as jnp, efn_jax as ej
        >>> model = ej.Model(tau=1e-2, zeta=0.11)
        >>> ej.response(model, ej.Step(1.0), jnp.linspace(0, 20, 5), method=ej.Closed()).tip.shape
        (5,)
    """

    name: ClassVar[str] = "closed"
    supports: ClassVar[Supports] = Supports(jit=True, vmap=True, grad=True, jvp=True)

    def solve(
        self, model: AnyModel, inlet: Inlet, T: Times, X: jax.Array, fields: Fields
    ) -> Response:
        if not inlet.is_exponential:
            raise ValueError(
                f"method='closed' needs an inlet that is a sum of exponentials (Step, "
                f"SmoothedStep, Sine, Release); got {type(inlet).__name__}: use method='lti' "
                "or method='ode'"
            )
        fields = check_fields(fields, FIELDS)
        T, uniform = prepare_times(T)
        if isinstance(model, PreparedModel):
            check_prepared_fields(model, fields)
            prepared = model
        else:
            # Two compiled calls, not one fused one: fused, XLA hoists the per-block quadrature
            # of the coupling out of its loops (M = 5000 then peaks at 2.8 GB instead of 0.5 GB).
            prepared = _prepare(model, X, fields, model.needs_run_time_checks())
        response: Response = _closed_prepared(prepared, inlet, T, uniform)
        return response

    def cost(
        self, model: AnyModel, inlet: Inlet, T: ArrayLike, X: ArrayLike | None, fields: Fields | int
    ) -> Cost:
        """Preparing the model (unless prepared) and ``n_T`` evaluations of the pole sum."""
        base = model_of(model)
        P, count = output_points(model, X), n_fields(fields)
        n_T = max(1, int(np.size(T)))
        N, M = int(base.n_modes), int(base.n_pressure_modes)
        flops, mem = (0.0, 0.0) if base is not model else prepare_estimate(base, P, count)
        f2, m2 = _evaluation(n_T, N, M, P * count)
        return Cost(
            f"method='closed' with N={N}, M={M}, {n_T:.3g} output times and {P} points",
            mem + m2,
            flops + f2,
            knob=f"pass fewer output times or points, or {_knob_modes(N, M)}",
        )


def check_prepared_fields(prepared: PreparedModel, fields: tuple[str, ...]) -> None:
    """Refuse fields a PreparedModel was prepared without."""
    missing = [f for f in fields if f not in prepared.fields]
    if missing:
        raise ValueError(
            f"this PreparedModel was prepared without the fields {missing}: prepare it with "
            f"fields={fields!r} or ask for fewer fields"
        )


# jax.jit rather than eqx.filter_jit: every argument is a pytree of arrays (static
# configuration lives in the treedefs), and the plain dispatch costs ~0.8 ms less per call.
@functools.partial(jax.jit, static_argnums=3)
def _closed_prepared(
    prepared: PreparedModel, inlet: Inlet, T: jax.Array, uniform: bool
) -> Response:
    columns = closed_columns(prepared, inlet, T, uniform)
    return response_from_columns(prepared, T, columns, "closed")


@eqx.filter_jit
def _closed_model(
    model: Model,
    inlet: Inlet,
    T: jax.Array,
    X: jax.Array,
    fields: tuple[str, ...],
    uniform: bool,
) -> Response:
    prepared = build_prepared(model, X, fields)
    columns = closed_columns(prepared, inlet, T, uniform)
    return response_from_columns(prepared, T, columns, "closed")


@eqx.filter_jit
def _closed(model: Model, inlet: Inlet, T: jax.Array, X: jax.Array) -> Response:
    """Jit-safe closed form of every field (for callers that already checked their inputs)."""
    return _closed_model(model, inlet, T, X, FIELDS, False)
