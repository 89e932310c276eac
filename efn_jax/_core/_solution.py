"""Result types and input preparation shared by every solver (below the solvers, above nothing).

Every public entry point turns its array arguments into checked JAX arrays here, so that the
same code path serves concrete calls and calls under ``jax.jit``/``vmap``/``grad``:

* shapes (and dtypes) are checked statically, always;
* values are checked in Python with a clear :class:`ValueError` when they are concrete;
* when they are traced, the same check becomes an :func:`equinox.error_if` on the array, so an
  invalid value still fails at run time with one line naming the parameter, what is wrong
  with its value (below or above the range, inf or NaN: a traced value cannot be printed into
  the message) and the allowed range. :func:`efn_jax.error_line` finds that line in the
  ``JaxRuntimeError`` JAX raises under ``jax.jit``.
"""

from __future__ import annotations

from typing import Protocol

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike
from numpy import dtype as DType

from ._validate import check_range, check_time_grid, is_concrete, runtime_message

__all__ = [
    "FrequencyResponse",
    "Response",
    "TimeGrid",
    "checked_range",
    "inlet_values",
    "prepare_frequencies",
    "prepare_points",
    "prepare_times",
]


class Response(eqx.Module):
    """A time response at points X.

    Attributes:
        T: times, shape ``(n_T,)`` (beam time ``Ωt``).
        X: beam points, shape ``(P,)``.
        deflection: ``D(X, T) = d/h``, shape ``(n_T, P)``.
        elastic: ``D_e``, shape ``(n_T, P)`` (``None`` when not requested, see ``fields``).
        quasi_static: ``D_p``, shape ``(n_T, P)`` (or ``None``).
        pressure: ``P(X, T) = p/E`` at the beam points, shape ``(n_T, P)`` (or ``None``).
        method: the method that produced it.
    """

    T: jax.Array
    X: jax.Array
    deflection: jax.Array | None
    elastic: jax.Array | None
    quasi_static: jax.Array | None
    pressure: jax.Array | None
    method: str = eqx.field(static=True, default="closed")

    @property
    def tip(self) -> jax.Array:
        """``D`` at the last output point (the tip for the default ``X = 1``), shape ``(n_T,)``."""
        return _last_column(self.deflection, "deflection")


class FrequencyResponse(eqx.Module):
    """Complex frequency response per unit inlet amplitude ``P̄``.

    Attributes:
        nu: frequencies ``ν = ω/Ω``, shape ``(F,)``.
        X: beam points, shape ``(P,)``.
        deflection: ``D(X, ν)/P̄``, shape ``(F, P)`` complex.
        elastic: ``D_e/P̄``; quasi_static: ``D_p/P̄``; pressure: ``P(X, ν)/P̄`` — same shape
            (``None`` when not requested).
        modal: the modal amplitudes ``A_n/P̄``, shape ``(F, N)`` (``None`` when not requested).
    """

    nu: jax.Array
    X: jax.Array
    deflection: jax.Array | None
    elastic: jax.Array | None
    quasi_static: jax.Array | None
    pressure: jax.Array | None
    modal: jax.Array | None

    @property
    def tip(self) -> jax.Array:
        """``D/P̄`` at the last point (the tip by default), shape ``(F,)``."""
        return _last_column(self.deflection, "deflection")


def _last_column(values: jax.Array | None, field: str) -> jax.Array:
    if values is None:
        raise ValueError(f"the {field} field was not computed (see the fields argument)")
    # One slice, not NumPy-style indexing (several dispatched operations when eager).
    return jax.lax.index_in_dim(values, values.shape[1] - 1, axis=1, keepdims=False)


def _float_dtype() -> DType:
    return jnp.result_type(float)


def checked_range(
    name: str,
    array: jax.Array,
    low: float = -np.inf,
    high: float = np.inf,
    *,
    closed_low: bool = True,
    closed_high: bool = True,
) -> jax.Array:
    """``array`` checked to be finite and in the interval: eagerly if concrete, else at run time.

    Returns the array (wrapped in :func:`equinox.error_if` when traced, so that the check is
    part of the computation and cannot be optimised away).
    """
    if is_concrete(array):
        check_range(
            name, array, low, high, closed_low=closed_low, closed_high=closed_high, shape=None
        )
        return array
    below = (array < low) if closed_low else (array <= low)
    above = (array > high) if closed_high else (array >= high)
    nan, inf = jnp.isnan(array), jnp.isinf(array)
    bad = nan | inf | below | above
    # The worst kind of fault in the array: 3 NaN, 2 ±inf, 1 above, 0 below (or none). Under
    # vmap equinox raises the largest index of the batch, which is again the worst.
    kind = jnp.where(
        jnp.any(nan), 3, jnp.where(jnp.any(inf), 2, jnp.where(jnp.any(above & ~inf), 1, 0))
    )
    checked: jax.Array = eqx.branched_error_if(
        array, jnp.any(bad), kind, range_messages(name, low, high, closed_low, closed_high)
    )
    return checked


