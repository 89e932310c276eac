"""The diffrax integrations behind ``ode`` (modal ODEs) and ``pde`` (method of lines).

The solvers' options, checks and costs are :class:`efn_jax.ODE` (:mod:`efn_jax._solvers._ode`)
and :class:`efn_jax.PDE` (:mod:`efn_jax._solvers._pde`), which import this module (and diffrax)
on first use: a closed form needs neither.

``ode`` — the modal system of :mod:`efn_jax._model` with any inlet:

    b_m' = −λ_m (b_m − c_m u),   a_n'' + 2ζ a_n' + ω_n² a_n = −ω_n² K (h_n u + Σ_m j_nm b_m),

``u = P_in(T)``, from rest in the steady state of ``inlet.initial_level``. The pressure block is
stiff (``λ_m = β_m²/τ`` reaches ~4e13 for τ = 1e-8, M = 200) while the beam block is an
undamped-ish oscillator ringing at ``ω_N`` for the whole horizon (its decay rate is ζ for every
mode), so the two want opposite solvers. Two formulations are offered (``solver=``):

* explicit names (``"dopri8"``, ``"tsit5"``, ``"dopri5"``) — *split* (default ``"dopri8"``): the
  pressure coordinates are eliminated from the beam by ``r_n = a_n − Σ_m v_nm b_m`` (the
  change of variables of :class:`efn_jax._system.DiagonalSystem`), which leaves the non-stiff
  oscillator ``r' = s + r_in u``, ``s' = −ω² r − 2ζ s + s_in u`` driven by the inlet only; it is
  integrated by the explicit solver. ``b`` (independent of the beam) is integrated on its own by
  ``Kvaerno5`` (L-stable; its steps follow the inlet, not the beam's ringing, so only a few
  hundred cheap M×M implicit steps are taken). Then ``a = r + V b``.
* implicit names (``"kvaerno3"``, ``"kvaerno4"``, ``"kvaerno5"``) — *coupled*: the full state
  ``(a, a', b)`` by one implicit solve. Correct at any stiffness, but every step of the beam's
  ringing pays a dense (2N+M)² factorisation.

Measured (2 CPU cores shared with other jobs, so wall times are noisy; float64, ζ = 0.11,
N = 10, M = 200, unit step, 201 outputs, rtol = 1e-8, atol = 1e-10; error = max |ΔD| vs
``closed`` over the steady tip 1/2; times of a second, compiled call):

| τ | split tsit5: steps, err, time | split dopri8: steps, err, time |
| --- | --- | --- |
| 1e-4 (T ≤ 20) | 129 641 + 223, 6.5e-9, 10 s | 28 474 + 223, 3.3e-9, 1.8 s |
| 1e-2 (T ≤ 20) | 94 448 + 217, 8.4e-9, 21 s | 24 452 + 217, 3.3e-9, 1.9 s |
| 1 (T ≤ 20) | 107 068 + 210, 2.7e-7, 43 s | 26 095 + 210, 2.7e-7, 7.8 s |
| 100 (T ≤ 20) | 86 560 + 163, 1.1e-7, 11 s | 23 521 + 163, 1.1e-7, 3.8 s |

(steps = beam solve + pressure solve). The coupled ``kvaerno5`` solve of the same problem did
not finish T ∈ [0, 2] (a tenth of the horizon) in 13 minutes: each of its many steps (the beam
rings at ω_N ≈ 890 for the whole horizon) factorises a dense 220×220 Jacobian. Hence the
split formulation with ``"dopri8"`` as the default: ~4× fewer steps than Tsit5 for the same
accuracy, and insensitive to τ (an explicit solver on the coupled system would need steps
~3/λ_M, i.e. ~1e8 steps for τ = 1e-2).

Inlet jumps (a step at ``T = 0`` is the start of the integration; a late first sample and the
kinks of ``Samples``) are passed to ``diffrax.ClipStepSizeController(jump_ts=...)``.

``pde`` — the pressure PDE (13) by the method of lines (second-order finite differences on a
uniform grid in ``X_f``), coupled to the beam modes; see :class:`efn_jax.PDE`.
"""

from __future__ import annotations

from collections.abc import Callable
from typing import Any, TypeVar

