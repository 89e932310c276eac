"""The nondimensional actuator model and its modal coupling.

Governing equations (paper (6), (13), (17); docs/physics.md), in beam time ``T = Ωt``:

    ∂P/∂T = (1/τ) ∂²P/∂X_f²,   P(0, T) = P_in(T),   ∂P/∂X_f(1, T) = 0,
    D = D_e + D_p,   D_p = −K I₂[Φ P],
    ∂⁴D_e/∂X⁴ + 2ζ ∂D_e/∂T + ∂²D_e/∂T² = K (∂²/∂T² + 2ζ ∂/∂T) I₂[Φ P],

clamped at ``X = 0`` and free at ``X = 1``. With ``P = P_in + Σ_m B_m sin(β_m X_f)`` and
``D_e = Σ_n A_n Ψ_n`` the model is linear and time-invariant. Two changes of variable remove
every time derivative of the inlet:

* total beam coordinates ``a_n = ⟨Ψ_n, D⟩ = A_n − q_n``:
  ``a_n'' + 2ζ a_n' + α_n⁴ a_n = −α_n⁴ q_n``;
* total pressure coordinates ``b_m = B_m + c_m P_in``, ``c_m = 2/β_m``:
  ``b_m' = −λ_m (b_m − c_m P_in)``, ``λ_m = β_m²/τ = 1/τ_m``;

where ``q_n = ⟨Ψ_n, K I₂[Φ P]⟩ = K [h_n P_in + Σ_m j_nm b_m]`` and, integrating by parts twice
with the boundary conditions, ``⟨Ψ_n, I₂[f]⟩ = α_n⁻⁴ ∫₀¹ f Ψ_n'' dX``:

    g_n  = α_n⁻⁴ ∫ Φ Ψ_n'' dX,            j_nm = α_n⁻⁴ ∫ Φ sin(β_m X_f) Ψ_n'' dX,
    h_n  = g_n − Σ_m c_m j_nm   (→ 0 as M → ∞: the truncated Fourier series of P_in).

Outputs use the mode-acceleration split ``D = D_p + Σ_n (a_n + q_n) Ψ_n``: the quasi-static part
``D_p`` is kept whole and only the dynamic remainder is truncated at N modes.

Normalisation: ``Model(tau, zeta, gain=1)`` with the default uniform layout (Φ ≡ 1,
``X_f = X``) settles under a unit step at ``D(X) = −X²/2`` (tip ``−1/2``): the paper's
``D = −K Φ̄ P̄ X²/2`` with ``K = λφ*L²/h``.
"""

from __future__ import annotations

import dataclasses

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np

from ._layouts import DEFAULT_ORDER, DEFAULT_PANELS, Layout, Uniform, double_integral_from_nodes
from ._modes import EulerBernoulliBasis, _check_count, pressure_wavenumbers
from ._validate import check_range, is_concrete

__all__ = ["Coupling", "Model", "default_panels"]


def default_panels(n_pressure_modes: int) -> int:
    """Quadrature panels that resolve ``sin(β_M X_f)``: ``max(64, ⌈πM/12⌉)``.

    A panel is split in two sub-panels of width ``1/(2 n_panels)``; this keeps the phase of
    ``sin(β_M X)`` across a sub-panel below ~6 rad, which a 12-node Gauss rule integrates to
    ~1e-13 relative.
    """
    return max(DEFAULT_PANELS, int(np.ceil(np.pi * n_pressure_modes / 12)))


def _as_float(value):
    array = jnp.asarray(value)
    if not jnp.issubdtype(array.dtype, jnp.floating):
        array = array.astype(jnp.result_type(float))
    return array


class Coupling(eqx.Module):
    """Modal coupling of a model (all nondimensional).

    Attributes:
        omega: natural frequencies ``ω_n = α_n²``, shape ``(N,)``.
        lam: pressure-mode decay rates ``λ_m = β_m²/τ``, shape ``(M,)``.
        c: ``c_m = 2/β_m``, the sine coefficients of a uniform unit pressure, shape ``(M,)``.
        g: ``g_n = ⟨Ψ_n, I₂[Φ]⟩``, shape ``(N,)``.
        j: ``j_nm = ⟨Ψ_n, I₂[Φ sin(β_m X_f)]⟩``, shape ``(N, M)``.
        h: ``h_n = g_n − Σ_m c_m j_nm``, shape ``(N,)``.
    """

    omega: jax.Array
    lam: jax.Array
    c: jax.Array
    g: jax.Array
    j: jax.Array
    h: jax.Array


