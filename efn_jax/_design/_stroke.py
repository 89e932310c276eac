"""Stroke-aware isolation: a stroke floor, a density bound, and the leakage–stroke front.

The isolation objective of :class:`efn_jax.Isolate` is scale-free at fixed τ: nothing stops a
viscous optimum from cancelling its static moments (at τ = 1 it keeps < 1 % of the uniform
layout's stroke). Here a design must keep

* a **stroke floor**: ``f ≥ f_min`` with the stroke fraction ``f = D_s(1)/D_s,ref(1)``, the
  static tip ``D_s(1) = −K I₂[Φ](1)`` over that of the uniform layout ``Φ ≡ Φ_ref``
  (``−K Φ_ref/2``; ``Φ_ref`` is the actuator's ``Φ̄``, or 1 for a nondimensional model);
* a **density bound** ``|Φ| ≤ Φ_max``, the most chambers per unit length the walls allow
  (:attr:`efn_jax.ChamberGeometry.phi_max`).

The bound holds by construction (:class:`efn_jax.BoundedChebyshev`, in
:mod:`efn_jax._design._parametrisations`: ``Φ = Φ_max tanh(Σ θ_j T_j(2X−1))``);
the floor by an augmented Lagrangian on ``c = (f_min − f)/f_min ≤ 0`` (Rockafellar's form for
an inequality):

    J(θ) = J_0(θ) + (max(0, λ + ρc)² − λ²)/(2ρ),      λ ← max(0, λ + ρc) after each round,

where ``J_0`` is the isolation objective (``log10 L_k`` by default). :class:`StrokeFloor` wraps
any objective with it for :func:`efn_jax.optimise`; :func:`trace_front` follows the Pareto
front leakage vs stroke by **continuation** over ``f_min`` (each point warm-started from the
last, one compiled L-BFGS step of the design loop (:mod:`efn_jax._design._loop`) for the whole
front; by default the stroke is held *at* the
floor, ``λc + ρc²/2``, which traces the front and cannot stall where the floor is slack;
each point returns its best feasible iterate, its start and the start rescaled to the floor
counted, so the leakage cannot rise as the floor falls) and :func:`mode_isolating_reference` gives
``Ψ_k''`` at equal stroke. The channel budget is held (τ fixed; docs/physics.md), so ``Ψ_k''``'s
leakage does not depend on its scale while its stroke does: under the bound it reaches at most
``f = |Ψ_k(1)| Φ_max / (max|Ψ_k''| Φ_ref/2)``.

Example:
    >>> import efn_jax
    >>> base = efn_jax.Model(tau=1e-2, zeta=0.11, n_modes=6, n_pressure_modes=20)
    >>> param = efn_jax.BoundedChebyshev(8, phi_max=2.0)
    >>> objective = efn_jax.StrokeFloor(efn_jax.Isolate(2), floor=0.3)
    >>> r = efn_jax.optimise(objective, base, param, steps=50, progress=False)  # doctest: +SKIP
"""

from __future__ import annotations

import dataclasses
import math
import time
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._core._layouts import Layout, ModeIsolating
from .._core._model import Model
from .._core._modes import mode_shape
from .._io import _fronts
from . import _loop
from ._objective import AbstractObjective, as_objective, prepared
from ._parametrisations import AbstractParametrisation
from ._parametrisations import BoundedChebyshev as BoundedChebyshev
from ._parametrisations import TanhChebyshev as TanhChebyshev

__all__ = [
    "BoundedChebyshev",
    "FrontLoss",
    "FrontPoint",
    "StrokeFloor",
    "TanhChebyshev",
    "front_envelope",
    "front_table",
    "mode_isolating_reference",
    "stroke_fraction",
    "trace_front",
]


def stroke_fraction(model: Model, reference=1.0) -> jax.Array:
    """``f = D_s(1)/(−K Φ_ref/2)``: static tip over the uniform layout ``Φ ≡ reference``'s."""
    return model.static_deflection(1.0) / (-model.gain * reference * 0.5)


