"""Channel-layout design by gradient descent (paper §IV-C; docs/physics.md).

Three pieces are kept apart (the dynamax style):

* a **parametrisation** owns the unconstrained leaves θ that the optimiser moves and maps them,
  in one step ``constrain(θ) -> Layout``, to a channel density Φ(X):

  - :class:`SmoothChebyshev` — ``Φ = s(θ) Σ_j θ_j T_j(2X − 1)``, normalised (``normalise=``)
    so that ``∫Φ² dX = 1`` (``"rms"``, the default), ``∫|Φ| dX = 1`` (``"arc"``: the channel
    length, hence τ, is held) or not at all (``"none"``);
  - :class:`ChannelCounts` — the manufacturable layout: S equal segments, segment s carrying
    ``c_s ∈ {−c_max, …, c_max}`` whole channels (sign = side of the neutral plane),
    ``Φ_s = c_s / c_ref``. During optimisation the counts are relaxed continuously,
    ``c_s = c_max tanh θ_s`` (bounded, smooth), and a rounding penalty
    ``ρ(t) · mean_s sin²(π c_s)`` whose weight ρ is ramped linearly from 0 to ``rounding``
    over the run pushes them to integers; at the end they are rounded (:meth:`round`) and the
    rounded design is evaluated and reported.

* an **objective** is a function ``model -> scalar`` (:class:`Isolate`, :class:`Eliminate` or
  any user callable), evaluated on the model ``Model(layout=constrain(θ), τ=…)``;
* the **loop** (:func:`optimise`, :func:`design`) is optax (Adam or L-BFGS) with one jitted
  step, progress line, checkpoints, resume, tolerance and non-finite stops.

Measures (all per unit inlet amplitude). ``a_n = ⟨Ψ_n, D⟩`` is mode n's share of the
deflection (the total modal coordinate of :mod:`efn_jax._model`; ‖Ψ_n‖ = 1 so its energy is
``|a_n|²``). For a harmonic inlet ``a_n(ν) = −ω_n² q_n(ν) / (ω_n² − ν² + 2iζν)`` with the
modal excitation ``q_n(ν) = K[h_n + Σ_m j_nm λ_m c_m/(λ_m + iν)]``. Given a frequency weight
``w(ν)`` the energy of mode n is ``E_n = ∫ w(ν) |a_n(ν)|² dν`` and

    leakage of mode k       L_k = Σ_{n≠k} E_n / E_k,
    participation of mode k p_k = E_k / Σ_n E_n.

``w`` is a band indicator (``band=(ν_lo, ν_hi)``) or, for the impulse-like inlet
``Bump(A, width)``, ``|P̂(ν)|²/π`` — then by Parseval ``E_n = ∫₀^∞ a_n(T)² dT`` exactly, which is
what :func:`verify_leakage` recomputes from a time response. The frequency integrals use
composite Gauss–Legendre panels graded geometrically around every resonance ``ω_n = α_n²``.
*Inviscid* objectives (τ → 0) use the ν-independent ``q_n = K g_n = K α_n⁻⁴ ∫ΦΨ_n''``: then
``E_n = K² g_n² W_n`` with layout-independent weights ``W_n`` computed once. *Viscous* ones use
the model's τ and its M pressure modes (consistent with ``frf``/``response``).

Channel budget (docs/physics.md), the ``budget=`` argument: ``"fixed"`` keeps the model's τ
whatever the layout (the total channel length, which sets τ, is held — exact for
``normalise="arc"``); ``"follow"`` lets τ follow the layout's channel length,
``τ = τ_ref (S(1)/S_ref)²`` with ``S(1) = ∫|Φ| + L/l`` (τ ∝ l² since ``t_f* ∝ 1/ε² = l²/h_f²``)
and ``S_ref = 1 + L/l``, the uniform layout Φ ≡ 1 that ``τ_ref`` (the model's τ) refers to.
Note that leakage is invariant to the scale of Φ when τ is fixed (X_f is normalised), so the
normalisation only matters for stroke and for ``budget="follow"``.

Stroke: ``f = D_s(1)/D_s,ref(1)``, the static tip deflection ``−K I₂[Φ](1)`` over that of
the uniform layout Φ ≡ 1 (same normalisation: both have ∫Φ² = 1 under ``"rms"``).
"""

from __future__ import annotations

import dataclasses
import difflib
import json
import math
import os
import sys
import time
from collections.abc import Callable, Sequence
from pathlib import Path

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import optax

from ._inlets import Bump
from ._layouts import Chebyshev, Layout, Segments
from ._model import Model
from ._modes import cantilever_eigenvalues, mode_shape

__all__ = [
    "ChannelCounts",
    "DesignResult",
    "Eliminate",
    "Isolate",
    "SmoothChebyshev",
    "design",
    "frequency_rule",
    "leakage",
    "optimise",
    "run_design_scene",
    "verify_leakage",
]

# --------------------------------------------------------------------------------------------
# parametrisations


