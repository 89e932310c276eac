"""The limits of the linear theory, and the choice of beam theory.

The model is linear three times over: small deflection (the beam's slope ``θ ≈ dz/dx``),
a linear channel (cross-section ``a/h_f² ≈ 1 + A_P p/E``) and a slender beam
(Euler–Bernoulli). This module measures how far a computed scene is from each edge.

* :func:`elastica`: the exact large-deflection static shape. With no external load an
  inextensible rod under an eigen-curvature κ has zero bending moment, so its curvature *is*
  κ: ``θ' = κ_p``, ``x' = cos θ``, ``z' = sin θ`` (arc length ``s``, lengths in units of L).
  In the model's variables ``κ_p L = (h/L) κ`` with ``κ = −KΦP`` (``D = d/h``, ``X = s/L``):

      θ(X) = −(h/L) K ∫₀^X Φ P dξ,   x(X) = ∫₀^X cos θ,   z(X) = ∫₀^X sin θ,

  against the linear theory's ``x = X``, ``z = (h/L) D``, ``D = −K I₂[ΦP]``. A uniform layout
  under a uniform pressure gives a circular arc of radius ``1/|θ(1)|``.
* :func:`linearity_report`: the peak ``|d|/L``, the peak tip slope, the linearised
  channel-area strain ``A_P·P`` and the elastica's tip error over a computed response, with
  the thresholds of issue 13 (``|d|/L > 0.1``, slope ``> 0.2`` rad, strain ``> 0.25``).
* :func:`beam_theory_error_estimate`: how wrong an Euler–Bernoulli model of a thick beam is
  over a horizon, from the Timoshenko frequency shifts of the modes the scene excites.
"""

from __future__ import annotations

import math

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from .._core._model import Model
from .._core._modes import BeamTheory
from .._core._theories import theory_with
from .._core._validate import check_positive, check_range
from .._solvers._response import inlet_values, prepare_points, response

__all__ = [
    "LINEARITY_LIMITS",
    "Elastica",
    "LinearityReport",
    "beam_theory_error_estimate",
    "elastica",
    "linear_range",
    "linearity_report",
    "static_linearity_report",
]

#: Where the linear theory stops being trustworthy (issue 13): peak ``|d|/L``, peak tip
#: slope in rad, linearised channel-area strain ``A_P p/E``.
LINEARITY_LIMITS = {"deflection_over_length": 0.1, "tip_slope_rad": 0.2, "area_strain": 0.25}


class Elastica(eqx.Module):
    """The exact static shape and its linear counterpart, lengths in units of L.

    Attributes:
        X: material points (arc length / L), shape ``(P,)``.
        x, z: exact position of each point (along and across the undeformed beam).
        theta: exact slope angle θ, rad.
        z_linear: the linear theory's ``(h/L) D`` (its ``x`` is ``X``).
    """

    X: jax.Array
    x: jax.Array
    z: jax.Array
    theta: jax.Array
    z_linear: jax.Array

    @property
    def tip_error(self) -> jax.Array:
        """``|z_lin(1) − z(1)|/|z(1)|`` at the last point: the linear tip's relative error."""
        return jnp.abs(self.z_linear[-1] - self.z[-1]) / jnp.abs(self.z[-1])


def _pressure_at_nodes(model, rule, pressure):
    if callable(pressure):
        return jnp.asarray(pressure(rule.nodes))
    return jnp.asarray(pressure) * jnp.ones_like(rule.nodes)


