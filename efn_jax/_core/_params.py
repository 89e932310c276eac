"""Physical parameters (SI) of the EFN beam actuator and the fluids, and the nondimensional groups.

The physical level takes SI units and converts once; everything downstream works in the paper's
nondimensional variables (docs/physics.md, paper §II):

* beam: ``X = x/L``, ``D = d/h``, ``P = p/E``, ``T = Ωt`` with ``Ω = sqrt(EI/(ρA L⁴))``;
* channel: ``ε = h_f/l``, ``t_f* = μ A_P/(Q₁ E ε²)``, ``τ = Ω t_f*``;
* coupling: ``φ* = l/(l_f L)``, ``Φ = φ/φ*``, gain ``K = λ φ* L²/h``.

Two things in the paper's numbers are worth knowing (docs/physics.md):

* Table I labels its viscosity rows "density order"; they are viscosities in Pa·s.
* The τ values quoted in §IV-A (air ~1e-4, water ~1e-2, glycerol ~1) do not follow from
  Table I and the definitions of §II-B, which give τ = 1346 μ/(Pa·s): 0.0135 (air, 1e-5 Pa·s),
  1.35 (water), 1346 (glycerol, 1 Pa·s). The quoted values are ~135 times smaller for air and
  water and ~1346 times smaller for glycerol: they span four decades where the viscosities span
  five, so no single misprinted factor explains them. Both are exposed: :data:`PAPER_QUOTED_TAU`
  and ``Actuator.model_parameters(tau_source="paper" | "table")``.
"""

from __future__ import annotations

import math
from collections.abc import Callable
from typing import Any

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._modes import BeamTheory
from ._theories import beam_theory
from ._validate import is_concrete, suggest

__all__ = [
    "FLUID_PRESETS",
    "PAPER_QUOTED_TAU",
    "Actuator",
    "Fluid",
    "fluid",
    "rectangular_channel_conductance",
]

# ζ(5) (Apéry-like constant), so that the algebraic 1/n⁵ part of the tanh series is summed exactly.
_ZETA5 = 1.0369277551433699263313655
# Σ_{n odd} 1/n⁵ = (1 − 2⁻⁵) ζ(5).
_ODD_ZETA5 = (31.0 / 32.0) * _ZETA5

#: The paper's quoted characteristic time ratios τ (§IV-A), by fluid base name.
PAPER_QUOTED_TAU: dict[str, float] = {"air": 1e-4, "water": 1e-2, "glycerol": 1.0}


# --------------------------------------------------------------------------------------------
# validation helpers


def _real_scalar_converter(qualified_name: str) -> Callable[[Any], jax.Array]:
    """Converter turning a real number into a floating JAX array, naming the field on failure."""

    def convert(value: Any) -> jax.Array:
        if not is_concrete(value):
            return value  # type: ignore[no-any-return]  # a tracer
        # bool is an int subclass; True as a length is a bug, not a value.
        if isinstance(value, bool | np.bool_) or value is None or isinstance(value, str | bytes):
            raise TypeError(f"{qualified_name} must be a real number, got {value!r}")
        try:
            arr = jnp.asarray(value)
        except (TypeError, ValueError) as err:
            raise TypeError(f"{qualified_name} must be a real number, got {value!r}") from err
        if jnp.issubdtype(arr.dtype, jnp.complexfloating) or arr.dtype == jnp.bool_:
            raise TypeError(f"{qualified_name} must be a real number, got {value!r}")
        if not jnp.issubdtype(arr.dtype, jnp.floating):
            arr = arr.astype(jnp.result_type(float))
        return arr

    return convert


def _scalar_value(qualified_name: str, value: Any) -> float | None:
    """The python float of a concrete scalar field (None for tracers); rejects non-scalars."""
    if not is_concrete(value):
        return None
    shape = np.shape(value)
    if shape != ():
        raise ValueError(f"{qualified_name} must be a scalar, got an array of shape {shape}")
    return float(value)