class SmoothChebyshev(eqx.Module):
    """Smooth layouts ``Φ = s(θ) Σ_j θ_j T_j(2X − 1)`` (degree ``J − 1``; module docstring).

    Attributes:
        degree: polynomial degree (``J = degree + 1`` coefficients; static).
        normalise: ``"rms"`` (∫Φ² = scale²), ``"arc"`` (∫|Φ| = scale) or ``"none"``.
        scale: the normalised size (default 1).
    """

    degree: int = eqx.field(static=True)
    normalise: str = eqx.field(static=True, default="rms")
    scale: float = eqx.field(static=True, default=1.0)

    def __check_init__(self):
        if not (isinstance(self.degree, int) and 0 <= self.degree <= 200):
            raise ValueError(
                f"SmoothChebyshev.degree must be an int in [0, 200], got {self.degree}"
            )
        if self.normalise not in ("rms", "arc", "none"):
            raise ValueError(
                f"SmoothChebyshev.normalise must be 'rms', 'arc' or 'none', got {self.normalise!r}"
            )
        if not (self.scale > 0):
            raise ValueError(f"SmoothChebyshev.scale must be > 0, got {self.scale}")

    def init(self, start="uniform") -> jax.Array:
        """θ for ``"uniform"`` (Φ ≡ const), ``"mode:K"`` (a Chebyshev fit of Ψ_K'') or an array."""
        J = self.degree + 1
        if isinstance(start, str) and start == "uniform":
            return jnp.zeros(J).at[0].set(1.0)
        if isinstance(start, str) and start.startswith("mode:"):
            k = int(start.split(":", 1)[1])
            x = 0.5 * (np.cos(np.pi * (np.arange(4 * J) + 0.5) / (4 * J)) + 1.0)
            y = np.asarray(mode_shape(jnp.asarray(x), k, derivative=2))[:, -1]
            return jnp.asarray(np.polynomial.chebyshev.chebfit(2 * x - 1, y, self.degree))
        theta = jnp.asarray(start, dtype=float)
        if theta.shape != (J,):
            raise ValueError(f"start must have shape ({J},), got {theta.shape}")
        return theta

    def constrain(self, theta) -> Layout:
        raw = Chebyshev(theta)
        if self.normalise == "none":
            return raw
        if self.normalise == "rms":
            x, w = _gl(self.degree + 8)
            size = jnp.sqrt(jnp.sum(w * raw(x) ** 2))
        else:
            size = raw.arc_length(1.0)
        return Chebyshev(theta * (self.scale / size))

    def describe(self, theta) -> dict:
        layout = self.constrain(theta)
        return {
            "parametrisation": "chebyshev",
            "degree": self.degree,
            "normalise": self.normalise,
            "scale": self.scale,
            "coefficients": np.asarray(layout.coefficients).tolist(),
        }

    def penalty(self, theta, weight):
        return jnp.zeros((), jnp.result_type(theta))


class ChannelCounts(eqx.Module):
    """Manufacturable layouts: S equal segments with whole channels ``c_s ∈ [−c_max, c_max]``.

    ``Φ_s = c_s / c_ref``; relaxation ``c_s = c_max tanh θ_s`` and rounding penalty
    ``ρ mean_s sin²(π c_s)`` (module docstring).

    Attributes:
        n_segments: S (static).
        c_max: the most channels a segment may hold on one side (integer ≥ 1).
        c_ref: channels per segment of the reference uniform layout Φ ≡ 1 (default 1).
    """

    n_segments: int = eqx.field(static=True)
    c_max: int = eqx.field(static=True)
    c_ref: float = eqx.field(static=True, default=1.0)

    def __check_init__(self):
        if not (isinstance(self.n_segments, int) and 1 <= self.n_segments <= 10_000):
            raise ValueError(
                f"ChannelCounts.n_segments must be an int in [1, 10000], got {self.n_segments!r}"
            )
        if not (isinstance(self.c_max, int | np.integer) and self.c_max >= 1):
            raise ValueError(
                f"ChannelCounts.c_max must be an integer >= 1 (channels per segment), got "
                f"{self.c_max!r}"
            )
        if not (self.c_ref > 0):
            raise ValueError(f"ChannelCounts.c_ref must be > 0, got {self.c_ref!r}")

    def counts(self, theta):
        return self.c_max * jnp.tanh(theta)

    def init(self, start="uniform") -> jax.Array:
        """θ for ``"uniform"`` (one channel per segment, c_s = 1), or counts given as an array."""
        if isinstance(start, str) and start == "uniform":
            counts = np.ones(self.n_segments)
        elif isinstance(start, str) and start.startswith("mode:"):
            k = int(start.split(":", 1)[1])
            x = (np.arange(self.n_segments) + 0.5) / self.n_segments
            y = np.asarray(mode_shape(jnp.asarray(x), k, derivative=2))[:, -1]
            counts = y / np.max(np.abs(y)) * (self.c_max - 0.5)
        else:
            counts = np.asarray(start, dtype=float)
            if counts.shape != (self.n_segments,):
                raise ValueError(f"start must have shape ({self.n_segments},), got {counts.shape}")
        c = np.clip(counts / self.c_max, -0.95, 0.95)
        return jnp.asarray(np.arctanh(c))

    def constrain(self, theta) -> Layout:
        return Segments(self.counts(theta) / self.c_ref)

    def round(self, theta) -> np.ndarray:
        """The integer counts of the relaxed design (nearest integer, clipped to ±c_max)."""
        counts = np.rint(np.asarray(self.counts(theta))).astype(int)
        return np.clip(counts, -self.c_max, self.c_max)

    def rounded_layout(self, theta) -> Segments:
        counts = self.round(theta)
        if not np.any(counts):
            raise ValueError("the rounded design has no channel (every segment rounds to 0)")
        return Segments(counts / self.c_ref)

    def describe(self, theta) -> dict:
        return {
            "parametrisation": "segments",
            "n_segments": self.n_segments,
            "c_max": self.c_max,
            "c_ref": self.c_ref,
            "relaxed_counts": np.asarray(self.counts(theta)).tolist(),
            "counts": self.round(theta).tolist(),
        }

    def penalty(self, theta, weight):
        return weight * jnp.mean(jnp.sin(jnp.pi * self.counts(theta)) ** 2)


def _gl(n):
    t, w = np.polynomial.legendre.leggauss(n)
    return jnp.asarray(0.5 * (t + 1.0)), jnp.asarray(0.5 * w)


# --------------------------------------------------------------------------------------------
# frequency weights


def bump_spectrum(bump: Bump, nu, n_nodes: int = 512) -> np.ndarray:
    """``|P̂(ν)|`` of a bump inlet, ``P̂(ν) = ∫₀^w P_in(T) e^{−iνT} dT`` (Gauss–Legendre)."""
    width = float(bump.width)
    t, w = np.polynomial.legendre.leggauss(n_nodes)
    T = 0.5 * width * (t + 1.0)
    values = np.asarray(bump(jnp.asarray(T)))
    nu = np.asarray(nu, float)
    spectrum = (0.5 * width * w * values)[None, :] * np.exp(-1j * nu[:, None] * T[None, :])
    return np.abs(spectrum.sum(axis=1))


