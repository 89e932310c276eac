"""The planner's result: :class:`Plan`, the cheapest model that meets a scene's target."""

from __future__ import annotations

import dataclasses

from .._core._model import Model
from .._core._modes import BeamTheory, EulerBernoulli

__all__ = ["Plan"]


@dataclasses.dataclass(frozen=True)
class Plan:
    """The planner's choice for a scene.

    Attributes:
        method: ``"closed"``, ``"lti"`` (time responses) or ``"frf"``.
        regime: ``"inviscid"``, ``"coupled"`` or ``"quasi-static"``.
        n_modes: beam modes N.
        n_pressure_modes: pressure modes M.
        estimated_error: a-priori estimate of ``max |D − D_∞|`` over the scene, relative to the
            static scale ``S₀`` (``beam_tail + pressure_tail``).
        reason: a human-readable account of the choice.
        options: method options (``lti``: ``max_step``).
        cost: the cost model of the choice (:func:`efn_jax._analysis._planner.cost_model`).
        verified_error: with ``verify=True``, ``max |D(N, M) − D(2N, 2M)| / S₀``; else None.
        n_panels: quadrature panels that resolve ``sin(β_M X_f)``.
        beam_tail: the beam-tail part of the estimate (relative to ``S₀``).
        pressure_tail: the pressure-tail part of the estimate (relative to ``S₀``).
        scale: the static scale ``S₀`` itself (units of D).
        beam: the beam theory (a :class:`~efn_jax.BeamTheory`, with the real beam's
            parameters; :func:`efn_jax.plan`).
        beam_error: the estimated error of the simplest theory (Euler–Bernoulli) of the real
            beam over the scene (:func:`efn_jax.beam_theory_error_estimate`, relative to the
            static tip), or ``None`` when the real beam is not known beyond the model.
        beam_reason: why that beam theory.
        beam_estimate: the whole estimate (highest counted mode, its frequency shift,
            per-mode errors, the horizon and ``nu_max`` it was evaluated at), or ``None``.
    """

    method: str
    regime: str
    n_modes: int
    n_pressure_modes: int
    estimated_error: float
    reason: str
    options: dict = dataclasses.field(default_factory=dict)
    cost: float = 0.0
    verified_error: float | None = None
    n_panels: int = 64
    beam_tail: float = 0.0
    pressure_tail: float = 0.0
    scale: float = 1.0
    beam: BeamTheory = dataclasses.field(default_factory=EulerBernoulli)
    beam_error: float | None = None
    beam_reason: str = ""
    beam_estimate: dict | None = None

    @property
    def rotary_inertia(self) -> float:
        """``r²`` of the planned beam theory (0 when it has none)."""
        return self.beam.parameters().get("rotary_inertia", 0.0)

    @property
    def shear_flexibility(self) -> float:
        """``s²`` of the planned beam theory (0 when it has none)."""
        return self.beam.parameters().get("shear_flexibility", 0.0)

    @property
    def solver(self):
        """The planned time-response solver (``ej.response(model, inlet, T, method=plan.solver)``),
        or ``None`` for an FRF."""
        from .._solvers._methods import as_solver

        return None if self.method == "frf" else as_solver(self.method, self.options)

    def apply(self, model: Model) -> Model:
        """``model`` with this plan's N, M (its quadrature follows M) and beam theory."""
        model = model.with_truncation(self.n_modes, self.n_pressure_modes)
        return model if model.beam == self.beam else model.replace(beam=self.beam)

    def __str__(self):
        return (
            f"method={self.method} regime={self.regime} N={self.n_modes} "
            f"M={self.n_pressure_modes} beam={self.beam} "
            f"estimated_error={self.estimated_error:.2e}\n{self.reason}\nbeam: {self.beam_reason}"
        )