def elastica(model: Model, pressure=1.0, X=None, *, thickness_ratio) -> Elastica:
    """Exact large-deflection static shape under the eigen-curvature ``κ = −KΦP``.

    Solves ``θ' = (h/L) κ``, ``x' = cos θ``, ``z' = sin θ`` from the clamp (module docstring)
    by the model's layout-adapted Gauss rule (exact to ~1e-13 for smooth θ per panel).

    Args:
        model: the :class:`Model` (gain K, layout Φ; the beam theory does not matter: the
            static shape has no shear force).
        pressure: ``P = p/E``: a number (uniform, the steady state of any inlet level) or a
            callable ``P(X)`` of beam points (a quasi-static field), returning the shape of X.
        X: output points in ``[0, 1]`` (default 101 points).
        thickness_ratio: ``h/L`` (> 0), which turns ``D = d/h`` into lengths ``d/L``.

    Returns:
        :class:`Elastica`.

    Example:
        >>> import efn_jax
        >>> shape = efn_jax.elastica(efn_jax.Model(tau=1.0, zeta=0.1), 0.1, thickness_ratio=0.5)
        >>> round(float(shape.tip_error), 5)  # doctest: +SKIP
        0.00021
    """
    check_positive("thickness_ratio", thickness_ratio, "a thickness ratio h/L")
    X = prepare_points(np.linspace(0.0, 1.0, 101) if X is None else X)
    if callable(pressure) and not isinstance(pressure, eqx.Module):
        return _elastica(model, pressure, X, thickness_ratio)
    # One compiled function rather than ~40 eager operations (each lowered on first use).
    return _elastica_compiled(
        model, jnp.asarray(pressure, X.dtype), X, jnp.asarray(thickness_ratio, X.dtype)
    )


_inlet_values_compiled = eqx.filter_jit(inlet_values)


@eqx.filter_jit
def _elastica_compiled(model, pressure, X, thickness_ratio):
    return _elastica(model, pressure, X, thickness_ratio)


def _elastica(model, pressure, X, thickness_ratio):
    rule = model.rule()
    kappa = -model.gain * model.layout(rule.nodes) * _pressure_at_nodes(model, rule, pressure)
    theta_nodes = thickness_ratio * rule.cumulative_at_nodes(kappa)
    theta = thickness_ratio * rule.cumulative(kappa, X)
    x = rule.cumulative(jnp.cos(theta_nodes), X)
    z = rule.cumulative(jnp.sin(theta_nodes), X)
    if callable(pressure):
        from .._core._layouts import double_integral_from_nodes

        D = double_integral_from_nodes(rule, kappa, X)
    else:
        D = model.static_deflection(X, pressure)
    return Elastica(X=X, x=x, z=z, theta=theta, z_linear=thickness_ratio * D)


class LinearityReport(eqx.Module):
    """How close a computed scene comes to the limits of the linear theory.

    Attributes:
        peak_deflection_over_length: ``max |d|/L`` over the output points and times.
        peak_tip_slope_rad: ``max |∂d/∂x|`` at the tip over the times (linear theory's angle).
        area_strain: ``A_P max|P_in|``: the linearised relative change of the channel area.
        elastica_tip_error: the linear static tip's relative error against :func:`elastica`
            at the peak inlet pressure (uniform).
        limits: the thresholds (:data:`LINEARITY_LIMITS`).
    """

    peak_deflection_over_length: float
    peak_tip_slope_rad: float
    area_strain: float
    elastica_tip_error: float
    limits: dict = eqx.field(static=True)

    @property
    def exceeded(self) -> tuple[str, ...]:
        """Names of the quantities above their limit."""
        values = {
            "deflection_over_length": self.peak_deflection_over_length,
            "tip_slope_rad": self.peak_tip_slope_rad,
            "area_strain": self.area_strain,
        }
        return tuple(k for k, v in values.items() if v > self.limits[k])

    def as_dict(self) -> dict:
        """Plain floats for ``summary.json``."""
        return {
            "peak_deflection_over_length": float(self.peak_deflection_over_length),
            "peak_tip_slope_rad": float(self.peak_tip_slope_rad),
            "area_strain": float(self.area_strain),
            "elastica_tip_error": float(self.elastica_tip_error),
            "exceeded": list(self.exceeded),
        }

    def warning(self) -> str | None:
        """One line naming every exceeded limit, or ``None``."""
        if not self.exceeded:
            return None
        parts = {
            "deflection_over_length": f"|d|/L = {self.peak_deflection_over_length:.3g} > "
            f"{self.limits['deflection_over_length']:g}",
            "tip_slope_rad": f"tip slope = {self.peak_tip_slope_rad:.3g} rad > "
            f"{self.limits['tip_slope_rad']:g}",
            "area_strain": f"channel area strain A_P·P = {self.area_strain:.3g} > "
            f"{self.limits['area_strain']:g}",
        }
        return (
            "beyond linear theory: "
            + "; ".join(parts[k] for k in self.exceeded)
            + f" (linear static tip off the exact elastica by {100 * self.elastica_tip_error:.2g} %)"
        )