def _augmented(c, lam, rho):
    return (jnp.maximum(0.0, lam + rho * c) ** 2 - lam**2) / (2.0 * rho)


def _augmented_equality(c, lam, rho):
    return lam * c + 0.5 * rho * c**2


class StrokeFloor(AbstractObjective):
    """An objective with a stroke floor ``f ≥ floor`` by an augmented Lagrangian (module doc).

    Args:
        objective: the base objective (``Isolate``, ``Eliminate``, ``PeakAt``, any callable).
        floor: ``f_min`` in ``(0, ∞)`` (1 = the uniform layout's stroke).
        reference: ``Φ_ref`` of the uniform reference layout.
        rho: the penalty parameter ``ρ > 0``.
        multiplier: the current ``λ ≥ 0`` (:meth:`update` returns the next one).
    """

    objective: AbstractObjective
    floor: float = eqx.field(static=True)
    reference: float = eqx.field(static=True)
    rho: float = eqx.field(static=True)
    multiplier: float = eqx.field(static=True)

    def __init__(self, objective, floor, reference=1.0, rho=100.0, multiplier=0.0):
        floor = float(floor)
        if not (math.isfinite(floor) and floor > 0):
            raise ValueError(f"floor must be a stroke fraction > 0, got {floor!r}")
        if not (math.isfinite(float(rho)) and float(rho) > 0):
            raise ValueError(f"rho must be > 0, got {rho!r}")
        if not (math.isfinite(float(multiplier)) and float(multiplier) >= 0):
            raise ValueError(f"multiplier must be >= 0, got {multiplier!r}")
        if not (math.isfinite(float(reference)) and float(reference) != 0):
            raise ValueError(f"reference must be a non-zero density, got {reference!r}")
        self.objective, self.floor = as_objective(objective), floor
        self.reference, self.rho, self.multiplier = float(reference), float(rho), float(multiplier)

    def check(self, model):
        inner = prepared(self.objective, model)
        return eqx.tree_at(lambda s: s.objective, self, inner)

    def violation(self, model):
        return (self.floor - stroke_fraction(model, self.reference)) / self.floor

    def __call__(self, model):
        return self.objective(model) + _augmented(self.violation(model), self.multiplier, self.rho)

    def update(self, model) -> StrokeFloor:
        """The same floor with the multiplier after one round, ``max(0, λ + ρ c)``."""
        lam = max(0.0, self.multiplier + self.rho * float(self.violation(model)))
        return StrokeFloor(self.objective, self.floor, self.reference, self.rho, lam)

    def report(self, model) -> dict:
        return {
            **self.objective.report(model),
            "stroke_fraction": float(stroke_fraction(model, self.reference)),
            "floor": self.floor,
            "multiplier": self.multiplier,
        }

    def describe(self) -> dict:
        inner = self.objective.describe()
        return {"objective": "stroke_floor", "floor": self.floor, "rho": self.rho, "inner": inner}


class FrontLoss(eqx.Module):
    """A front point's loss ``J_0(θ) + (augmented term of c = (f_min − f)/f_min)`` with
    ``args = (f_min, λ)`` (traced: one compiled step for every floor and round)."""

    measure: AbstractObjective
    base: Model
    parametrisation: AbstractParametrisation
    reference: float = eqx.field(static=True)
    rho: float = eqx.field(static=True)
    equality: bool = eqx.field(static=True)

    def model(self, theta) -> Model:
        return self.base.replace(layout=self.parametrisation.constrain(theta))

    def __call__(self, theta, args):
        floor, lam = args
        model = self.model(theta)
        c = (floor - stroke_fraction(model, self.reference)) / floor
        term = (
            _augmented_equality(c, lam, self.rho) if self.equality else _augmented(c, lam, self.rho)
        )
        return self.measure(model) + term


