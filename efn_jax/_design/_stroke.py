"""Stroke-aware isolation: a stroke floor, a density bound, and the leakage–stroke front.

The isolation objective of :class:`efn_jax.Isolate` is scale-free at fixed τ: nothing stops a
viscous optimum from cancelling its static moments (at τ = 1 it keeps < 1 % of the uniform
layout's stroke). Here a design must keep

* a **stroke floor**: ``f ≥ f_min`` with the stroke fraction ``f = D_s(1)/D_s,ref(1)``, the
  static tip ``D_s(1) = −K I₂[Φ](1)`` over that of the uniform layout ``Φ ≡ Φ_ref``
  (``−K Φ_ref/2``; ``Φ_ref`` is the actuator's ``Φ̄``, or 1 for a nondimensional model);
* a **density bound** ``|Φ| ≤ Φ_max``, the most chambers per unit length the walls allow
  (:attr:`efn_jax.ChamberGeometry.phi_max`).

The bound holds by construction (:class:`BoundedChebyshev`: ``Φ = Φ_max tanh(Σ θ_j T_j(2X−1))``);
the floor by an augmented Lagrangian on ``c = (f_min − f)/f_min ≤ 0`` (Rockafellar's form for
an inequality):

    J(θ) = J_0(θ) + (max(0, λ + ρc)² − λ²)/(2ρ),      λ ← max(0, λ + ρc) after each round,

where ``J_0`` is the isolation objective (``log10 L_k`` by default). :class:`StrokeFloor` wraps
any objective with it for :func:`efn_jax.optimise`; :func:`trace_front` follows the Pareto
front leakage vs stroke by **continuation** over ``f_min`` (each point warm-started from the
last, one compiled L-BFGS step for the whole front; by default the stroke is held *at* the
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

import csv
import dataclasses
import io
import math
import time
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax

from .._core._layouts import Layout, ModeIsolating, _float_array, chebyshev_series
from .._core._model import Model
from .._core._modes import mode_shape

__all__ = [
    "BoundedChebyshev",
    "FrontPoint",
    "StrokeFloor",
    "TanhChebyshev",
    "front_envelope",
    "front_figure",
    "front_table",
    "mode_isolating_reference",
    "stroke_fraction",
    "trace_front",
    "write_front",
]


class TanhChebyshev(Layout):
    """A bounded smooth layout ``Φ(X) = Φ_max tanh(Σ_j c_j T_j(2X − 1))``; ``|Φ| < Φ_max``.

    Attributes:
        coefficients: ``c_j``, shape ``(J,)``.
        phi_max: the bound ``Φ_max > 0`` (static).
    """

    coefficients: jax.Array = eqx.field(converter=_float_array)
    phi_max: float = eqx.field(static=True, default=1.0)

    def __check_init__(self):
        if self.coefficients.ndim != 1 or self.coefficients.shape[0] < 1:
            raise ValueError(
                "TanhChebyshev.coefficients must be a non-empty 1-D array, got shape "
                f"{self.coefficients.shape}"
            )
        if not (math.isfinite(self.phi_max) and self.phi_max > 0):
            raise ValueError(f"TanhChebyshev.phi_max must be finite and > 0, got {self.phi_max}")

    def __call__(self, X):
        return self.phi_max * jnp.tanh(chebyshev_series(self.coefficients, X))


class BoundedChebyshev(eqx.Module):
    """Parametrisation for :func:`efn_jax.optimise` with ``|Φ| ≤ Φ_max`` by construction.

    ``θ`` are the Chebyshev coefficients of ``artanh(Φ/Φ_max)`` (degree ``degree``).

    Attributes:
        degree: polynomial degree (static).
        phi_max: the density bound (static; e.g. ``ChamberGeometry.phi_max``).
        level: the ``"uniform"`` start ``Φ ≡ level`` (default 1; must be ``< phi_max``).
    """

    degree: int = eqx.field(static=True)
    phi_max: float = eqx.field(static=True, default=2.0)
    level: float = eqx.field(static=True, default=1.0)

    def __check_init__(self):
        if not (isinstance(self.degree, int) and 0 <= self.degree <= 200):
            raise ValueError(
                f"BoundedChebyshev.degree must be an int in [0, 200], got {self.degree}"
            )
        if not (math.isfinite(self.phi_max) and self.phi_max > 0):
            raise ValueError(f"BoundedChebyshev.phi_max must be finite and > 0, got {self.phi_max}")
        if not (0 < abs(self.level) < self.phi_max):
            raise ValueError(
                f"BoundedChebyshev.level must satisfy 0 < |level| < phi_max = {self.phi_max}, "
                f"got {self.level}"
            )

    def init(self, start="uniform") -> jax.Array:
        """θ for ``"uniform"`` (Φ ≡ level), ``"mode:K"`` (Ψ_K'' scaled to 0.9 Φ_max), a
        :class:`~efn_jax.Layout` (fitted, clipped to ±0.95 Φ_max) or an array of coefficients."""
        J = self.degree + 1
        if isinstance(start, str) and start == "uniform":
            return jnp.zeros(J).at[0].set(math.atanh(self.level / self.phi_max))
        x = 0.5 * (np.cos(np.pi * (np.arange(4 * J) + 0.5) / (4 * J)) + 1.0)
        if isinstance(start, str) and start.startswith("mode:"):
            k = int(start.split(":", 1)[1])
            y = np.asarray(mode_shape(jnp.asarray(x), k, derivative=2))[:, -1]
            y = 0.9 * y / np.max(np.abs(y))
        elif isinstance(start, Layout):
            y = np.clip(np.asarray(start(jnp.asarray(x))) / self.phi_max, -0.95, 0.95)
        else:
            theta = jnp.asarray(start, dtype=float)
            if theta.shape != (J,):
                raise ValueError(f"start must have shape ({J},), got {theta.shape}")
            return theta
        return jnp.asarray(np.polynomial.chebyshev.chebfit(2 * x - 1, np.arctanh(y), self.degree))

    def constrain(self, theta) -> TanhChebyshev:
        return TanhChebyshev(theta, self.phi_max)

    def penalty(self, theta, weight):
        return jnp.zeros((), jnp.result_type(theta))

    def describe(self, theta) -> dict:
        return {
            "parametrisation": "bounded_chebyshev",
            "degree": self.degree,
            "phi_max": self.phi_max,
            "coefficients": np.asarray(theta).tolist(),
        }


def stroke_fraction(model: Model, reference=1.0) -> jax.Array:
    """``f = D_s(1)/(−K Φ_ref/2)``: static tip over the uniform layout ``Φ ≡ reference``'s."""
    return model.static_deflection(1.0) / (-model.gain * reference * 0.5)