_SLOPE_STEP = 1e-3


def linearity_points(X=None) -> np.ndarray:
    """The beam points :func:`linearity_report` evaluates: ``X`` and three next to the tip.

    Args:
        X: points for the peak deflection (default ``linspace(0, 1, 21)``).

    Returns:
        ``(len(X) + 3,)``: ``X``, then ``1 − 2δ, 1 − δ, 1`` (``δ = 1e-3``) for the tip slope.
    """
    X = np.asarray(prepare_points(np.linspace(0.0, 1.0, 21) if X is None else X))
    return np.concatenate([X, [1.0 - 2 * _SLOPE_STEP, 1.0 - _SLOPE_STEP, 1.0]])


def linearity_report(
    model: Model,
    inlet,
    T,
    actuator=None,
    *,
    thickness_ratio=None,
    area_compliance=None,
    X=None,
    method: str = "closed",
    limits=None,
    deflection=None,
    **options,
) -> LinearityReport:
    """Peak ``|d|/L``, tip slope, channel-area strain and elastica error of a scene.

    Computes the response on ``X`` (default 21 points) plus two points next to the tip, whose
    one-sided second-order difference ``(3D(1) − 4D(1−δ) + D(1−2δ))/(2δ)``, ``δ = 1e-3``,
    gives the tip slope (error ``δ²|D'''|/3``, below 1e-6 of it here). The pressure never
    exceeds the inlet's extremes (maximum principle of the diffusion (13)), so the peak channel
    strain is ``A_P max|P_in|``.

    Args:
        model: the :class:`Model`.
        inlet: the inlet ``P_in(T)``.
        T: times ``(n_T,)`` (the scene's horizon).
        actuator: an :class:`Actuator`, which supplies ``h/L`` and ``A_P``; or give
        thickness_ratio: ``h/L`` and
        area_compliance: ``A_P`` directly.
        X: beam points for the peak deflection (default ``linspace(0, 1, 21)``).
        method: passed to :func:`efn_jax.response`.
        **options: passed to :func:`efn_jax.response`.
        limits: thresholds (default :data:`LINEARITY_LIMITS`).
        deflection: the response ``D`` already computed on :func:`linearity_points` ``(X)``
            over ``T``, shape ``(n_T, len(X) + 3)``, which is then not computed again
            (``efn-jax run`` computes it in the scene's one compiled program).

    Returns:
        :class:`LinearityReport` (``as_dict()`` for JSON, ``warning()`` for the CLI line).
    """
    if actuator is not None:
        thickness_ratio = float(actuator.h / actuator.L)
        area_compliance = float(actuator.A_P)
    if thickness_ratio is None or area_compliance is None:
        raise ValueError(
            "linearity_report needs an actuator, or thickness_ratio and area_compliance"
        )
    check_positive("thickness_ratio", thickness_ratio, "a thickness ratio h/L")
    check_range("area_compliance", area_compliance, 0.0)
    limits = dict(LINEARITY_LIMITS if limits is None else limits)
    points = linearity_points(X)
    if deflection is None:
        out = response(model, inlet, T, points, method=method, **options)
        D, T = np.asarray(out.deflection), np.asarray(out.T)
    else:
        D, T = np.asarray(deflection), np.asarray(T)
        if D.shape != (T.shape[0], points.shape[0]):
            raise ValueError(
                f"deflection must have shape (n_T, len(X) + 3) = {(T.shape[0], points.shape[0])}"
                f", got {D.shape}"
            )
    peak = thickness_ratio * float(np.max(np.abs(D[:, : points.shape[0] - 3])))
    slope = (3 * D[:, -1] - 4 * D[:, -2] + D[:, -3]) / (2 * _SLOPE_STEP)
    peak_slope = thickness_ratio * float(np.max(np.abs(slope)))
    p_in = np.asarray(_inlet_values_compiled(inlet, jnp.asarray(T)))
    p_peak = float(np.max(np.abs(p_in)))
    p_signed = float(p_in[np.argmax(np.abs(p_in))])
    if p_peak > 0:
        tip_error = float(
            elastica(model, p_signed, [1.0], thickness_ratio=thickness_ratio).tip_error
        )
    else:
        tip_error = 0.0
    return LinearityReport(
        peak_deflection_over_length=peak,
        peak_tip_slope_rad=peak_slope,
        area_strain=float(area_compliance) * p_peak,
        elastica_tip_error=tip_error,
        limits=limits,
    )