@dataclasses.dataclass
class FrontPoint:
    """One point of a leakage–stroke front.

    Attributes:
        floor: the stroke floor asked for.
        stroke: the stroke fraction reached.
        leakage: ``L_k`` of the design (the measure's frequency weight).
        params: θ, the unconstrained parameters.
        layout: the design.
        steps: L-BFGS steps spent on this point.
        multiplier: the final λ.
        dominated: an earlier point has at least this stroke and at most this leakage (so this
            one is not on the Pareto front).
    """

    floor: float
    stroke: float
    leakage: float
    params: jax.Array
    layout: Layout
    steps: int
    multiplier: float
    dominated: bool = False


class _Rescaled(Layout):
    """``factor · base(X)`` (to refit a design at another stroke; leakage unchanged at τ fixed)."""

    base: Layout
    factor: float = eqx.field(static=True)

    def __call__(self, X):
        return self.factor * self.base(X)


class _Tracer:
    """One front's compiled pieces (the loss, its L-BFGS step, the evaluation of a design)
    and the continuation from one floor to the next (:func:`trace_front`)."""

    def __init__(self, loss: FrontLoss, rounds, steps, tol, feasibility):
        self.loss, self.rounds, self.steps, self.tol = loss, rounds, steps, tol
        self.feasibility = feasibility
        self.step = _loop.CompiledStep(loss, _loop.optimizer_from_name("lbfgs"))
        self.value = eqx.filter_jit(lambda theta, args: loss(theta, args))  # numbers compiled in
        measure, reference = loss.measure, loss.reference

        @eqx.filter_jit
        def evaluate(theta):
            model = loss.model(theta)
            return measure.leakage(model), stroke_fraction(model, reference)

        self._evaluate = evaluate

    def evaluate(self, theta) -> tuple[float, float]:
        L, f = self._evaluate(theta)
        return float(L), float(f)

    def feasible(self, f, floor) -> bool:
        return math.isfinite(f) and f >= floor * (1.0 - self.feasibility)

    def candidates(self, theta, floor) -> list:
        """The start and the start rescaled to the floor (τ fixed: the same leakage, the
        stroke times the factor; refitted to the family within |Φ| < Φ_max)."""
        p = self.loss.parametrisation
        out = [theta]
        _, f0 = self.evaluate(theta)
        if math.isfinite(f0) and f0 > 0 and abs(floor / f0 - 1.0) > 1e-12:
            rescaled = p.init(_Rescaled(p.constrain(theta), floor / f0))
            if bool(jnp.all(jnp.isfinite(rescaled))):
                out.append(rescaled)
        return out

    def point(self, theta, floor, earlier) -> FrontPoint:
        """The design at ``floor`` from θ: the best feasible iterate of ``rounds`` rounds of
        L-BFGS (each with the multiplier of the last), its start and the rescaled start
        counted (module docstring); the last iterate when none is feasible."""
        f_arr = jnp.asarray(floor)
        candidates = self.candidates(theta, floor)
        values = [float(self.value(c, (f_arr, jnp.asarray(0.0)))) for c in candidates]
        best: dict[str, Any] = {"theta": None, "L": math.inf, "f": math.nan}

        def consider(theta):
            L, f = self.evaluate(theta)
            if self.feasible(f, floor) and L < best["L"]:
                best.update(theta=theta, L=L, f=f)

        for c in candidates:
            consider(c)
        # Optimise from the candidate of least augmented objective (the rescaled start, when
        # the floor moved: it holds the stroke at the floor with the previous leakage).
        theta = candidates[int(np.nanargmin(values))] if np.any(np.isfinite(values)) else theta
        lam, spent = 0.0, 0
        for _ in range(self.rounds):
            run = _loop.minimise(
                self.step,
                theta,
                steps=self.steps,
                args=(f_arr, jnp.asarray(lam)),
                stop=[_loop.quiet(self.tol)],
                callbacks=[lambda p: consider(p.theta)],
                nonfinite="keep",
            )
            theta, spent = run.theta, spent + run.steps
            _, f = self.evaluate(theta)
            lam = lam + self.loss.rho * (floor - f) / floor
            if not self.loss.equality:
                lam = max(0.0, lam)
        if best["theta"] is None:  # nothing feasible (a floor above what the bound allows)
            L, f = self.evaluate(theta)
        else:  # the best feasible iterate, at least as good as the (feasible) start
            theta, L, f = best["theta"], best["L"], best["f"]
        dominated = any(q.stroke >= f and q.leakage <= L for q in earlier)
        layout = self.loss.parametrisation.constrain(theta)
        return FrontPoint(floor, f, L, theta, layout, spent, lam, dominated)