def _check_positive(qualified_name: str, value: Any, what: str) -> float | None:
    v = _scalar_value(qualified_name, value)
    if v is not None and not (math.isfinite(v) and v > 0.0):
        raise ValueError(f"{qualified_name} must be a finite positive {what}, got {v!r}")
    return v


def _real_field(qualified_name: str, **kwargs: Any) -> Any:
    return eqx.field(converter=_real_scalar_converter(qualified_name), **kwargs)


# --------------------------------------------------------------------------------------------
# channel conductance


def rectangular_channel_conductance(aspect: Any = 1.0, n_terms: int = 16) -> jax.Array:
    """Nondimensional flow rate ``Q₁`` of a rectangular channel (paper eqs. (11)–(12)).

    ``Q₁ = ∫∫ U dY dZ`` where ``∇²U = −1`` on the rectangle ``0 < Y < a``, ``0 < Z < 1``
    (height 1, width ``a = aspect``) and ``U = 0`` on the walls: the flow rate for a unit
    pressure gradient in units of ``h_f⁴/μ``. The standard Fourier series is, for ``a ≥ 1``,

        Q₁(a) = a/12 − (16/π⁵) Σ_{n odd} tanh(nπa/2)/n⁵.

    Its terms decay only as ``n⁻⁵``, so we write ``tanh x = 1 − 2/(e^{2x} + 1)`` and sum the
    algebraic part exactly, ``Σ_{n odd} n⁻⁵ = (31/32) ζ(5)``:

        Q₁(a) = a/12 − (16/π⁵) [ (31/32) ζ(5) − Σ_{n odd} 2/(n⁵ (e^{nπa} + 1)) ],

    whose remaining terms fall as ``e^{−nπa}``: 16 terms are exact in float64 for ``a ≥ 1``.
    For ``a < 1`` the roles of the sides swap (``U`` scales as length², ``Q`` as length⁴):
    ``Q₁(a) = a⁴ Q₁(1/a)``, which avoids the cancellation of the direct series for thin
    channels. Square channel: ``Q₁ = 0.0351442537…`` (the paper rounds it to 0.035).
    Wide channels approach parallel plates: ``Q₁ ≈ a/12 − 0.0525``, i.e.
    ``(a/12)(1 − 0.630/a)``.

    Args:
        aspect: width/height ``a > 0`` of the cross-section (dimensionless), any shape.
        n_terms: number of odd ``n`` kept in the exponentially convergent correction sum.

    Returns:
        ``Q₁`` with the shape of ``aspect`` (dimensionless), in JAX's default float dtype.

    Example:
        >>> round(float(rectangular_channel_conductance(1.0)), 6)
        0.035144
    """
    if isinstance(n_terms, bool) or not isinstance(n_terms, int | np.integer) or n_terms < 1:
        raise ValueError(f"n_terms must be a positive integer, got {n_terms!r}")
    a = jnp.asarray(aspect)
    if not jnp.issubdtype(a.dtype, jnp.floating):
        a = a.astype(jnp.result_type(float))
    if is_concrete(a):
        a_np = np.asarray(a)
        if not np.all(np.isfinite(a_np) & (a_np > 0)):
            raise ValueError(f"aspect must be finite and positive, got {aspect!r}")
    b = jnp.maximum(a, 1.0 / a)  # the long side over the short one, ≥ 1
    n = jnp.arange(1, 2 * n_terms, 2, dtype=a.dtype)
    nb = jnp.expand_dims(b, -1) * n
    tail = jnp.sum(2.0 / (n**5 * (jnp.exp(jnp.pi * nb) + 1.0)), axis=-1)
    q_long = b / 12.0 - (16.0 / jnp.pi**5) * (_ODD_ZETA5 - tail)
    return jnp.where(a >= 1.0, q_long, a**4 * q_long)


# --------------------------------------------------------------------------------------------
# fluids

#: Preset viscosities in Pa·s. Real values near 20 °C, and the paper's orders of magnitude
#: (Table I, whose rows are mislabelled "density order").
FLUID_PRESETS: dict[str, float] = {
    "air": 1.8e-5,
    "water": 1.0e-3,
    "glycerol": 1.41,
    "air_paper": 1e-5,
    "water_paper": 1e-3,
    "glycerol_paper": 1.0,
}