class Model(eqx.Module):
    """A soft beam actuator with an embedded fluidic network, in nondimensional form.

    Attributes:
        tau: ``τ = Ω t_f*`` — fluid (viscous–elastic) time over beam (inertial–elastic) time; > 0.
        zeta: damping ratio ``ζ = c/(2ΩρA)``, in ``[0, 1)``.
        gain: ``K = λ φ* L²/h`` (dimensionless; deflection per unit ``p/E`` and unit ``Φ``).
        layout: the channel layout ``Φ(X)`` (default ``Uniform(1.0)``).
        length_ratio: ``L/l``, beam length over channel length (enters ``X_f``; default 0).
        n_modes: number of beam modes ``N`` (static).
        n_pressure_modes: number of pressure modes ``M`` (static).
        n_panels: quadrature panels for the layout integrals (static; default
            ``max(64, ⌈πM/12⌉)``: a sub-panel then spans at most ~1 period of
            ``sin(β_M X_f)``, which 12 Gauss nodes integrate to ~1e-13).
        order: Gauss–Legendre nodes per sub-panel (static).

    Example:
        >>> import efn_jax
        >>> model = efn_jax.Model(tau=1e-2, zeta=0.11, gain=1.0)
        >>> round(float(model.static_deflection(1.0)), 12)
        -0.5
    """

    tau: jax.Array = eqx.field(converter=_as_float)
    zeta: jax.Array = eqx.field(converter=_as_float)
    gain: jax.Array = eqx.field(default=1.0, converter=_as_float)
    layout: Layout = eqx.field(default_factory=Uniform)
    length_ratio: jax.Array = eqx.field(default=0.0, converter=_as_float)
    n_modes: int = eqx.field(static=True, default=20)
    n_pressure_modes: int = eqx.field(static=True, default=200)
    n_panels: int | None = eqx.field(static=True, default=None)
    order: int = eqx.field(static=True, default=DEFAULT_ORDER)

    def __check_init__(self):
        check_range("Model.tau", self.tau, 0.0, np.inf, closed_low=False, closed_high=False)
        check_range("Model.zeta", self.zeta, 0.0, 1.0, closed_high=False)
        check_range("Model.gain", self.gain)
        check_range("Model.length_ratio", self.length_ratio, 0.0, np.inf, closed_high=False)
        _check_count("Model.n_modes", self.n_modes, maximum=5000)
        _check_count("Model.n_pressure_modes", self.n_pressure_modes, maximum=100_000)
        if self.n_panels is not None:
            _check_count("Model.n_panels", self.n_panels, maximum=100_000)
        _check_count("Model.order", self.order, maximum=64)
        if not isinstance(self.layout, Layout):
            raise TypeError(f"Model.layout must be an efn_jax Layout, got {self.layout!r}")
        if is_concrete(*jax.tree_util.tree_leaves(self.layout), self.length_ratio):
            total = float(self.layout.arc_length(1.0) + self.length_ratio)
            if not (np.isfinite(total) and total > 0):
                raise ValueError(
                    f"Model.layout has no channel: ∫|Φ|dX + L/l = {total!r} (must be > 0)"
                )

    @classmethod
    def from_actuator(cls, actuator, fluid, *, tau_source: str = "table", layout=None, **config):
        """Build the model of a physical actuator filled with a fluid.

        Args:
            actuator: an :class:`efn_jax.Actuator` (SI units).
            fluid: a :class:`efn_jax.Fluid`, preset name or viscosity in Pa·s.
            tau_source: ``"table"`` (τ from Table I through the definitions of §II-B) or
                ``"paper"`` (the τ quoted in §IV-A, which reproduces the paper's figures).
            layout: a layout; default the actuator's uniform density ``Φ̄``.
            **config: static configuration (``n_modes``, ``n_pressure_modes``, ...).
        """
        params = actuator.model_parameters(fluid, tau_source=tau_source)
        if layout is None:
            layout = Uniform(params["phi_bar"])
        return cls(
            tau=params["tau"],
            zeta=params["zeta"],
            gain=params["gain"],
            layout=layout,
            length_ratio=params["length_ratio"],
            **config,
        )

    def with_truncation(self, n_modes: int | None = None, n_pressure_modes: int | None = None):
        """The same actuator with other mode counts (``None`` keeps the current one)."""
        return dataclasses.replace(
            self,
            n_modes=self.n_modes if n_modes is None else n_modes,
            n_pressure_modes=self.n_pressure_modes
            if n_pressure_modes is None
            else n_pressure_modes,
        )

    # -- geometry ---------------------------------------------------------------------------
    @property
    def basis(self) -> EulerBernoulliBasis:
        """The beam's modal basis (the only way solvers reach the mode shapes)."""
        return EulerBernoulliBasis(self.n_modes)

    @property
    def panels(self) -> int:
        """The number of quadrature panels actually used (see ``n_panels``)."""
        if self.n_panels is not None:
            return self.n_panels
        return default_panels(self.n_pressure_modes)

    def rule(self):
        """Quadrature rule adapted to the layout."""
        return self.layout.rule(self.panels, self.order)

    def _arc(self, rule):
        density = jnp.abs(self.layout(rule.nodes))
        total = rule.integrate(density) + self.length_ratio
        return density, total

    def channel_coordinate(self, X, rule=None) -> jax.Array:
        """``X_f(X) = (∫₀^X |Φ| + (L/l) X) / (∫₀¹ |Φ| + L/l)``, shape of X."""
        rule = rule or self.rule()
        X = _as_float(X)
        density, total = self._arc(rule)
        return (rule.cumulative(density, X) + self.length_ratio * X) / total

    def _nodes_channel_coordinate(self, rule):
        density, total = self._arc(rule)
        return (rule.cumulative_at_nodes(density) + self.length_ratio * rule.nodes) / total

    def pressure_wavenumbers(self):
        """``β_m``, shape ``(M,)``."""
        return pressure_wavenumbers(self.n_pressure_modes, dtype=self.tau.dtype)

    # -- coupling ---------------------------------------------------------------------------
    def coupling(self) -> Coupling:
        """The modal coupling ``g``, ``j``, ``h`` and the rates (see :class:`Coupling`)."""
        rule = self.rule()
        dtype = jnp.result_type(self.tau, rule.nodes)
        alpha = self.basis.eigenvalues(dtype)
        beta = self.pressure_wavenumbers().astype(dtype)
        phi = self.layout(rule.nodes)  # (K, Q)
        curvature = self.basis.shape(rule.nodes, derivative=2) / alpha[None, None, :] ** 4
        weighted = (rule.weights * phi)[..., None] * curvature  # (K, Q, N)
        g = jnp.sum(weighted, axis=(0, 1))
        X_f = self._nodes_channel_coordinate(rule)
        sines = jnp.sin(X_f[..., None] * beta[None, None, :])  # (K, Q, M)
        j = jnp.einsum("kqn,kqm->nm", weighted, sines)
        c = 2.0 / beta
        return Coupling(omega=alpha**2, lam=beta**2 / self.tau, c=c, g=g, j=j, h=g - j @ c)

    def output_operators(self, X):
        """Spatial operators for outputs at beam points X (1-D, shape ``(P,)``).

        Returns:
            ``(psi, i2phi, d, sines)``: ``Ψ_n(X)`` ``(P, N)``; ``I₂[Φ](X)`` ``(P,)``;
            ``d_m(X) = I₂[Φ sin(β_m X_f)](X)`` ``(P, M)``; ``sin(β_m X_f(X))`` ``(P, M)``.
        """
        rule = self.rule()
        X = _as_float(X)
        beta = self.pressure_wavenumbers().astype(X.dtype)
        phi = self.layout(rule.nodes)
        X_f_nodes = self._nodes_channel_coordinate(rule)
        modes = jnp.sin(X_f_nodes[..., None] * beta[None, None, :])
        values = jnp.concatenate([phi[..., None], phi[..., None] * modes], -1)
        integrals = double_integral_from_nodes(rule, values, X)  # (P, 1 + M)
        X_f = self.channel_coordinate(X, rule)
        return (
            self.basis.shape(X),
            integrals[..., 0],
            integrals[..., 1:],
            jnp.sin(X_f[:, None] * beta[None, :]),
        )

    def static_deflection(self, X, pressure=1.0) -> jax.Array:
        """Steady deflection under a uniform pressure: ``D = −K I₂[Φ](X) P̄``."""
        X = _as_float(X)
        rule = self.rule()
        return -self.gain * double_integral_from_nodes(rule, self.layout(rule.nodes), X) * pressure