def _check_front_options(constraint, floors, rounds, steps, feasibility) -> list[float]:
    if constraint not in ("equality", "inequality"):
        raise ValueError(f"constraint must be 'equality' or 'inequality', got {constraint!r}")
    floors = [float(f) for f in floors]
    if not floors or any(not (math.isfinite(f) and f > 0) for f in floors):
        raise ValueError(f"floors must be stroke fractions > 0, got {floors!r}")
    for name, count in (("rounds", rounds), ("steps", steps)):
        if isinstance(count, bool) or not isinstance(count, int) or count < 1:
            raise ValueError(f"{name} must be an integer >= 1, got {count!r}")
    if not (math.isfinite(float(feasibility)) and 0 <= float(feasibility) < 1):
        raise ValueError(f"feasibility must be in [0, 1), got {feasibility!r}")
    return floors


def trace_front(
    measure,
    base: Model,
    parametrisation: BoundedChebyshev,
    floors,
    *,
    reference=1.0,
    start="uniform",
    rho: float = 100.0,
    rounds: int = 4,
    steps: int = 60,
    tol: float = 1e-9,
    constraint: str = "equality",
    warm_start: bool = True,
    feasibility: float = 1e-2,
    progress: bool = False,
    callback=None,
) -> list[FrontPoint]:
    """The Pareto front ``L_k`` vs stroke by continuation over the floor (module docstring).

    Args:
        measure: an :class:`efn_jax.Isolate` (``leakage(model)`` and ``__call__``; its
            ``log10 L`` is the objective) — viscous or inviscid.
        base: the model (τ, ζ, K, N, M; its layout is replaced; τ held).
        parametrisation: a :class:`~efn_jax.BoundedChebyshev` (any parametrisation).
        floors: the stroke floors, in the order of continuation (e.g. decreasing from 1).
        reference: ``Φ_ref`` (the actuator's ``Φ̄``; 1 for a nondimensional model).
        start: the first point's start (later points start from the previous optimum).
        rho: augmented-Lagrangian ``ρ``; rounds: multiplier updates per point; steps: L-BFGS
            steps per round (at most; a round stops when the objective changes < ``tol``).
        constraint: ``"equality"`` (default) traces ``min L_k`` at ``f = f_min`` — the front
            itself wherever less stroke buys less leakage, and it cannot stall on a plateau
            where the floor is slack; ``"inequality"`` solves ``f ≥ f_min`` (the floor as
            such; a point whose floor is slack then repeats the previous design). Points
            dominated by an earlier one (more stroke and less leakage) are flagged
            ``dominated``.
        warm_start: start each point from the previous optimum (the continuation; default);
            ``False`` starts every point from ``start``.
        feasibility: a design is feasible at floor ``f_min`` when its stroke is at least
            ``f_min (1 − feasibility)`` (relative; default 1e-2, about what ρ = 100 holds).
            Each point returns its best feasible iterate, counting its start and the start
            rescaled to the floor (at fixed τ the leakage does not depend on the scale of Φ,
            the stroke is linear in it): so a point is never worse than a feasible start, and
            with ``warm_start`` the leakage cannot rise as the floor decreases. Only when no
            iterate is feasible (a floor above what ``|Φ| < Φ_max`` allows) is the last one
            returned.
        progress: print one line per point.
        callback: ``callback(index, point)`` after each point (0-based; a checkpoint, a
            progress line); an exception it raises stops the front.

    Returns:
        One :class:`FrontPoint` per floor.
    """
    floors = _check_front_options(constraint, floors, rounds, steps, feasibility)
    measure = as_objective(measure, "measure")
    first = parametrisation.init(start)
    measure = prepared(measure, base.replace(layout=parametrisation.constrain(first)))
    loss = FrontLoss(
        measure, base, parametrisation, float(reference), rho, constraint == "equality"
    )
    tracer = _Tracer(loss, rounds, steps, tol, feasibility)
    theta = first
    points: list[FrontPoint] = []
    t0 = time.perf_counter()
    for index, floor in enumerate(floors):
        if index > 0 and not warm_start:
            theta = parametrisation.init(start)
        point = tracer.point(theta, floor, points)
        theta = point.params
        points.append(point)
        if progress:
            print(
                f"  floor {floor:.3f}: stroke {point.stroke:.4f}, leakage {point.leakage:.4e} "
                f"({point.steps} steps, {'dominated, ' if point.dominated else ''}"
                f"{time.perf_counter() - t0:.1f} s)",
                flush=True,
            )
        if callback is not None:
            callback(index, points[-1])
    return points