def _augmented(c, lam, rho):
    return (jnp.maximum(0.0, lam + rho * c) ** 2 - lam**2) / (2.0 * rho)


def _augmented_equality(c, lam, rho):
    return lam * c + 0.5 * rho * c**2


class StrokeFloor:
    """An objective with a stroke floor ``f ≥ floor`` by an augmented Lagrangian (module doc).

    Args:
        objective: the base objective (``Isolate``, ``Eliminate``, ``PeakAt``, any callable).
        floor: ``f_min`` in ``(0, ∞)`` (1 = the uniform layout's stroke).
        reference: ``Φ_ref`` of the uniform reference layout.
        rho: the penalty parameter ``ρ > 0``.
        multiplier: the current ``λ ≥ 0`` (:meth:`update` returns the next one).
    """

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
        self.objective, self.floor = objective, floor
        self.reference, self.rho, self.multiplier = float(reference), float(rho), float(multiplier)

    def check(self, model):
        if hasattr(self.objective, "check"):
            self.objective.check(model)
        return self

    def violation(self, model):
        return (self.floor - stroke_fraction(model, self.reference)) / self.floor

    def __call__(self, model):
        return self.objective(model) + _augmented(self.violation(model), self.multiplier, self.rho)

    def update(self, model) -> StrokeFloor:
        """The same floor with the multiplier after one round, ``max(0, λ + ρ c)``."""
        lam = max(0.0, self.multiplier + self.rho * float(self.violation(model)))
        return StrokeFloor(self.objective, self.floor, self.reference, self.rho, lam)

    def report(self, model) -> dict:
        base = self.objective.report(model) if hasattr(self.objective, "report") else {}
        return {
            **base,
            "stroke_fraction": float(stroke_fraction(model, self.reference)),
            "floor": self.floor,
            "multiplier": self.multiplier,
        }

    def describe(self) -> dict:
        inner = self.objective.describe() if hasattr(self.objective, "describe") else "callable"
        return {"objective": "stroke_floor", "floor": self.floor, "rho": self.rho, "inner": inner}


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


