"""Channel layouts ``Φ(X)``: the normalised channel density along the beam.

``Φ = φ/φ*`` is the number of channel segments per unit length (paper eq. (6)); its sign says
on which side of the neutral plane the channels lie (negative: the far side), so it sets the
bending direction of eq. (3). The channel coordinate is the arc length (docs/physics.md)

    S(X) = ∫₀^X |Φ(ξ)| dξ + (L/l) X,        X_f(X) = S(X) / S(1),

which grows whichever side a channel is on. The paper's (9) uses Φ instead of |Φ|; with a
sign-changing Φ that is not monotone and cannot be a coordinate along the channel. For a
physically consistent layout (``l = l_f ∫ φ dx + L``) ``S(1) = 1`` and the normalisation is the
identity; for a layout given up to a scale factor (such as ``Ψ_k''``) the scale multiplies the
gain, and the channel still runs from ``X_f = 0`` (inlet, clamped end) to ``X_f = 1`` (sealed).

Every layout is an ``eqx.Module`` whose array fields are its parameters, evaluated and
integrated differentiably; the double integral ``I₂[f](X) = ∫₀^X ∫₀^η f dξ dη`` is computed as
``X ∫₀^X f − ∫₀^X ξ f`` with the layout-adapted quadrature of :mod:`efn_jax._quadrature`.
"""

from __future__ import annotations

import abc
from collections.abc import Callable
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from ._modes import _check_count, _eigenvalues_float64, mode_shape
from ._quadrature import PanelRule, panel_rule
from ._validate import check_final, check_range, check_real, is_concrete

__all__ = [
    "Chebyshev",
    "Layout",
    "ModeIsolating",
    "Sampled",
    "Segments",
    "Uniform",
]

DEFAULT_PANELS = 64
DEFAULT_ORDER = 12


class Layout(eqx.Module):
    """Abstract base: a channel density ``Φ(X)`` on ``0 ≤ X ≤ 1``.

    A subclass implements :meth:`__call__` (and :meth:`breakpoints` where Φ is not smooth);
    the quadrature, arc length and double integrals below follow from them. The concrete
    layouts are final (equinox's abstract/final pattern): subclass :class:`Layout`.
    """

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        check_final(cls, Layout)

    @abc.abstractmethod
    def __call__(self, X: ArrayLike) -> jax.Array:
        """``Φ(X)``, the shape of ``X``."""

    def breakpoints(self) -> np.ndarray:
        """Static interior points where Φ may be discontinuous or non-smooth."""
        return np.zeros(0)

    def rule(self, n_panels: int = DEFAULT_PANELS, order: int = DEFAULT_ORDER) -> PanelRule:
        """The quadrature rule adapted to this layout's breakpoints and sign changes."""
        return panel_rule(self, self.breakpoints(), n_panels=n_panels, order=order)

    def arc_length(self, X: ArrayLike) -> jax.Array:
        """``∫₀^X |Φ(ξ)| dξ`` (channel length per beam length, dimensionless), shape of X."""
        return _arc_length(self, _float_array(X))

    def channel_coordinate(
        self, X: ArrayLike, length_ratio: ArrayLike = 0.0, *, normalise: bool = True
    ) -> jax.Array:
        """Channel coordinate ``X_f(X)`` by arc length (module docstring).

        Args:
            X: beam coordinate, any shape, in ``[0, 1]``.
            length_ratio: ``L/l``, the beam length over the total channel length (≥ 0).
            normalise: divide by ``S(1)`` so that the channel ends at ``X_f = 1``.

        Returns:
            ``X_f`` with the shape of X.

        Example:
            >>> import efn_jax
            >>> round(float(efn_jax.Uniform().channel_coordinate(0.5)), 12)
            0.5
        """
        return _channel_coordinate(self, _float_array(X), _float_array(length_ratio), normalise)

    def double_integral(
        self, X: ArrayLike, f: Callable[[jax.Array], jax.Array] | None = None
    ) -> jax.Array:
        """``I₂[Φ f](X) = ∫₀^X ∫₀^η Φ(ξ) f(ξ) dξ dη`` at the points X.

        Args:
            X: beam coordinate(s), any shape.
            f: optional callable ``f(X)`` (vectorised); ``None`` means ``f ≡ 1``.

        Returns:
            Array with the shape of X.
        """
        return _double_integral(self, _float_array(X), f)

    def mean(self) -> jax.Array:
        """``∫₀¹ Φ dX`` (for a uniform layout, the paper's Φ̄)."""
        return _mean(self)


@eqx.filter_jit
def _arc_length(layout: Layout, X: jax.Array) -> jax.Array:
    rule = layout.rule()
    return rule.cumulative(jnp.abs(layout(rule.nodes)), X)


@eqx.filter_jit
def _channel_coordinate(
    layout: Layout, X: jax.Array, length_ratio: ArrayLike, normalise: bool
) -> jax.Array:
    rule = layout.rule()
    density = jnp.abs(layout(rule.nodes))
    S = rule.cumulative(density, X) + length_ratio * X
    if not normalise:
        return S
    return S / (rule.integrate(density) + length_ratio)


