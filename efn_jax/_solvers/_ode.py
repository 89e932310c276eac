"""Time responses by numerical integration with diffrax: ``ode`` (modal ODEs) and ``pde``.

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
uniform grid in ``X_f``), coupled to the beam modes; see :func:`pde_response`.
"""

from __future__ import annotations

import diffrax
import equinox as eqx
import jax.numpy as jnp
import numpy as np

from .._core._inlets import Samples
from .._core._layouts import double_integral_from_nodes
from .._core._solution import Response, inlet_values
from .._core._system import DiagonalSystem, assemble_outputs
from .._core._validate import check_range, runtime_message

__all__ = ["ode_response", "pde_response"]

_EXPLICIT = {"tsit5": diffrax.Tsit5, "dopri5": diffrax.Dopri5, "dopri8": diffrax.Dopri8}
_IMPLICIT = {
    "kvaerno3": diffrax.Kvaerno3,
    "kvaerno4": diffrax.Kvaerno4,
    "kvaerno5": diffrax.Kvaerno5,
}
SOLVERS = tuple(_EXPLICIT) + tuple(_IMPLICIT)

# Rough steps per unit time an explicit Runge–Kutta solver needs for a rate/frequency w:
# stability radius ~3 on the imaginary/real axis → w/3 steps per unit time at least.
_STABILITY = 3.0
# A pressure mode is slaved to the inlet when λ_m > _SLAVED · max(ω_N, 1/T_end).
_SLAVED = 1e8


def _check_options(solver, rtol, atol, max_steps, valid=SOLVERS):
    if solver not in valid:
        raise ValueError(f"solver must be one of {valid}, got {solver!r}")
    check_range("rtol", rtol, 0.0, 1.0, closed_low=False)
    check_range("atol", atol, 0.0, np.inf, closed_low=False, closed_high=False)
    if not isinstance(max_steps, (int, np.integer)) or isinstance(max_steps, bool) or max_steps < 1:
        raise ValueError(f"max_steps must be a positive integer, got {max_steps!r}")


def _max_steps_message(what, max_steps):
    return (
        f"method={what!r}: the solver reached max_steps={max_steps} before the end of the "
        "horizon; increase the `max_steps` option, shorten the horizon T, loosen rtol/atol or "
        "use fewer modes (method='closed' or 'lti' have no step limit)"
    )


def _jump_times(inlet, dtype):
    """Times where the inlet jumps or kinks (excluding T = 0, the start)."""
    if isinstance(inlet, Samples):
        return jnp.asarray(inlet.times, dtype)
    return jnp.asarray(np.asarray(inlet.breakpoints(), float), dtype)


def _controller(rtol, atol, jumps, implicit):
    # Implicit solvers on stiff problems: the PI coefficients recommended by diffrax.
    pid = (
        diffrax.PIDController(rtol=rtol, atol=atol, pcoeff=0.3, icoeff=0.4)
        if implicit
        else diffrax.PIDController(rtol=rtol, atol=atol)
    )
    if jumps.shape[0] == 0:
        return pid
    return diffrax.ClipStepSizeController(pid, jump_ts=jumps)


