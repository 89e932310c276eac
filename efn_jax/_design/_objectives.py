"""Design objectives: modal energies, leakage and stroke of a layout (paper §IV-C).

:class:`Isolate` and :class:`Eliminate` are modal measures
(:class:`efn_jax._design._objective.AbstractModalMeasure`): objectives ``model -> scalar`` that
:func:`efn_jax.optimise` minimises over a parametrisation (:mod:`efn_jax._design._parametrisations`).
``check(model)`` returns the measure with its frequency rule built for that model.

Measures (all per unit inlet amplitude). ``a_n = ⟨Ψ_n, D⟩`` is mode n's share of the
deflection (the total modal coordinate of :mod:`efn_jax._model`; ‖Ψ_n‖ = 1 so its energy is
``|a_n|²``; on a Timoshenko beam ``⟨·,·⟩`` is the mass inner product ``∫(W W + r² Θ Θ)``, under
which its modes are orthonormal, and ``ω_n`` are its frequencies). For a harmonic inlet ``a_n(ν) = −ω_n² q_n(ν) / (ω_n² − ν² + 2iζν)`` with the
modal excitation ``q_n(ν) = K[h_n + Σ_m j_nm λ_m c_m/(λ_m + iν)]``. Given a frequency weight
``w(ν)`` the energy of mode n is ``E_n = ∫ w(ν) |a_n(ν)|² dν`` and

    leakage of mode k       L_k = Σ_{n≠k} E_n / E_k,
    participation of mode k p_k = E_k / Σ_n E_n.

``w`` is a band indicator (``band=(ν_lo, ν_hi)``) or, for the impulse-like inlet
``Bump(A, width)``, ``|P̂(ν)|²/π`` — then by Parseval ``E_n = ∫₀^∞ a_n(T)² dT`` exactly, which is
what :func:`verify_leakage` recomputes from a time response. The frequency integrals use
composite Gauss–Legendre panels graded geometrically around every resonance ``ω_n`` (the model basis's: ``α_n²`` for Euler–Bernoulli, the Timoshenko ``ω_n``).
*Inviscid* objectives (τ → 0) use the ν-independent ``q_n = K g_n = K ω_n⁻² ∫ΦΘ_n'`` (EB: ``α_n⁻⁴∫ΦΨ_n''``): then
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

from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._core._inlets import Bump
from .._core._modes import mode_shape
from ._objective import AbstractModalMeasure

__all__ = [
    "Eliminate",
    "Isolate",
    "bump_spectrum",
    "frequency_rule",
    "leakage",
    "modal_energies",
    "verify_leakage",
]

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
    pieces: list = [np.linspace(lo, min(hi, omega[0] * 4), 9)]
    grades = zeta * 2.0 ** np.arange(-3, 40)
    gaps = np.diff(np.concatenate([[0.0], omega, [np.inf]]))
    for n, w_n in enumerate(omega):
        for side, gap in ((-1.0, gaps[n]), (1.0, gaps[n + 1])):
            g = grades[grades < 0.6 * gap]
            pieces.append(w_n + side * g)
        pieces.append([w_n])
    if hi > omega[-1]:
        pieces.append(np.geomspace(max(omega[-1], lo, 1e-6), hi, 40))
    edges = np.unique(np.clip(np.concatenate(pieces), lo, hi))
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
    """``g_n = ω_n⁻² ∫ Φ Θ_n' dX`` (EB: ``α_n⁻⁴ ∫ Φ Ψ_n''``), shape ``(N,)``."""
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


@eqx.filter_jit
def _compiled_modal_energies(model, nu, weights, inviscid: bool) -> jax.Array:
    # One program per model structure: called on a concrete model (leakage, reports, a
    # design's verification), the coupling's quadrature and projections would otherwise run
    # primitive by primitive, each compiled on its own for every new size. Inside a traced
    # objective it is inlined like any nested jit.
    return modal_energies(model, nu, weights, inviscid)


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


def _resonances(model) -> np.ndarray:
    """The model's own natural frequencies ``ω_n`` (its basis: EB ``α_n²`` or Timoshenko), ``(N,)``."""
    return np.asarray(model.basis.frequencies(np.float64), dtype=float)


def _check_band(band, model, mode):
    if band is None:
        return
    omega = _resonances(model)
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


def _measure_settings(band, bump):
    """``(band, bump)`` of a modal measure: one of them, by default ``Bump(1, 0.1)``."""
    if band is not None and bump is not None:
        raise ValueError("give band= or bump=, not both")
    if band is None and bump is None:
        bump = Bump(1.0, 0.1)
    return (None if band is None else tuple(band)), bump