def frequency_rule(
    omega, zeta, band=None, bump=None, order: int = 8, tail: float = 20.0
) -> tuple[np.ndarray, np.ndarray]:
    """Nodes and weights for ``∫ w(ν) F(ν) dν`` (module docstring).

    Args:
        omega: resonances ``ω_n`` (the model's, ``(N,)``).
        zeta: damping ratio (sets the width of the resonance peaks).
        band: ``(ν_lo, ν_hi)``; the weight is 1 on it.
        bump: a :class:`Bump` inlet instead: the weight is ``|P̂|²/π`` on ``[0, tail·ω_N]``.
        order: Gauss–Legendre nodes per panel.

    Returns:
        ``(nu, weights)`` as float64 numpy arrays.
    """
    omega = np.asarray(omega, float)
    zeta = max(float(zeta), 1e-3)
    lo, hi = (0.0, tail * omega[-1]) if band is None else (float(band[0]), float(band[1]))
    edges = [np.linspace(lo, min(hi, omega[0] * 4), 9)]
    grades = zeta * 2.0 ** np.arange(-3, 40)
    gaps = np.diff(np.concatenate([[0.0], omega, [np.inf]]))
    for n, w_n in enumerate(omega):
        for side, gap in ((-1.0, gaps[n]), (1.0, gaps[n + 1])):
            g = grades[grades < 0.6 * gap]
            edges.append(w_n + side * g)
        edges.append([w_n])
    if hi > omega[-1]:
        edges.append(np.geomspace(max(omega[-1], lo, 1e-6), hi, 40))
    edges = np.unique(np.clip(np.concatenate(edges), lo, hi))
    t, w = np.polynomial.legendre.leggauss(order)
    a, b = edges[:-1], edges[1:]
    nu = (a[:, None] + 0.5 * (b - a)[:, None] * (t[None, :] + 1.0)).ravel()
    weights = (0.5 * (b - a)[:, None] * w[None, :]).ravel()
    if bump is not None:
        weights = weights * bump_spectrum(bump, nu) ** 2 / np.pi
    return nu, weights


# --------------------------------------------------------------------------------------------
# measures and objectives


def _fixed_rule(layout, n_panels: int = 16, order: int = 16):
    """Static composite Gauss–Legendre nodes/weights on panels that include the breakpoints.

    Integrals of Φ times a smooth function (``∫ΦΨ_n''``, ``∫(1 − X)Φ``) need no sign-change
    adaptation (that is only for ``|Φ|``), so the inviscid objectives use this cheaper rule.
    """
    edges = np.unique(np.concatenate([np.linspace(0, 1, n_panels + 1), layout.breakpoints()]))
    t, w = np.polynomial.legendre.leggauss(order)
    a, b = edges[:-1], edges[1:]
    nodes = (a[:, None] + 0.5 * (b - a)[:, None] * (t[None, :] + 1.0)).ravel()
    weights = (0.5 * (b - a)[:, None] * w[None, :]).ravel()
    return jnp.asarray(nodes), jnp.asarray(weights)


def _inviscid_g(model):
    """``g_n = α_n⁻⁴ ∫ Φ Ψ_n'' dX``, shape ``(N,)``."""
    x, w = _fixed_rule(model.layout)
    alpha = model.basis.eigenvalues(x.dtype)
    curvature = model.basis.shape(x, derivative=2) / alpha[None, :] ** 4
    return (w * model.layout(x)) @ curvature


def modal_energies(model, nu, weights, inviscid: bool) -> jax.Array:
    """``E_n = Σ_f w_f |a_n(ν_f)|²`` (module docstring); traceable, shape ``(N,)``."""
    omega2 = model.basis.eigenvalues(jnp.result_type(float)) ** 4
    nu = jnp.asarray(nu)
    weights = jnp.asarray(weights)
    H = -omega2[None, :] / (omega2[None, :] - nu[:, None] ** 2 + 2j * model.zeta * nu[:, None])
    if inviscid:
        g = model.gain * _inviscid_g(model)
        W = jnp.sum(weights[:, None] * jnp.abs(H) ** 2, axis=0)
        return g**2 * W
    coupling = model.coupling()
    b = (coupling.lam * coupling.c)[None, :] / (coupling.lam[None, :] + 1j * nu[:, None])
    q = model.gain * (coupling.h[None, :] + b @ coupling.j.T)
    a = q * H
    return jnp.sum(weights[:, None] * (jnp.real(a) ** 2 + jnp.imag(a) ** 2), axis=0)


def _tip_stroke(model):
    """Static tip deflection ``−K I₂[Φ](1) = −K ∫₀¹ (1 − ξ) Φ dξ``."""
    x, w = _fixed_rule(model.layout)
    return -model.gain * jnp.sum(w * (1.0 - x) * model.layout(x))


def _check_mode(mode, model):
    if not (isinstance(mode, int | np.integer) and mode >= 1):
        raise ValueError(f"mode must be an integer >= 1, got {mode!r}")
    if mode > model.n_modes:
        raise ValueError(
            f"mode {mode} is not among the model's {model.n_modes} beam modes "
            f"(raise [solver] n_modes or choose mode <= {model.n_modes})"
        )


def _check_band(band, model, mode):
    omega = np.asarray(cantilever_eigenvalues(model.n_modes)) ** 2
    if band is None:
        return
    lo, hi = (float(v) for v in band)
    if not (np.isfinite(lo) and np.isfinite(hi) and 0.0 <= lo < hi):
        raise ValueError(f"band must be (lo, hi) with 0 <= lo < hi, got {tuple(band)!r}")
    if hi > omega[-1]:
        raise ValueError(
            f"band ({lo:g}, {hi:g}) reaches past the model's highest mode ω_{model.n_modes} = "
            f"{omega[-1]:.4g}: the response there is not modelled (raise n_modes or lower hi)"
        )
    if not (lo <= omega[mode - 1] <= hi):
        raise ValueError(
            f"band ({lo:g}, {hi:g}) does not hold mode {mode}'s resonance ω_{mode} = "
            f"{omega[mode - 1]:.4g}"
        )


