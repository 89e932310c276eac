"""The planner's modal data: layout integrals of the modes in numpy float64 (no JAX).

Every quantity is a closed form of the modal structure (:mod:`efn_jax._core._model`)
evaluated with numpy — ``α_n`` and ``Ψ_n`` in their overflow-free form, the layout integrals
``j_nm``, ``g_n``, ``h_n`` and ``d_m(X)`` on a layout-adapted Gauss–Legendre rule — for the
first ``N_MAX`` beam and ``M_C`` pressure modes at a few output points. They do not depend on
τ, ζ or K and are cached per layout, ``L/l`` and points. The estimates use the
Euler–Bernoulli modes whatever the beam theory (the theory's own error is estimated from its
spectrum, :mod:`efn_jax._analysis._beam_choice`).
"""

from __future__ import annotations

import dataclasses
from collections import OrderedDict

import numpy as np

from .._core._layouts import DEFAULT_ORDER, Chebyshev, ModeIsolating, Sampled, Segments, Uniform
from .._core._model import default_panels
from .._core._modes import _eigenvalues_float64, _shape_from_alpha
from .._core._quadrature import _antiderivative_basis, _gauss_legendre

__all__ = ["M_C", "N_MAX", "Modal", "layout_values", "modal_data", "shape"]

N_MAX = 48  # beam modes examined by the estimates
M_C = 512  # pressure modes computed exactly by the estimates (quadrature-resolved)


def shape(X, alpha, derivative):
    """``Ψ^{(k)}(X)`` in the overflow-free form of :mod:`efn_jax._modes`, numpy float64."""
    return _shape_from_alpha(X, alpha, derivative, xp=np)


def layout_values(layout, x):
    """``Φ(x)`` in numpy for the library's layouts; any other layout is evaluated once by JAX."""
    if isinstance(layout, Uniform):
        return np.full(x.shape, float(layout.value))
    if isinstance(layout, Segments):
        inner = np.asarray(layout.edges[1:-1], float)
        return np.asarray(layout.values, float)[np.searchsorted(inner, x, side="right")]
    if isinstance(layout, Chebyshev):
        return np.polynomial.chebyshev.chebval(2.0 * x - 1.0, np.asarray(layout.coefficients))
    if isinstance(layout, ModeIsolating):
        alpha = _eigenvalues_float64(layout.mode)[-1:]
        return float(layout.scale) * shape(x[..., None], alpha, 2)[..., 0]
    if isinstance(layout, Sampled):
        return np.interp(x, np.asarray(layout.X), np.asarray(layout.values, float))
    import jax.numpy as jnp

    return np.asarray(layout(jnp.asarray(x)), float)


@dataclasses.dataclass(frozen=True)
class Modal:
    """Layout integrals of N_MAX beam and M_C pressure modes at the points Xe."""

    omega: np.ndarray  # (N,) α_n²
    beta: np.ndarray  # (M,)
    j: np.ndarray  # (N, M)
    h: np.ndarray  # (N,)
    psi: np.ndarray  # (P, N) Ψ_n(Xe)
    d: np.ndarray  # (P, M) I₂[Φ sin(β_m X_f)](Xe)
    i2_max: float  # max_X |I₂[Φ](X)|
    g: np.ndarray  # (N,) g_n = α_n⁻⁴ ∫ Φ Ψ_n'' dX
    psi_tip: np.ndarray  # (N,) Ψ_n(1)
    i2_tip: float  # I₂[Φ](1)


_CACHE: OrderedDict = OrderedDict()


def modal_data(layout, length_ratio: float, Xe: np.ndarray) -> Modal:
    """The τ-, ζ- and K-independent modal data, cached per layout, L/l and points."""
    import jax

    leaves, treedef = jax.tree_util.tree_flatten(layout)
    key = (
        str(treedef),
        tuple(np.asarray(v, float).tobytes() for v in leaves),
        float(length_ratio),
        Xe.tobytes(),
    )
    if key in _CACHE:
        _CACHE.move_to_end(key)
        return _CACHE[key]
    data = compute_modal(layout, length_ratio, Xe)
    _CACHE[key] = data
    if len(_CACHE) > 8:
        _CACHE.popitem(last=False)
    return data


