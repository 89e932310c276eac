"""Layouts of chamber patterns: a layout rescaled, and the pattern differentiable in its centres.

:class:`ScaledLayout` rescales any layout (the continuous design scaled to a pattern's channel
budget, or flipped to the far side). :class:`ChamberLayout` is a pattern's buildable layout
with the chamber centres as an array, whose quadrature panels end at the chamber edges, so the
model's integrals are exact and differentiable functions of the centres (what refinement,
:func:`efn_jax.refine_pattern`, descends).
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._core._layouts import Layout
from .._core._quadrature import PanelRule, _gauss_legendre
from ._chambers import ChamberPattern

__all__ = ["ChamberLayout", "ScaledLayout"]


class ScaledLayout(Layout):
    """``Φ(X) = factor · base(X)``: any layout rescaled (its breakpoints kept).

    Attributes:
        base: the layout; factor: the scale (dimensionless).
    """

    base: Layout
    factor: jax.Array

    def __call__(self, X):
        return self.factor * self.base(X)

    def breakpoints(self):
        return self.base.breakpoints()


class ChamberLayout(Layout):
    """A chamber pattern's buildable layout, differentiable in the chamber centres.

    ``Φ = s_i ρ`` on ``[c_i − h, c_i + h]`` and zero elsewhere, with ``ρ = 1/(φ* b)`` (per
    metre → dimensionless: ``1e3/(φ* b_mm)``), ``h = b/(2L)``: the same function as
    :meth:`ChamberPattern.layout`, but the centres are an array (traced), not static edges. Its
    :meth:`rule` puts panel edges at the chamber edges as traced values (the uniform grid and
    the chamber edges sorted together, each panel halved: Φ is constant on a panel), so every
    integral of the model is an exact function of the centres, and its derivative is carried by
    the panels' widths and nodes. Centres must keep their order and not overlap (the walls).

    Attributes:
        centres: ``c_i = x_i/L``, shape ``(n,)``, increasing.
        sides: ``s_i = ±1`` (float), shape ``(n,)``.
        half: ``h = b/(2L)`` (static); density: ``ρ`` (static).
    """

    centres: jax.Array
    sides: jax.Array
    half: float = eqx.field(static=True)
    density: float = eqx.field(static=True)

    @classmethod
    def of(cls, pattern: ChamberPattern) -> ChamberLayout:
        """The layout of a one-network :class:`ChamberPattern` (or ``of_network(i)``'s)."""
        if pattern.n_networks != 1:
            raise ValueError(
                f"ChamberLayout.of needs one network, got {pattern.n_networks}: "
                "use pattern.of_network(i)"
            )
        g = pattern.geometry
        return cls(
            jnp.asarray(pattern.x_mm / g.L_mm),
            jnp.asarray(pattern.side, dtype=float),
            0.5 * g.chamber_width_mm / g.L_mm,
            1e3 / (g.phi_star * g.chamber_width_mm),
        )

    def _edges(self):
        return jnp.stack([self.centres - self.half, self.centres + self.half], 1).reshape(-1)

    def breakpoints(self) -> np.ndarray:
        """The chamber edges, when the centres are concrete.

        Raises:
            ValueError: under a trace: a computation that needs static breakpoints (e.g. the
                inviscid objectives' fixed rule) cannot follow moving chambers; use
                :meth:`ChamberPattern.layout` there, or a viscous/FRF objective.
        """
        try:
            return np.asarray(self._edges(), dtype=np.float64)
        except jax.errors.TracerArrayConversionError:
            raise ValueError(
                "ChamberLayout.breakpoints: the chamber centres are traced, and this "
                "computation needs static breakpoints (the inviscid objectives' fixed rule); "
                "refine with an objective that integrates on the model's rule (viscous "
                "Isolate, PeakAt, MatchMagnitude)"
            ) from None

    def __call__(self, X):
        X = jnp.asarray(X)
        index = jnp.searchsorted(self._edges(), X, side="right")
        chamber = jnp.clip((index - 1) // 2, 0, self.centres.shape[0] - 1)
        return jnp.where(index % 2 == 1, self.sides[chamber] * self.density, 0.0)

    def rule(self, n_panels: int = 64, order: int = 12) -> PanelRule:
        """Panels at the (traced) chamber edges and a uniform grid, each halved (docstring)."""
        t_np, w_np, _ = _gauss_legendre(order)
        dtype = self.centres.dtype
        t, w = jnp.asarray(t_np, dtype), jnp.asarray(w_np, dtype)
        grid = jnp.linspace(0.0, 1.0, n_panels + 1, dtype=dtype)
        edges = jnp.sort(jnp.concatenate([grid, jnp.clip(self._edges(), 0.0, 1.0)]))
        a, b = edges[:-1], edges[1:]
        mid = 0.5 * (a + b)
        sub_a = jnp.stack([a, mid], 1).reshape(-1)
        sub_b = jnp.stack([mid, b], 1).reshape(-1)
        width = sub_b - sub_a
        nodes = sub_a[:, None] + width[:, None] * (t[None, :] + 1.0) / 2.0
        weights = 0.5 * width[:, None] * w[None, :]
        return PanelRule(
            edges=jnp.concatenate([sub_a, sub_b[-1:]]), nodes=nodes, weights=weights, order=order
        )