@eqx.filter_jit
def _double_integral(
    layout: Layout, X: jax.Array, f: Callable[[jax.Array], jax.Array] | None
) -> jax.Array:
    rule = layout.rule()
    values = layout(rule.nodes)
    if f is not None:
        values = values * f(rule.nodes)
    return double_integral_from_nodes(rule, values, X)


@eqx.filter_jit
def _mean(layout: Layout) -> jax.Array:
    rule = layout.rule()
    return rule.integrate(layout(rule.nodes))


def double_integral_from_nodes(rule: PanelRule, values: jax.Array, X: jax.Array) -> jax.Array:
    """``I₂[f](X) = X ∫₀^X f − ∫₀^X ξ f`` from node values ``(K, Q, ...)``; shape X.shape + ...."""
    trailing = values.shape[2:]
    nodes = rule.nodes.reshape(rule.nodes.shape + (1,) * len(trailing))
    first = rule.cumulative(values, X)
    moment = rule.cumulative(nodes * values, X)
    return X.reshape(X.shape + (1,) * len(trailing)) * first - moment


def double_integral_weights(rule: PanelRule, X: jax.Array) -> jax.Array:
    """Node weights of ``f ↦ I₂[f](X_p)``, shape ``(P, K, Q)`` (see
    :func:`double_integral_from_nodes`, which this equals as ``einsum("pkq,kq->p", ·, f)``)."""
    X = jnp.asarray(X).reshape(-1)
    first = rule.cumulative_weights(X)
    return (X[:, None, None] - rule.nodes[None]) * first


def _float_array(value: ArrayLike) -> jax.Array:
    try:
        array = jnp.asarray(value)
    except TypeError:
        raise TypeError(f"layout values must be real numbers, got {value!r}") from None
    if not jnp.issubdtype(array.dtype, jnp.floating):
        array = array.astype(jnp.result_type(float))
    return array


class Uniform(Layout):
    """Uniform density ``Φ(X) = Φ̄`` (paper §IV-A, B).

    Attributes:
        value: ``Φ̄`` (dimensionless, non-zero; negative puts the channels on the far side).
    """

    value: jax.Array = eqx.field(default=1.0, converter=_float_array)

    def __check_init__(self) -> None:
        check_real("Uniform.value", self.value)
        if is_concrete(self.value) and float(self.value) == 0.0:
            raise ValueError("Uniform.value must be non-zero (a layout with no channel), got 0.0")

    def __call__(self, X: ArrayLike) -> jax.Array:
        X = jnp.asarray(X)
        return jnp.full(X.shape, self.value, dtype=jnp.result_type(X, self.value))


class Segments(Layout):
    """Piecewise-constant density on S segments (signed).

    ``Φ(X) = values[s]`` for ``edges[s] ≤ X < edges[s+1]``. A manufactured layout with
    ``c_s`` channels in segment ``s`` of length ``ΔX`` has ``values[s] ∝ c_s / ΔX``.

    Attributes:
        values: densities, shape ``(S,)``; sign = side of the neutral plane.
        edges: segment edges, shape ``(S + 1,)`` from 0 to 1 (static; default equal segments).

    Example:
        >>> import efn_jax
        >>> layout = efn_jax.Segments([1.0, -1.0])
        >>> float(layout(0.75))
        -1.0
    """

    values: jax.Array = eqx.field(converter=_float_array)
    edges: tuple[float, ...] = eqx.field(static=True, default=None)

    def __init__(self, values: ArrayLike, edges: ArrayLike | None = None):
        self.values = _float_array(values)
        if self.values.ndim != 1 or self.values.shape[0] < 1:
            raise ValueError(
                f"Segments.values must be a non-empty 1-D array, got shape {self.values.shape}"
            )
        n = self.values.shape[0]
        if edges is None:
            edges = np.linspace(0.0, 1.0, n + 1)
        array = np.asarray(edges, dtype=np.float64)
        if array.shape != (n + 1,):
            raise ValueError(f"Segments.edges must have shape ({n + 1},), got {array.shape}")
        if not (array[0] == 0.0 and array[-1] == 1.0 and np.all(np.diff(array) > 0)):
            raise ValueError(
                f"Segments.edges must increase strictly from 0 to 1, got {array.tolist()}"
            )
        self.edges = tuple(float(e) for e in array)

    def __check_init__(self) -> None:
        check_real("Segments.values", self.values, shape=None)

    def breakpoints(self) -> np.ndarray:
        return np.asarray(self.edges[1:-1])

    def __call__(self, X: ArrayLike) -> jax.Array:
        X = jnp.asarray(X)
        inner = jnp.asarray(self.edges[1:-1], dtype=X.dtype if X.dtype != int else float)
        index = jnp.searchsorted(inner, X, side="right")
        return self.values[index]