import diffrax
import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import DTypeLike

from .._core._inlets import Inlet, Samples
from .._core._layouts import double_integral_from_nodes
from .._core._model import Model
from .._core._solution import Response, inlet_values
from .._core._system import DiagonalSystem, assemble_outputs
from .._core._validate import runtime_message

__all__ = ["EXPLICIT", "IMPLICIT", "call", "ode_solve", "pde_solve"]

R = TypeVar("R")
#: A vector field ``f(t, y, args)`` for diffrax.
Field = Callable[[jax.Array, jax.Array, object], jax.Array]
#: ``(D, D_e, D_p, P)`` at the output points, each ``(n_T, P)``.
Outputs = tuple[jax.Array, jax.Array, jax.Array, jax.Array]

#: The diffrax solvers by name: explicit ones integrate the split beam, implicit ones the
#: coupled system (the names are efn_jax._solvers._ode.EXPLICIT and IMPLICIT).
EXPLICIT = {"tsit5": diffrax.Tsit5, "dopri5": diffrax.Dopri5, "dopri8": diffrax.Dopri8}
IMPLICIT = {
    "kvaerno3": diffrax.Kvaerno3,
    "kvaerno4": diffrax.Kvaerno4,
    "kvaerno5": diffrax.Kvaerno5,
}


def _max_steps_message(what: str, max_steps: int) -> str:
    return (
        f"method={what!r}: the solver reached max_steps={max_steps} before the end of the "
        "horizon; increase the `max_steps` option, shorten the horizon T, loosen rtol/atol or "
        "use fewer modes (method='closed' or 'lti' have no step limit)"
    )


def _jump_times(inlet: Inlet, dtype: DTypeLike) -> jax.Array:
    """Times where the inlet jumps or kinks (excluding T = 0, the start)."""
    if isinstance(inlet, Samples):
        return jnp.asarray(inlet.times, dtype)
    return jnp.asarray(np.asarray(inlet.breakpoints(), float), dtype)


def _controller(
    rtol: jax.Array, atol: jax.Array, jumps: jax.Array, implicit: bool
) -> diffrax.AbstractStepSizeController[Any, Any]:
    # Implicit solvers on stiff problems: the PI coefficients recommended by diffrax.
    pid = (
        diffrax.PIDController(rtol=rtol, atol=atol, pcoeff=0.3, icoeff=0.4)
        if implicit
        else diffrax.PIDController(rtol=rtol, atol=atol)
    )
    if jumps.shape[0] == 0:
        return pid
    clipped: diffrax.AbstractStepSizeController[Any, Any] = diffrax.ClipStepSizeController(
        pid, jump_ts=jumps
    )
    return clipped


def _solve(
    field: Field,
    solver: diffrax.AbstractSolver[Any],
    y0: jax.Array,
    T: jax.Array,
    rtol: jax.Array,
    atol: jax.Array,
    jumps: jax.Array,
    max_steps: int,
    implicit: bool,
) -> tuple[jax.Array, diffrax.RESULTS, jax.Array]:
    t1 = jnp.maximum(T[-1], jnp.asarray(1e-12, T.dtype))
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(field),  # type: ignore[arg-type]  # diffrax types t as RealScalarLike
        solver,
        t0=jnp.zeros((), T.dtype),
        t1=t1,
        dt0=None,
        y0=y0,
        saveat=diffrax.SaveAt(ts=T),
        stepsize_controller=_controller(rtol, atol, jumps, implicit),
        max_steps=max_steps,
        throw=False,
    )
    ys: jax.Array = sol.ys
    return ys, sol.result, sol.stats["num_steps"]


def _raise_on(result: diffrax.RESULTS, outputs: Outputs, what: str, max_steps: int) -> Outputs:
    outputs = eqx.error_if(
        outputs,
        result == diffrax.RESULTS.max_steps_reached,
        runtime_message(_max_steps_message(what, max_steps)),
    )
    checked: Outputs = eqx.error_if(
        outputs,
        result != diffrax.RESULTS.successful,
        runtime_message(
            f"method={what!r}: the diffrax solve failed (not max_steps); try other rtol/atol/solver"
        ),
    )
    return checked