class _Measure:
    """Shared set-up of :class:`Isolate`/:class:`Eliminate`: the frequency weights."""

    def __init__(self, mode, band, bump, inviscid):
        if band is not None and bump is not None:
            raise ValueError("give band= or bump=, not both")
        if band is None and bump is None:
            bump = Bump(1.0, 0.1)
        self.mode, self.band, self.bump, self.inviscid = mode, band, bump, bool(inviscid)
        self._rule = None

    def check(self, model):
        _check_mode(self.mode, model)
        _check_band(self.band, model, self.mode)
        omega = np.asarray(cantilever_eigenvalues(model.n_modes)) ** 2
        self._rule = frequency_rule(omega, float(model.zeta), self.band, self.bump)
        return self

    def energies(self, model):
        if self._rule is None:
            self.check(model)
        nu, w = self._rule
        return modal_energies(model, nu, w, self.inviscid)

    def describe(self):
        return {
            "mode": int(self.mode),
            "band": None if self.band is None else [float(v) for v in self.band],
            "bump_width": None if self.bump is None else float(self.bump.width),
            "regime": "inviscid" if self.inviscid else "viscous",
        }


class Isolate(_Measure):
    """Objective: isolate mode k — ``log10`` of the leakage ``L_k`` (or ``L_k`` itself).

    Args:
        mode: k (1-based).
        band: ``(ν_lo, ν_hi)`` frequency band, or
        bump: an impulse-like :class:`Bump` inlet (default ``Bump(1, 0.1)`` if neither is given).
        inviscid: use ``q_n = K g_n`` (τ → 0); otherwise the model's τ.
        log: minimise ``log10 L`` (better scaled down to 1e-12; default) instead of ``L``.
    """

    def __init__(self, mode: int, band=None, bump=None, inviscid=False, log=True):
        super().__init__(mode, band, bump, inviscid)
        self.log = bool(log)

    def leakage(self, model):
        E = self.energies(model)
        k = self.mode - 1
        return (jnp.sum(E) - E[k]) / E[k]

    def __call__(self, model):
        L = self.leakage(model)
        return jnp.log10(L) if self.log else L

    def report(self, model) -> dict:
        E = np.asarray(self.energies(model))
        k = self.mode - 1
        return {
            "leakage": float((E.sum() - E[k]) / E[k]),
            "participation": (E / E.sum()).tolist(),
            "stroke_fraction": float(_tip_stroke(model) / (-model.gain * 0.5)),
        }

    def describe(self):
        return {"objective": "isolate", "log": self.log, **super().describe()}


class Eliminate(_Measure):
    """Objective: eliminate mode k while keeping static tip stroke.

    With ``keep_stroke=None`` it maximises the stroke fraction f with the participation as a
    penalty, ``−f + penalty · p_k``; with ``keep_stroke = f_min`` it minimises
    ``p_k + penalty · max(0, f_min − f)²``.
    """

    def __init__(
        self, mode: int, keep_stroke=None, penalty=1e4, band=None, bump=None, inviscid=True
    ):
        super().__init__(mode, band, bump, inviscid)
        if keep_stroke is not None and not (0.0 < float(keep_stroke) <= 1.0):
            raise ValueError(
                f"keep_stroke must be a fraction in (0, 1] of the uniform layout's stroke, got "
                f"{keep_stroke!r}"
            )
        if not (float(penalty) > 0):
            raise ValueError(f"penalty must be > 0, got {penalty!r}")
        self.keep_stroke = None if keep_stroke is None else float(keep_stroke)
        self.penalty = float(penalty)

    def participation(self, model):
        E = self.energies(model)
        return E[self.mode - 1] / jnp.sum(E)

    def stroke_fraction(self, model):
        return _tip_stroke(model) / (-model.gain * 0.5)

    def __call__(self, model):
        p = self.participation(model)
        f = self.stroke_fraction(model)
        if self.keep_stroke is None:
            return -f + self.penalty * p
        return p + self.penalty * jnp.maximum(self.keep_stroke - f, 0.0) ** 2

    def report(self, model) -> dict:
        E = np.asarray(self.energies(model))
        k = self.mode - 1
        return {
            "participation_mode": float(E[k] / E.sum()),
            "participation": (E / E.sum()).tolist(),
            "stroke_fraction": float(self.stroke_fraction(model)),
        }

    def describe(self):
        return {
            "objective": "eliminate",
            "keep_stroke": self.keep_stroke,
            "penalty": self.penalty,
            **super().describe(),
        }


def leakage(model, mode: int, band=None, bump=None, inviscid=False) -> float:
    """Leakage ``L_k`` of a model's layout (module docstring); checked, not jitted."""
    objective = Isolate(mode, band=band, bump=bump, inviscid=inviscid, log=False).check(model)
    return float(objective.leakage(model))


# --------------------------------------------------------------------------------------------
# second path: a time response


def verify_leakage(
    model,
    mode: int,
    bump: Bump | None = None,
    inviscid=False,
    horizon: float = 40.0,
    method: str = "lti",
    n_points: int = 8,
    points_per_period: float = 16.0,
) -> dict:
    """Recompute ``L_k`` for a bump inlet from a time response and compare with the closed form.

    The deflection snapshots ``D(X, T)`` of ``response(model, bump, T, X, method)`` are projected
    onto the modes, ``a_n(T) = ∫Ψ_n D dX`` by composite Gauss–Legendre quadrature (panels at the
    layout's breakpoints, ``n_points`` nodes each), and ``E_n = ∫₀^{horizon} a_n² dT`` by Simpson's
    rule on a grid with ``points_per_period`` samples per period of the highest mode. Every mode
    decays as ``e^{−ζT}``, so the horizon's truncation nearly cancels in the ratio.

    ``inviscid=True`` evaluates the model with a tiny τ (1e-9) in the time response (the
    limit the inviscid objective describes).

    Returns:
        ``{"closed": L_closed, "time": L_time, "relative_difference": …}``.
    """
    from ._response import response

    bump = Bump(1.0, 0.1) if bump is None else bump
    _check_mode(mode, model)
    if inviscid:
        model = eqx.tree_at(lambda m: m.tau, model, jnp.asarray(1e-9))
    closed = leakage(model, mode, bump=bump, inviscid=False)
    omega_max = float(cantilever_eigenvalues(model.n_modes)[-1]) ** 2
    h = 2 * np.pi / omega_max / points_per_period
    n = int(np.ceil(horizon / h / 2)) * 2
    T = np.linspace(0.0, horizon, n + 1)
    edges = np.unique(np.concatenate([np.linspace(0, 1, 9), model.layout.breakpoints()]))
    t, w = np.polynomial.legendre.leggauss(n_points)
    a, b = edges[:-1], edges[1:]
    X = (a[:, None] + 0.5 * (b - a)[:, None] * (t[None, :] + 1.0)).ravel()
    WX = (0.5 * (b - a)[:, None] * w[None, :]).ravel()
    options = {"max_step": float(bump.width) / 64} if method == "lti" else {}
    r = response(model, bump, T, X, method=method, **options)
    psi = np.asarray(mode_shape(jnp.asarray(X), model.n_modes))  # (P, N)
    amplitudes = np.asarray(r.deflection) @ (WX[:, None] * psi)  # (n_T, N)
    simpson = np.ones(n + 1)
    simpson[1:-1:2], simpson[2:-1:2] = 4.0, 2.0
    E = (simpson * (h_ := T[1] - T[0]) / 3.0) @ amplitudes**2
    del h_
    k = mode - 1
    timed = float((E.sum() - E[k]) / E[k])
    return {
        "closed": closed,
        "time": timed,
        "relative_difference": abs(timed - closed) / abs(closed),
        "method": method,
        "n_times": n + 1,
    }


