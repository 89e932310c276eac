"""Where the chambers of a layout go: quantiles of the arc length, then the walls.

**Placement** (quantiles of the arc length). A layout with ``∫|Φ| dX = A`` holds
``n = φ* L A`` chambers. Chamber i is put where the normalised arc length reaches the middle
of its share, ``∫₀^{X_i}|Φ| / ∫₀¹|Φ| = (i − ½)/n``, and takes the sign of Φ there: the discrete
pattern with the same cumulative channel count as Φ to within ½ chamber.

**Walls.** The placement is projected onto the walls' set (pitch ``p = b + w_min`` between
neighbours, end walls; :mod:`efn_jax._design._chambers`) in the least-squares sense: with
``y_i = x_i − i p`` the constraints read "y non-decreasing in a box", whose L2 projection is the
isotonic regression (pool-adjacent-violators) clipped to the box (:func:`project_centres`, also
as a traceable JAX function for refinement, :func:`project_centres_jax`).

**Several networks** (:func:`joint_chamber_pattern`) share one beam: their chambers obey the
one pitch between *any* two chambers, so the joint density ``Σ_i|Φ_i| ≤ Φ_max`` bounds them
together (:func:`joint_budget` scales all budgets by one factor to meet it). Each network's
chambers are put at its own quantiles, then all are projected together onto the walls' set and
keep their network label.

Example:
    >>> import efn_jax
    >>> act = efn_jax.Actuator.gamus2018()
    >>> geom = efn_jax.ChamberGeometry.from_actuator(act)
    >>> pattern = efn_jax.chamber_pattern(efn_jax.Uniform(float(act.phi_bar)), geom)
    >>> pattern.n_chambers
    25
"""

from __future__ import annotations

import math

import jax
import jax.numpy as jnp
import numpy as np

from .._core._layouts import Layout
from ._chambers import ChamberGeometry, ChamberPattern

__all__ = [
    "chamber_pattern",
    "joint_budget",
    "joint_chamber_pattern",
    "project_centres",
    "project_centres_jax",
]


def _isotonic(y: np.ndarray) -> np.ndarray:
    """Least-squares non-decreasing fit (pool adjacent violators)."""
    values, weights, counts = [], [], []
    for v in y:
        values.append(float(v))
        weights.append(1.0)
        counts.append(1)
        while len(values) > 1 and values[-2] > values[-1]:
            w = weights[-2] + weights[-1]
            v = (weights[-2] * values[-2] + weights[-1] * values[-1]) / w
            c = counts[-2] + counts[-1]
            del values[-1], weights[-1], counts[-1]
            values[-1], weights[-1], counts[-1] = v, w, c
    return np.repeat(values, counts)


def _invert_arc(layout: Layout, targets: np.ndarray, iterations: int = 60) -> np.ndarray:
    """X with ``∫₀^X|Φ| / ∫₀¹|Φ| = targets`` by vectorised bisection (the arc is monotone)."""
    total = float(layout.arc_length(1.0))
    lo, hi = np.zeros_like(targets), np.ones_like(targets)
    for _ in range(iterations):
        mid = 0.5 * (lo + hi)
        below = np.asarray(layout.arc_length(jnp.asarray(mid))) / total < targets
        lo, hi = np.where(below, mid, lo), np.where(below, hi, mid)
    return 0.5 * (lo + hi)


def chamber_pattern(layout: Layout, geometry: ChamberGeometry, n_chambers=None) -> ChamberPattern:
    """The chamber pattern of a layout (module docstring: quantiles, then the wall projection).

    Args:
        layout: any :class:`~efn_jax.Layout`, in the actuator's units (``Φ = φ/φ*``).
        geometry: a :class:`ChamberGeometry` (e.g. ``ChamberGeometry.from_actuator(act)``).
        n_chambers: how many chambers; default ``round(φ* L ∫|Φ| dX)``, the layout's own
            channel budget. Any other count rescales the layout's budget to it.

    Returns:
        A :class:`ChamberPattern` whose ``displacement_mm`` says how far the walls moved each
        chamber from its quantile position.

    Raises:
        ValueError: if the chambers cannot fit with the walls (more than ``max_chambers``).
    """
    if not isinstance(layout, Layout):
        raise TypeError(f"layout must be an efn_jax Layout, got {type(layout).__name__}")
    arc = float(layout.arc_length(1.0))
    if not (math.isfinite(arc) and arc > 0):
        raise ValueError(f"layout has no channel: ∫|Φ| dX = {arc!r}")
    if n_chambers is None:
        n = round(geometry.chambers_per_unit_phi * arc)
        if n < 1:
            raise ValueError(
                f"the layout holds {geometry.chambers_per_unit_phi * arc:.3g} chambers (< 1/2): "
                "give n_chambers"
            )
    else:
        if isinstance(n_chambers, bool) or not isinstance(n_chambers, int | np.integer):
            raise ValueError(f"n_chambers must be an integer >= 1, got {n_chambers!r}")
        n = int(n_chambers)
        if n < 1:
            raise ValueError(f"n_chambers must be an integer >= 1, got {n}")
    if n > geometry.max_chambers:
        raise ValueError(
            f"n_chambers = {n} does not fit: at most {geometry.max_chambers} chambers of "
            f"{geometry.chamber_width_mm:.3g} mm with {geometry.min_wall_mm:.3g} mm walls fit in "
            f"L = {geometry.L_mm:.4g} mm"
        )
    target, side = _quantiles(layout, geometry, n)
    x = project_centres(target, geometry)
    return ChamberPattern(geometry, x, side, displacement_mm=x - target)