class _ModalMeasure(AbstractModalMeasure):
    """Shared by :class:`Isolate` and :class:`Eliminate`: the frequency weight and its rule.

    ``rule`` is ``(nu, weights)`` of :func:`frequency_rule` for the model :meth:`check` was
    given (``None`` until then: :meth:`energies` builds it from the model it is called on).
    """

    mode: eqx.AbstractVar[int]
    band: eqx.AbstractVar[tuple | None]
    bump: eqx.AbstractVar[Bump | None]
    inviscid: eqx.AbstractVar[bool]
    rule: eqx.AbstractVar[tuple | None]

    def check(self, model):
        _check_mode(self.mode, model)
        _check_band(self.band, model, self.mode)
        omega = _resonances(model)
        rule = frequency_rule(omega, float(model.zeta), self.band, self.bump)
        return eqx.tree_at(lambda m: m.rule, self, rule, is_leaf=lambda x: x is None)

    def energies(self, model):
        rule = self.rule if self.rule is not None else self.check(model).rule
        nu, w = rule
        return _compiled_modal_energies(model, nu, w, self.inviscid)

    def _settings(self) -> dict:
        return {
            "mode": int(self.mode),
            "band": None if self.band is None else [float(v) for v in self.band],
            "bump_width": None if self.bump is None else float(self.bump.width),
            "regime": "inviscid" if self.inviscid else "viscous",
        }


class Isolate(_ModalMeasure):
    """Objective: isolate mode k — ``log10`` of the leakage ``L_k`` (or ``L_k`` itself).

    Args:
        mode: k (1-based).
        band: ``(ν_lo, ν_hi)`` frequency band, or
        bump: an impulse-like :class:`Bump` inlet (default ``Bump(1, 0.1)`` if neither is given).
        inviscid: use ``q_n = K g_n`` (τ → 0); otherwise the model's τ.
        log: minimise ``log10 L`` (better scaled down to 1e-12; default) instead of ``L``.
    """

    mode: int = eqx.field(static=True)
    band: tuple | None = eqx.field(static=True)
    bump: Bump | None
    inviscid: bool = eqx.field(static=True)
    log: bool = eqx.field(static=True)
    rule: tuple | None

    def __init__(self, mode: int, band=None, bump=None, inviscid=False, log=True):
        self.band, self.bump = _measure_settings(band, bump)
        self.mode, self.inviscid, self.log, self.rule = mode, bool(inviscid), bool(log), None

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
        return {"objective": "isolate", "log": self.log, **self._settings()}


class Eliminate(_ModalMeasure):
    """Objective: eliminate mode k while keeping static tip stroke.

    With ``keep_stroke=None`` it maximises the stroke fraction f with the participation as a
    penalty, ``−f + penalty · p_k``; with ``keep_stroke = f_min`` it minimises
    ``p_k + penalty · max(0, f_min − f)²``.
    """

    mode: int = eqx.field(static=True)
    keep_stroke: float | None = eqx.field(static=True)
    penalty: float = eqx.field(static=True)
    band: tuple | None = eqx.field(static=True)
    bump: Bump | None
    inviscid: bool = eqx.field(static=True)
    rule: tuple | None

    def __init__(
        self, mode: int, keep_stroke=None, penalty=1e4, band=None, bump=None, inviscid=True
    ):
        self.band, self.bump = _measure_settings(band, bump)
        self.mode, self.inviscid, self.rule = mode, bool(inviscid), None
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
            **self._settings(),
        }


def leakage(model, mode: int, band=None, bump=None, inviscid=False) -> float:
    """Leakage ``L_k`` of a model's layout (module docstring); checked, then one compiled program."""
    objective = Isolate(mode, band=band, bump=bump, inviscid=inviscid, log=False).check(model)
    return float(objective.leakage(model))


# --------------------------------------------------------------------------------------------
# second path: a time response