def inlet_peak(inlet) -> float:
    """``P_in`` of largest magnitude (signed) of an inlet: its amplitude, or its samples' peak."""
    values = getattr(inlet, "values", None)
    if values is not None:  # Samples
        v = np.asarray(values, float)
        return float(v[np.argmax(np.abs(v))])
    amplitude = getattr(inlet, "amplitude", None)
    if amplitude is None:
        raise TypeError(f"inlet {inlet!r} has neither an amplitude nor sampled values")
    return float(amplitude)


def static_linearity_report(
    model: Model,
    pressure,
    actuator=None,
    *,
    thickness_ratio=None,
    area_compliance=None,
    X=None,
    limits=None,
) -> LinearityReport:
    """The limits of linear theory for the *static* shape under a uniform pressure.

    For scenes without a time horizon (an FRF only): the same quantities as
    :func:`linearity_report` for the steady deflection ``D_s = −K I₂[Φ] P`` at ``P = pressure``
    (use the inlet's peak, :func:`inlet_peak`): peak ``|d|/L`` over ``X``, tip slope
    ``(h/L)|D_s'(1)|``, channel-area strain ``A_P |P|`` and the elastica tip error. Dynamic
    amplification (up to ``1/(2ζ)`` at a resonance) is not included: the FRF gives it.

    Args:
        model: the :class:`Model`.
        pressure: the uniform pressure ``P = p/E`` (signed).
        actuator: as :func:`linearity_report`.
        thickness_ratio: as :func:`linearity_report`.
        area_compliance: as :func:`linearity_report`.
        X: as :func:`linearity_report`.
        limits: as :func:`linearity_report`.

    Returns:
        :class:`LinearityReport`.
    """
    from .._core._inlets import Step

    points = linearity_points(X)
    static = np.asarray(model.static_deflection(points, float(pressure)))
    return linearity_report(
        model,
        Step(jnp.asarray(float(pressure))),
        np.ones(1),  # any T > 0: the step's value (T = 0 is the state before it acts)
        actuator,
        thickness_ratio=thickness_ratio,
        area_compliance=area_compliance,
        X=X,
        limits=limits,
        deflection=static[None, :],
    )