def _number(x: float) -> str:
    """A bound as the eager checks write it (``0.0``, ``1.0``, ``inf``)."""
    return str(float(x))


def range_messages(
    name: str, low: float, high: float, closed_low: bool = True, closed_high: bool = True
) -> tuple[str, ...]:
    """One-line messages of a traced value outside ``[low, high]``: below, above, inf, NaN.

    Example:
        >>> range_messages("Model.zeta", 0.0, 1.0, closed_high=False)[1]
        'Model.zeta must be finite and in [0.0, 1.0), got a value >= 1.0 (traced)'
    """
    interval = (
        f"{'[' if closed_low else '('}{_number(low)}, {_number(high)}{']' if closed_high else ')'}"
    )
    head = f"{name} must be finite and in {interval}, got"
    below = f"a value {'<' if closed_low else '<='} {_number(low)}"
    above = f"a value {'>' if closed_high else '>='} {_number(high)}"
    return tuple(
        runtime_message(f"{head} {what} (traced)") for what in (below, above, "inf", "NaN")
    )


def _one_dimensional(name: str, value: ArrayLike, what: str) -> jax.Array:
    if isinstance(value, jax.Array | np.ndarray) or hasattr(value, "shape"):
        shape = tuple(np.shape(value))
    else:
        try:
            shape = np.shape(np.asarray(value, dtype=float))
        except (TypeError, ValueError):
            raise TypeError(f"{name} must be {what}, got {value!r}") from None
    if len(shape) > 1 or (len(shape) == 1 and shape[0] == 0):
        raise ValueError(f"{name} must be a scalar or a non-empty 1-D array, got shape {shape}")
    array = jnp.asarray(value)
    if not (jnp.issubdtype(array.dtype, jnp.floating) or jnp.issubdtype(array.dtype, jnp.integer)):
        raise TypeError(f"{name} must be real, got dtype {array.dtype}")
    array = array.astype(_float_dtype()) if not is_concrete(value) else array
    return jnp.atleast_1d(array)


def _prepare_vector(
    name: str, value: ArrayLike, high: float, closed_high: bool, what: str
) -> jax.Array:
    """A scalar or 1-D array of values in ``[0, high]`` as a 1-D float array (traceable)."""
    if is_concrete(value):
        array = np.asarray(value) if isinstance(value, jax.Array) else np.asarray(value, float)
        if array.ndim == 0:
            array = array[None]
        if array.ndim != 1 or array.size == 0:
            raise ValueError(
                f"{name} must be a scalar or a non-empty 1-D array, got shape {array.shape}"
            )
        check_range(name, array, 0.0, high, closed_high=closed_high, shape=None)
        dtype = _float_dtype()
        if isinstance(value, jax.Array) and value.ndim == 1 and value.dtype == dtype:
            return value  # already on the device: no second copy
        return jnp.asarray(array, dtype=dtype)
    vector = _one_dimensional(name, value, what).astype(_float_dtype())
    return checked_range(name, vector, 0.0, high, closed_high=closed_high)


def prepare_points(X: ArrayLike) -> jax.Array:
    """Output points X (scalar or ``(P,)``, in ``[0, 1]``) as a 1-D float array (traceable)."""
    return _prepare_vector("X", X, 1.0, True, "beam points in [0, 1]")


def prepare_frequencies(nu: ArrayLike) -> jax.Array:
    """Frequencies ν (scalar or ``(F,)``, ``≥ 0``) as a 1-D float array (traceable)."""
    return _prepare_vector("nu", nu, np.inf, False, "frequencies >= 0")