# --------------------------------------------------------------------------------------------
# the loop

TRACE_COUNT = {"step": 0}


@dataclasses.dataclass
class DesignResult:
    """What a design run returns.

    Attributes:
        params: the final θ (the best finite iterate).
        layout: ``constrain(params)`` (for :class:`ChannelCounts`, the relaxed layout).
        model: the model with that layout (and τ per the budget).
        history: objective value per step.
        status: ``"converged"``, ``"target"``, ``"max_steps"``, ``"nonfinite: …"`` or
            ``"interrupted"``.
        steps: steps taken (in total, across resumes).
        wall_time: seconds of this run, compile_time: seconds of the first (compiling) step.
        summary: the report (objective values, leakage, rounding, verification…).
    """

    params: jax.Array
    layout: Layout
    model: Model
    history: list
    status: str
    steps: int
    wall_time: float
    compile_time: float
    summary: dict = dataclasses.field(default_factory=dict)


def _model_for(base, parametrisation, budget, theta, layout=None):
    layout = parametrisation.constrain(theta) if layout is None else layout
    tau = base.tau
    if budget == "follow":
        rule = layout.rule(base.panels, base.order)
        S = rule.integrate(jnp.abs(layout(rule.nodes))) + base.length_ratio
        tau = base.tau * (S / (1.0 + base.length_ratio)) ** 2
    return eqx.tree_at(lambda m: (m.layout, m.tau), base, (layout, tau))


def _save_atomic(path: Path, write):
    tmp = path.with_name(path.name + ".tmp")
    with open(tmp, "wb") as f:
        write(f)
        f.flush()
        os.fsync(f.fileno())
    os.replace(tmp, path)


def _save_checkpoint(out_dir, theta, state, step, history, status):
    out_dir = Path(out_dir)
    _save_atomic(
        out_dir / "checkpoint.eqx",
        lambda f: eqx.tree_serialise_leaves(f, (theta, state, jnp.asarray(step))),
    )
    text = json.dumps({"step": step, "history": history, "status": status}).encode()
    _save_atomic(out_dir / "history.json", lambda f: f.write(text))


def _load_checkpoint(out_dir, theta, state):
    out_dir = Path(out_dir)
    like = (theta, state, jnp.asarray(0))
    theta, state, step = eqx.tree_deserialise_leaves(out_dir / "checkpoint.eqx", like)
    history = json.loads((out_dir / "history.json").read_text())["history"]
    return theta, state, int(step), history


def _progress(step, steps, value, start, enabled, end=False):
    if not enabled:
        return
    width = 24
    done = int(width * step / max(steps, 1))
    rate = step / max(time.perf_counter() - start, 1e-9)
    sys.stderr.write(
        f"\r  design [{'#' * done}{'.' * (width - done)}] {step}/{steps} "
        f"objective {value: .6e}  {rate:.1f} it/s"
    )
    if end:
        sys.stderr.write("\n")
    sys.stderr.flush()