def linear_range(model: Model, actuator, limits=None) -> dict:
    """The uniform pressure at which a layout's static shape reaches each limit of linear theory.

    For a design, which is made per unit pressure: the static ``|d|/L``, the tip slope and the
    channel-area strain ``A_P p/E`` are all proportional to ``p`` (``D_s = −K I₂[Φ] p/E``), so
    each limit of :data:`LINEARITY_LIMITS` (or ``limits``) is reached at
    ``p = E · limit / value(p/E = 1)``. Dynamic overshoot (up to ~2× for a step) comes on top.

    Args:
        model: the :class:`Model` (its layout and gain).
        actuator: the :class:`Actuator` (``E``, ``h/L``, ``A_P``).
        limits: thresholds (default :data:`LINEARITY_LIMITS`).

    Returns:
        ``{"pressure_pa": {limit name: Pa or None (never reached)}, "first": name of the
        limit reached first, "first_pressure_pa": its pressure, "basis": "static"}``.

    Example:
        >>> import efn_jax as ej
        >>> act = ej.Actuator.gamus2018()
        >>> r = ej.linear_range(ej.Model.from_actuator(act, "water"), act)
        >>> r["first"], round(r["first_pressure_pa"] / 1e5, 3)  # bar
        ('area_strain', 0.515)
    """
    limits = dict(LINEARITY_LIMITS if limits is None else limits)
    unit = static_linearity_report(model, 1.0, actuator, limits=limits)
    values = {
        "deflection_over_length": unit.peak_deflection_over_length,
        "tip_slope_rad": unit.peak_tip_slope_rad,
        "area_strain": unit.area_strain,
    }
    E = float(actuator.E)
    pressure = {k: (E * limits[k] / v if v > 0 else None) for k, v in values.items()}
    reached = {k: v for k, v in pressure.items() if v is not None}
    first = min(reached, key=lambda k: reached[k]) if reached else None
    return {
        "pressure_pa": pressure,
        "first": first,
        "first_pressure_pa": None if first is None else reached[first],
        "basis": "static",
    }


def beam_error_terms(
    omega_eb,
    omega_t,
    share,
    static: float,
    zeta: float,
    horizon: float,
    nu_max: float | None = None,
    frequency_response: bool = False,
) -> dict:
    """The numpy core of :func:`beam_theory_error_estimate` (shared with the planner).

    Args:
        omega_eb, omega_t: Euler–Bernoulli and Timoshenko frequencies ``(N,)``, units of Ω.
        share: ``|c_n| = |K g_n W_n(1)|``, each mode's share of the tip ``(N,)``.
        static: ``|D_static(1)|``.
        zeta: damping ratio.
        horizon: last time (beam time); ignored for a frequency response.
        nu_max: highest frequency of the scene (``None``: every mode counts).
        frequency_response: estimate an FRF over ``ν ≤ nu_max`` instead of a time response.
    """
    omega_eb = np.asarray(omega_eb, np.float64)
    omega_t = np.asarray(omega_t, np.float64)
    share = np.asarray(share, np.float64)
    N = omega_eb.size
    counted = np.ones(N, bool) if nu_max is None else omega_eb <= nu_max
    if not counted.any():
        counted[0] = True
    shift = np.abs(omega_eb - omega_t)
    if frequency_response:
        # resonance peak of height ω_n/(2ζ) moved by Δω_n: |ΔH| ≈ peak · min(2, Δω_n/ζ)
        z = max(float(zeta), _ZETA_FLOOR)
        per_mode = share * omega_eb / (2.0 * z) * np.minimum(2.0, shift / z)
    else:
        t_star = float(horizon) if zeta == 0 else min(float(horizon), 1.0 / zeta)
        per_mode = share * np.minimum(2.0, shift * t_star) * math.exp(-zeta * t_star)
    per_mode = np.where(counted, per_mode, 0.0) / max(float(static), 1e-300)
    highest = int(np.nonzero(counted)[0][-1])
    return {
        "estimate": float(per_mode.sum()),
        "highest_mode": highest + 1,
        "frequency_shift": float(1 - omega_t[highest] / omega_eb[highest]),
        "per_mode": per_mode.tolist(),
    }