class Fluid(eqx.Module):
    """A Newtonian fluid filling the channel network.

    Attributes:
        name: label (static). Presets: ``"air"`` (μ = 1.8e-5 Pa·s), ``"water"`` (1.0e-3 Pa·s),
            ``"glycerol"`` (1.41 Pa·s), all near 20 °C; and the paper's Table I orders of
            magnitude ``"air_paper"`` (1e-5), ``"water_paper"`` (1e-3), ``"glycerol_paper"``
            (1.0). Glycerol's viscosity falls by ~half per 10 °C near room temperature, so a
            measured value beats the preset.
        viscosity: dynamic viscosity ``μ`` in Pa·s, finite and > 0.

    Example:
        >>> round(float(Fluid.preset("water").viscosity), 9)
        0.001
    """

    name: str = eqx.field(static=True)
    viscosity: jax.Array = _real_field("Fluid.viscosity")

    def __check_init__(self) -> None:
        if not isinstance(self.name, str):
            raise TypeError(f"Fluid.name must be a string, got {self.name!r}")
        _check_positive("Fluid.viscosity", self.viscosity, "viscosity in Pa·s")

    @classmethod
    def preset(cls, name: str) -> Fluid:
        """The named preset (case-insensitive); see the class docstring for the values.

        Raises:
            ValueError: for an unknown name; the message lists the valid names and the
                nearest match.
        """
        if not isinstance(name, str):
            raise TypeError(f"fluid preset name must be a string, got {name!r}")
        key = name.strip().lower()
        if key not in FLUID_PRESETS:
            raise ValueError(
                f"unknown fluid {name!r}{suggest(key, FLUID_PRESETS)}; valid names are "
                f"{sorted(FLUID_PRESETS)}"
            )
        return cls(name=key, viscosity=FLUID_PRESETS[key])  # type: ignore[arg-type]

    @property
    def base_name(self) -> str:
        """The name without a ``_paper`` suffix (``"water_paper"`` → ``"water"``)."""
        return self.name.removesuffix("_paper")


def fluid(name_or_viscosity: str | float | Fluid) -> Fluid:
    """A :class:`Fluid` from a preset name, a viscosity in Pa·s (named ``"custom"``), or a Fluid.

    Example:
        >>> fluid("glycerol_paper").name
        'glycerol_paper'
    """
    if isinstance(name_or_viscosity, Fluid):
        return name_or_viscosity
    if isinstance(name_or_viscosity, str):
        return Fluid.preset(name_or_viscosity)
    return Fluid(name="custom", viscosity=name_or_viscosity)  # type: ignore[arg-type]


# Methods take a parameter called ``fluid``; this alias keeps the coercion reachable there.
_as_fluid = fluid


# --------------------------------------------------------------------------------------------
# actuator

_LENGTH = "length in metres"


