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

Thick beams: ``Model(..., beam=Timoshenko(r², s²))`` (or ``beam="timoshenko",
rotary_inertia=r², shear_flexibility=s²``) uses the Timoshenko basis (:mod:`efn_jax._timoshenko`,
docs/timoshenko.md). A model holds its beam theory (:class:`~efn_jax.BeamTheory`) as a static
field and reaches the beam only through the theory's basis at N modes (:attr:`Model.basis`). The pressure is then an
eigen-curvature ``κ = −KΦP`` in the bending moment ``M ∝ Θ' − κ``; the static shape is the same
``D_p = I₂[κ]``, the total coordinates ``a_n = ⟨(W_n, Θ_n), (D, Θ)⟩`` under the mass inner product
``∫(W W + r² Θ Θ)`` obey the same equation with ``ω_n`` the Timoshenko frequencies, and
``⟨(W_n, Θ_n), (D_p, D_p')⟩ = ω_n⁻² ∫ κ Θ_n' dX``: every formula above holds with ``α_n⁴ → ω_n²``
and ``Ψ_n'' → Θ_n'`` (the basis's ``curvature``), and ``Ψ_n → W_n`` in the outputs.

Normalisation: ``Model(tau, zeta, gain=1)`` with the default uniform layout (Φ ≡ 1,
``X_f = X``) settles under a unit step at ``D(X) = −X²/2`` (tip ``−1/2``): the paper's
``D = −K Φ̄ P̄ X²/2`` with ``K = λφ*L²/h``.
"""

from __future__ import annotations

import dataclasses
from typing import Any, overload

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from ._layouts import (
    DEFAULT_ORDER,
    DEFAULT_PANELS,
    Layout,
    Uniform,
    double_integral_from_nodes,
    double_integral_weights,
)
from ._modes import (
    BeamBasis,
    BeamTheory,
    _check_count,
    pressure_mode_block,
    pressure_mode_projection,
    pressure_wavenumbers,
)
from ._params import Actuator, Fluid
from ._quadrature import PanelRule
from ._theories import BEAM_THEORIES, beam_theory
from ._validate import check_range, inputs_checked, is_concrete, real_array

__all__ = ["BEAM_THEORIES", "Coupling", "Model", "default_panels", "describe_beam"]


@overload
def default_panels(n_pressure_modes: int) -> int: ...


@overload
def default_panels(n_pressure_modes: np.ndarray) -> np.ndarray: ...


def default_panels(n_pressure_modes: int | np.ndarray) -> int | np.ndarray:
    """Quadrature panels that resolve ``sin(β_M X_f)``: ``max(64, ⌈πM/12⌉)``.

    A panel is split in two sub-panels of width ``1/(2 n_panels)``; this keeps the phase of
    ``sin(β_M X)`` across a sub-panel below ~6 rad, which a 12-node Gauss rule integrates to
    ~1e-13 relative. An int for one count; broadcasts over an array of counts (floats, the
    planner's cost model).
    """
    panels: np.ndarray = np.maximum(
        DEFAULT_PANELS, np.ceil(np.pi * np.asarray(n_pressure_modes) / 12)
    )
    return int(panels) if np.ndim(panels) == 0 else panels


def _as_float(value: ArrayLike) -> jax.Array:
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


#: The output operators at P points: ``(Ψ_n(X) (P, N), I₂[Φ](X) (P,), d_m(X) (P, M),
#: sin(β_m X_f(X)) (P, M))`` (:meth:`Model.output_operators`).
Operators = tuple[jax.Array, jax.Array, jax.Array, jax.Array]

#: Largest beam-mode count N and pressure-mode count M a :class:`Model` accepts.
MAX_MODES = 5000
MAX_PRESSURE_MODES = 100_000
# Keywords of Model(...) that are not fields: the parameters of a theory given by name.
_LEGACY_BEAM_KEYWORDS = ("rotary_inertia", "shear_flexibility")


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
        beam: the beam theory (static): :class:`~efn_jax.EulerBernoulli` (default) or
            :class:`~efn_jax.Timoshenko`, or its name (``"euler-bernoulli"``,
            ``"timoshenko"``), parsed once here (module docstring).
        rotary_inertia: ``r² = I/(AL²)`` of a theory given by name (Timoshenko only;
            ``h²/(12L²)`` for a rectangle; Table I: 3.0e-4); read back from ``beam``.
        shear_flexibility: ``s² = EI/(kGAL²)``, likewise (Table I: 1.05e-3).

    Example:
        >>> import efn_jax
        >>> model = efn_jax.Model(tau=1e-2, zeta=0.11, gain=1.0)
        >>> round(float(model.static_deflection(1.0)), 12)
        -0.5
    """

    tau: jax.Array
    zeta: jax.Array
    gain: jax.Array
    layout: Layout
    length_ratio: jax.Array
    n_modes: int = eqx.field(static=True)
    n_pressure_modes: int = eqx.field(static=True)
    n_panels: int | None = eqx.field(static=True)
    order: int = eqx.field(static=True)
    beam: BeamTheory = eqx.field(static=True)

    def __init__(
        self,
        tau: ArrayLike,
        zeta: ArrayLike,
        gain: ArrayLike = 1.0,
        layout: Layout | None = None,
        length_ratio: ArrayLike = 0.0,
        n_modes: int = 20,
        n_pressure_modes: int = 200,
        n_panels: int | None = None,
        order: int = DEFAULT_ORDER,
        beam: BeamTheory | str = "euler-bernoulli",
        rotary_inertia: float | None = None,
        shear_flexibility: float | None = None,
    ):
        self.tau = real_array("Model.tau")(tau)
        self.zeta = real_array("Model.zeta")(zeta)
        self.gain = real_array("Model.gain")(gain)
        self.layout = Uniform() if layout is None else layout
        self.length_ratio = real_array("Model.length_ratio")(length_ratio)
        self.n_modes = n_modes
        self.n_pressure_modes = n_pressure_modes
        self.n_panels = n_panels
        self.order = order
        # The edge: a theory's name (and the legacy r², s² keywords) become the object here.
        self.beam = beam_theory(
            beam, rotary_inertia=rotary_inertia, shear_flexibility=shear_flexibility
        )

    def __check_init__(self) -> None:
        check_range("Model.tau", self.tau, 0.0, np.inf, closed_low=False, closed_high=False)
        check_range("Model.zeta", self.zeta, 0.0, 1.0, closed_high=False)
        check_range("Model.gain", self.gain)
        check_range("Model.length_ratio", self.length_ratio, 0.0, np.inf, closed_high=False)
        _check_count("Model.n_modes", self.n_modes, maximum=min(MAX_MODES, self.beam.max_modes))
        _check_count("Model.n_pressure_modes", self.n_pressure_modes, maximum=MAX_PRESSURE_MODES)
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

    def checked(self) -> Model:
        """This model with its parameters checked at run time when they are traced.

        ``__check_init__`` checks concrete values; under ``jit``/``vmap``/``grad`` the values
        are tracers, so the solvers call this to attach :func:`equinox.error_if` checks that
        fail with the parameter's name and range (a negative τ would otherwise give NaN).
        """
        from ._solution import checked_range

        # Concrete values are checked here and now (a model edited by eqx.tree_at has not
        # been through __check_init__); traced ones get run-time checks.

        tau = checked_range("Model.tau", self.tau, 0.0, np.inf, closed_low=False, closed_high=False)
        zeta = checked_range("Model.zeta", self.zeta, 0.0, 1.0, closed_high=False)
        gain = checked_range("Model.gain", self.gain)
        ratio = checked_range(
            "Model.length_ratio", self.length_ratio, 0.0, np.inf, closed_high=False
        )
        if is_concrete(self.tau, self.zeta, self.gain, self.length_ratio):
            return self
        checked: Model = eqx.tree_at(
            lambda m: (m.tau, m.zeta, m.gain, m.length_ratio), self, (tau, zeta, gain, ratio)
        )
        return checked

    def needs_run_time_checks(self) -> bool:
        """Whether compiled code must check this model's values at run time.

        Called by the entry points before they call a compiled function (whose static
        argument it becomes). Concrete values are checked now, raising :class:`ValueError`, and
        need no run-time check; traced ones do, unless the caller is inside
        :func:`efn_jax._validate.checked_inputs`. Without run-time checks the compiled program
        has no host callback, so JAX's persistent compilation cache can keep it.
        """
        if is_concrete(self.tau, self.zeta, self.gain, self.length_ratio):
            self.checked()
            return False
        return not inputs_checked()

    @classmethod
    def from_actuator(
        cls,
        actuator: Actuator,
        fluid: Fluid | str | float,
        *,
        tau_source: str = "table",
        layout: Layout | None = None,
        beam: BeamTheory | type[BeamTheory] | str = "euler-bernoulli",
        **config: Any,
    ) -> Model:
        """Build the model of a physical actuator filled with a fluid.

        Args:
            actuator: an :class:`efn_jax.Actuator` (SI units).
            fluid: a :class:`efn_jax.Fluid`, preset name or viscosity in Pa·s.
            tau_source: ``"table"`` (τ from Table I through the definitions of §II-B) or
                ``"paper"`` (the τ quoted in §IV-A, which reproduces the paper's figures).
            layout: a layout; default the actuator's uniform density ``Φ̄``.
            beam: a :class:`~efn_jax.BeamTheory`, or the name of one, which then takes what
                it needs from the actuator (:meth:`~efn_jax.BeamTheory.from_actuator`:
                ``"timoshenko"`` takes ``r²`` and ``s²`` from :meth:`Actuator.beam_parameters`,
                i.e. its Poisson ratio and shear coefficient).
            **config: static configuration (``n_modes``, ``n_pressure_modes``, ...).
        """
        params = actuator.model_parameters(fluid, tau_source=tau_source)
        if layout is None:
            layout = Uniform(jnp.asarray(params["phi_bar"]))
        return cls(
            tau=params["tau"],
            zeta=params["zeta"],
            gain=params["gain"],
            layout=layout,
            length_ratio=params["length_ratio"],
            beam=beam_theory(beam, label="beam", actuator=actuator),
            **config,
        )

    def replace(self, **changes: Any) -> Model:
        """This model with some fields replaced: the one way to derive a model.

        Array fields (``tau``, ``zeta``, ``gain``, ``length_ratio``) and the ``layout`` are
        swapped as pytree leaves, so the values may be traced (inside ``jax.jit``, ``vmap``,
        ``grad``) and a layout of another type is accepted. Concrete values are checked as
        the constructor checks them; traced ones are checked where the solvers call
        :meth:`checked`. Changing a static field (mode counts, quadrature, the beam theory
        or its legacy ``rotary_inertia``, ``shear_flexibility`` keywords) builds a new model
        through the constructor.

        Args:
            **changes: field names and their new values.

        Returns:
            The derived model.

        Example:
            >>> import efn_jax
            >>> model = efn_jax.Model(tau=1e-2, zeta=0.11)
            >>> round(float(model.replace(gain=2.0).static_deflection(1.0)), 12)
            -1.0
        """
        fields = {field.name: field for field in dataclasses.fields(self)}
        unknown = sorted(set(changes) - set(fields) - set(_LEGACY_BEAM_KEYWORDS))
        if unknown:
            raise TypeError(f"Model.replace: no field named {', '.join(map(repr, unknown))}")
        if any(name not in fields or fields[name].metadata.get("static") for name in changes):
            rebuilt: Model = dataclasses.replace(self, **changes)
            return rebuilt
        leaves = {
            name: value if name == "layout" else real_array(f"Model.{name}")(value)
            for name, value in changes.items()
        }
        if "layout" in leaves and not isinstance(leaves["layout"], Layout):
            raise TypeError(f"Model.layout must be an efn_jax Layout, got {leaves['layout']!r}")
        names = tuple(leaves)
        derived: Model = eqx.tree_at(
            lambda m: tuple(getattr(m, n) for n in names), self, tuple(leaves.values())
        )
        derived.__check_init__()  # concrete values now; traced ones in checked()
        return derived

    def with_truncation(
        self, n_modes: int | None = None, n_pressure_modes: int | None = None
    ) -> Model:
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
    def basis(self) -> BeamBasis:
        """The beam theory's modal basis at N modes (the only way solvers reach the beam)."""
        return self.beam.basis(self.n_modes)

    @property
    def rotary_inertia(self) -> float:
        """``r²`` of the beam theory, 0 when it has none (``model.beam`` holds it)."""
        return self.beam.parameters().get("rotary_inertia", 0.0)

    @property
    def shear_flexibility(self) -> float:
        """``s²`` of the beam theory, 0 when it has none (``model.beam`` holds it)."""
        return self.beam.parameters().get("shear_flexibility", 0.0)

    @property
    def panels(self) -> int:
        """The number of quadrature panels actually used (see ``n_panels``)."""
        if self.n_panels is not None:
            return self.n_panels
        return default_panels(self.n_pressure_modes)

    def rule(self) -> PanelRule:
        """Quadrature rule adapted to the layout."""
        return self.layout.rule(self.panels, self.order)

    def _arc(self, rule: PanelRule) -> tuple[jax.Array, jax.Array]:
        density = jnp.abs(self.layout(rule.nodes))
        total = rule.integrate(density) + self.length_ratio
        return density, total

    def channel_coordinate(self, X: ArrayLike, rule: PanelRule | None = None) -> jax.Array:
        """``X_f(X) = (∫₀^X |Φ| + (L/l) X) / (∫₀¹ |Φ| + L/l)``, shape of X."""
        rule = rule or self.rule()
        X = _as_float(X)
        density, total = self._arc(rule)
        return (rule.cumulative(density, X) + self.length_ratio * X) / total

    def _nodes_channel_coordinate(self, rule: PanelRule) -> jax.Array:
        density, total = self._arc(rule)
        return (rule.cumulative_at_nodes(density) + self.length_ratio * rule.nodes) / total

    def pressure_wavenumbers(self) -> jax.Array:
        """``β_m``, shape ``(M,)``."""
        return pressure_wavenumbers(self.n_pressure_modes, dtype=self.tau.dtype)

    # -- coupling ---------------------------------------------------------------------------
    def coupling(self, rule: PanelRule | None = None) -> Coupling:
        """The modal coupling ``g``, ``j``, ``h`` and the rates (see :class:`Coupling`).

        Args:
            rule: the quadrature rule (default :meth:`rule`; pass it to share one between
                :meth:`coupling` and :meth:`output_operators`).
        """
        if rule is None and is_concrete(self.tau):  # a direct call: estimate it first
            from ._resources import check_prepare

            check_prepare(self, 0, 0, what="Model.coupling")
        if rule is None:
            return _coupling(self)
        return self._operators(None, rule)[0]

    def output_operators(self, X: ArrayLike, rule: PanelRule | None = None) -> Operators:
        """Spatial operators for outputs at beam points X (1-D, shape ``(P,)``).

        Args:
            X: output points, shape ``(P,)``.
            rule: the quadrature rule (default :meth:`rule`).

        Returns:
            ``(psi, i2phi, d, sines)``: ``Ψ_n(X)`` ``(P, N)``; ``I₂[Φ](X)`` ``(P,)``;
            ``d_m(X) = I₂[Φ sin(β_m X_f)](X)`` ``(P, M)``; ``sin(β_m X_f(X))`` ``(P, M)``.
        """
        outputs = self._operators(_as_float(X), rule or self.rule())[1]
        assert outputs is not None  # X was given
        return outputs

    def coupling_and_outputs(
        self, X: ArrayLike, rule: PanelRule | None = None
    ) -> tuple[Coupling, Operators]:
        """``(coupling(), output_operators(X))`` from one pass over the pressure modes.

        Both need ``sin(β_m X_f)`` at every quadrature node (``K·Q·M`` values, the dominant
        cost of preparing a model); computed together, each block of modes is evaluated once.
        """
        coupling, outputs = self._operators(_as_float(X), rule or self.rule())
        assert outputs is not None  # X was given
        return coupling, outputs

    def _operators(self, X: jax.Array | None, rule: PanelRule) -> tuple[Coupling, Operators | None]:
        """Coupling and (when X is not None) output operators, sharing the node sines."""
        dtype = jnp.result_type(self.tau, rule.nodes)
        M = self.n_pressure_modes
        basis = self.basis
        alpha = basis.eigenvalues(dtype)  # √ω_n
        beta = self.pressure_wavenumbers().astype(dtype)
        phi = self.layout(rule.nodes)  # (K, Q)
        # ⟨mode n, I₂[f]⟩ = ω_n⁻² ∫ f Θ_n' dX (Ψ_n'' for Euler–Bernoulli; module docstring).
        kernel = basis.static_projection(rule.nodes, dtype)
        weighted = (rule.weights * phi)[..., None] * kernel  # (K, Q, N)
        g = jnp.sum(weighted, axis=(0, 1))
        X_f_nodes = self._nodes_channel_coordinate(rule).reshape(-1)
        n_nodes = X_f_nodes.shape[0]
        rows = weighted.reshape(n_nodes, -1).T  # (N, K·Q)
        if X is not None:
            # d_m(X_p) = I₂[Φ sin(β_m X_f)](X_p): the same node sines under other weights.
            output_rows = double_integral_weights(rule, X).reshape(-1, n_nodes) * phi.reshape(1, -1)
            rows = jnp.concatenate([rows, output_rows.astype(rows.dtype)], axis=0)
        projected = pressure_mode_projection(rows, X_f_nodes, M)  # (N [+ P], M)
        j = projected[: self.n_modes]
        c = 2.0 / beta
        coupling = Coupling(omega=alpha**2, lam=beta**2 / self.tau, c=c, g=g, j=j, h=g - j @ c)
        if X is None:
            return coupling, None
        X_f = self.channel_coordinate(X, rule)
        outputs = (
            basis.shape(X),
            output_rows.sum(axis=1),  # I₂[Φ](X_p): the same node weights, applied to Φ
            projected[self.n_modes :],
            pressure_mode_block(X_f, 0, M),
        )
        return coupling, outputs

    def static_deflection(self, X: ArrayLike, pressure: ArrayLike = 1.0) -> jax.Array:
        """Steady deflection under a uniform pressure: ``D = −K I₂[Φ](X) P̄``.

        One compiled function (the layout's root-splitting rule is dozens of small operations,
        each a dispatch of its own when run eagerly).
        """
        return _static_deflection(self, _as_float(X), _as_float(pressure))


@eqx.filter_jit
def _coupling(model: Model) -> Coupling:
    # The rule and the operators as one program, as for _static_deflection below.
    return model._operators(None, model.rule())[0]


@eqx.filter_jit
def _static_deflection(model: Model, X: jax.Array, pressure: jax.Array) -> jax.Array:
    rule = model.rule()
    return -model.gain * double_integral_from_nodes(rule, model.layout(rule.nodes), X) * pressure


def describe_beam(model: Model) -> dict[str, str | float]:
    """The beam theory of ``model`` for a summary: ``{"beam"}`` and the theory's parameters.

    Design and fit summaries carry it because the planner may choose Timoshenko for a scene
    whose ``[solver] beam`` is ``"auto"``: a reader re-evaluating a design needs the same basis.
    """
    return model.beam.describe()