def _timoshenko_amplitudes(model, bump, T, X, WX, method, options) -> np.ndarray:
    """Total modal coordinates ``a_n(T)`` of a Timoshenko response (``verify_leakage``), ``(n_T, N)``."""
    from .._solvers._response import response

    points = np.concatenate([X, [1.0]])  # the tip for the boundary term r² D_p(1) Θ_n(1)
    r = response(
        model, bump, T, points, method=method, fields=("elastic", "quasi_static"), **options
    )
    basis = model.basis
    r2 = basis.mass_rotary_weight
    W = np.asarray(basis.deflection(jnp.asarray(X)))  # (P, N)
    kernel = W - r2 * np.asarray(basis.curvature(jnp.asarray(X)))  # W_n − r² Θ_n'
    theta_tip = np.asarray(basis.rotation(jnp.asarray([1.0])))[0]  # Θ_n(1), (N,)
    elastic, quasi = np.asarray(r.elastic), np.asarray(r.quasi_static)  # (n_T, P + 1)
    gram = W.T @ (WX[:, None] * W)  # ∫W_m W_n, ≈ I − O(r²)
    c = np.linalg.solve(gram, (elastic[:, :-1] @ (WX[:, None] * W)).T).T
    return c + quasi[:, :-1] @ (WX[:, None] * kernel) + r2 * quasi[:, -1:] * theta_tip[None, :]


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

    The snapshots of ``response(model, bump, T, X, method)`` give the total modal coordinates
    ``a_n(T)`` (composite Gauss–Legendre quadrature, panels at the layout's breakpoints,
    ``n_points`` nodes each), and ``E_n = ∫₀^{horizon} a_n² dT`` by Simpson's rule on a grid
    with ``points_per_period`` samples per period of the model's highest mode ``ω_N``. Every
    mode decays as ``e^{−ζT}``, so the horizon's truncation nearly cancels in the ratio.

    Euler–Bernoulli: ``a_n = ∫Ψ_n D dX``. Timoshenko: ``a_n = ⟨(W_n, Θ_n), (D, Θ)⟩`` under the
    mass inner product ``∫(W W + r² Θ Θ)``, but a response carries no rotation Θ, so it is
    assembled exactly from its parts: the elastic part ``D_e = Σ c_n W_n`` (in the span of the
    W_n; ``c`` by solving the ``L²`` Gram system ``∫W_mW_n c = ∫W_m D_e``, with rotation
    ``Σ c_n Θ_n``) and the quasi-static part ``D_p`` (rotation ``D_p'``, no shear at rest),
    whose mass product, integrated by parts with ``D_p(0) = 0``, is
    ``∫D_p (W_n − r²Θ_n') dX + r² D_p(1) Θ_n(1)``. So
    ``a_n = c_n + ∫D_p (W_n − r²Θ_n') dX + r² D_p(1) Θ_n(1)`` (for EB, ``∫Ψ_n D``).

    ``inviscid=True`` evaluates the model with a tiny τ (1e-9) in the time response (the
    limit the inviscid objective describes).

    Returns:
        ``{"closed": L_closed, "time": L_time, "relative_difference": …}`` (``inf`` when
        ``L_closed = 0`` but ``L_time`` is not).
    """
    from .._solvers._response import response

    bump = Bump(jnp.asarray(1.0), jnp.asarray(0.1)) if bump is None else bump
    _check_mode(mode, model)
    if inviscid:
        model = model.replace(tau=1e-9)
    closed = leakage(model, mode, bump=bump, inviscid=False)
    omega_max = float(_resonances(model)[-1])  # the model's own ω_N (Timoshenko ω_N < α_N²)
    h = 2 * np.pi / omega_max / points_per_period
    n = int(np.ceil(horizon / h / 2)) * 2
    T = np.linspace(0.0, horizon, n + 1)
    edges = np.unique(np.concatenate([np.linspace(0, 1, 9), model.layout.breakpoints()]))
    t, w = np.polynomial.legendre.leggauss(n_points)
    a, b = edges[:-1], edges[1:]
    X = (a[:, None] + 0.5 * (b - a)[:, None] * (t[None, :] + 1.0)).ravel()
    WX = (0.5 * (b - a)[:, None] * w[None, :]).ravel()
    options: dict[str, Any] = {"max_step": float(bump.width) / 64} if method == "lti" else {}
    if model.beam.rotation_is_slope:  # Θ = W': the deflection alone gives a_n
        r = response(model, bump, T, X, method=method, **options)
        psi = np.asarray(mode_shape(jnp.asarray(X), model.n_modes))  # (P, N)
        amplitudes = np.asarray(r.deflection) @ (WX[:, None] * psi)  # (n_T, N)
    else:
        amplitudes = _timoshenko_amplitudes(model, bump, T, X, WX, method, options)
    simpson = np.ones(n + 1)
    simpson[1:-1:2], simpson[2:-1:2] = 4.0, 2.0
    E = (simpson * (h_ := T[1] - T[0]) / 3.0) @ amplitudes**2
    del h_
    k = mode - 1
    timed = float(np.delete(E, k).sum() / E[k])  # not (ΣE − E_k)/E_k: no cancellation
    return {
        "closed": closed,
        "time": timed,
        # An exact isolator (closed = 0) has no relative difference: inf unless both vanish.
        "relative_difference": abs(timed - closed) / abs(closed)
        if closed != 0
        else (0.0 if timed == 0 else float("inf")),
        "method": method,
        "n_times": n + 1,
    }