class TimeGrid(eqx.Module):
    """Equally spaced output times ``start + i (stop − start)/(num − 1)``, ``i < num``.

    The same times as ``jnp.linspace(start, stop, num)``, but known to be equally spaced even
    when ``start`` and ``stop`` are traced (arguments of the user's :func:`jax.jit`, batched by
    :func:`jax.vmap`), so the closed form evaluates them by its blocked products
    (:mod:`efn_jax._poles`) — ~√n_T exponentials per pole instead of n_T. A concrete array of
    equally spaced times is recognised by itself; a traced array is not, and takes the direct
    path. Methods other than ``closed`` receive ``times()``.

    Attributes:
        start: first time ``≥ 0`` (beam time ``Ωt``), scalar.
        stop: last time ``≥ start``, scalar.
        num: number of times (static, ``≥ 1``; ``num = 1`` is the single time ``start``).

    Example:
        >>> import jax, efn_jax
        >>> model = efn_jax.Model(tau=1e-2, zeta=0.11, gain=1.0)
        >>> tip = jax.jit(lambda t_end: efn_jax.response(
        ...     model, efn_jax.Step(1.0), efn_jax.TimeGrid(0.0, t_end, 400)).tip)
        >>> tip(20.0).shape
        (400,)
    """

    start: jax.Array = eqx.field(converter=lambda v: jnp.asarray(v, dtype=_float_dtype()))
    stop: jax.Array = eqx.field(converter=lambda v: jnp.asarray(v, dtype=_float_dtype()))
    num: int = eqx.field(static=True)

    def __check_init__(self) -> None:
        if isinstance(self.num, bool) or not isinstance(self.num, int | np.integer):
            raise TypeError(f"TimeGrid.num must be an integer, got {self.num!r}")
        if not 1 <= self.num <= 10**9:
            raise ValueError(f"TimeGrid.num must be in [1, 1e9], got {self.num}")
        for name in ("start", "stop"):
            if np.shape(getattr(self, name)) != ():
                raise ValueError(
                    f"TimeGrid.{name} must be a scalar, got shape {np.shape(getattr(self, name))}"
                )
        if is_concrete(self.start) and is_concrete(self.stop):
            start, stop = float(self.start), float(self.stop)
            if not (np.isfinite(start) and start >= 0.0):
                raise ValueError(f"TimeGrid.start must be finite and >= 0, got {start}")
            if not (np.isfinite(stop) and stop >= start):
                raise ValueError(f"TimeGrid.stop must be finite and >= start = {start}, got {stop}")

    @property
    def shape(self) -> tuple[int]:
        """``(num,)``, as for the array of times (the resource guards read it)."""
        return (self.num,)

    def times(self) -> jax.Array:
        """The times, shape ``(num,)`` (checked at run time when traced)."""
        start = checked_range("TimeGrid.start", self.start, 0.0)
        stop = self.stop
        if not is_concrete(stop) or not is_concrete(start):
            stop = eqx.error_if(
                stop,
                ~(jnp.isfinite(stop) & (stop >= start)),
                runtime_message(
                    "TimeGrid.stop must be finite and >= TimeGrid.start, got a value outside "
                    "(traced)"
                ),
            )
        if self.num == 1:
            return start[None]
        step = (stop - start) / (self.num - 1)
        return start + step * jnp.arange(self.num, dtype=start.dtype)


def as_times(T: ArrayLike | TimeGrid) -> ArrayLike:
    """The array of times of T (a :class:`TimeGrid` becomes ``T.times()``; others unchanged)."""
    return T.times() if isinstance(T, TimeGrid) else T


def prepare_times(T: ArrayLike | TimeGrid) -> tuple[jax.Array, bool]:
    """Output times (scalar or ``(n_T,)``, ``≥ 0``, non-decreasing) and whether they are uniform.

    Returns:
        ``(T, uniform)``: a 1-D float array, and ``True`` when T is a :class:`TimeGrid` or is
        concrete and equally spaced to 1e-12 of its span (then :mod:`efn_jax._poles` evaluates
        it by blocked products instead of one exponential per time and pole). A traced array
        is never assumed uniform.
    """
    if isinstance(T, TimeGrid):
        times = T.times()
        return times, T.num >= 8
    if is_concrete(T):
        array = check_time_grid("T", T)
        uniform = False
        if array.size >= 8:
            spacing = np.diff(array)
            span = array[-1] - array[0]
            uniform = bool(
                span > 0 and np.all(np.abs(spacing - span / (array.size - 1)) <= 1e-12 * span)
            )
        dtype = _float_dtype()
        if isinstance(T, jax.Array) and T.ndim == 1 and T.dtype == dtype:
            return T, uniform  # already on the device: no second copy
        return jnp.asarray(array, dtype=dtype), uniform
    times = _one_dimensional("T", T, "times >= 0").astype(_float_dtype())
    times = checked_range("T", times, 0.0, np.inf, closed_high=False)
    times = eqx.error_if(
        times,
        jnp.any(times[1:] < times[:-1]),
        runtime_message("T must be non-decreasing, got a decrease (traced)"),
    )
    return times, False


class InletLike(Protocol):
    """What the solvers read of an inlet: ``P_in(T)`` and the level held before ``T = 0``."""

    def __call__(self, T: ArrayLike) -> jax.Array: ...

    @property
    def initial_level(self) -> ArrayLike: ...


def inlet_values(inlet: InletLike, T: ArrayLike) -> jax.Array:
    """``P_in`` at T with the rest convention: ``initial_level`` at ``T ≤ 0``."""
    T = jnp.asarray(T)
    return jnp.where(T > 0, inlet(jnp.where(T > 0, T, 1.0)), inlet.initial_level)