def optimise(
    objective: Callable,
    base_model: Model,
    parametrisation,
    start="uniform",
    *,
    optimizer: str = "lbfgs",
    learning_rate: float = 0.05,
    steps: int = 200,
    tol: float = 1e-10,
    target: float | None = None,
    budget: str = "fixed",
    rounding: float = 0.0,
    out_dir=None,
    checkpoint_every: int = 10,
    resume: bool = False,
    progress: bool = True,
    callback: Callable | None = None,
) -> DesignResult:
    """Minimise ``objective(model(constrain(θ)))`` over θ with optax.

    Args:
        objective: ``model -> scalar`` (traceable).
        base_model: supplies τ, ζ, K, mode counts (its layout is replaced).
        parametrisation: :class:`SmoothChebyshev`, :class:`ChannelCounts` or any object with
            ``init(start)``, ``constrain(θ) -> Layout`` and ``penalty(θ, weight)``.
        start: passed to ``parametrisation.init``.
        optimizer: ``"lbfgs"`` (``optax.lbfgs`` with its zoom line search) or ``"adam"``.
        steps: maximum number of steps (total, counting resumed ones).
        tol: stop when the objective changes by less than ``tol · max(1, |J|)`` over a step.
        target: stop when the objective falls below it.
        budget: ``"fixed"`` or ``"follow"`` (module docstring).
        rounding: final weight ρ of the rounding penalty (ramped linearly over the steps).
        out_dir: checkpoint folder (``checkpoint.eqx`` + ``history.json``, written atomically
            every ``checkpoint_every`` steps and at the end).
        resume: continue from the checkpoint in ``out_dir``.
        progress: write a one-line progress bar to stderr.
        callback: ``callback(step, value)`` after each step; raise StopIteration to stop.

    Returns:
        A :class:`DesignResult` (the last finite iterate; ``status`` says why it stopped).
    """
    if optimizer not in ("lbfgs", "adam"):
        raise ValueError(f"optimizer must be 'lbfgs' or 'adam', got {optimizer!r}")
    if budget not in ("fixed", "follow"):
        raise ValueError(f"budget must be 'fixed' or 'follow', got {budget!r}")
    if not (isinstance(steps, int) and steps >= 1):
        raise ValueError(f"steps must be an integer >= 1, got {steps!r}")
    if not (isinstance(checkpoint_every, int) and checkpoint_every >= 1):
        raise ValueError(f"checkpoint_every must be an integer >= 1, got {checkpoint_every!r}")
    if resume and out_dir is None:
        raise ValueError("resume=True needs out_dir (where the checkpoint is)")
    theta = parametrisation.init(start)
    model0 = _model_for(base_model, parametrisation, budget, theta)
    if hasattr(objective, "check"):
        objective.check(model0)
    value0 = float(objective(model0))
    if not np.isfinite(value0):
        raise ValueError(f"the objective is not finite at the start ({value0!r})")

    tx = optax.lbfgs() if optimizer == "lbfgs" else optax.adam(learning_rate)
    # Strong-typed leaves: optax's initial state has weak-typed scalars that its update returns
    # strong, which would make the jitted step compile twice.
    state = jax.tree.map(
        lambda x: jnp.asarray(x, dtype=x.dtype) + jnp.zeros((), x.dtype), tx.init(theta)
    )

    def loss(theta, weight):
        model = _model_for(base_model, parametrisation, budget, theta)
        return objective(model) + parametrisation.penalty(theta, weight)

    @eqx.filter_jit
    def step_fn(theta, state, weight):
        TRACE_COUNT["step"] += 1  # Python side effect: runs once per trace
        if optimizer == "lbfgs":
            value_fn = lambda p: loss(p, weight)
            value, grad = optax.value_and_grad_from_state(value_fn)(theta, state=state)
            updates, state = tx.update(
                grad, state, theta, value=value, grad=grad, value_fn=value_fn
            )
        else:
            value, grad = jax.value_and_grad(loss)(theta, weight)
            updates, state = tx.update(grad, state, theta)
        return optax.apply_updates(theta, updates), state, value

    history: list[float] = []
    done = 0
    if out_dir is not None:
        Path(out_dir).mkdir(parents=True, exist_ok=True)
        if resume:
            if not (Path(out_dir) / "checkpoint.eqx").exists():
                raise FileNotFoundError(f"no checkpoint to resume from in {out_dir}")
            theta, state, done, history = _load_checkpoint(out_dir, theta, state)

    status = "max_steps"
    start_time = time.perf_counter()
    compile_time = 0.0
    good = (theta, state)
    try:
        while done < steps:
            weight = jnp.asarray(rounding * min(1.0, (done + 1) / max(0.8 * steps, 1)), dtype=float)
            t0 = time.perf_counter()
            new_theta, new_state, value = step_fn(theta, state, weight)
            value = float(value)
            if done == 0 or compile_time == 0.0:
                compile_time = time.perf_counter() - t0
            finite = np.isfinite(value) and bool(jnp.all(jnp.isfinite(new_theta)))
            if not finite:
                # The objective is evaluated at the incoming iterate, so the iterate that made
                # it non-finite is the current θ: fall back to the one before it.
                theta, state = good
                done = max(done - 1, 0)
                history = history[:done]
                status = (
                    f"nonfinite: step {done + 2} gave objective {value!r} (or non-finite "
                    f"parameters); kept the last good iterate (step {done})"
                )
                break
            good = (theta, state)
            theta, state = new_theta, new_state
            history.append(value)
            done += 1
            _progress(done, steps, value, start_time, progress)
            if callback is not None:
                callback(done, value)
            if out_dir is not None and done % checkpoint_every == 0:
                _save_checkpoint(out_dir, theta, state, done, history, "running")
            if target is not None and value <= target:
                status = "target"
                break
            if len(history) >= 2 and abs(history[-1] - history[-2]) <= tol * max(1.0, abs(value)):
                if rounding == 0.0 or weight >= rounding:
                    status = "converged"
                    break
    except KeyboardInterrupt:
        status = "interrupted"
    except StopIteration:
        status = "stopped by callback"
    _progress(done, steps, history[-1] if history else value0, start_time, progress, end=True)
    if status.startswith("nonfinite"):
        # The iterate of the failed step is discarded; the checkpoint on disk stays the last good.
        if out_dir is not None:
            _save_checkpoint(out_dir, theta, state, done, history, status)
    elif out_dir is not None:
        _save_checkpoint(out_dir, theta, state, done, history, status)
    wall = time.perf_counter() - start_time
    layout = parametrisation.constrain(theta)
    return DesignResult(
        params=theta,
        layout=layout,
        model=_model_for(base_model, parametrisation, budget, theta),
        history=history,
        status=status,
        steps=done,
        wall_time=wall,
        compile_time=compile_time,
    )


# --------------------------------------------------------------------------------------------
# the documented entry point


def _report(objective, model):
    if hasattr(objective, "report"):
        return objective.report(model)
    return {"objective": float(objective(model))}