def _solve(field, solver, y0, T, rtol, atol, jumps, max_steps, implicit):
    t1 = jnp.maximum(T[-1], jnp.asarray(1e-12, T.dtype))
    sol = diffrax.diffeqsolve(
        diffrax.ODETerm(field),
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
    return sol.ys, sol.result, sol.stats["num_steps"]


def _raise_on(result, outputs, what, max_steps):
    outputs = eqx.error_if(
        outputs,
        result == diffrax.RESULTS.max_steps_reached,
        runtime_message(_max_steps_message(what, max_steps)),
    )
    return eqx.error_if(
        outputs,
        result != diffrax.RESULTS.successful,
        runtime_message(
            f"method={what!r}: the diffrax solve failed (not max_steps); try other rtol/atol/solver"
        ),
    )


def _call(fn, what, *args):
    """Run a jitted solve, turning diffrax's step limit into a ValueError."""
    try:
        return fn(*args)
    except eqx.EquinoxRuntimeError as error:
        if "max_steps" in str(error):
            raise ValueError(_max_steps_message(what, args[-1])) from None
        raise


# ---------------------------------------------------------------------------------------------
# ode


def ode_response(
    model,
    inlet,
    T,
    X,
    *,
    solver: str = "dopri8",
    rtol: float = 1e-8,
    atol: float = 1e-10,
    max_steps: int = 200_000,
    return_stats: bool = False,
) -> Response:
    """Response by diffrax integration of the modal ODEs (module docstring).

    Args:
        model, inlet, T, X: as for :func:`efn_jax.response` (T, X already checked).
        solver: ``"dopri8"`` (default), ``"tsit5"``, ``"dopri5"`` — split formulation: explicit
            beam solve on the eliminated non-stiff oscillator plus an L-stable Kvaerno5 solve of
            the pressure modes; ``"kvaerno3"``, ``"kvaerno4"``, ``"kvaerno5"`` — the coupled
            system by one implicit solve (orders of magnitude slower; an independent check for
            short horizons / few modes). Default ``dopri8``: ~4× fewer steps than ``tsit5`` at
            equal accuracy (table in the module docstring).
        rtol, atol: tolerances of the PID step-size controller (states are O(|K| P̄)).
        max_steps: step limit of each diffrax solve. A horizon that needs more steps raises
            ``ValueError`` (checked up front from ``T·ω_N`` for the explicit solvers, and after
            the solve otherwise).
        return_stats: also return ``{"num_steps": ...}`` (for benchmarking).
    """
    _check_options(solver, rtol, atol, max_steps)
    end = float(np.asarray(T)[-1])
    omega_max = float(model.beam.frequencies(model.n_modes)[-1])  # numpy: concrete under jit
    if solver in _EXPLICIT:
        estimate = end * omega_max / _STABILITY
        if estimate > max_steps:
            raise ValueError(
                f"method='ode': the horizon T = {end:g} needs at least ~{estimate:.3g} explicit "
                f"steps (beam frequency ω_N = {omega_max:.4g}, N = {model.n_modes}), more "
                f"than max_steps={max_steps}; increase the `max_steps` option, shorten T, "
                "use fewer beam modes or method='closed'/'lti'"
            )
    out = _call(
        _ode, "ode", model, inlet, T, X, solver, jnp.asarray(rtol), jnp.asarray(atol), max_steps
    )
    response, steps = out
    if return_stats:
        return response, {"num_steps": steps}  # type: ignore[return-value]  # (response, stats)
    return response


@eqx.filter_jit
def _ode(model, inlet, T, X, solver, rtol, atol, max_steps):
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
    slaved = lam > _SLAVED * jnp.maximum(jnp.sqrt(omega2[-1]), 1.0 / horizon)

    def pressure_field(t, b, args):
        return jnp.where(slaved, 0.0, -lam * (b - c * inlet(t)))

    if solver in _IMPLICIT:

        def field(t, y, args):
            a, w, b = y[:N], y[N : 2 * N], y[2 * N :]
            u = inlet(t)
            q = K * (h * u + j @ jnp.where(slaved, c * u, b))
            return jnp.concatenate(
                [w, -2.0 * zeta * w - omega2 * (a + q), pressure_field(t, b, args)]
            )

        y0 = jnp.concatenate([a0, jnp.zeros_like(a0), b0])
        ys, result, steps = _solve(
            field, _IMPLICIT[solver](), y0, T, rtol, atol, jumps, max_steps, implicit=True
        )
        a, b = ys[:, :N], ys[:, 2 * N :]
        b = jnp.where(slaved[None, :], c[None, :] * inlet_values(inlet, T)[:, None], b)
    else:
        # Eliminated beam (DiagonalSystem): r = a − V b, s = a' + V Λ b.
        r_in, s_in = system.r_in, system.s_in

        def beam_field(t, y, args):
            r, s = y[:N], y[N:]
            u = inlet(t)
            return jnp.concatenate([s + r_in * u, -omega2 * r - 2.0 * zeta * s + s_in * u])

        y0 = jnp.concatenate([a0 - v @ b0, v @ (lam * b0)])
        rs, result_beam, steps_beam = _solve(
            beam_field, _EXPLICIT[solver](), y0, T, rtol, atol, jumps, max_steps, implicit=False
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
    outputs = _raise_on(result, outputs, "ode", max_steps)
    return Response(T, X, *outputs, method="ode"), steps


# ---------------------------------------------------------------------------------------------
# pde


def pde_response(
    model,
    inlet,
    T,
    X,
    *,
    n_grid: int = 200,
    solver: str = "kvaerno5",
    rtol: float = 1e-8,
    atol: float = 1e-10,
    max_steps: int = 200_000,
) -> Response:
    """Response with the pressure PDE (13) solved by the method of lines.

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
    implicit diffrax solver (``"kvaerno3/4/5"``).
    """
    _check_options(solver, rtol, atol, max_steps, valid=tuple(_IMPLICIT))
    if (
        not isinstance(n_grid, (int, np.integer))
        or isinstance(n_grid, bool)
        or not 2 <= n_grid <= 20_000
    ):
        raise ValueError(f"n_grid must be an integer in [2, 20000], got {n_grid!r}")
    return _call(
        _pde,
        "pde",
        model,
        inlet,
        T,
        X,
        int(n_grid),
        solver,
        jnp.asarray(rtol),
        jnp.asarray(atol),
        max_steps,
    )


def _interpolation_matrix(xf, n):
    """Rows of linear interpolation from the grid ``i/n`` (i = 0..n) to points ``xf``."""
    position = jnp.clip(xf, 0.0, 1.0) * n
    index = jnp.clip(jnp.floor(position), 0, n - 1).astype(jnp.int32)
    frac = position - index
    eye = jnp.eye(n + 1, dtype=xf.dtype)
    return (1.0 - frac)[..., None] * eye[index] + frac[..., None] * eye[index + 1]


@eqx.filter_jit
def _pde(model, inlet, T, X, n, solver, rtol, atol, max_steps):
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

    def field(t, y, args):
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
        field, _IMPLICIT[solver](), y0, T, rtol, atol, jumps, max_steps, implicit=True
    )
    u = inlet_values(inlet, T)
    a = ys[:, :N]
    full = jnp.concatenate([u[:, None], ys[:, 2 * N :]], axis=1)  # (n_T, n+1)
    q = full @ Qmat.T
    elastic = (a + q) @ psi.T
    quasi_static = full @ Dp.T
    pressure = full @ Pmat.T
    outputs = (elastic + quasi_static, elastic, quasi_static, pressure)
    outputs = _raise_on(result, outputs, "pde", max_steps)
    return Response(T, X, *outputs, method="pde")