def _model_with(base, layout):
    return eqx.tree_at(lambda m: m.layout, base, layout)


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
        parametrisation: a :class:`BoundedChebyshev` (or anything with ``init``/``constrain``).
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
    if constraint not in ("equality", "inequality"):
        raise ValueError(f"constraint must be 'equality' or 'inequality', got {constraint!r}")
    equality = constraint == "equality"
    floors = [float(f) for f in floors]
    if not floors or any(not (math.isfinite(f) and f > 0) for f in floors):
        raise ValueError(f"floors must be stroke fractions > 0, got {floors!r}")
    for name, count in (("rounds", rounds), ("steps", steps)):
        if isinstance(count, bool) or not isinstance(count, int) or count < 1:
            raise ValueError(f"{name} must be an integer >= 1, got {count!r}")
    if not (math.isfinite(float(feasibility)) and 0 <= float(feasibility) < 1):
        raise ValueError(f"feasibility must be in [0, 1), got {feasibility!r}")
    if hasattr(measure, "check"):
        measure.check(_model_with(base, parametrisation.constrain(parametrisation.init(start))))
    tx = optax.lbfgs()

    def loss(theta, floor, lam):
        model = _model_with(base, parametrisation.constrain(theta))
        c = (floor - stroke_fraction(model, reference)) / floor
        term = _augmented_equality(c, lam, rho) if equality else _augmented(c, lam, rho)
        return measure(model) + term

    loss_jit = eqx.filter_jit(loss)

    @eqx.filter_jit
    def step(theta, state, floor, lam):
        value_fn = lambda p: loss(p, floor, lam)
        value, grad = optax.value_and_grad_from_state(value_fn)(theta, state=state)
        updates, state = tx.update(grad, state, theta, value=value, grad=grad, value_fn=value_fn)
        return optax.apply_updates(theta, updates), state, value

    @eqx.filter_jit
    def evaluate(theta):
        model = _model_with(base, parametrisation.constrain(theta))
        return measure.leakage(model), stroke_fraction(model, reference)

    def fresh_state(theta):
        return jax.tree.map(
            lambda x: jnp.asarray(x, dtype=x.dtype) + jnp.zeros((), x.dtype), tx.init(theta)
        )

    def feasible(f, floor):
        return math.isfinite(f) and f >= floor * (1.0 - feasibility)

    theta = parametrisation.init(start)
    points: list[FrontPoint] = []
    t0 = time.perf_counter()
    for index, floor in enumerate(floors):
        if index > 0 and not warm_start:
            theta = parametrisation.init(start)
        lam, spent = 0.0, 0
        f_arr = jnp.asarray(floor)
        # The candidates this point must not be worse than: its start (the previous design,
        # feasible at a lower floor) and that start rescaled to the floor (τ fixed: the same
        # leakage, the stroke times the factor; refitted to the family within |Φ| < Φ_max).
        candidates = [theta]
        L0, f0 = (float(v) for v in evaluate(theta))
        if math.isfinite(f0) and f0 > 0 and abs(floor / f0 - 1.0) > 1e-12:
            rescaled = parametrisation.init(_Rescaled(parametrisation.constrain(theta), floor / f0))
            if bool(jnp.all(jnp.isfinite(rescaled))):
                candidates.append(rescaled)
        values = [float(loss_jit(c, f_arr, jnp.asarray(0.0))) for c in candidates]
        best, best_L, best_f = None, math.inf, math.nan
        for c in candidates:
            L_c, f_c = (float(v) for v in evaluate(c))
            if feasible(f_c, floor) and L_c < best_L:
                best, best_L, best_f = c, L_c, f_c
        # Optimise from the candidate of least augmented objective (the rescaled start, when
        # the floor moved: it holds the stroke at the floor with the previous leakage).
        theta = candidates[int(np.nanargmin(values))] if np.any(np.isfinite(values)) else theta
        for _ in range(rounds):
            state = fresh_state(theta)
            previous, quiet = math.inf, 0
            for k in range(steps):
                new_theta, state, value = step(theta, state, f_arr, jnp.asarray(lam))
                value = float(value)
                if not (math.isfinite(value) and bool(jnp.all(jnp.isfinite(new_theta)))):
                    break
                theta = new_theta
                spent += 1
                L_k, f_k = (float(v) for v in evaluate(theta))
                if feasible(f_k, floor) and L_k < best_L:
                    best, best_L, best_f = theta, L_k, f_k
                # A fresh L-BFGS state can creep for a few steps (short first line searches):
                # stop only after three quiet steps in a row, and never in the first five.
                quiet = quiet + 1 if abs(previous - value) <= tol * max(1.0, abs(value)) else 0
                if k >= 5 and quiet >= 3:
                    break
                previous = value
            _, f = evaluate(theta)
            lam = lam + rho * (floor - float(f)) / floor
            if not equality:
                lam = max(0.0, lam)
        if best is None:  # nothing feasible (a floor above what the bound allows): the last
            L, f = (float(v) for v in evaluate(theta))
        else:  # the best feasible iterate, at least as good as the (feasible) start
            theta, L, f = best, best_L, best_f
        dominated = any(q.stroke >= f and q.leakage <= L for q in points)
        layout = parametrisation.constrain(theta)
        points.append(FrontPoint(floor, f, L, theta, layout, spent, lam, dominated))
        if progress:
            print(
                f"  floor {floor:.3f}: stroke {f:.4f}, leakage {L:.4e} ({spent} steps, "
                f"{'dominated, ' if dominated else ''}"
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
    model = _model_with(base, ModeIsolating(mode, scale))
    # One compiled evaluation instead of an op-by-op dispatch of the viscous energies (the
    # measure's frequency rule is set up outside the trace).
    if hasattr(measure, "check"):
        measure.check(model)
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
    design that gives it.
    """
    buffer = io.StringIO()
    writer = csv.writer(buffer, lineterminator="\n")
    writer.writerow(
        [
            "label",
            "floor",
            "stroke_fraction",
            "leakage",
            "steps",
            "multiplier",
            "dominated",
            "envelope_leakage",
            "envelope_floor",
        ]
    )
    for label, points in fronts.items():
        for p, (L_env, j) in zip(points, front_envelope(points, feasibility)):
            writer.writerow(
                [
                    label,
                    repr(float(p.floor)),
                    repr(float(p.stroke)),
                    repr(float(p.leakage)),
                    p.steps,
                    repr(float(p.multiplier)),
                    int(p.dominated),
                    repr(float(L_env)),
                    repr(float(points[j].floor)) if j >= 0 else "nan",
                ]
            )
    return buffer.getvalue()


def write_front(path, fronts: dict) -> Path:
    """Write fronts ``{label: [FrontPoint, ...]}`` as CSV (:func:`front_table`)."""
    path = Path(path)
    path.write_text(front_table(fronts), encoding="utf-8")
    return path


def plot_front(path, fronts: dict, references: dict | None = None) -> Path:
    """Write :func:`front_figure` as a PNG (150 dpi)."""
    import matplotlib.pyplot as plt

    fig = front_figure(fronts, references)
    path = Path(path)
    fig.savefig(path, dpi=150)
    plt.close(fig)
    return path


def front_figure(fronts: dict, references: dict | None = None, mode: int = 2):
    """Leakage vs stroke (log y), one curve per label; ``references``: {label: (f_max, L)}
    (``Ψ_k''`` at the density bound: dashed up to its largest stroke). Returns the figure."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    import matplotlib.pyplot as plt

    fig, ax = plt.subplots(figsize=(6, 4), constrained_layout=True)
    for i, (label, points) in enumerate(fronts.items()):
        f = [p.stroke for p in points]
        L = [p.leakage for p in points]
        (line,) = ax.plot(f, L, "o-", ms=3, label=label)
        if references and label in references:
            f_max, L_ref = references[label]
            ax.plot([0, f_max], [L_ref, L_ref], "--", color=line.get_color(), lw=1)
            ax.plot([f_max], [L_ref], "x", color=line.get_color())
        del i
    ax.set_yscale("log")
    ax.set_xlabel("stroke fraction $f$ (uniform layout = 1)")
    ax.set_ylabel(f"leakage $L_{mode}$")
    ax.set_title(f"leakage–stroke fronts (dashed: $\\Psi_{mode}''$ at the density bound)")
    ax.legend(fontsize=8)
    return fig