def compute_modal(layout, length_ratio, Xe):
    order = DEFAULT_ORDER
    t, w, to_coefficients = _gauss_legendre(order)
    # Sub-panels of width 1/(2·panels) (the Model's rule), cut at the layout's breakpoints and at
    # the output points, so that ∫₀^X over whole sub-panels is exact.
    edges = np.concatenate(
        [
            np.linspace(0.0, 1.0, 2 * default_panels(M_C) + 1),
            np.asarray(layout.breakpoints(), float).reshape(-1),
            Xe,
        ]
    )
    edges = np.unique(edges[(edges >= 0.0) & (edges <= 1.0)])
    edges = edges[np.concatenate([[True], np.diff(edges) > 1e-12])]
    edges[0], edges[-1] = 0.0, 1.0

    def nodes_of(edges):
        a, b = edges[:-1], edges[1:]
        return a[:, None] + (b - a)[:, None] * (t[None, :] + 1.0) / 2.0

    # |Φ| has a kink where Φ changes sign: cut the sub-panel there (bisection in numpy).
    nodes = nodes_of(edges)
    phi = layout_values(layout, nodes)
    change = np.sign(phi[:, :-1]) * np.sign(phi[:, 1:]) < 0
    rows = np.flatnonzero(change.any(axis=1))
    if rows.size:
        first = np.argmax(change[rows], axis=1)
        lo, hi = nodes[rows, first], nodes[rows, first + 1]
        f_lo = layout_values(layout, lo)
        for _ in range(60):
            mid = 0.5 * (lo + hi)
            f_mid = layout_values(layout, mid)
            left = np.sign(f_mid) == np.sign(f_lo)
            lo, hi, f_lo = (
                np.where(left, mid, lo),
                np.where(left, hi, mid),
                np.where(left, f_mid, f_lo),
            )
        edges = np.unique(np.concatenate([edges, 0.5 * (lo + hi)]))
        nodes = nodes_of(edges)
        phi = layout_values(layout, nodes)
    width = np.diff(edges)
    weights = 0.5 * width[:, None] * w[None, :]

    # channel coordinate X_f at the nodes: cumulative ∫|Φ| through the Legendre interpolant
    integration = _antiderivative_basis(t, order, xp=np) @ to_coefficients  # (Q, Q)
    density = np.abs(phi)
    panel_totals = np.sum(weights * density, axis=1)
    offsets = np.concatenate([[0.0], np.cumsum(panel_totals)])
    S = offsets[:-1, None] + 0.5 * width[:, None] * (density @ integration.T)
    S = S + length_ratio * nodes
    X_f = (S / (offsets[-1] + length_ratio)).reshape(-1)

    alpha = _eigenvalues_float64(N_MAX)
    beta = (2.0 * np.arange(1, M_C + 1) - 1.0) * np.pi / 2.0
    s = nodes.reshape(-1)
    wphi = (weights * phi).reshape(-1)
    curvature = shape(s[:, None], alpha[None, :], 2) / alpha[None, :] ** 4  # (Q, N)
    sines = np.sin(X_f[:, None] * beta[None, :])  # (Q, M)
    weighted = wphi[:, None] * curvature
    j = weighted.T @ sines
    g = weighted.sum(axis=0)
    h = g - j @ (2.0 / beta)
    # d_m(X) = ∫₀^X (X − s) Φ(s) sin(β_m X_f(s)) ds: exact sums, X being sub-panel edges
    lever = np.where(s[None, :] < Xe[:, None], Xe[:, None] - s[None, :], 0.0)  # (P, Q)
    d = (lever * wphi[None, :]) @ sines
    psi = shape(Xe[:, None], alpha[None, :], 0)
    # I₂[Φ] at every sub-panel edge: X ∫₀^X Φ − ∫₀^X ξΦ
    first = np.concatenate([[0.0], np.cumsum(np.sum(weights * phi, axis=1))])
    moment = np.concatenate([[0.0], np.cumsum(np.sum(weights * phi * nodes, axis=1))])
    i2 = edges * first - moment
    i2_max = float(np.max(np.abs(i2)))
    psi_tip = shape(np.ones((1, 1)), alpha[None, :], 0)[0]
    return Modal(
        omega=alpha**2,
        beta=beta,
        j=j,
        h=h,
        psi=psi,
        d=d,
        i2_max=i2_max,
        g=g,
        psi_tip=psi_tip,
        i2_tip=float(i2[-1]),
    )


# -- inlets -----------------------------------------------------------------------------------