class ModeIsolating(Layout):
    """The paper's mode-isolating layout ``Φ(X) = s Ψ_k''(X)`` (§IV-C).

    In the inviscid limit the modal excitation of mode n is ``∝ ∫Φ Ψ_n'' dX / α_n⁴`` and the
    ``Ψ_n''`` are orthogonal, so this layout excites mode k only.

    Attributes:
        mode: k ≥ 1 (static).
        scale: s; the default ``1/α_k²`` makes ``max |Φ| = 2``, of order one like a uniform layout.
    """

    mode: int = eqx.field(static=True)
    scale: jax.Array = eqx.field(default=None, converter=lambda v: v)

    def __init__(self, mode: int, scale: ArrayLike | None = None):
        self.mode = _check_count("ModeIsolating.mode", mode, maximum=2000)
        if scale is None:
            # numpy, not jax: a layout built under jax.jit must not stage its own constants
            scale = 1.0 / float(_eigenvalues_float64(self.mode)[-1]) ** 2
        self.scale = _float_array(scale)

    def __check_init__(self) -> None:
        check_real("ModeIsolating.scale", self.scale)

    def __call__(self, X: ArrayLike) -> jax.Array:
        X = _float_array(X)
        return self.scale * mode_shape(X, self.mode, derivative=2)[..., -1]


def chebyshev_series(coefficients: jax.Array, X: ArrayLike) -> jax.Array:
    """``Σ_j c_j T_j(2X − 1)`` by the Clenshaw recurrence (stable for any degree), shape of X."""
    X = _float_array(X)
    y = 2.0 * X - 1.0
    c = coefficients
    b1 = jnp.zeros_like(y)
    b2 = jnp.zeros_like(y)
    for j in range(c.shape[0] - 1, 0, -1):
        b1, b2 = 2.0 * y * b1 - b2 + c[j], b1
    return y * b1 - b2 + c[0]


class Chebyshev(Layout):
    """Smooth family for optimisation: ``Φ(X) = Σ_j c_j T_j(2X − 1)``.

    Attributes:
        coefficients: Chebyshev coefficients ``c_j``, shape ``(J,)``.
    """

    coefficients: jax.Array = eqx.field(converter=_float_array)

    def __check_init__(self) -> None:
        check_real("Chebyshev.coefficients", self.coefficients, shape=None)
        if self.coefficients.ndim != 1 or self.coefficients.shape[0] < 1:
            raise ValueError(
                "Chebyshev.coefficients must be a non-empty 1-D array, got shape "
                f"{self.coefficients.shape}"
            )

    def __call__(self, X: ArrayLike) -> jax.Array:
        return chebyshev_series(self.coefficients, X)


class Sampled(Layout):
    """Arbitrary samples of Φ, linearly interpolated (held constant outside).

    Attributes:
        X: sample positions (static), strictly increasing in ``[0, 1]``, at least two.
        values: ``Φ`` at the samples, shape ``(S,)`` (differentiable).
    """

    X: tuple[float, ...] = eqx.field(static=True)
    values: jax.Array = eqx.field(converter=_float_array)

    def __init__(self, X: ArrayLike, values: ArrayLike):
        x = np.asarray(X, dtype=np.float64)
        if x.ndim != 1 or x.size < 2:
            raise ValueError(f"Sampled.X must be 1-D with >= 2 entries, got shape {x.shape}")
        check_range("Sampled.X", x, 0.0, 1.0, shape=None)
        if np.any(np.diff(x) <= 0):
            raise ValueError("Sampled.X must be strictly increasing")
        self.X = tuple(float(v) for v in x)
        self.values = _float_array(values)

    def __check_init__(self) -> None:
        if is_concrete(self.values) and np.asarray(self.values).shape != (len(self.X),):
            raise ValueError(
                f"Sampled.values must have shape ({len(self.X)},), got "
                f"{np.asarray(self.values).shape}"
            )
        check_real("Sampled.values", self.values, shape=None)

    def breakpoints(self) -> np.ndarray:
        return np.asarray(self.X)

    def __call__(self, X: ArrayLike) -> jax.Array:
        X = _float_array(X)
        return jnp.interp(X, jnp.asarray(self.X, dtype=X.dtype), self.values)


def check_layout(layout: object) -> None:
    """Raise a clear error unless ``layout`` is a :class:`Layout` with a non-vanishing Φ."""
    if not isinstance(layout, Layout):
        raise TypeError(f"layout must be an efn_jax Layout, got {type(layout).__name__}")
    if is_concrete(*jax.tree_util.tree_leaves(layout)):
        total = float(jnp.abs(layout.mean()) + layout.arc_length(1.0))
        if not np.isfinite(total) or total == 0.0:
            raise ValueError(f"layout has no channel: ∫|Φ| dX = {total!r} (must be > 0)")


__all__ += ["check_layout", "double_integral_from_nodes", "double_integral_weights"]
