"""Frequency responses in closed form, for any layout.

For a harmonic inlet ``P_in = P̄ e^{iνT}`` the steady state of the modal system
(:mod:`efn_jax._model`) is, per unit ``P̄``,

    b_m = λ_m c_m / (λ_m + iν),
    q_n = K [h_n + Σ_m j_nm b_m]                       (modal excitation, = ⟨Ψ_n, K I₂[ΦP]⟩),
    A_n = a_n + q_n = q_n (2iζν − ν²) / (ω_n² − ν² + 2iζν),
    D_p = −K [I₂[Φ](X) + Σ_m d_m(X) (b_m − c_m)],   D = D_p + Σ_n A_n Ψ_n(X).

The factor ``(2iζν − ν²)/(ω_n² − ν² + 2iζν)`` is the paper's acceleration-input resonance of
(30): the resonances sit at ``ν ≈ ω_n`` whatever the fluid, which only filters ``q_n``.

The beam enters through its basis (:class:`efn_jax.BeamBasis`): Euler–Bernoulli ``ω_n = α_n²``
and the mode shapes ``Ψ_n``; Timoshenko its own ``ω_n``, the deflection shapes ``W_n`` in place
of ``Ψ_n`` and ``⟨·,·⟩`` the mass inner product ``∫(W W + r² Θ Θ)`` (docs/timoshenko.md §3).

With ``pressure="exact"`` the modal pressure series is replaced by the exact harmonic field
``cosh(s(1 − X_f))/cosh(s)``, ``s = sqrt(iντ)``, so nothing is truncated in M.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jax.typing import ArrayLike

from .._core._layouts import double_integral_from_nodes
from .._core._model import Model
from .._core._solution import FrequencyResponse, prepare_frequencies, prepare_points
from ._costs import AnyModel, Fields, check_frf
from ._poles import (
    FRF_FIELDS,
    PreparedModel,
    _prepare,
    build_prepared,
    check_fields,
    evaluate_frf,
    excitation_frf,
    frf_from_columns,
)

__all__ = ["FrequencyResponse", "frf", "modal_excitation", "pressure_frf"]

PRESSURE_MODELS = ("modal", "exact")


def _check(model: object, pressure: str) -> None:
    if not isinstance(model, Model | PreparedModel):
        raise TypeError(
            f"model must be an efn_jax.Model or PreparedModel, got {type(model).__name__}"
        )
    if pressure not in PRESSURE_MODELS:
        raise ValueError(f"pressure must be one of {PRESSURE_MODELS}, got {pressure!r}")
    if pressure == "exact" and isinstance(model, PreparedModel):
        raise ValueError(
            "pressure='exact' integrates the exact field over the layout, which a "
            "PreparedModel does not keep: pass the Model"
        )


def frf(
    model: AnyModel,
    nu: ArrayLike,
    X: ArrayLike | None = None,
    pressure: str = "modal",
    *,
    fields: Fields = FRF_FIELDS,
) -> FrequencyResponse:
    """Frequency response ``D(X, ν)/P̄`` and its parts, in closed form (module docstring).

    Args:
        model: the :class:`Model`, or a :class:`PreparedModel` (from :func:`efn_jax.prepare`;
            ``pressure="modal"`` only) to reuse its residues.
        nu: nondimensional angular frequencies ``ν = ω/Ω ≥ 0``, scalar or ``(F,)`` (may be
            traced).
        X: beam points in ``[0, 1]``, scalar or ``(P,)`` (default: the tip; with a
            PreparedModel its prepared points, and X must not be given).
        pressure: ``"modal"`` (M pressure modes, consistent with the time-domain methods)
            or ``"exact"`` (the exact harmonic pressure field; no truncation in M).
        fields: the fields to compute (``"modal"`` pressure model), a subset of
            ``("deflection", "elastic", "quasi_static", "pressure", "modal")``.

    Returns:
        A :class:`FrequencyResponse`. Jit-compiled; a second call with new values of the same
        shapes does not recompile. Works under ``jax.jit``, ``jax.vmap`` and ``jax.grad``.

    Example:
        >>> import efn_jax
        >>> model = efn_jax.Model(tau=1e-2, zeta=0.11)
        >>> round(abs(complex(efn_jax.frf(model, 0.0).tip[0])), 12)  # static: K/2
        0.5
    """
    _check(model, pressure)
    fields = check_fields(fields)
    nu = prepare_frequencies(nu)
    check_frf(model, nu, X, fields)  # memory and work (efn_jax._budget)
    if isinstance(model, PreparedModel):
        if X is not None:
            raise ValueError(
                "X cannot be given with a PreparedModel: it was prepared at fixed points"
            )
        missing = [f for f in fields if f not in model.fields]
        if missing:
            raise ValueError(f"this PreparedModel was prepared without the fields {missing}")
        prepared = model
    else:
        X = prepare_points(1.0 if X is None else X)
        if pressure != "modal":
            return _frf(model, nu, X, pressure, model.needs_run_time_checks())
        # Two compiled calls rather than one fused (see efn_jax._solvers._closed.Closed.solve).
        prepared = _prepare(model, X, fields, model.needs_run_time_checks())
    response: FrequencyResponse = _frf_prepared(prepared, nu)
    return response


@jax.jit  # all arguments are arrays (see efn_jax._solvers._closed._closed_prepared)
def _frf_prepared(prepared: PreparedModel, nu: jax.Array) -> FrequencyResponse:
    return frf_from_columns(prepared, nu, evaluate_frf(prepared, nu))


@eqx.filter_jit
def _frf_modal(
    model: Model, nu: jax.Array, X: jax.Array, fields: tuple[str, ...], checks: bool = True
) -> FrequencyResponse:
    prepared = build_prepared(model, X, fields, checks)
    return frf_from_columns(prepared, nu, evaluate_frf(prepared, nu))


@eqx.filter_jit
def _frf(
    model: Model, nu: jax.Array, X: jax.Array, pressure: str, checks: bool = True
) -> FrequencyResponse:
    """Jit-safe FRF of every field (inputs already checked; ``checks``: run-time checks)."""
    if pressure == "modal":
        return _frf_modal(model, nu, X, FRF_FIELDS, checks)
    if checks:
        model = model.checked()
    psi = model.basis.shape(X)
    K = model.gain
    omega2 = model.basis.frequencies(nu.dtype) ** 2
    from .._core._pressure import _harmonic_pressure

    # The exact harmonic field cosh(s(1 − X_f))/cosh(s) integrated over the layout: no
    # truncation in M, at the price of F × (quadrature nodes) field evaluations.
    rule = model.rule()
    phi = model.layout(rule.nodes)
    X_f_nodes = model._nodes_channel_coordinate(rule)
    H = _harmonic_pressure(X_f_nodes[None], nu[:, None, None], model.tau)  # (F, K, Q)
    curvature = model.basis.curvature(rule.nodes) / omega2[None, None, :]
    weighted = (rule.weights * phi)[..., None] * curvature
    q = K * jnp.einsum("kqn,fkq->fn", weighted, H)
    values = jnp.moveaxis(phi[None] * H, 0, -1)  # (K, Q, F)
    quasi_static = -K * double_integral_from_nodes(rule, values, X).T
    field = _harmonic_pressure(model.channel_coordinate(X, rule)[None], nu[:, None], model.tau)
    resonance = (2j * model.zeta * nu[:, None] - nu[:, None] ** 2) / (
        omega2[None, :] - nu[:, None] ** 2 + 2j * model.zeta * nu[:, None]
    )
    modal = q * resonance
    elastic = modal @ psi.T
    return FrequencyResponse(nu, X, elastic + quasi_static, elastic, quasi_static, field, modal)


def pressure_frf(model: AnyModel, nu: ArrayLike, X: ArrayLike = 1.0) -> jax.Array:
    """Exact harmonic pressure ``P(X, ν)/P̄ = cosh(s(1 − X_f))/cosh(s)``, ``s = sqrt(iντ)``.

    Args:
        model: the :class:`Model` (τ and the channel coordinate ``X_f(X)``).
        nu: frequencies ``ν ≥ 0``, scalar or ``(F,)``.
        X: beam points, scalar or ``(P,)``.

    Returns:
        Complex array ``(F, P)``.
    """
    if isinstance(model, PreparedModel):
        model = model.model
    _check(model, "exact")
    return _pressure_frf(
        model, prepare_frequencies(nu), prepare_points(X), model.needs_run_time_checks()
    )


@eqx.filter_jit
def _pressure_frf(model: Model, nu: jax.Array, X: jax.Array, checks: bool = True) -> jax.Array:
    from .._core._pressure import _harmonic_pressure

    if checks:
        model = model.checked()
    field: jax.Array = _harmonic_pressure(model.channel_coordinate(X)[None], nu[:, None], model.tau)
    return field


def modal_excitation(model: AnyModel, nu: ArrayLike = 0.0) -> jax.Array:
    """Modal excitation ``q_n(ν)/P̄ = ⟨φ_n, K I₂[Φ P(·, ν)]⟩`` — what each beam mode is driven by.

    Mode n's elastic amplitude is ``q_n`` times the resonance factor, so ``|q_n|/|q_k|`` for
    ``n ≠ k`` measures how well a layout isolates mode k. At ``ν = 0`` (or ``τ → 0``) the
    pressure is uniform and ``q_n = K g_n = K ω_n⁻² ∫ Φ Θ_n' dX`` — on a Euler–Bernoulli beam
    ``K α_n⁻⁴ ∫ Φ Ψ_n'' dX`` (paper (32)); on a Timoshenko beam ``⟨·,·⟩`` is the mass inner
    product ``∫(W W + r² Θ Θ)``, ``ω_n`` its frequencies and ``Θ_n'`` its bending curvature.

    Args:
        model: the :class:`Model` or a :class:`PreparedModel`.
        nu: frequencies ``ν ≥ 0``, scalar or ``(F,)`` (may be traced).

    Returns:
        Complex array ``(F, N)``.

    Example:
        >>> import efn_jax as ej
        >>> q = ej.modal_excitation(ej.Model(tau=1e-6, zeta=0.1, layout=ej.ModeIsolating(2)))
        >>> bool(abs(q[0, 0]) < 1e-8 * abs(q[0, 1]))
        True
    """
    from ._costs import check_modal_excitation

    _check(model, "modal")
    nu = prepare_frequencies(nu)
    check_modal_excitation(model, nu)
    if isinstance(model, PreparedModel):
        excitation: jax.Array = _excitation_prepared(model, nu)
        return excitation
    return _modal_excitation(model, nu, model.needs_run_time_checks())


@jax.jit  # all arguments are arrays (see efn_jax._solvers._closed._closed_prepared)
def _excitation_prepared(prepared: PreparedModel, nu: jax.Array) -> jax.Array:
    return excitation_frf(prepared, nu)


@eqx.filter_jit
def _modal_excitation(model: Model, nu: jax.Array, checks: bool = True) -> jax.Array:
    X = jnp.ones(1, dtype=nu.dtype)
    return excitation_frf(build_prepared(model, X, ("modal",), checks), nu)
