"""From a channel density Φ(X) to the chamber pattern a lab moulds, and what building costs.

The pieces (docs/physics.md): :mod:`efn_jax._design._chambers` (the geometry and the pattern),
:mod:`efn_jax._design._placement` (quantiles, walls, several networks),
:mod:`efn_jax._design._chamber_layouts` (the differentiable chamber layout),
:mod:`efn_jax._design._refine` (refinement of the positions by the design loop) and
:mod:`efn_jax._io._chamber_files` (the table, SVG and DXF). Here: the continuous-to-buildable
loss (:func:`fabrication_loss`) and the table read back (:func:`read_chamber_table`; the CSV
stores every number with 17 significant digits, so reading it back rebuilds the identical
layout, and the identical leakage and stroke).

Example:
    >>> import efn_jax
    >>> act = efn_jax.Actuator.gamus2018()
    >>> geom = efn_jax.ChamberGeometry.from_actuator(act)
    >>> pattern = efn_jax.chamber_pattern(efn_jax.Uniform(float(act.phi_bar)), geom)
    >>> efn_jax.read_chamber_table(pattern.table()).n_chambers
    25
"""

from __future__ import annotations

import dataclasses
import math
from pathlib import Path

import jax.numpy as jnp

from .._core._layouts import Layout
from .._io import _chamber_files
from ._chamber_layouts import ScaledLayout
from ._chambers import ChamberGeometry, ChamberPattern
from ._objective import as_objective

__all__ = ["fabrication_loss", "read_chamber_table", "scaled_to_pattern"]


def scaled_to_pattern(layout: Layout, pattern: ChamberPattern):
    """The continuous layout scaled to the pattern's channel budget (the fair comparison).

    ``∫|Φ| dX`` becomes ``n/(φ* L)``, the budget of the n chambers; a pure rescaling, so the
    continuous layout's τ-fixed leakage is unchanged and only its stroke scales.

    Returns:
        ``(ScaledLayout, factor)``.
    """
    arc = float(layout.arc_length(1.0))
    factor = pattern.n_chambers / (pattern.geometry.chambers_per_unit_phi * arc)
    return ScaledLayout(layout, jnp.asarray(factor)), factor


def _evaluate(objective, model, geometry):
    report = dict(objective.report(model))
    report["objective"] = float(objective(model))
    tip = float(model.static_deflection(1.0))
    report["static_tip"] = tip
    report["stroke_vs_uniform"] = tip / (-float(model.gain) * geometry.phi_bar * 0.5)
    return report


def fabrication_loss(objective, model, continuous: Layout, pattern: ChamberPattern) -> dict:
    """What building costs: the objective's report for the continuous and the buildable layout.

    The continuous layout is first rescaled to the pattern's channel budget
    (:func:`scaled_to_pattern`), so both have the same number of chambers' worth of channel.

    Args:
        objective: an objective (e.g. :class:`efn_jax.Isolate`; its ``report`` is recorded)
            or a callable ``model -> scalar``.
        model: the base :class:`~efn_jax.Model` (its layout is replaced).
        continuous: the continuous optimum.
        pattern: its :class:`ChamberPattern`.

    Returns:
        ``{"continuous": {...}, "buildable": {...}, "leakage_ratio": buildable/continuous
        (when both report a leakage), "stroke_ratio": …, "pattern": pattern.summary()}``;
        each report carries ``static_tip`` (``D(1)`` under a unit static pressure) and
        ``stroke_vs_uniform`` (over the actuator's uniform ``−K Φ̄/2``).
    """

    objective = as_objective(objective)
    scaled, factor = scaled_to_pattern(continuous, pattern)
    cont = _evaluate(objective, model.replace(layout=scaled), pattern.geometry)
    built = _evaluate(objective, model.replace(layout=pattern.layout()), pattern.geometry)
    out = {"continuous": cont, "buildable": built, "budget_factor": factor}
    if "leakage" in cont and "leakage" in built:
        # An exactly isolating continuous layout (Ψ_k'' inviscid) has zero leakage.
        out["leakage_ratio"] = (
            built["leakage"] / cont["leakage"] if cont["leakage"] > 0 else math.inf
        )
    out["stroke_ratio"] = built["static_tip"] / cont["static_tip"]
    out["pattern"] = pattern.summary()
    return out


def read_chamber_table(path_or_text) -> ChamberPattern:
    """Read a chamber table (:func:`efn_jax.write_chamber_pattern`, :meth:`ChamberPattern.table`;
    a path or the text)."""
    if isinstance(path_or_text, str) and path_or_text.startswith("#"):
        text, source = path_or_text, "<text>"
    else:
        path = Path(path_or_text)
        text, source = path.read_text(encoding="utf-8"), str(path)
    meta, x, side, network = _chamber_files.parse_table(text, source)
    names = [f.name for f in dataclasses.fields(ChamberGeometry)]
    missing = [n for n in names if n not in meta]
    if missing:
        raise ValueError(f"{source}: the header lacks {missing}")
    geometry = ChamberGeometry(**{n: float(meta[n]) for n in names})
    if x is None:
        raise ValueError(f"{source}: the table lists no chamber")
    return ChamberPattern(geometry, x, side, network=network)
