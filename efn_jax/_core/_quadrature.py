"""Composite Gauss–Legendre rules on [0, 1] that follow a layout's breakpoints and sign changes.

Every integral the model needs over the beam is of a function that is smooth between the
layout's breakpoints (segment ends, sample points) and the zeros of Φ (where ``|Φ|``, hence the
channel coordinate's slope, has a kink). The rule below splits ``[0, 1]`` at the breakpoints into
panels, splits every panel again at the first sign change of Φ found in it (or at its midpoint),
and puts ``Q`` Gauss–Legendre nodes on each sub-panel. The zero is located by bisection and then
polished by one Newton step that carries the gradient, so the rule is differentiable in the
layout's parameters (``dr/dθ = −∂_θΦ(r)/Φ'(r)``).

On each sub-panel the sampled values are expanded in Legendre polynomials, which gives exact
(to degree ``Q − 1``) cumulative integrals at arbitrary points: that is how the channel
coordinate ``X_f = ∫|Φ|`` and the double integral ``I₂[f](X) = X ∫₀^X f − ∫₀^X ξ f`` are evaluated.
"""

from __future__ import annotations

import functools
from collections.abc import Callable
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike, DTypeLike

__all__ = ["PanelRule", "panel_rule"]


@functools.lru_cache(maxsize=32)
def _gauss_legendre(order: int) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Nodes, weights on [−1, 1] and the node-values → Legendre-coefficients matrix."""
    t, w = np.polynomial.legendre.leggauss(order)
    vander = np.polynomial.legendre.legvander(t, order - 1)  # (Q, Q): L_j(t_i)
    to_coefficients = ((2.0 * np.arange(order) + 1.0) / 2.0)[:, None] * (vander * w[:, None]).T
    return t, w, to_coefficients


def _antiderivative_basis(t: Any, order: int, xp: Any = jnp) -> Any:
    """``A_j(t) = ∫_{−1}^t L_j``, ``j < order``, shape ``t.shape + (order,)``."""
    # A_0 = t + 1, A_j = (L_{j+1} − L_{j−1}) / (2j + 1).
    legendre = [xp.ones_like(t), t]
    for j in range(1, order):
        legendre.append(((2 * j + 1) * t * legendre[j] - j * legendre[j - 1]) / (j + 1))
    columns = [t + 1.0]
    for j in range(1, order):
        columns.append((legendre[j + 1] - legendre[j - 1]) / (2 * j + 1))
    return xp.stack(columns, axis=-1)


class PanelRule(eqx.Module):
    """A composite Gauss–Legendre rule on [0, 1] (see module docstring).

    Attributes:
        edges: sub-panel edges, shape ``(K + 1,)``, increasing from 0 to 1.
        nodes: quadrature nodes, shape ``(K, Q)``.
        weights: quadrature weights, shape ``(K, Q)`` (they sum to 1).
    """

    edges: jax.Array
    nodes: jax.Array
    weights: jax.Array
    order: int = eqx.field(static=True)

    def integrate(self, values: jax.Array) -> jax.Array:
        """``∫₀¹ f dX`` from node values of shape ``(K, Q, ...)``."""
        w = self.weights.reshape(self.weights.shape + (1,) * (values.ndim - 2))
        return jnp.sum(w * values, axis=(0, 1))

    def _local(self, X: jax.Array) -> tuple[jax.Array, jax.Array, jax.Array]:
        """Sub-panel index and local coordinate ``t ∈ [−1, 1]`` of each point in X."""
        n_sub = self.edges.shape[0] - 1
        k = jnp.clip(jnp.searchsorted(self.edges, X, side="right") - 1, 0, n_sub - 1)
        a, b = self.edges[k], self.edges[k + 1]
        t = jnp.clip(2.0 * (X - a) / (b - a) - 1.0, -1.0, 1.0)
        return k, t, b - a

    def cumulative(self, values: jax.Array, X: jax.Array) -> jax.Array:
        """``∫₀^X f`` at points X (any shape) from node values of shape ``(K, Q, ...)``.

        Exact when f is a polynomial of degree < Q on every sub-panel.
        """
        X = jnp.asarray(X)
        shape = X.shape
        X = X.reshape(-1)
        trailing = values.shape[2:]
        _, _, to_coefficients = _gauss_legendre(self.order)
        totals = self.integrate_panels(values)  # (K, ...)
        offsets = jnp.concatenate([jnp.zeros((1,) + trailing, totals.dtype), jnp.cumsum(totals, 0)])
        k, t, h = self._local(X)
        # Legendre coefficients of the panels holding X only (not of all K panels): the cost
        # is P·Q²·(...) instead of K·Q²·(...), which for one output point and M = 100 pressure
        # modes was most of the time of the model's operators.
        coefficients = jnp.einsum(
            "ji,pi...->pj...", jnp.asarray(to_coefficients, values.dtype), values[k]
        )
        basis = _antiderivative_basis(t, self.order)  # (P, Q)
        basis = basis.reshape(basis.shape + (1,) * len(trailing))
        local = jnp.sum(basis * coefficients, axis=1)
        scale = (0.5 * h).reshape(h.shape + (1,) * len(trailing))
        return (offsets[k] + scale * local).reshape(shape + trailing)

    def cumulative_weights(self, X: jax.Array) -> jax.Array:
        """The linear functionals ``f ↦ ∫₀^{X_p} f`` as node weights, shape ``(P, K, Q)``.

        ``einsum("pkq,kq->p", cumulative_weights(X), values) == cumulative(values, X)`` for
        1-D X: the full quadrature weights on the sub-panels below ``X_p``, the interpolant's
        weights on the sub-panel holding it, zeros above. With the weights, a family of
        integrands evaluated at the nodes is integrated by one matrix product.
        """
        X = jnp.asarray(X).reshape(-1)
        k, t, h = self._local(X)
        _, _, to_coefficients = _gauss_legendre(self.order)
        local = (0.5 * h)[:, None] * (
            _antiderivative_basis(t, self.order) @ jnp.asarray(to_coefficients, X.dtype)
        )  # (P, Q)
        panels = jnp.arange(self.nodes.shape[0])[None, :]
        below = (panels < k[:, None])[..., None]
        here = (panels == k[:, None])[..., None]
        return jnp.where(below, self.weights[None], 0.0) + jnp.where(here, local[:, None, :], 0.0)

    def integrate_panels(self, values: jax.Array) -> jax.Array:
        """Per-sub-panel integrals, shape ``(K, ...)``."""
        w = self.weights.reshape(self.weights.shape + (1,) * (values.ndim - 2))
        return jnp.sum(w * values, axis=1)

    def cumulative_at_nodes(self, values: jax.Array) -> jax.Array:
        """``∫₀^{x} f`` at every node ``x`` of the rule, shape ``(K, Q, ...)``."""
        t, _, to_coefficients = _gauss_legendre(self.order)
        # (Q, Q): ∫_{−1}^{t_i} of the interpolant through the node values.
        integration = _antiderivative_basis(t, self.order, xp=np) @ to_coefficients
        trailing = values.shape[2:]
        totals = self.integrate_panels(values)
        offsets = jnp.concatenate([jnp.zeros((1,) + trailing, totals.dtype), jnp.cumsum(totals, 0)])
        width = self.edges[1:] - self.edges[:-1]
        local = jnp.einsum("ij,kj...->ki...", jnp.asarray(integration, values.dtype), values)
        scale = (0.5 * width).reshape(width.shape + (1,) * (len(trailing) + 1))
        return offsets[:-1, None] + scale * local


def panel_rule(
    phi: Callable[[jax.Array], jax.Array],
    breakpoints: ArrayLike,
    n_panels: int = 64,
    order: int = 12,
    dtype: DTypeLike | None = None,
) -> PanelRule:
    """Build the layout-adapted composite rule (module docstring).

    Args:
        phi: the channel density, a callable ``Φ(X)`` vectorised over X.
        breakpoints: static interior points in (0, 1) where Φ may be non-smooth.
        n_panels: number of uniform panels before the breakpoints are added.
        order: Gauss–Legendre nodes per sub-panel ``Q``.
        dtype: floating dtype of the rule (default: JAX's default float).

    Returns:
        A :class:`PanelRule` with ``K = 2 × (number of panels)`` sub-panels.
    """
    dtype = dtype or jnp.result_type(float)
    uniform = np.linspace(0.0, 1.0, n_panels + 1)
    interior = np.asarray(breakpoints, dtype=np.float64).reshape(-1)
    interior = interior[(interior > 0.0) & (interior < 1.0)]
    edges = np.unique(np.concatenate([uniform, interior]))
    # Drop slivers produced by breakpoints that nearly coincide with the uniform grid.
    keep = np.concatenate([[True], np.diff(edges) > 1e-12])
    edges = edges[keep]
    edges[-1] = 1.0
    a = jnp.asarray(edges[:-1], dtype)
    b = jnp.asarray(edges[1:], dtype)
    if isinstance(phi, eqx.Module):
        # A layout: one compiled function, not ~40 eager operations (each lowered on first use).
        return _split_panels_compiled(phi, a, b, order)
    return _split_panels(phi, a, b, order)


@eqx.filter_jit
def _split_panels_compiled(
    phi: Callable[[jax.Array], jax.Array], a: jax.Array, b: jax.Array, order: int
) -> PanelRule:
    return _split_panels(phi, a, b, order)


def _split_panels(
    phi: Callable[[jax.Array], jax.Array], a: jax.Array, b: jax.Array, order: int
) -> PanelRule:
    """Split each panel ``[a_i, b_i]`` at Φ's first sign change in it (or its midpoint)."""
    dtype = a.dtype
    t_np, w_np, _ = _gauss_legendre(order)
    t, w = jnp.asarray(t_np, dtype), jnp.asarray(w_np, dtype)

    probe = a[:, None] + (b - a)[:, None] * (t[None, :] + 1.0) / 2.0  # (P, Q)
    values = phi(probe)
    sign = jnp.sign(values)
    change = sign[:, :-1] * sign[:, 1:] < 0
    has_root = jnp.any(change, axis=1)
    first = jnp.argmax(change, axis=1)
    rows = jnp.arange(probe.shape[0])
    lo = jnp.where(has_root, probe[rows, first], a)
    hi = jnp.where(has_root, probe[rows, jnp.minimum(first + 1, order - 1)], b)
    lo, hi = jax.lax.stop_gradient(lo), jax.lax.stop_gradient(hi)
    f_lo = jax.lax.stop_gradient(phi(lo))

    def bisect(
        _: int, bracket: tuple[jax.Array, jax.Array, jax.Array]
    ) -> tuple[jax.Array, jax.Array, jax.Array]:
        lo, hi, f_lo = bracket
        mid = 0.5 * (lo + hi)
        f_mid = phi(mid)
        left = jnp.sign(f_mid) == jnp.sign(f_lo)
        return (jnp.where(left, mid, lo), jnp.where(left, hi, mid), jnp.where(left, f_mid, f_lo))

    lo, hi, _ = jax.lax.fori_loop(0, 60, bisect, (lo, hi, f_lo))
    root0 = jax.lax.stop_gradient(0.5 * (lo + hi))
    # One Newton step carries dr/dθ = −∂θΦ/Φ' (the value is already converged).
    value, slope = jax.jvp(phi, (root0,), (jnp.ones_like(root0),))
    safe_slope = jnp.where(slope == 0, 1.0, slope)
    root = root0 - jnp.where(slope == 0, 0.0, value / safe_slope)
    root = jnp.clip(root, lo, hi)
    split = jnp.where(has_root, root, 0.5 * (a + b))
    split = jnp.clip(split, a + 1e-3 * (b - a), b - 1e-3 * (b - a))

    sub_a = jnp.stack([a, split], axis=1).reshape(-1)
    sub_b = jnp.stack([split, b], axis=1).reshape(-1)
    width = sub_b - sub_a
    nodes = sub_a[:, None] + width[:, None] * (t[None, :] + 1.0) / 2.0
    weights = 0.5 * width[:, None] * w[None, :]
    all_edges = jnp.concatenate([sub_a, sub_b[-1:]])
    return PanelRule(edges=all_edges, nodes=nodes, weights=weights, order=order)