def design(
    objective: Callable,
    model: Model,
    parametrisation=None,
    start="uniform",
    *,
    out_dir=None,
    resume: bool = False,
    verify: bool = True,
    verify_options: dict | None = None,
    figures: bool = True,
    **options,
) -> DesignResult:
    """Design a channel layout: optimise, evaluate (rounded, if discrete), verify, write.

    Args:
        objective: an :class:`Isolate`, :class:`Eliminate` or a callable ``model -> scalar``.
        model: the base :class:`Model` (τ, ζ, K, N, M; its layout is replaced).
        parametrisation: default ``SmoothChebyshev(12)``.
        start: initial design (``"uniform"``, ``"mode:K"`` or θ).
        out_dir: write ``checkpoint.eqx``, ``history.json``, ``layout.csv``, ``layout.json``,
            ``summary.json`` and figures (``layout.png``, ``frf.png``, ``participation.png``).
        resume: continue from ``out_dir``'s checkpoint.
        verify: for an isolation objective, recompute the bump leakage from a time response
            (:func:`verify_leakage`) and record both values.
        **options: passed to :func:`optimise` (optimizer, steps, learning_rate, tol, target,
            budget, rounding, checkpoint_every, progress).

    Returns:
        A :class:`DesignResult` whose ``summary`` is what ``summary.json`` holds.

    Example:
        >>> import efn_jax
        >>> from efn_jax._design import Isolate, SmoothChebyshev, design
        >>> base = efn_jax.Model(tau=1e-6, zeta=0.11, n_modes=10, n_pressure_modes=20)
        >>> r = design(Isolate(2, band=(0, 91), inviscid=True), base, SmoothChebyshev(9),
        ...            steps=150, progress=False, verify=False)  # doctest: +SKIP
    """
    parametrisation = parametrisation or SmoothChebyshev(12)
    budget = options.get("budget", "fixed")
    if hasattr(objective, "check"):
        objective.check(model)
    theta0 = parametrisation.init(start)
    model0 = _model_for(model, parametrisation, budget, theta0)
    before = _report(objective, model0)
    result = optimise(
        objective, model, parametrisation, start, out_dir=out_dir, resume=resume, **options
    )
    summary = {
        "status": result.status,
        "steps": result.steps,
        "wall_time_s": result.wall_time,
        "compile_time_s": result.compile_time,
        "objective_initial": float(objective(model0)),
        "objective_final": result.history[-1] if result.history else None,
        "objective": objective.describe() if hasattr(objective, "describe") else "callable",
        "budget": budget,
        "tau": float(result.model.tau),
        "zeta": float(model.zeta),
        "n_modes": model.n_modes,
        "n_pressure_modes": model.n_pressure_modes,
        "initial": before,
        "final": _report(objective, result.model),
        "layout": parametrisation.describe(result.params),
        "jax_version": jax.__version__,
        "device": str(jax.devices()[0]),
    }
    evaluated = result.model
    if isinstance(parametrisation, ChannelCounts):
        rounded = _model_for(
            model,
            parametrisation,
            budget,
            result.params,
            layout=parametrisation.rounded_layout(result.params),
        )
        summary["rounded"] = _report(objective, rounded)
        summary["rounded"]["tau"] = float(rounded.tau)
        evaluated = rounded
    if isinstance(objective, Isolate):
        from ._layouts import ModeIsolating

        reference = eqx.tree_at(lambda m: m.layout, model, ModeIsolating(objective.mode))
        summary["mode_isolating_reference"] = _report(objective, reference)
    if verify and isinstance(objective, Isolate):
        summary["verification"] = verify_leakage(
            evaluated, objective.mode, inviscid=objective.inviscid, **(verify_options or {})
        )
    result.summary = summary
    if out_dir is not None:
        write_outputs(out_dir, result, parametrisation, model0, evaluated, objective, figures)
    return result


def write_outputs(out_dir, result, parametrisation, model0, evaluated, objective, figures=True):
    """Write layout.csv/json, summary.json and (optionally) the figures into ``out_dir``."""
    out = Path(out_dir)
    out.mkdir(parents=True, exist_ok=True)
    X = np.linspace(0.0, 1.0, 501)
    phi = np.asarray(evaluated.layout(jnp.asarray(X)))
    rows = "X,Phi\n" + "".join(f"{x:.6f},{p:.12g}\n" for x, p in zip(X, phi))
    _save_atomic(out / "layout.csv", lambda f: f.write(rows.encode()))
    desc = json.dumps(parametrisation.describe(result.params), indent=2).encode()
    _save_atomic(out / "layout.json", lambda f: f.write(desc))
    text = json.dumps(result.summary, indent=2, default=float).encode()
    _save_atomic(out / "summary.json", lambda f: f.write(text))
    if figures:
        write_figures(out, model0, evaluated, objective)


def write_figures(out: Path, model0, model1, objective) -> list[Path]:
    """Φ and the channel sketch, FRF before/after, modal participation bars (Agg, PNG)."""
    import matplotlib

    matplotlib.use("Agg", force=False)
    from . import _plot
    from ._frf import frf

    paths = []
    fig = _plot.plot_layout(model1.layout, title="optimised layout")
    _plot.save(fig, out / "layout.png")
    paths.append(out / "layout.png")
    top = float(cantilever_eigenvalues(model1.n_modes)[-1]) ** 2
    nu = np.geomspace(0.3, min(300.0, 0.9 * top), 400)
    curves = {
        "initial": np.asarray(frf(model0, nu).tip),
        "optimised": np.asarray(frf(model1, nu).tip),
    }
    fig = _plot.plot_frf(nu, curves, title="tip FRF before/after")
    _plot.save(fig, out / "frf.png")
    paths.append(out / "frf.png")
    if hasattr(objective, "energies"):
        fig, axes = _plot.figure(1, 1)
        ax = axes[0, 0]
        n = np.arange(1, model1.n_modes + 1)
        for shift, (label, m) in zip((-0.2, 0.2), (("initial", model0), ("optimised", model1))):
            E = np.asarray(objective.energies(m))
            ax.bar(n + shift, np.maximum(E / E.sum(), 1e-18), width=0.4, label=label)
        ax.set_yscale("log")
        ax.set_xlabel("mode n")
        ax.set_ylabel("participation $E_n/\\Sigma E$")
        ax.legend()
        _plot.save(fig, out / "participation.png")
        paths.append(out / "participation.png")
    return paths


# --------------------------------------------------------------------------------------------
# scenes: the [design] table

#: ``[design]`` keys → (type, default, doc). Types: str/int/float/bool/band/choice tuples.
DESIGN_KEYS: dict[str, tuple] = {
    "objective": (("isolate", "eliminate"), "isolate", "what to do with `mode`"),
    "mode": (int, 2, "the mode k to isolate or eliminate"),
    "regime": (("inviscid", "viscous"), "inviscid", "q_n = K g_n (τ → 0) or the model's τ"),
    "band": ("band", None, "[ν_lo, ν_hi] (default: the bump inlet's spectrum)"),
    "bump_width": (float, 0.1, "width of the impulse-like Bump inlet (when no band)"),
    "parametrisation": (("chebyshev", "segments"), "chebyshev", "smooth or manufacturable"),
    "degree": (int, 12, "chebyshev: polynomial degree"),
    "normalise": (("rms", "arc", "none"), "rms", "chebyshev: ∫Φ² = 1, ∫|Φ| = 1 or none"),
    "n_segments": (int, 25, "segments: S"),
    "c_max": (int, 3, "segments: most channels per segment on either side"),
    "c_ref": (float, 1.0, "segments: channels per segment of the reference Φ ≡ 1"),
    "rounding": (float, 0.0, "segments: final weight of the rounding penalty"),
    "budget": (("fixed", "follow"), "fixed", "τ fixed, or τ = τ_ref (S(1)/S_ref)²"),
    "start": (str, "uniform", "'uniform' or 'mode:K'"),
    "keep_stroke": (float, None, "eliminate: at least this stroke fraction"),
    "penalty": (float, 1e4, "eliminate: penalty weight"),
    "log": (bool, True, "isolate: minimise log10 of the leakage"),
    "optimizer": (("lbfgs", "adam"), "lbfgs", "optax optimiser"),
    "learning_rate": (float, 0.05, "adam: step size"),
    "steps": (int, 200, "maximum steps"),
    "tol": (float, 1e-10, "stop when the objective changes less than this (relative)"),
    "target": (float, None, "stop when the objective falls below this"),
    "checkpoint_every": (int, 10, "steps between checkpoints"),
    "verify": (bool, True, "recompute the leakage from a time response"),
    "figures": (bool, True, "write PNG figures"),
}