def call(fn: Callable[..., R], what: str, *args: Any) -> R:
    """Run a jitted solve (its last argument ``max_steps``), turning diffrax's step limit into
    a ValueError."""
    try:
        return fn(*args)
    except eqx.EquinoxRuntimeError as error:
        if "max_steps" in str(error):
            raise ValueError(_max_steps_message(what, args[-1])) from None
        raise


# ---------------------------------------------------------------------------------------------
# ode


@eqx.filter_jit
def ode_solve(
    model: Model,
    inlet: Inlet,
    T: jax.Array,
    X: jax.Array,
    solver: str,
    rtol: jax.Array,
    atol: jax.Array,
    slaved_ratio: float,
    max_steps: int,
) -> tuple[Response, jax.Array | tuple[jax.Array, jax.Array]]:
    """The ode response and its step counts (:class:`efn_jax.ODE`; the module docstring)."""
    dtype = T.dtype
    system = DiagonalSystem.from_model(model)
    K, zeta = system.gain, system.zeta
    omega2 = system.omega**2
    lam, c, h, j, v = system.lam, system.c, system.h, system.j, system.v
    level = jnp.asarray(inlet.initial_level, dtype)
    a0 = -K * system.g * level
    b0 = c * level
    jumps = _jump_times(inlet, dtype)
    rtol, atol = rtol.astype(dtype), atol.astype(dtype)
    N = omega2.shape[0]

    # Pressure modes far faster than anything the beam or the horizon resolves are slaved to
    # the inlet, b_m = c_m u: their initial layer (length 1/λ_m) imparts an impulse
    # ~ω_N K j_nm c_m/λ_m < 1e-8 K |j c| to the beam, and integrating them only forces the
    # implicit solver through layers of length down to τ/β_M² (4e-14 for τ = 1e-8).
    horizon = jnp.maximum(T[-1], 1e-30)
    slaved = lam > slaved_ratio * jnp.maximum(jnp.sqrt(omega2[-1]), 1.0 / horizon)

    def pressure_field(t: jax.Array, b: jax.Array, args: object) -> jax.Array:
        return jnp.where(slaved, 0.0, -lam * (b - c * inlet(t)))

    steps: jax.Array | tuple[jax.Array, jax.Array]
    if solver in IMPLICIT:

        def field(t: jax.Array, y: jax.Array, args: object) -> jax.Array:
            a, w, b = y[:N], y[N : 2 * N], y[2 * N :]
            u = inlet(t)
            q = K * (h * u + j @ jnp.where(slaved, c * u, b))
            return jnp.concatenate(
                [w, -2.0 * zeta * w - omega2 * (a + q), pressure_field(t, b, args)]
            )

        y0 = jnp.concatenate([a0, jnp.zeros_like(a0), b0])
        ys, result, steps = _solve(
            field, IMPLICIT[solver](), y0, T, rtol, atol, jumps, max_steps, implicit=True
        )
        a, b = ys[:, :N], ys[:, 2 * N :]
        b = jnp.where(slaved[None, :], c[None, :] * inlet_values(inlet, T)[:, None], b)
    else:
        # Eliminated beam (DiagonalSystem): r = a − V b, s = a' + V Λ b.
        r_in, s_in = system.r_in, system.s_in

        def beam_field(t: jax.Array, y: jax.Array, args: object) -> jax.Array:
            r, s = y[:N], y[N:]
            u = inlet(t)
            return jnp.concatenate([s + r_in * u, -omega2 * r - 2.0 * zeta * s + s_in * u])

        y0 = jnp.concatenate([a0 - v @ b0, v @ (lam * b0)])
        rs, result_beam, steps_beam = _solve(
            beam_field, EXPLICIT[solver](), y0, T, rtol, atol, jumps, max_steps, implicit=False
        )
        b, result_p, steps_p = _solve(
            pressure_field, diffrax.Kvaerno5(), b0, T, rtol, atol, jumps, max_steps, implicit=True
        )
        result = diffrax.RESULTS.where(
            result_beam == diffrax.RESULTS.successful, result_p, result_beam
        )
        steps = (steps_beam, steps_p)
        u_out = inlet_values(inlet, T)
        b = jnp.where(slaved[None, :], c[None, :] * u_out[:, None], b)
        a = rs[:, :N] + b @ v.T
    u = inlet_values(inlet, T)
    outputs = assemble_outputs(system, model.output_operators(X), a, b, u)
    D, D_e, D_p, P = _raise_on(result, outputs, "ode", max_steps)
    return Response(T, X, D, D_e, D_p, P, method="ode"), steps