def mode_isolating_reference(measure, base: Model, mode: int, phi_max, reference=1.0) -> dict:
    """``Ψ_k''`` at the density bound: its leakage (any scale, τ held) and its largest stroke.

    Returns:
        ``{"leakage": L_k(Ψ_k''), "max_stroke": f at max|Φ| = Φ_max (stroke-positive sign),
        "scale": that scale}``.
    """
    x = np.linspace(0.0, 1.0, 20001)
    peak = float(np.max(np.abs(np.asarray(mode_shape(jnp.asarray(x), mode, derivative=2))[:, -1])))
    tip = float(np.asarray(mode_shape(jnp.asarray(1.0), mode))[..., -1])  # Ψ_k(1) = ±2
    # I₂[s Ψ_k''](1) = s Ψ_k(1): choose the sign of s for a stroke in the uniform layout's sense.
    scale = math.copysign(float(phi_max) / peak, tip * reference)
    model = base.replace(layout=ModeIsolating(mode, scale))
    # One compiled evaluation instead of an op-by-op dispatch of the viscous energies (the
    # measure's frequency rule is set up outside the trace).
    measure = prepared(measure, model)
    leakage = eqx.filter_jit(lambda m: measure.leakage(m))(model)
    return {
        "leakage": float(leakage),
        "max_stroke": float(stroke_fraction(model, reference)),
        "scale": scale,
    }


def front_envelope(points, feasibility: float = 1e-2) -> list[tuple[float, int]]:
    """The non-dominated envelope at each point's floor: the least leakage of any traced design
    feasible there (stroke ``≥ floor (1 − feasibility)``), and which point gave it.

    A floor is a lower bound, so a design traced at a higher floor is a candidate at a lower
    one: the envelope is what a designer asking for at least that stroke gets. Returns one
    ``(leakage, index)`` per point (``(nan, -1)`` where no design is feasible).
    """
    out = []
    for p in points:
        feasible = [
            (q.leakage, j)
            for j, q in enumerate(points)
            if math.isfinite(q.leakage) and q.stroke >= p.floor * (1.0 - feasibility)
        ]
        out.append(min(feasible) if feasible else (math.nan, -1))
    return out


def front_table(fronts: dict, feasibility: float = 1e-2) -> str:
    """Fronts ``{label: [FrontPoint, ...]}`` as CSV text, one row per point (17 digits).

    ``leakage`` and ``stroke_fraction`` are the point's own design; ``envelope_leakage`` the
    non-dominated envelope at its floor (:func:`front_envelope`: the least leakage of any
    design of the front with at least that stroke) and ``envelope_floor`` the floor of the
    design that gives it (:func:`efn_jax._io._fronts.front_csv` formats it).
    """
    envelopes = {label: front_envelope(points, feasibility) for label, points in fronts.items()}
    return _fronts.front_csv(fronts, envelopes)
