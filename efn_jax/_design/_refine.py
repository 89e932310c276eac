"""Refinement: a built pattern's chamber positions re-optimised by the design loop.

The placement (:mod:`efn_jax._design._placement`) ignores the objective, and quantising a
layout into chambers can cost more than a design can afford (study 8a: a resonance bound).
:class:`~efn_jax._design._chamber_layouts.ChamberLayout` makes the model's integrals exact,
differentiable functions of the chamber centres, so the built design itself can be descended:
:func:`refine_pattern` minimises the objective over the centres (in mm) with the design loop
(:func:`efn_jax._design._loop.minimise`) and a projected descent with backtracking
(:func:`efn_jax._design._loop.projected_descent`), the projection being the placement's own
onto the walls (:func:`efn_jax._design._placement.project_centres_jax`). Sides and count are
kept.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._core._model import Model
from . import _loop
from ._chamber_layouts import ChamberLayout
from ._chambers import ChamberGeometry, ChamberPattern
from ._objective import AbstractObjective, as_objective
from ._placement import project_centres_jax

__all__ = ["ChamberLoss", "refine_pattern"]


class ChamberLoss(eqx.Module):
    """``J(x) = Σ_i objective_i(base_i with ChamberLayout(x[rows_i]/L))``: the objective of a
    pattern's chamber centres ``x`` (mm), one term per network (its own chambers, model and
    objective)."""

    objectives: tuple[AbstractObjective, ...]
    bases: tuple[Model, ...]
    rows: tuple[tuple[int, ...], ...] = eqx.field(static=True)
    length_mm: float = eqx.field(static=True)

    def __call__(self, x_mm, args=None):
        del args
        total = 0.0
        for objective, base, rows in zip(self.objectives, self.bases, self.rows):
            chambers = base.layout
            centres = x_mm[np.asarray(rows)] / self.length_mm
            layout = ChamberLayout(centres, chambers.sides, chambers.half, chambers.density)
            total = total + objective(base.replace(layout=layout))
        return total


def _check(steps, step_mm) -> float:
    if isinstance(steps, bool) or not isinstance(steps, int | np.integer) or steps < 0:
        raise ValueError(f"steps must be an integer >= 0, got {steps!r}")
    step_mm = float(step_mm)
    if not (math.isfinite(step_mm) and step_mm > 0):
        raise ValueError(f"step_mm must be a finite length > 0 (mm), got {step_mm!r}")
    return step_mm


def chamber_loss(objective, model, pattern: ChamberPattern) -> ChamberLoss:
    """The :class:`ChamberLoss` of a pattern: one objective and one model per network.

    Raises:
        ValueError: not one objective and one model per network.
    """
    k = pattern.n_networks
    given = list(objective) if k > 1 else [objective]
    models = list(model) if k > 1 else [model]
    if len(given) != k or len(models) != k:
        raise ValueError(
            f"the pattern holds {k} networks: give one objective and one model per network, "
            f"got {len(given)} and {len(models)}"
        )
    assert pattern.network is not None
    rows = tuple(
        tuple(int(i) for i in np.flatnonzero(pattern.network == n)) for n in range(1, k + 1)
    )
    bases = tuple(
        m.replace(layout=ChamberLayout.of(pattern.of_network(i)))
        for i, m in enumerate(models, start=1)
    )
    objectives = tuple(as_objective(q) for q in given)
    return ChamberLoss(objectives, bases, rows, pattern.geometry.L_mm)


def _projection(geometry: ChamberGeometry):
    return lambda x: project_centres_jax(x, geometry)


def refine_pattern(
    objective, model, pattern: ChamberPattern, steps: int = 60, step_mm: float = 0.5
) -> tuple[ChamberPattern, dict]:
    """Re-optimise a pattern's chamber positions for ``objective`` (sides and count kept).

    Projected gradient descent with backtracking on the centres in mm (module docstring): the
    gradient of ``objective(model with ChamberLayout(x))`` (exact, :class:`ChamberLayout`), a
    step along its direction, then the least-squares projection onto the walls (the
    placement's own projection: pitch ``b + w_min`` between neighbours, whatever their
    networks, and the end walls), accepted only if the objective falls (else the step is
    halved; the step grows ×1.5 after a success). It stops after ``steps`` accepted steps, or
    when no step ≥ 1e-4 mm decreases the objective. With several networks the objective is
    the sum of one objective per network, each on its own model with its own chambers (e.g.
    ``Σ_i log10 L_i``).

    Args:
        objective: ``model -> scalar``, traceable (e.g. :class:`efn_jax.PeakAt`, checked); with
            several networks a sequence, one per network.
        model: the base :class:`~efn_jax.Model` (its layout is replaced); with several
            networks a sequence, one per network.
        pattern: a :class:`ChamberPattern` (its chambers' order along the beam is kept).
        steps: the most accepted steps (≥ 0; 0 returns the pattern unchanged).
        step_mm: the first step's length in mm (> 0).

    Returns:
        ``(refined pattern, {"objective_initial", "objective_final", "steps",
        "max_move_mm"})``; the refined pattern's ``displacement_mm`` is measured from the
        quantile positions of ``pattern`` (the moves add up).

    Raises:
        ValueError: a bad ``steps``/``step_mm``, or not one objective and model per network.
    """
    step_mm = _check(steps, step_mm)
    loss = chamber_loss(objective, model, pattern)
    g = pattern.geometry
    optimizer = _loop.projected_descent(_projection(g), step_mm)
    x0 = jnp.asarray(np.asarray(pattern.x_mm, dtype=np.float64))
    run = _loop.minimise(loss, x0, optimizer=optimizer, steps=int(steps))
    x = np.asarray(run.theta, dtype=np.float64)
    # J at the start (the first step's value) and at the last accepted point (kept in the
    # descent's state by its line search).
    first = run.history[0] if run.history else float(eqx.filter_jit(lambda t: loss(t))(x0))
    value = float(run.state.value) if run.steps else first
    assert pattern.displacement_mm is not None
    quantile = pattern.x_mm - pattern.displacement_mm
    refined = ChamberPattern(
        g, x, pattern.side, displacement_mm=x - quantile, network=pattern.network
    )
    return refined, {
        "objective_initial": first,
        "objective_final": value,
        "steps": run.steps,
        "max_move_mm": float(np.max(np.abs(x - pattern.x_mm))),
    }