@eqx.filter_jit
def _tip_shares(model):
    """``(K g_n W_n(1), D_static(1))``: one compiled function (eager, the layout's rule and the
    coupling are dozens of small dispatches)."""
    g = model.coupling().g
    psi_tip = model.basis.shape(jnp.ones(1, g.dtype))[0]
    rule = model.rule()
    from .._core._layouts import double_integral_from_nodes

    static = (
        -model.gain
        * double_integral_from_nodes(rule, model.layout(rule.nodes), jnp.ones(1, g.dtype))[0]
    )
    return model.gain * g * psi_tip, static


#: The damping ratio below which an FRF estimate treats the beam as damped by this much (an
#: undamped resonance is infinite in either theory).
_ZETA_FLOOR = 1e-6


def beam_theory_error_estimate(
    model: Model,
    horizon: float,
    *,
    rotary_inertia: float | None = None,
    shear_flexibility: float | None = None,
    nu_max: float | None = None,
    frequency_response: bool = False,
    reference: BeamTheory | None = None,
    theory: BeamTheory | None = None,
) -> dict:
    """Estimated error of a simpler beam theory's tip against the real beam's over a horizon.

    By default the Euler–Bernoulli tip against the Timoshenko one of ``r²``, ``s²``. Mode n
    rings with amplitude ``|c_n|`` (its share of the tip, ``c_n = q_n W_n(1)`` with the
    inviscid step forcing ``q_n = K g_n``) at ``ω_n`` decaying as ``e^{−ζT}``; a frequency
    error ``Δω_n`` turns it into a phase error ``Δω_n t``, so the difference of the two
    theories is at most

        e_n = |c_n| min(2, Δω_n t*) e^{−ζ t*},   t* = min(horizon, 1/ζ)

    (``t e^{−ζt}`` peaks at ``t = 1/ζ``). The estimate is ``Σ_n e_n / |D_static(1)|`` over the
    modes the scene excites (``ω_n ≤ nu_max``, or all N); the static shapes agree exactly.
    For a frequency response (``frequency_response=True``) mode n's dynamic amplitude peaks
    at ``|c_n| ω_n/(2ζ)`` and moving the peak by ``Δω_n`` changes the FRF there by about
    ``e_n = |c_n| ω_n/(2ζ) min(2, Δω_n/ζ)`` (ζ floored at 1e-6: an undamped peak is infinite in
    either theory).

    Args:
        model: the (Euler–Bernoulli or Timoshenko) :class:`Model` of the scene.
        horizon: the scene's last time (beam time, ≥ 0; ignored for a frequency response).
        rotary_inertia: ``r²`` of the real beam (:meth:`Actuator.beam_parameters`).
        shear_flexibility: ``s²`` of the real beam.
        nu_max: the scene's highest frequency (beam time); modes above it count only if
            none is below.
        frequency_response: estimate the error of an FRF on ``ν ≤ nu_max``.
        reference: the real beam as a :class:`~efn_jax.BeamTheory`, instead of ``r²``, ``s²``.
        theory: the theory whose error is estimated (default the reference's simplest
            approximation, Euler–Bernoulli).

    Returns:
        ``{"estimate", "highest_mode", "frequency_shift", "per_mode"}``: the relative tip
        error, the index (1-based) of the highest counted mode, its relative frequency shift
        ``1 − ω_T/ω_EB`` and the per-mode list ``e_n/|D_static(1)|``.
    """
    check_range("horizon", horizon, 0.0)
    if reference is None:
        reference = theory_with(rotary_inertia=rotary_inertia, shear_flexibility=shear_flexibility)
    if reference is None:
        raise TypeError("beam_theory_error_estimate needs rotary_inertia and shear_flexibility")
    if theory is None:
        theory = (*reference.simpler(), reference)[0]
    N = model.n_modes
    shares, static_tip = _tip_shares(model)
    return beam_error_terms(
        theory.frequencies(N),
        reference.frequencies(N),
        np.abs(np.asarray(shares, np.float64)),
        abs(float(static_tip)),
        float(model.zeta),
        float(horizon),
        nu_max,
        frequency_response,
    )
