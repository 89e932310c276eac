"""``method="ode"``: the modal ODEs integrated by diffrax, for any inlet.

:class:`ODE` holds the options, their checks and the cost estimate; the integration itself
(the split and the coupled formulations, the measurements behind the default ``dopri8``) is
:mod:`efn_jax._solvers._integrate`, imported with diffrax on the first solve.

Stiffness: the split formulation integrates the pressure modes with an implicit solver;
modes with ``λ_m > SLAVED·max(ω_N, 1/T)`` are slaved to the inlet, the others integrated.
With ``λ_m = β_m²/τ`` up to ``~4e13`` (τ = 1e-8, M = 200) the fastest integrated mode reaches
``3.9e11`` at N = 20, and the solve took 155 s at T = 20 against 6 s at τ = 1e-2 (issue 12);
at N = 5, T = 5 (``λ·T = 2.4e11``) it is a slow test of the suite. A pressure block whose
fastest integrated mode has ``λ·T_end > STIFF_LIMIT`` is refused up front, naming
``method='closed'``/``'lti'`` (exact for this linear model at any τ) and the counts to lower.
"""

from __future__ import annotations

import math
from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from .._core._inlets import Inlet
from .._core._resources import ResourceError, _counts
from .._core._solution import Response
from .._core._validate import check_range, static_float
from ._costs import (
    AnyModel,
    Cost,
    Fields,
    Times,
    end_time,
    highest_frequency,
    model_of,
    output_points,
    positive,
)
from ._solver import Solver, Supports

__all__ = ["ODE"]

#: The diffrax solvers by name: explicit ones integrate the split beam (the pressure modes by
#: Kvaerno5), implicit ones the coupled system.
EXPLICIT = ("tsit5", "dopri5", "dopri8")
IMPLICIT = ("kvaerno3", "kvaerno4", "kvaerno5")
#: Rough steps per unit time an explicit Runge–Kutta solver needs for a frequency ω: its
#: stability radius is ~3 on the imaginary axis, so ω/3 steps per unit time at least.
STABILITY = 3.0
#: A pressure mode is slaved to the inlet when λ_m > SLAVED · max(ω_N, 1/T_end).
SLAVED = 1e8
#: The pressure block is refused when λ·T_end of its fastest integrated mode exceeds this.
STIFF_LIMIT = 1e12


def check_steps(max_steps: object) -> int:
    """``max_steps`` is a positive integer."""
    if not isinstance(max_steps, int | np.integer) or isinstance(max_steps, bool) or max_steps < 1:
        raise ValueError(f"max_steps must be a positive integer, got {max_steps!r}")
    return int(max_steps)


def check_tolerances(solver: str, valid: tuple[str, ...], rtol: float, atol: float) -> None:
    """The diffrax solver's name and the step controller's tolerances."""
    if solver not in valid:
        raise ValueError(f"solver must be one of {valid}, got {solver!r}")
    check_range("rtol", rtol, 0.0, 1.0, closed_low=False)
    check_range("atol", atol, 0.0, np.inf, closed_low=False, closed_high=False)


