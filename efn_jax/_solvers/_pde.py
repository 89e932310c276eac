"""``method="pde"``: the pressure PDE (13) by the method of lines, coupled to the beam modes.

:class:`PDE` holds the options, their checks and the cost estimate; the integration is
:func:`efn_jax._solvers._integrate.pde_solve`, imported with diffrax on the first solve.
"""

from __future__ import annotations

from typing import ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike

from .._core._inlets import Inlet
from .._core._solution import Response
from .._core._validate import static_float
from ._costs import AnyModel, Cost, Fields, Times, end_time, highest_frequency, model_of
from ._ode import IMPLICIT, check_steps, check_tolerances
from ._solver import Solver, Supports

__all__ = ["PDE"]


class PDE(Solver):
    """The pressure PDE (13) by the method of lines, with the beam modes, integrated by diffrax.

    Grid: ``X_f,i = i/n``, ``i = 0..n`` (``n = n_grid``); ``P_0 = P_in(T)`` (Dirichlet),
    second-order central differences inside and a ghost point ``P_{n+1} = P_{n−1}`` for
    ``∂P/∂X_f(1) = 0``. Second-order finite differences rather than Chebyshev collocation:
    the step inlet is incompatible with the initial state, so the solution is not smooth near
    ``T = 0`` and spectral accuracy would not be realised, while collocation's eigenvalues
    grow like ``n⁴/τ`` (vs ``4n²/τ``) and its dense operator costs more; a clean observed
    order 2 is also the sharper check of the modal series. ``P`` at the quadrature nodes is
    linear interpolation on the grid (second order too); the maps grid → ``q_n``,
    ``D_p(X)``, ``P(X)`` are built once from the model's quadrature rule.

    Beam: total modal coordinates ``a_n'' + 2ζa_n' + ω_n² a_n = −ω_n² q_n``,
    ``q_n = K ω_n⁻² ∫ Φ Θ_n' P dX`` (the basis's bending curvature ``Θ_n'``; for
    Euler–Bernoulli ``ω_n² = α_n⁴`` and ``Θ_n' = Ψ_n''``); output
    ``D = D_p + Σ (a_n + q_n) W_n`` (``W_n = Ψ_n`` for Euler–Bernoulli).
    The coupled semi-discrete system (eigenvalues up to ``~4n²/τ``) is integrated by an
    implicit diffrax solver. Supports ``jax.vmap`` and ``jax.grad``, not forward mode; the
    times must be concrete.

    Attributes:
        n_grid: pressure grid intervals ``n`` in ``X_f``, in ``[2, 20000]``.
        solver: ``"kvaerno5"`` (default), ``"kvaerno4"`` or ``"kvaerno3"``.
        rtol, atol: tolerances of the PID step-size controller.
        max_steps: step limit of the diffrax solve (a ``ValueError`` when reached).

    Example:
        >>> import numpy as np, efn_jax as ej
        >>> model = ej.Model(tau=1e-2, zeta=0.11, n_modes=2, n_pressure_modes=4)
        >>> ej.response(model, ej.Step(1.0), np.linspace(0, 0.1, 2), method=ej.PDE(n_grid=20)).method
        'pde'
    """

    n_grid: int = eqx.field(static=True, default=200)
    solver: str = eqx.field(static=True, default="kvaerno5")
    rtol: float = eqx.field(static=True, default=1e-8, converter=static_float)
    atol: float = eqx.field(static=True, default=1e-10, converter=static_float)
    max_steps: int = eqx.field(static=True, default=200_000)

    name: ClassVar[str] = "pde"
    supports: ClassVar[Supports] = Supports(jit=False, vmap=True, grad=True, jvp=False)

    def __check_init__(self) -> None:
        check_tolerances(self.solver, IMPLICIT, self.rtol, self.atol)
        check_steps(self.max_steps)
        n_grid = self.n_grid
        if (
            not isinstance(n_grid, int | np.integer)
            or isinstance(n_grid, bool)
            or not 2 <= n_grid <= 20_000
        ):
            raise ValueError(f"n_grid must be an integer in [2, 20000], got {n_grid!r}")

    def solve(
        self, model: AnyModel, inlet: Inlet, T: Times, X: jax.Array, fields: Fields
    ) -> Response:
        from ._integrate import call, pde_solve

        rtol, atol = jnp.asarray(self.rtol), jnp.asarray(self.atol)
        args = (model_of(model), inlet, T, X, int(self.n_grid), self.solver, rtol, atol)
        response: Response = call(pde_solve, "pde", *args, self.max_steps)
        return response

    def cost(
        self, model: AnyModel, inlet: Inlet, T: ArrayLike, X: ArrayLike | None, fields: Fields | int
    ) -> Cost | None:
        """The coupled implicit solve (Kvaerno5, order 5 at rtol 1e-8) follows the beam's
        ringing: ``~5 T ω_N`` steps, each a Jacobian and a dense factorisation of the
        ``S = 2N + n_grid + 1`` system, ``2.5 S³`` flops (N = 8, n_grid = 200, T = 20: ~12 min;
        issue 12 saw no result in 150 s)."""
        base, end = model_of(model), end_time(T)
        if end is None:
            return None
        N, n_grid = int(base.n_modes), int(self.n_grid)
        S = 2.0 * N + n_grid + 1.0
        omega = highest_frequency(base)
        steps = 5.0 * end * omega + 50.0
        return Cost(
            f"method='pde' with N={N}, n_grid={n_grid} up to T = {end:.4g} (about {steps:.3g} "
            f"implicit steps, each factorising a dense {int(S)}² system; the beam rings at "
            f"ω_N = {omega:.4g})",
            flops=steps * (2.5 * S**3 + 30.0 * S**2),
            steps=steps,
            knob="use method='closed' or 'lti', fewer beam modes N, a smaller n_grid or a "
            "shorter horizon",
        )