class Actuator(eqx.Module):
    """A cantilevered elastomer beam with a serpentine channel network, in SI units.

    The channel runs along the beam and turns into ``φ`` segments per metre, each of length
    ``l_f`` across the beam, so its total length is ``l = l_f ∫₀ᴸ φ dx + L`` (paper (9) at
    ``X = 1``); for uniform ``φ`` this fixes ``l_f = (l − L)/(φ L)``.

    Attributes:
        E: Young's modulus ``E`` of the elastomer, Pa.
        rho: density ``ρ`` of the elastomer, kg/m³.
        h: beam height ``h``, m (the deflection scale, ``D = d/h``).
        w: beam width ``w``, m.
        L: beam length ``L``, m (clamped at ``x = 0``, free at ``x = L``).
        l: total channel length ``l``, m; ``l > L``.
        h_f: channel height ``h_f``, m; ``h_f < h`` and ``h_f < l``.
        A_P: area compliance ``A_P`` (dimensionless): the channel cross-section is
            ``a/h_f² ≈ 1 + A_P p/E``.
        lam: ``λ`` (dimensionless), the change of slope per channel segment per unit
            normalised pressure ``p/E`` (eq. (3)).
        phi: uniform channel density ``φ``, segments per metre.
        zeta: modal damping ratio ``ζ = c/(2ΩρA)`` (dimensionless), in ``[0, 1)``.
        channel_aspect: width/height of the channel cross-section (dimensionless), default 1
            (square).
        poisson_ratio: ``ν`` of the elastomer (dimensionless), in ``(−1, 0.5]``; default 0.5
            (incompressible). Sets ``G = E/(2(1 + ν))`` for the Timoshenko beam.
        shear_coefficient: Timoshenko shear coefficient ``k`` in ``(0, 1]``; default ``None``:
            Cowper's ``10(1 + ν)/(12 + 11ν)`` for a rectangle (0.857 at ν = 0.5).

    Example:
        >>> act = Actuator.gamus2018()
        >>> round(float(act.omega), 3)
        3.693
    """

    E: jax.Array = _real_field("Actuator.E")
    rho: jax.Array = _real_field("Actuator.rho")
    h: jax.Array = _real_field("Actuator.h")
    w: jax.Array = _real_field("Actuator.w")
    L: jax.Array = _real_field("Actuator.L")
    l: jax.Array = _real_field("Actuator.l")
    h_f: jax.Array = _real_field("Actuator.h_f")
    A_P: jax.Array = _real_field("Actuator.A_P")
    lam: jax.Array = _real_field("Actuator.lam")
    phi: jax.Array = _real_field("Actuator.phi")
    zeta: jax.Array = _real_field("Actuator.zeta")
    channel_aspect: jax.Array = _real_field("Actuator.channel_aspect", default=1.0)
    poisson_ratio: jax.Array = _real_field("Actuator.poisson_ratio", default=0.5)
    shear_coefficient: jax.Array | None = eqx.field(
        default=None,
        converter=lambda v: (
            None if v is None else _real_scalar_converter("Actuator.shear_coefficient")(v)
        ),
    )

    def __check_init__(self) -> None:
        pos = {
            "E": "Young's modulus in Pa",
            "rho": "density in kg/m³",
            "h": _LENGTH,
            "w": _LENGTH,
            "L": _LENGTH,
            "l": _LENGTH,
            "h_f": _LENGTH,
            "A_P": "dimensionless area compliance",
            "lam": "dimensionless slope change per unit normalised pressure",
            "phi": "channel density in segments per metre",
            "channel_aspect": "dimensionless channel width/height ratio",
        }
        v = {k: _check_positive(f"Actuator.{k}", getattr(self, k), what) for k, what in pos.items()}
        zeta = _scalar_value("Actuator.zeta", self.zeta)
        if zeta is not None and not (math.isfinite(zeta) and 0.0 <= zeta < 1.0):
            # The modal solutions use ω_nd = sqrt(α_n⁴ − ζ²) for underdamped modes (paper).
            raise ValueError(
                f"Actuator.zeta must be a finite damping ratio in [0, 1), got {zeta!r}"
            )
        nu = _scalar_value("Actuator.poisson_ratio", self.poisson_ratio)
        if nu is not None and not (math.isfinite(nu) and -1.0 < nu <= 0.5):
            raise ValueError(f"Actuator.poisson_ratio must be finite and in (-1, 0.5], got {nu!r}")
        if self.shear_coefficient is not None:
            k = _scalar_value("Actuator.shear_coefficient", self.shear_coefficient)
            if k is not None and not (math.isfinite(k) and 0.0 < k <= 1.0):
                raise ValueError(
                    f"Actuator.shear_coefficient must be finite and in (0, 1], got {k!r}"
                )
        if v["l"] is not None and v["L"] is not None and not v["l"] > v["L"]:
            raise ValueError(
                f"Actuator.l must exceed Actuator.L = {v['L']!r} m (the channel runs at least "
                f"along the beam), got {v['l']!r}"
            )
        if v["h_f"] is not None and v["h"] is not None and not v["h_f"] < v["h"]:
            raise ValueError(
                f"Actuator.h_f must be smaller than Actuator.h = {v['h']!r} m (the channel is "
                f"embedded in the beam), got {v['h_f']!r}"
            )
        if v["h_f"] is not None and v["l"] is not None and not v["h_f"] < v["l"]:
            raise ValueError(
                f"Actuator.h_f must be smaller than Actuator.l = {v['l']!r} m (a slender "
                f"channel, ε = h_f/l < 1), got {v['h_f']!r}"
            )

    @classmethod
    def gamus2018(cls, **overrides: Any) -> Actuator:
        """The experimental actuator of the paper's Table I (Econ 60 beam), in SI.

        ``E = 2 MPa, ρ = 1100 kg/m³, ζ = 0.11, h = 12 mm, w = 90 mm, L = 200 mm, l = 3250 mm,
        h_f = 2 mm, A_P = 9.7, λ = 0.15, φ = 25/L`` (25 segments over the beam), square channel.

        Args:
            **overrides: fields to replace, in SI (e.g. ``zeta=0.05``).
        """
        L = 0.2
        params: dict[str, Any] = dict(
            E=2.0e6,
            rho=1100.0,
            h=0.012,
            w=0.09,
            L=L,
            l=3.25,
            h_f=0.002,
            A_P=9.7,
            lam=0.15,
            phi=25.0 / L,
            zeta=0.11,
            channel_aspect=1.0,
            poisson_ratio=0.5,
            shear_coefficient=None,
        )
        unknown = set(overrides) - set(params)
        if unknown:
            raise TypeError(f"unknown Actuator fields {sorted(unknown)}; valid: {sorted(params)}")
        params.update(overrides)
        return cls(**params)

    # ---- beam -------------------------------------------------------------------------------

    @property
    def second_moment(self) -> jax.Array:
        """Second moment of area ``I = w h³/12``, m⁴."""
        return self.w * self.h**3 / 12.0

    @property
    def area(self) -> jax.Array:
        """Cross-sectional area ``A = w h``, m²."""
        return self.w * self.h

    @property
    def mass_per_length(self) -> jax.Array:
        """Mass per unit length ``ρA``, kg/m."""
        return self.rho * self.area

    @property
    def omega(self) -> jax.Array:
        """Characteristic frequency ``Ω = sqrt(EI/(ρA L⁴)) = (h/L²) sqrt(E/(12ρ))``, rad/s.

        The n-th natural frequency is ``α_n² Ω``.
        """
        return jnp.sqrt(self.E * self.second_moment / (self.mass_per_length * self.L**4))

    @property
    def shear_modulus(self) -> jax.Array:
        """``G = E/(2(1 + ν))``, Pa (E/3 for an incompressible elastomer)."""
        return self.E / (2.0 * (1.0 + self.poisson_ratio))

    @property
    def timoshenko_shear_coefficient(self) -> jax.Array:
        """``k``: the given ``shear_coefficient`` or Cowper's ``10(1 + ν)/(12 + 11ν)``."""
        if self.shear_coefficient is not None:
            return self.shear_coefficient
        nu = self.poisson_ratio
        return 10.0 * (1.0 + nu) / (12.0 + 11.0 * nu)

    @property
    def rotary_inertia(self) -> jax.Array:
        """``r² = I/(AL²) = h²/(12L²)`` (dimensionless; Table I: 3.0e-4)."""
        return self.second_moment / (self.area * self.L**2)

    @property
    def shear_flexibility(self) -> jax.Array:
        """``s² = EI/(kGAL²)`` (dimensionless; Table I: 1.05e-3 with G = E/3, k = 0.857)."""
        return (
            self.E
            * self.second_moment
            / (self.timoshenko_shear_coefficient * self.shear_modulus * self.area * self.L**2)
        )

    def beam_parameters(self) -> dict[str, float]:
        """``{"rotary_inertia": r², "shear_flexibility": s²}`` as python floats (Timoshenko)."""
        return {
            "rotary_inertia": float(self.rotary_inertia),
            "shear_flexibility": float(self.shear_flexibility),
        }

    def natural_frequency_hz(
        self, n: int = 1, beam: BeamTheory | str = "euler-bernoulli"
    ) -> jax.Array:
        """Undamped natural frequency of mode ``n`` (1-based), ``f_n = ω_n Ω/(2π)``, Hz.

        Args:
            n: the mode, ``>= 1``.
            beam: the beam theory (a :class:`~efn_jax.BeamTheory` or its name; a name takes
                this actuator's section groups): ``"euler-bernoulli"`` (``ω_n = α_n²``;
                traceable) or ``"timoshenko"`` (the Timoshenko ``ω_n`` of this actuator's
                ``r²``, ``s²``, which need concrete values).
        """
        omega = self.omega
        theory = beam_theory(beam, label="beam", actuator=self)
        return theory.basis(n).frequencies(omega.dtype)[n - 1] * omega / (2.0 * jnp.pi)

    # ---- channel layout ---------------------------------------------------------------------

    @property
    def segment_length(self) -> jax.Array:
        """Length of one channel segment ``l_f = (l − L)/(φ L)``, m (from ``l = l_f φ L + L``)."""
        return (self.l - self.L) / (self.phi * self.L)

    @property
    def phi_star(self) -> jax.Array:
        """Characteristic channel density ``φ* = l/(l_f L)``, segments per metre."""
        return self.l / (self.segment_length * self.L)

    @property
    def phi_bar(self) -> jax.Array:
        """Normalised uniform channel density ``Φ̄ = φ/φ*`` (dimensionless)."""
        return self.phi / self.phi_star

    @property
    def length_ratio(self) -> jax.Array:
        """Beam-to-channel length ratio ``L/l`` (dimensionless), the last term of (9)."""
        return self.L / self.l

    @property
    def c_phi(self) -> jax.Array:
        """``C_Φ = Φ̄ + L/l = X_f(1)`` (dimensionless).

        Equal to 1 for a consistent layout, i.e. one whose ``l_f`` follows from ``l``.
        """
        return self.phi_bar + self.length_ratio

    # ---- fluidic time scale -----------------------------------------------------------------

    @property
    def epsilon(self) -> jax.Array:
        """Slenderness ``ε = h_f/l`` of the channel (dimensionless)."""
        return self.h_f / self.l

    @property
    def conductance(self) -> jax.Array:
        """``Q₁`` of the channel cross-section (:func:`rectangular_channel_conductance`)."""
        return rectangular_channel_conductance(self.channel_aspect)

    def flow_time(self, fluid: str | float | Fluid) -> jax.Array:
        """Fluidic time scale ``t_f* = μ A_P/(Q₁ E ε²)``, s (eq. (13))."""
        mu = _as_fluid(fluid).viscosity
        return mu * self.A_P / (self.conductance * self.E * self.epsilon**2)

    def tau(self, fluid: str | float | Fluid) -> jax.Array:
        """Time-scale ratio ``τ = Ω t_f*`` (dimensionless, eq. (10)): fluid time over beam time."""
        return self.omega * self.flow_time(fluid)

    # ---- coupling ---------------------------------------------------------------------------

    @property
    def gain(self) -> jax.Array:
        """Coupling gain ``K = λ φ* L²/h`` (dimensionless, eq. (6))."""
        return self.lam * self.phi_star * self.L**2 / self.h

    def static_tip_deflection(self, pressure_pa: Any) -> jax.Array:
        """Magnitude of the settled tip deflection under uniform pressure, m.

        ``|d(L)| = h K Φ̄ (p/E)/2``; in the paper's sign convention ``D(X) = −K Φ̄ P̄ X²/2``.
        """
        return self.gain * self.phi_bar * self.nondimensional_pressure(pressure_pa) / 2.0 * self.h

    # ---- unit conversion --------------------------------------------------------------------

    def nondimensional_pressure(self, p_pa: Any) -> jax.Array:
        """``P = p/E`` for a gauge pressure ``p`` in Pa."""
        return jnp.asarray(p_pa) / self.E

    def to_time(self, T: Any) -> jax.Array:
        """Seconds from beam time: ``t = T/Ω``."""
        return jnp.asarray(T) / self.omega

    def to_deflection(self, D: Any) -> jax.Array:
        """Metres from nondimensional deflection: ``d = D h``."""
        return jnp.asarray(D) * self.h

    # ---- nondimensional groups --------------------------------------------------------------

    def model_parameters(
        self, fluid: str | float | Fluid, tau_source: str = "table"
    ) -> dict[str, float]:
        """The nondimensional groups the model needs, as python floats.

        Args:
            fluid: a :class:`Fluid`, preset name or viscosity in Pa·s.
            tau_source: ``"table"``: τ from this actuator and the fluid through the definitions
                of §II-B; ``"paper"``: the paper's quoted τ (§IV-A, :data:`PAPER_QUOTED_TAU`)
                for the fluid's base name (``"water"`` and ``"water_paper"`` → ``"water"``).
                For Table I they differ by ~135 (air, water) and ~1346 (glycerol).

        Returns:
            ``{"tau", "zeta", "gain", "length_ratio", "phi_bar"}``.

        Raises:
            ValueError: unknown ``tau_source``, or ``"paper"`` for a fluid the paper does not
                quote.
        """
        f = _as_fluid(fluid)
        if tau_source == "table":
            tau = float(self.tau(f))
        elif tau_source == "paper":
            if f.base_name not in PAPER_QUOTED_TAU:
                raise ValueError(
                    f"the paper quotes τ only for {sorted(PAPER_QUOTED_TAU)}, not for fluid "
                    f"{f.name!r}; use tau_source='table'"
                )
            tau = PAPER_QUOTED_TAU[f.base_name]
        else:
            raise ValueError(f"tau_source must be 'table' or 'paper', got {tau_source!r}")
        return {
            "tau": tau,
            "zeta": float(self.zeta),
            "gain": float(self.gain),
            "length_ratio": float(self.length_ratio),
            "phi_bar": float(self.phi_bar),
        }

    def summary(
        self, fluid: str | float | Fluid | None = None, beam: BeamTheory | str = "euler-bernoulli"
    ) -> dict[str, float]:
        """All derived quantities as python floats (SI / dimensionless), for display.

        Includes ``flow_time_s``, ``tau`` and, where quoted, ``tau_paper`` when a fluid is given.
        ``f1_hz``, ``f2_hz`` are the natural frequencies of the beam theory ``beam``
        (a :class:`~efn_jax.BeamTheory` or its name; see :meth:`natural_frequency_hz`).
        """
        f = None if fluid is None else _as_fluid(fluid)
        theory = beam_theory(beam, label="beam", actuator=self)
        # One compiled function: evaluated eagerly, these are ~40 small operations, each
        # traced and lowered on its first use in a process.
        out = {k: float(v) for k, v in _summary_values(self, f, theory).items()}
        if f is not None and f.base_name in PAPER_QUOTED_TAU:
            out["tau_paper"] = PAPER_QUOTED_TAU[f.base_name]
        return out


@eqx.filter_jit
def _summary_values(
    actuator: Actuator, fluid: Fluid | None, theory: BeamTheory
) -> dict[str, jax.Array]:
    out = {
        "second_moment_m4": actuator.second_moment,
        "area_m2": actuator.area,
        "mass_per_length_kg_per_m": actuator.mass_per_length,
        "omega_rad_per_s": actuator.omega,
        "f1_hz": actuator.natural_frequency_hz(1, theory),
        "f2_hz": actuator.natural_frequency_hz(2, theory),
        "segment_length_m": actuator.segment_length,
        "phi_star_per_m": actuator.phi_star,
        "phi_bar": actuator.phi_bar,
        "length_ratio": actuator.length_ratio,
        "c_phi": actuator.c_phi,
        "epsilon": actuator.epsilon,
        "conductance_Q1": actuator.conductance,
        "gain": actuator.gain,
        "zeta": actuator.zeta,
    }
    if fluid is not None:
        out["viscosity_pa_s"] = fluid.viscosity
        out["flow_time_s"] = actuator.flow_time(fluid)
        out["tau"] = actuator.tau(fluid)
    return out