class ODE(Solver):
    """The modal ODEs integrated by diffrax (:mod:`efn_jax._solvers._integrate`).

    Supports ``jax.vmap`` and ``jax.grad``; not forward mode (diffrax's checkpointed adjoint
    is a custom VJP); the times must be concrete.

    Attributes:
        solver: ``"dopri8"`` (default), ``"tsit5"``, ``"dopri5"`` — split formulation: explicit
            beam solve on the eliminated non-stiff oscillator plus an L-stable Kvaerno5 solve
            of the pressure modes; ``"kvaerno3"``, ``"kvaerno4"``, ``"kvaerno5"`` — the coupled
            system by one implicit solve (orders of magnitude slower; an independent check for
            short horizons and few modes). ``dopri8`` takes ~4× fewer steps than ``tsit5`` at
            equal accuracy (the table of :mod:`efn_jax._solvers._integrate`).
        rtol, atol: tolerances of the PID step-size controller (states are O(|K| P̄)).
        max_steps: step limit of each diffrax solve. A horizon that needs more steps raises
            ``ValueError`` (checked up front from ``T·ω_N`` for the explicit solvers, and after
            the solve otherwise).
        return_stats: ``solve`` also returns ``{"num_steps": ...}`` (for benchmarking).

    Example:
        >>> import numpy as np, efn_jax as ej
        >>> model = ej.Model(tau=1e-2, zeta=0.11, n_modes=2, n_pressure_modes=4)
        >>> ej.response(model, ej.Step(1.0), np.linspace(0, 1, 3), method=ej.ODE(rtol=1e-6)).method
        'ode'
    """

    solver: str = eqx.field(static=True, default="dopri8")
    rtol: float = eqx.field(static=True, default=1e-8, converter=static_float)
    atol: float = eqx.field(static=True, default=1e-10, converter=static_float)
    max_steps: int = eqx.field(static=True, default=200_000)
    return_stats: bool = eqx.field(static=True, default=False)

    name: ClassVar[str] = "ode"
    supports: ClassVar[Supports] = Supports(jit=False, vmap=True, grad=True, jvp=False)

    def __check_init__(self) -> None:
        check_tolerances(self.solver, EXPLICIT + IMPLICIT, self.rtol, self.atol)
        check_steps(self.max_steps)

    def solve(
        self, model: AnyModel, inlet: Inlet, T: Times, X: jax.Array, fields: Fields
    ) -> Response:
        from ._integrate import call, ode_solve

        model = model_of(model)
        end = float(np.asarray(T)[-1])
        omega_max = highest_frequency(model)
        if self.solver in EXPLICIT:
            estimate = end * omega_max / STABILITY
            if estimate > self.max_steps:
                raise ValueError(
                    f"method='ode': the horizon T = {end:g} needs at least ~{estimate:.3g} "
                    f"explicit steps (beam frequency ω_N = {omega_max:.4g}, N = "
                    f"{model.n_modes}), more than max_steps={self.max_steps}; increase the "
                    "`max_steps` option, shorten T, use fewer beam modes or "
                    "method='closed'/'lti'"
                )
        rtol, atol = jnp.asarray(self.rtol), jnp.asarray(self.atol)
        args = (model, inlet, T, X, self.solver, rtol, atol, SLAVED, self.max_steps)
        response: Response
        response, steps = call(ode_solve, "ode", *args)
        if self.return_stats:
            return response, {"num_steps": steps}  # type: ignore[return-value]  # (response, stats)
        return response

    def check_budget(
        self, model: AnyModel, inlet: Inlet, T: ArrayLike, X: ArrayLike | None, fields: Fields | int
    ) -> None:
        """Refuse a stiff pressure block (module docstring), then an over-budget beam solve."""
        base, end = model_of(model), end_time(T)
        tau = positive(base.tau)
        if end is not None and tau is not None and end > 0:
            _, M, _ = _counts(base)
            # the modes the solver does not slave to the inlet
            beta = math.pi * (np.arange(1, M + 1) - 0.5)
            lam = beta**2 / tau
            free = lam[lam <= SLAVED * max(highest_frequency(base), 1.0 / end)]
            stiffness = float(free[-1]) * end if free.size else 0.0
            if stiffness > STIFF_LIMIT:
                raise ResourceError(
                    f"{_what(model, T, X)}: the pressure block is too stiff for the ode solver "
                    f"(λ·T = {stiffness:.3g} > {STIFF_LIMIT:.0e} for its fastest integrated mode "
                    f"at τ = {tau:.3g}; the implicit solve then takes minutes to hours): use "
                    "method='closed' or 'lti' (exact for this linear model at any τ), or fewer "
                    "pressure modes M, a shorter horizon or a larger τ"
                )
        super().check_budget(model, inlet, T, X, fields)

    def cost(
        self, model: AnyModel, inlet: Inlet, T: ArrayLike, X: ArrayLike | None, fields: Fields | int
    ) -> Cost | None:
        """The explicit beam solve: ``~1.4 T ω_N`` Dormand–Prince-8 steps (``5 T ω_N`` for
        the 5th-order pairs), each 13 (7) stages of ``O(N)``. ``None`` for the coupled implicit
        solve (its own ``max_steps`` bounds it), a traced T, or a horizon beyond ``max_steps``
        (the solve's up-front check names its options)."""
        base, end = model_of(model), end_time(T)
        if end is None or self.solver not in EXPLICIT:
            return None
        N, _, _ = _counts(base)
        omega = highest_frequency(base)
        steps = (1.4 if self.solver == "dopri8" else 5.0) * end * omega
        if end * omega / STABILITY > self.max_steps:
            return None
        stages = 13.0 if self.solver == "dopri8" else 7.0
        return Cost(
            f"{_what(model, T, X)} ({steps:.3g} explicit steps: the beam rings at ω_N = "
            f"{omega:.4g} up to T = {end:.4g})",
            flops=steps * stages * (8.0 * N + 4.0),
            steps=steps,
            knob="use method='closed' or 'lti', fewer beam modes N or a shorter horizon",
        )


def _what(model: AnyModel, T: ArrayLike, X: ArrayLike | None) -> str:
    base = model_of(model)
    n_T = max(1, int(np.size(T)))
    N, M = int(base.n_modes), int(base.n_pressure_modes)
    return f"method='ode' with N={N}, M={M}, {n_T:.3g} output times and {output_points(model, X)} points"