def parse_design_table(table, source: str = "<scene>") -> dict:
    """Validate a ``[design]`` table; one-line :class:`ValueError` naming file and key."""

    def fail(key, message):
        from ._scene import SceneError

        raise SceneError(f"{source}: [design] {key}: {message}")

    if not isinstance(table, dict):
        fail("", "must be a table")
    out = {}
    for key, value in table.items():
        if key not in DESIGN_KEYS:
            close = difflib.get_close_matches(key, list(DESIGN_KEYS), n=1)
            hint = f" (did you mean '{close[0]}'?)" if close else ""
            fail(key, f"unknown key{hint}")
        kind = DESIGN_KEYS[key][0]
        if isinstance(kind, tuple):
            if value not in kind:
                close = difflib.get_close_matches(str(value), kind, n=1)
                hint = f" (did you mean '{close[0]}'?)" if close else ""
                fail(key, f"unknown value {value!r}{hint}; choose one of {', '.join(kind)}")
        elif kind == "band":
            ok = isinstance(value, list) and len(value) == 2
            ok = ok and all(isinstance(v, int | float) and not isinstance(v, bool) for v in value)
            if not ok:
                fail(key, f"must be [lo, hi] (two numbers), got {value!r}")
            value = (float(value[0]), float(value[1]))
        elif kind is bool:
            if not isinstance(value, bool):
                fail(key, f"must be true or false, got {value!r}")
        elif kind is int:
            if isinstance(value, bool) or not isinstance(value, int):
                fail(key, f"must be an integer, got {value!r}")
        elif kind is float:
            if isinstance(value, bool) or not isinstance(value, int | float):
                fail(key, f"must be a number, got {value!r}")
            value = float(value)
            if not math.isfinite(value):
                fail(key, f"must be finite, got {value!r}")
        elif kind is str and not isinstance(value, str):
            fail(key, f"must be a string, got {value!r}")
        out[key] = value
    for key, (_, default, _) in DESIGN_KEYS.items():
        out.setdefault(key, default)
    if out["c_max"] < 1:
        fail("c_max", f"must be >= 1 (whole channels per segment), got {out['c_max']}")
    if out["steps"] < 1:
        fail("steps", f"must be >= 1, got {out['steps']}")
    return out


def _objects_from_spec(spec, model):
    bump = None if spec["band"] is not None else Bump(1.0, spec["bump_width"])
    inviscid = spec["regime"] == "inviscid"
    if spec["objective"] == "isolate":
        objective = Isolate(
            spec["mode"], band=spec["band"], bump=bump, inviscid=inviscid, log=spec["log"]
        )
    else:
        objective = Eliminate(
            spec["mode"],
            keep_stroke=spec["keep_stroke"],
            penalty=spec["penalty"],
            band=spec["band"],
            bump=bump,
            inviscid=inviscid,
        )
    if spec["parametrisation"] == "chebyshev":
        parametrisation = SmoothChebyshev(spec["degree"], spec["normalise"])
    else:
        parametrisation = ChannelCounts(spec["n_segments"], spec["c_max"], spec["c_ref"])
    objective.check(model)
    return objective, parametrisation


def load_design_scene(path, overrides: Sequence[str] = ()):
    """Read a design scene: ``(model, objective, parametrisation, spec, source)``.

    The non-design tables (``[model]``/``[actuator]``+``[fluid]``, ``[solver]``, …) are read
    by :mod:`efn_jax._scene`; an absent ``[inlet]`` defaults to the design's bump.
    """
    from . import _scene

    data, source, base = _scene.read_scene(path, overrides)
    table = data.pop("design", None)
    if table is None:
        raise _scene.SceneError(f"{source}: [design]: missing table (a design scene needs one)")
    spec = parse_design_table(table, source)
    data.setdefault("inlet", {"kind": "bump", "amplitude": 1.0, "width": spec["bump_width"]})
    tables = _scene.validate(data, source, base)
    plan = _scene.build(tables, source, name=Path(source).stem)
    try:
        objective, parametrisation = _objects_from_spec(spec, plan.model)
    except ValueError as e:
        raise _scene.SceneError(f"{source}: [design]: {str(e).splitlines()[0]}") from None
    return plan.model, objective, parametrisation, spec, source


def run_design_scene(path, out_dir=None, resume: bool = False, overrides: Sequence[str] = ()):
    """Run a design scene (what ``efn-jax design SCENE [--out DIR] [--resume]`` calls).

    Returns:
        The summary dict (also written to ``out_dir/summary.json``; default out dir:
        ``design_out/<scene stem>``).
    """
    model, objective, parametrisation, spec, source = load_design_scene(path, overrides)
    out_dir = Path(out_dir) if out_dir is not None else Path("design_out") / Path(path).stem
    result = design(
        objective,
        model,
        parametrisation,
        spec["start"],
        out_dir=out_dir,
        resume=resume,
        verify=spec["verify"],
        figures=spec["figures"],
        optimizer=spec["optimizer"],
        learning_rate=spec["learning_rate"],
        steps=spec["steps"],
        tol=spec["tol"],
        target=spec["target"],
        budget=spec["budget"],
        rounding=spec["rounding"],
        checkpoint_every=spec["checkpoint_every"],
    )
    result.summary["scene"] = str(source)
    result.summary["out_dir"] = str(out_dir)
    text = json.dumps(result.summary, indent=2, default=float).encode()
    _save_atomic(out_dir / "summary.json", lambda f: f.write(text))
    return result.summary