# ---------------------------------------------------------------------------------------------
# pde


def _interpolation_matrix(xf: jax.Array, n: int) -> jax.Array:
    """Rows of linear interpolation from the grid ``i/n`` (i = 0..n) to points ``xf``."""
    position = jnp.clip(xf, 0.0, 1.0) * n
    index = jnp.clip(jnp.floor(position), 0, n - 1).astype(jnp.int32)
    frac = position - index
    eye = jnp.eye(n + 1, dtype=xf.dtype)
    return (1.0 - frac)[..., None] * eye[index] + frac[..., None] * eye[index + 1]


@eqx.filter_jit
def pde_solve(
    model: Model,
    inlet: Inlet,
    T: jax.Array,
    X: jax.Array,
    n: int,
    solver: str,
    rtol: jax.Array,
    atol: jax.Array,
    max_steps: int,
) -> Response:
    """The pde response (:class:`efn_jax.PDE`)."""
    dtype = T.dtype
    rule = model.rule()
    basis = model.basis
    K, zeta, tau = model.gain, model.zeta, model.tau
    alpha = basis.eigenvalues(dtype)
    omega2 = alpha**4
    N = alpha.shape[0]
    phi = model.layout(rule.nodes)  # (Kp, Q)
    xf_nodes = model._nodes_channel_coordinate(rule)  # (Kp, Q)
    W = _interpolation_matrix(xf_nodes, n)  # (Kp, Q, n+1)
    kernel = basis.static_projection(rule.nodes, dtype)  # Θ_n'/ω_n², (Kp, Q, N)
    weighted = (rule.weights * phi)[..., None] * kernel
    Qmat = K * jnp.einsum("kqn,kqg->ng", weighted, W)  # (N, n+1): q = Qmat @ [u, P]
    Dp = -K * double_integral_from_nodes(rule, phi[..., None] * W, X)  # (P, n+1)
    Pmat = _interpolation_matrix(model.channel_coordinate(X, rule), n)  # (P, n+1)
    psi = basis.shape(X)  # (P, N)
    rate = 1.0 / (tau * (1.0 / n) ** 2)
    jumps = _jump_times(inlet, dtype)
    rtol, atol = rtol.astype(dtype), atol.astype(dtype)

    def field(t: jax.Array, y: jax.Array, args: object) -> jax.Array:
        a, w, p = y[:N], y[N : 2 * N], y[2 * N :]
        u = inlet(t)
        full = jnp.concatenate([u[None], p])
        q = Qmat @ full
        left = full[:-1]
        right = jnp.concatenate([p[1:], p[-2:-1]])  # ghost point P_{n+1} = P_{n−1}
        dp = rate * (left - 2.0 * p + right)
        return jnp.concatenate([w, -2.0 * zeta * w - omega2 * (a + q), dp])

    level = jnp.asarray(inlet.initial_level, dtype)
    p0 = jnp.full((n,), level, dtype)
    a0 = -Qmat @ jnp.full((n + 1,), level, dtype)
    y0 = jnp.concatenate([a0, jnp.zeros_like(a0), p0])
    ys, result, _ = _solve(
        field, IMPLICIT[solver](), y0, T, rtol, atol, jumps, max_steps, implicit=True
    )
    u = inlet_values(inlet, T)
    a = ys[:, :N]
    full = jnp.concatenate([u[:, None], ys[:, 2 * N :]], axis=1)  # (n_T, n+1)
    q = full @ Qmat.T
    elastic = (a + q) @ psi.T
    quasi_static = full @ Dp.T
    pressure = full @ Pmat.T
    outputs = (elastic + quasi_static, elastic, quasi_static, pressure)
    D, D_e, D_p, P = _raise_on(result, outputs, "pde", max_steps)
    return Response(T, X, D, D_e, D_p, P, method="pde")