def _quantiles(layout: Layout, geometry: ChamberGeometry, n: int):
    """Chamber i's quantile position ``X_i L`` (mm) and the sign of Φ there (docstring)."""
    X = _invert_arc(layout, (np.arange(n) + 0.5) / n)
    phi = np.asarray(layout(jnp.asarray(X)))
    return X * geometry.L_mm, np.where(phi < 0, -1, 1)


def project_centres(target: np.ndarray, geometry: ChamberGeometry) -> np.ndarray:
    """The L2-nearest centres to ``target`` (sorted, mm) with pitch and end walls (docstring)."""
    n = target.size
    p = geometry.pitch_mm
    lo, hi = geometry.bounds_mm
    shift = np.arange(n) * p
    y = np.clip(_isotonic(target - shift), lo, hi - (n - 1) * p)
    x = y + shift
    # Rounding in y + shift can leave a gap a few ulp short of the pitch: nudge forwards.
    for i in range(1, n):
        x[i] = max(x[i], x[i - 1] + p)
    return x


def _isotonic_jax(y: jax.Array) -> jax.Array:
    """:func:`_isotonic` as a traceable JAX function: the same blocks, merged in the same order
    by the same formula, in fixed-size arrays (XLA may fuse a product and a sum into one
    rounding, so the pooled values agree to an ulp or two, not always bit for bit)."""
    n = y.shape[0]
    dtype = y.dtype

    def push(i, carry):
        values, weights, counts, top = carry
        values, weights, counts = (
            values.at[top].set(y[i]),
            weights.at[top].set(1.0),
            counts.at[top].set(1),
        )

        def violated(c):
            values, _, _, top = c
            return (top > 0) & (values[jnp.maximum(top - 1, 0)] > values[top])

        def merge(c):
            values, weights, counts, top = c
            w = weights[top - 1] + weights[top]
            v = (weights[top - 1] * values[top - 1] + weights[top] * values[top]) / w
            values, weights = values.at[top - 1].set(v), weights.at[top - 1].set(w)
            counts = counts.at[top - 1].set(counts[top - 1] + counts[top])
            return values, weights, counts, top - 1

        values, weights, counts, top = jax.lax.while_loop(
            violated, merge, (values, weights, counts, top)
        )
        return values, weights, counts, top + 1

    init = (jnp.zeros(n, dtype), jnp.zeros(n, dtype), jnp.zeros(n, jnp.int32), jnp.asarray(0))
    values, _, counts, top = jax.lax.fori_loop(0, n, push, init)
    ends = jnp.cumsum(jnp.where(jnp.arange(n) < top, counts, 0))
    block = jnp.searchsorted(ends, jnp.arange(n), side="right")
    return values[block]


def project_centres_jax(target: jax.Array, geometry: ChamberGeometry) -> jax.Array:
    """:func:`project_centres` as a traceable JAX function (refinement's projection inside the
    compiled step; the same centres to a few ulp)."""
    n = target.shape[0]
    p = geometry.pitch_mm
    lo, hi = geometry.bounds_mm
    shift = jnp.arange(n) * p
    y = jnp.clip(_isotonic_jax(target - shift), lo, hi - (n - 1) * p)
    x = y + shift

    def nudge(previous, xi):
        xi = jnp.maximum(xi, previous + p)
        return xi, xi

    # Rounding in y + shift can leave a gap a few ulp short of the pitch: nudge forwards.
    _, rest = jax.lax.scan(nudge, x[0], x[1:])
    return jnp.concatenate([x[:1], rest])


def _grid_with_breaks(layouts) -> np.ndarray:
    X = np.linspace(0.0, 1.0, 4001)
    breaks = [np.asarray(lay.breakpoints(), float).reshape(-1) for lay in layouts]
    extra = np.concatenate([np.concatenate([b - 1e-12, b + 1e-12]) for b in breaks] + [X[:0]])
    return np.unique(np.clip(np.concatenate([X, extra]), 0.0, 1.0))


