"""Frequency responses in closed form, for any layout.

For a harmonic inlet ``P_in = P̄ e^{iνT}`` the steady state of the modal system
(:mod:`efn_jax._model`) is, per unit ``P̄``,

    b_m = λ_m c_m / (λ_m + iν),
    q_n = K [h_n + Σ_m j_nm b_m]                       (modal excitation, = ⟨Ψ_n, K I₂[ΦP]⟩),
    A_n = a_n + q_n = q_n (2iζν − ν²) / (ω_n² − ν² + 2iζν),
    D_p = −K [I₂[Φ](X) + Σ_m d_m(X) (b_m − c_m)],   D = D_p + Σ_n A_n Ψ_n(X).

The factor ``(2iζν − ν²)/(ω_n² − ν² + 2iζν)`` is the paper's acceleration-input resonance of
(30): the resonances sit at ``ν ≈ α_n²`` whatever the fluid, which only filters ``q_n``.

With ``pressure="exact"`` the modal pressure series is replaced by the exact harmonic field
``cosh(s(1 − X_f))/cosh(s)``, ``s = sqrt(iντ)``, so nothing is truncated in M.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._layouts import double_integral_from_nodes
from ._model import Model
from ._response import prepare_points
from ._system import DiagonalSystem
from ._validate import check_range

__all__ = ["FrequencyResponse", "frf", "modal_excitation", "pressure_frf"]

PRESSURE_MODELS = ("modal", "exact")


class FrequencyResponse(eqx.Module):
    """Complex frequency response per unit inlet amplitude ``P̄``.

    Attributes:
        nu: frequencies ``ν = ω/Ω``, shape ``(F,)``.
        X: beam points, shape ``(P,)``.
        deflection: ``D(X, ν)/P̄``, shape ``(F, P)`` complex.
        elastic: ``D_e/P̄``; quasi_static: ``D_p/P̄``; pressure: ``P(X, ν)/P̄`` — same shape.
        modal: the modal amplitudes ``A_n/P̄``, shape ``(F, N)``.
    """

    nu: jax.Array
    X: jax.Array
    deflection: jax.Array
    elastic: jax.Array
    quasi_static: jax.Array
    pressure: jax.Array
    modal: jax.Array

    @property
    def tip(self) -> jax.Array:
        """``D/P̄`` at the last point (the tip by default), shape ``(F,)``."""
        return self.deflection[:, -1]


def _prepare_frequencies(nu):
    array = np.asarray(nu, dtype=float)
    if array.ndim == 0:
        array = array[None]
    if array.ndim != 1 or array.size == 0:
        raise ValueError(f"nu must be a scalar or non-empty 1-D array, got shape {array.shape}")
    check_range("nu", array, 0.0, np.inf, closed_high=False, shape=None)
    return jnp.asarray(array, dtype=jnp.result_type(float))


def _check(model, pressure):
    if not isinstance(model, Model):
        raise TypeError(f"model must be an efn_jax.Model, got {type(model).__name__}")
    if pressure not in PRESSURE_MODELS:
        raise ValueError(f"pressure must be one of {PRESSURE_MODELS}, got {pressure!r}")


def frf(model: Model, nu, X=1.0, pressure: str = "modal") -> FrequencyResponse:
    """Frequency response ``D(X, ν)/P̄`` and its parts, in closed form (module docstring).

    Args:
        model: the :class:`Model`.
        nu: nondimensional angular frequencies ``ν = ω/Ω ≥ 0``, scalar or ``(F,)``.
        X: beam points in ``[0, 1]``, scalar or ``(P,)`` (default: the tip).
        pressure: ``"modal"`` (M pressure modes, consistent with the time-domain methods)
            or ``"exact"`` (the exact harmonic pressure field; no truncation in M).

    Returns:
        A :class:`FrequencyResponse`. Jit-compiled; a second call with new values of the same
        shapes does not recompile.

    Example:
        >>> import efn_jax
        >>> model = efn_jax.Model(tau=1e-2, zeta=0.11)
        >>> round(abs(complex(efn_jax.frf(model, 0.0).tip[0])), 12)  # static: K/2
        0.5
    """
    _check(model, pressure)
    return _frf(model, _prepare_frequencies(nu), prepare_points(X), pressure)


@eqx.filter_jit
def _frf(model, nu, X, pressure):
    system = DiagonalSystem.from_model(model)
    psi, i2phi, d, sines = model.output_operators(X)
    K = model.gain
    omega2 = system.omega**2
    iv = 1j * nu[:, None]
    if pressure == "modal":
        b = (system.lam * system.c)[None, :] / (system.lam[None, :] + iv)  # (F, M)
        q = K * (system.h[None, :] + _complex_times_real(b, system.j.T))  # (F, N)
        quasi_static = -K * ((i2phi - d @ system.c)[None, :] + _complex_times_real(b, d.T))
        field = 1.0 + _complex_times_real(b - system.c[None, :], sines.T)
    else:
        from ._pressure import _harmonic_pressure

        rule = model.rule()
        phi = model.layout(rule.nodes)
        X_f_nodes = model._nodes_channel_coordinate(rule)
        H = _harmonic_pressure(X_f_nodes[None], nu[:, None, None], model.tau)  # (F, K, Q)
        curvature = model.basis.shape(rule.nodes, derivative=2) / system.omega[None, None, :] ** 2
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


def _complex_times_real(z, real):
    """``z @ real`` for complex z and a real matrix: two real products, half the flops."""
    return jnp.real(z) @ real + 1j * (jnp.imag(z) @ real)


def pressure_frf(model: Model, nu, X=1.0) -> jax.Array:
    """Exact harmonic pressure ``P(X, ν)/P̄ = cosh(s(1 − X_f))/cosh(s)``, ``s = sqrt(iντ)``.

    Args:
        model: the :class:`Model` (τ and the channel coordinate ``X_f(X)``).
        nu: frequencies ``ν ≥ 0``, scalar or ``(F,)``.
        X: beam points, scalar or ``(P,)``.

    Returns:
        Complex array ``(F, P)``.
    """
    _check(model, "exact")
    return _pressure_frf(model, _prepare_frequencies(nu), prepare_points(X))


@eqx.filter_jit
def _pressure_frf(model, nu, X):
    from ._pressure import _harmonic_pressure

    return _harmonic_pressure(model.channel_coordinate(X)[None], nu[:, None], model.tau)


def modal_excitation(model: Model, nu=0.0) -> jax.Array:
    """Modal excitation ``q_n(ν)/P̄ = ⟨Ψ_n, K I₂[Φ P(·, ν)]⟩`` — what each beam mode is driven by.

    Mode n's elastic amplitude is ``q_n`` times the resonance factor, so ``|q_n|/|q_k|`` for
    ``n ≠ k`` measures how well a layout isolates mode k. At ``ν = 0`` (or ``τ → 0``) the
    pressure is uniform and ``q_n = K g_n = K α_n⁻⁴ ∫ Φ Ψ_n'' dX`` (paper (32)).

    Args:
        model: the :class:`Model`.
        nu: frequencies ``ν ≥ 0``, scalar or ``(F,)``.

    Returns:
        Complex array ``(F, N)``.
    """
    _check(model, "modal")
    return _modal_excitation(model, _prepare_frequencies(nu))


@eqx.filter_jit
def _modal_excitation(model, nu):
    system = DiagonalSystem.from_model(model)
    b = (system.lam * system.c)[None, :] / (system.lam[None, :] + 1j * nu[:, None])
    return model.gain * (system.h[None, :] + _complex_times_real(b, system.j.T))