def joint_budget(layouts, geometry: ChamberGeometry) -> dict:
    """How many chambers each of several networks gets when they share one beam.

    Each network's own budget is ``φ* L ∫|Φ_i| dX``; sharing the beam, their chambers together
    obey the one pitch ``p``, so the **joint density** ``Σ_i |Φ_i(X)|`` must stay below
    ``Φ_max`` and the total below ``max_chambers``. All budgets are scaled by the one factor
    ``s = min(1, Φ_max / max_X Σ_i|Φ_i|, max_chambers / Σ_i n_i)`` (the networks keep their
    proportions; a pure rescaling leaves each network's τ-fixed leakage unchanged), then
    rounded (at least one chamber each; the largest trimmed until the total fits).

    Args:
        layouts: one :class:`~efn_jax.Layout` per network (signed: Φ < 0 on the far side).
        geometry: the shared :class:`ChamberGeometry`.

    Returns:
        ``{"own": [φ* L ∫|Φ_i|], "joint_peak_density": max Σ|Φ_i| (sampled on 4001 points and
        the breakpoints), "phi_max", "scale": s, "n_chambers": [n_i]}``.

    Raises:
        ValueError: a layout without channel, or more networks than chambers fit.
    """
    layouts = list(layouts)
    if not layouts:
        raise ValueError("layouts must give one layout per network, got none")
    own = []
    for i, lay in enumerate(layouts, start=1):
        if not isinstance(lay, Layout):
            raise TypeError(f"layouts[{i - 1}] must be an efn_jax Layout, got {type(lay).__name__}")
        arc = float(lay.arc_length(1.0))
        if not (math.isfinite(arc) and arc > 0):
            raise ValueError(f"network {i}'s layout has no channel: ∫|Φ| dX = {arc!r}")
        own.append(geometry.chambers_per_unit_phi * arc)
    if len(layouts) > geometry.max_chambers:
        raise ValueError(
            f"{len(layouts)} networks need one chamber each, but only {geometry.max_chambers} fit"
        )
    X = jnp.asarray(_grid_with_breaks(layouts))
    peak = float(np.max(sum(np.abs(np.asarray(lay(X))) for lay in layouts)))
    scale = min(1.0, geometry.phi_max / peak, geometry.max_chambers / sum(own))
    n = [max(1, round(scale * o)) for o in own]
    while sum(n) > geometry.max_chambers:
        n[int(np.argmax(n))] -= 1
    return {
        "own": own,
        "joint_peak_density": peak,
        "phi_max": geometry.phi_max,
        "scale": scale,
        "n_chambers": n,
    }


def joint_chamber_pattern(layouts, geometry: ChamberGeometry, n_chambers=None) -> ChamberPattern:
    """The chambers of several networks placed together on one beam, each labelled.

    Each network's chambers are first put at its own quantiles (as :func:`chamber_pattern`);
    then all of them, sorted along the beam, are projected together onto the walls' set (the
    pitch ``p = b + w_min`` between **any** two chambers, whatever their networks, and the end
    walls), so the networks' chambers interleave where both have channel. Chamber i keeps its
    network label and its side (the sign of its own Φ at its quantile).

    Args:
        layouts: one :class:`~efn_jax.Layout` per network (signed: Φ < 0 on the far side).
        geometry: the shared :class:`ChamberGeometry`.
        n_chambers: chambers per network (a sequence of integers ≥ 1); default
            :func:`joint_budget`'s.

    Returns:
        A :class:`ChamberPattern` with ``network`` labels ``1 … len(layouts)``.

    Raises:
        ValueError: a count that is not an integer ≥ 1, or a total that does not fit.
    """
    layouts = list(layouts)
    if n_chambers is None:
        counts = joint_budget(layouts, geometry)["n_chambers"]
    else:
        counts = list(n_chambers)
        if len(counts) != len(layouts):
            raise ValueError(
                f"n_chambers must give one count per network ({len(layouts)}), got {len(counts)}"
            )
        for i, c in enumerate(counts):
            if isinstance(c, bool) or not isinstance(c, int | np.integer) or c < 1:
                raise ValueError(f"n_chambers[{i}] must be an integer >= 1, got {c!r}")
    total = int(sum(counts))
    if total > geometry.max_chambers:
        raise ValueError(
            f"n_chambers = {list(counts)} (total {total}) does not fit: at most "
            f"{geometry.max_chambers} chambers of {geometry.chamber_width_mm:.3g} mm with "
            f"{geometry.min_wall_mm:.3g} mm walls fit in L = {geometry.L_mm:.4g} mm"
        )
    targets, sides, labels = [], [], []
    for k, (lay, n) in enumerate(zip(layouts, counts), start=1):
        if not isinstance(lay, Layout):
            raise TypeError(f"layouts[{k - 1}] must be an efn_jax Layout, got {type(lay).__name__}")
        t, s = _quantiles(lay, geometry, int(n))
        targets.append(t)
        sides.append(s)
        labels.append(np.full(int(n), k))
    target, side, network = (np.concatenate(v) for v in (targets, sides, labels))
    order = np.lexsort((network, target))  # along the beam; ties by network
    target, side, network = target[order], side[order], network[order]
    x = project_centres(target, geometry)
    return ChamberPattern(geometry, x, side, displacement_mm=x - target, network=network)
