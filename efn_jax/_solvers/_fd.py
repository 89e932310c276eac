"""The paper's appendix finite-difference scheme (eqs. 34–37), corrected.

Beam, in the total deflection ``D`` (paper (34); its ``C = √(c²L⁴/ρAEI) = cL²/√(ρA EI)`` is
exactly ``2ζ`` with ``ζ = c/(2ΩρA)``, ``Ω = √(EI/ρAL⁴)``)::

    ∂⁴D/∂X⁴ + 2ζ ∂D/∂T + ∂²D/∂T² = F_XX = −K ∂²/∂X² [Φ P].

It is solved in the equivalent *moment form* ``D̈ + 2ζḊ = −∂²M/∂X²`` with
``M = D'' + KΦP = D_e''`` (because ``D_p'' = −KΦP``). In the interior this is the printed
scheme (35) with the five-point stencil ``D_{i+2} − 4D_{i+1} + 6D_i − 4D_{i−1} + D_{i−2}`` (the
printed ``D_{i+1} − 4D_{i+1} + …`` is a typo) and ``F_XX = −K δ²(Φ̄P)_i``, the second difference
of node values — the consistent weak form, which also holds when Φ jumps (Segments: F_XX then
has delta functions). ``Φ̄_i`` is Φ averaged against the hat function of node i (exact for
piecewise-constant layouts, ``Φ_i + O(ΔX²)`` for smooth ones).

Boundary conditions (the paper gives none for D):

* clamped end: ``D(0) = D'(0) = 0`` — ghost ``D_{−1} = D_1``;
* free end: the *elastic* part obeys (5b), ``D_e''(1) = D_e'''(1) = 0``, but ``D_p = −K I₂[ΦP]``
  does not, so ``D''(1) = −K Φ(1) P(1, T)`` and ``D'''(1) = −K (ΦP)'(1, T)``; in moment form
  ``M(1) = 0`` and ``M'(1) = 0`` — ghosts ``D_{N+1} = 2D_N − D_{N−1} − ΔX² K Φ_N P_N`` and
  ``M_{N+1} = M_{N−1}`` (central, second order).

``boundary="homogeneous"`` applies (5b) to D instead (``D''(1) = D'''(1) = 0``); it is kept only
to document the error: its steady state is ``−K I₂[Φ − Φ(1)]``, identically zero for a uniform
layout instead of ``−K X²/2``.

Time stepping: explicit central differences (35), ``(1 + ζΔT) D^{n+1} = 2D^n − (1 − ζΔT)
D^{n−1} − ΔT² δ²M^n``. Von Neumann (and the eigenvalues of the discrete operator with these
boundary rows, whose largest is below ``16/ΔX⁴``) give stability for ``Δ = ΔT/ΔX² ≤ 1/2``,
independent of ζ; ``ΔT = courant·ΔX²`` (default ``courant = 0.5``). With ``ΔT ∝ ΔX²`` the scheme is
``O(ΔX²)`` overall.

Pressure (13)/(18) in the channel coordinate ``X_f``, beam time: ``∂P/∂T = (1/τ) ∂²P/∂X_f²`` —
the ``k`` of (37) is ``1/τ`` (with ``Δ = ΔT/ΔX_f²`` the paper's Δ reused), so ``kΔ =
ΔT/(τΔX_f²)``. Implicit, "one-sided" backward Euler (36): ``(I + kΔ L) P^{n+1} = P^n +
kΔ e_1 P_in^{n+1}``. The last row of (37) as printed (``2kΔ + 1`` with one ``−kΔ``) is a
Dirichlet ``P = 0`` ghost beyond the end, not the sealed end (18b); the Neumann row (ghost
``P_{n+1} = P_{n−1}``) is ``−2kΔ, 1 + 2kΔ``, used here. (The sign of N in (36) is also such that
``P^n − N`` adds ``+kΔ P_in``.) Backward Euler is first order in time, but ``ΔT ∝ ΔX²`` makes
it ``O(ΔX²)`` like the beam, and it is L-stable: for small τ (down to 1e-8 and below) the stiff
pressure modes are damped in one step and the pressure is correctly quasi-uniform.
``pressure_scheme="crank-nicolson"`` is second order in time but only A-stable: when
``ΔT ≫ τΔX_f²`` its stiff modes ring (amplification → −1), so it is accurate only for large τ.

Outputs: ``D`` at X by cubic interpolation of the grid; ``D_p = −K I₂[Φ̄P]`` from the FD pressure
by the discrete double sum ``δ²D_p = −KΦ̄_iP_i`` (the same discretisation as the beam, so
``D_e = D − D_p`` vanishes exactly in the discrete steady state); ``P`` at X by linear
interpolation in ``X_f``. Output times between steps are interpolated linearly.

The time loop is a ``lax.scan`` over output times with a ``fori_loop`` of steps inside. With a
dynamic trip count JAX differentiates it in forward mode only (and storing millions of steps
for reverse mode would not be sensible anyway), so :func:`_run` has a custom JVP that forms
the Jacobian in the model's and inlet's parameters by forward mode and returns a tangent
linear in the input tangent: ``jax.jvp``, ``jax.grad`` and ``jax.jacrev`` all work, at
``1 + n_params`` forward runs (T is concrete and not differentiated).

float32: the explicit update ``D^{n+1} = 2D^n − D^{n−1} − ΔT² δ⁴D`` accumulates rounding at
every step, amplified by the grid (max |tip error| / steady tip against float64, τ = 1e-2,
unit step: 8.2e-4 at n_grid = 16, T = 2 (1 024 steps); 0.10 at n_grid = 32, T = 5 (10 240);
0.79 at n_grid = 64, T = 20 (164 000; issue 12 saw 24 %)). ``FD.solve`` estimates it as
``ε₃₂·n_steps·n_grid²/12`` (2.6e-3, 0.10, 6.7 at those points: at or above every measurement)
and refuses float32 above ``FLOAT32_LIMIT`` = 1 %, naming float64 and the other methods.
"""

from __future__ import annotations

from typing import Any, ClassVar

import equinox as eqx
import jax
import jax.flatten_util
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike, DTypeLike

from .._core._inlets import Inlet
from .._core._layouts import Layout
from .._core._model import Model
from .._core._modes import BeamTheory, EulerBernoulli
from .._core._solution import Response, inlet_values
from ._costs import AnyModel, Cost, Fields, Times, end_time, model_of
from ._solver import Solver, Supports

__all__ = ["FD"]

BOUNDARIES = ("corrected", "homogeneous")
PRESSURE_SCHEMES = ("euler", "crank-nicolson")
DEFAULT_MAX_STEPS = 10_000_000
#: float32 rounding of the explicit scheme, estimated as ε·n_steps·n_grid²/FLOAT32_GROWTH of
#: the deflection (module docstring; fitted to the measured errors), is refused above
#: FLOAT32_LIMIT.
FLOAT32_GROWTH = 12.0
FLOAT32_LIMIT = 1e-2
DENSE_PRESSURE_MAX = 96
UNROLL = 8


def _check_int(name: str, value: object, minimum: int) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer) or value < minimum:
        raise ValueError(f"fd option {name} must be an integer >= {minimum}, got {value!r}")
    return int(value)


def _hat_average(layout: Layout, n_grid: int, dtype: DTypeLike, order: int = 8) -> jax.Array:
    """``Φ̄_i = ∫ hat_i Φ / ∫ hat_i`` on the beam grid, split at the layout's breakpoints."""
    nodes = np.linspace(0.0, 1.0, n_grid + 1)
    points = np.unique(np.concatenate([nodes, np.asarray(layout.breakpoints(), float)]))
    a, b = points[:-1], points[1:]
    xg, wg = np.polynomial.legendre.leggauss(order)
    x = 0.5 * (a + b)[:, None] + 0.5 * (b - a)[:, None] * xg[None, :]
    w = 0.5 * (b - a)[:, None] * wg[None, :]
    cell = np.minimum(np.floor(0.5 * (a + b) * n_grid).astype(int), n_grid - 1)
    cell = np.broadcast_to(cell[:, None], x.shape).ravel()
    t = (x.ravel() * n_grid - cell).clip(0.0, 1.0)
    phi = layout(jnp.asarray(x.ravel(), dtype))
    weights, local = jnp.asarray(w.ravel(), dtype), jnp.asarray(t, dtype)
    integral = jnp.zeros(n_grid + 1, phi.dtype)
    integral = (
        integral.at[cell].add(weights * phi * (1.0 - local)).at[cell + 1].add(weights * phi * local)
    )
    support = np.full(n_grid + 1, 1.0 / n_grid)
    support[[0, -1]] *= 0.5
    return integral / jnp.asarray(support, dtype)


def _double_sum(f: jax.Array, h: float) -> jax.Array:
    """Discrete ``I₂``: ``u`` with ``δ²u_i = f_i`` (i < N), ``u_0 = 0``, ``u_{−1} = u_1``."""
    slopes = h * (jnp.cumsum(f[:-1]) - 0.5 * f[0])
    return jnp.concatenate([jnp.zeros(1, f.dtype), h * jnp.cumsum(slopes)])


def _cubic_weights(X: ArrayLike, n_grid: int) -> tuple[np.ndarray, np.ndarray]:
    """Indices ``(P, 4)`` and 4-point Lagrange weights for node values on the uniform grid."""
    s = np.asarray(X, float) * n_grid
    first = np.clip(np.floor(s).astype(int) - 1, 0, n_grid - 3)
    idx = first[:, None] + np.arange(4)[None, :]
    w = np.ones(idx.shape)
    for j in range(4):
        for k in range(4):
            if j != k:
                w[:, j] *= (s - idx[:, k]) / (idx[:, j] - idx[:, k])
    return idx, w


#: The state of the time loop: ``(D^{n−1}, D^n, P^{n−1}, P^n, n)``.
State = tuple[jax.Array, jax.Array, jax.Array, jax.Array, jax.Array]


class _Config(eqx.Module):
    n_grid: int = eqx.field(static=True)
    n_pressure: int = eqx.field(static=True)
    boundary: str = eqx.field(static=True)
    scheme: str = eqx.field(static=True)


class FD(Solver):
    """The paper's appendix finite differences, stencil and boundary conditions corrected.

    Explicit in the beam (35), implicit in the pressure (36), on uniform grids (module
    docstring). Euler–Bernoulli beams only. Supports ``jax.vmap``, ``jax.grad`` and
    ``jax.jvp`` (a custom JVP of the step loop); the times must be concrete.

    Attributes:
        n_grid: beam grid intervals ``1/ΔX`` (≥ 4; error ``O(ΔX²)``).
        courant: ``Δ = ΔT/ΔX²`` (stable for ``0 < Δ ≤ 1/2``).
        pressure_grid: pressure grid intervals in ``X_f`` (default ``n_grid``).
        max_steps: refuse (ValueError, before running) a horizon that needs more time steps.
        boundary: ``"corrected"`` (free-end conditions of D = D_e + D_p) or ``"homogeneous"``
            ((5b) applied to D; wrong, for documentation only).
        pressure_scheme: ``"euler"`` (backward Euler, the paper's; default) or
            ``"crank-nicolson"``.

    Example:
        >>> import numpy as np, efn_jax as ej
        >>> model = ej.Model(tau=1e-2, zeta=0.11)
        >>> ej.response(model, ej.Step(1.0), np.array([0.1]), method=ej.FD(n_grid=8)).method
        'fd'
    """

    n_grid: int = eqx.field(static=True, default=64)
    courant: float = eqx.field(static=True, default=0.5, converter=float)
    pressure_grid: int | None = eqx.field(static=True, default=None)
    max_steps: int = eqx.field(static=True, default=DEFAULT_MAX_STEPS)
    boundary: str = eqx.field(static=True, default="corrected")
    pressure_scheme: str = eqx.field(static=True, default="euler")

    name: ClassVar[str] = "fd"
    supports: ClassVar[Supports] = Supports(jit=False, vmap=True, grad=True, jvp=True)
    beam_theories: ClassVar[tuple[type[BeamTheory], ...]] = (EulerBernoulli,)

    def __check_init__(self) -> None:
        _check_int("n_grid", self.n_grid, 4)
        _check_int("pressure_grid", self.n_pressure, 2)
        _check_int("max_steps", self.max_steps, 1)
        if not (0.0 < self.courant <= 0.5):
            raise ValueError(
                f"fd option courant = ΔT/ΔX² must be in (0, 0.5] (explicit scheme (35) is "
                f"unstable above 1/2), got {self.courant!r}"
            )
        if self.boundary not in BOUNDARIES:
            raise ValueError(
                f"fd option boundary must be one of {BOUNDARIES}, got {self.boundary!r}"
            )
        if self.pressure_scheme not in PRESSURE_SCHEMES:
            raise ValueError(
                f"fd option pressure_scheme must be one of {PRESSURE_SCHEMES}, got "
                f"{self.pressure_scheme!r}"
            )

    @property
    def n_pressure(self) -> int:
        """The pressure grid intervals (``pressure_grid``, default ``n_grid``)."""
        return self.n_grid if self.pressure_grid is None else self.pressure_grid

    def steps(self, end: float) -> tuple[int, float, float]:
        """``(n_steps, ΔT, ΔT_max)`` up to ``end``: ``ΔT ≤ courant·ΔX²`` dividing ``end``."""
        h = 1.0 / self.n_grid
        dt_max = self.courant * h * h
        n_total = int(np.ceil(end / dt_max * (1 - 1e-12))) if end > 0 else 0
        return n_total, (end / n_total if n_total > 0 else dt_max), dt_max

    def solve(
        self, model: AnyModel, inlet: Inlet, T: Times, X: jax.Array, fields: Fields
    ) -> Response:
        model = model_of(model)
        T_np = np.asarray(T, dtype=float)
        n_grid = int(self.n_grid)
        end = float(T_np[-1])
        n_total, dt, dt_max = self.steps(end)
        steps = n_total + 1
        if steps > self.max_steps:
            raise ValueError(
                f"method='fd' needs about {steps:.3g} time steps (ΔT = {self.courant}·ΔX² = "
                f"{dt_max:.3g} with n_grid={n_grid}, up to T = {end:.6g}), more than "
                f"max_steps={self.max_steps:.3g}: raise the option max_steps, use a coarser "
                "n_grid, a shorter horizon, or another method ('closed', 'lti')"
            )
        dtype = jnp.result_type(float)
        rounding = float(np.finfo(np.float32).eps) * steps * n_grid**2 / FLOAT32_GROWTH
        if dtype == jnp.float32 and rounding > FLOAT32_LIMIT:
            raise ValueError(
                f"method='fd' in float32 would lose about {100 * rounding:.2g} % of the "
                f"deflection to rounding over its {steps:.3g} explicit steps (n_grid={n_grid}, "
                f"up to T = {end:.6g}; 79 % measured at n_grid=64, T=20): enable float64 "
                "(jax.config.update('jax_enable_x64', True)), use a coarser n_grid or a "
                "shorter horizon, or method='closed'/'lti' (accurate in float32)"
            )
        index = np.minimum(np.floor(T_np / dt + 1e-9).astype(np.int64), n_total)
        frac = np.clip(T_np / dt - index, 0.0, 1.0)
        counts = np.diff(np.concatenate([[-1], index]))  # steps to take before each output
        config = _Config(n_grid, int(self.n_pressure), self.boundary, self.pressure_scheme)
        grids = _run(
            model,
            inlet,
            jnp.asarray(counts, jnp.int32),
            jnp.asarray(frac, dtype),
            jnp.asarray(dt, dtype),
            config,
        )
        X_np = np.asarray(X, dtype=float)
        idx, w = _cubic_weights(X_np, n_grid)
        T_out, X_out = jnp.asarray(T_np, dtype), jnp.asarray(X_np, dtype)
        return _outputs(model, config, *grids, T_out, X_out, idx, jnp.asarray(w, dtype))

    def cost(
        self, model: AnyModel, inlet: Inlet, T: ArrayLike, X: ArrayLike | None, fields: Fields | int
    ) -> Cost | None:
        """``T/(courant ΔX²)`` explicit steps of ``O(n_grid + pressure_grid)`` (``None`` for a
        traced T or beyond ``max_steps``, which the solve refuses naming its options)."""
        end = end_time(T)
        if end is None:
            return None
        n_grid, n_p = int(self.n_grid), int(self.n_pressure)
        steps = end / (self.courant / float(n_grid) ** 2) + 1.0
        if steps > self.max_steps:
            return None
        per_step = 60.0 * n_grid + (2.0 * n_p * n_p if n_p <= 96 else 20.0 * n_p)
        return Cost(
            f"method='fd' with n_grid={n_grid} up to T = {end:.4g} ({steps:.3g} explicit steps)",
            flops=steps * per_step,
            steps=steps,
            knob="use a coarser n_grid, a shorter horizon or method='closed'/'lti'",
        )


@eqx.filter_jit
def _outputs(
    model: Model,
    config: _Config,
    D_grid: jax.Array,
    P_grid: jax.Array,
    Pb_grid: jax.Array,
    T: jax.Array,
    X: jax.Array,
    idx: np.ndarray,
    w: jax.Array,
) -> Response:
    n_grid = config.n_grid
    h = 1.0 / n_grid
    phi_bar = _hat_average(model.layout, n_grid, T.dtype)
    Dp_grid = jax.vmap(lambda Pb: _double_sum(-model.gain * phi_bar * Pb, h))(Pb_grid)
    deflection = jnp.sum(D_grid[:, idx] * w[None], axis=-1)
    quasi = jnp.sum(Dp_grid[:, idx] * w[None], axis=-1)
    xf_grid = jnp.linspace(0.0, 1.0, config.n_pressure + 1, dtype=T.dtype)
    X_f = model.channel_coordinate(X)
    pressure = jax.vmap(lambda P: jnp.interp(X_f, xf_grid, P))(P_grid)
    return Response(T, X, deflection, deflection - quasi, quasi, pressure, method="fd")


@eqx.filter_jit
def _run(
    model: Model,
    inlet: Inlet,
    counts: jax.Array,
    frac: jax.Array,
    dt: jax.Array,
    config: _Config,
) -> tuple[jax.Array, jax.Array, jax.Array]:
    """:func:`_march`, differentiable in both modes in the model's and inlet's parameters.

    The time loop has a dynamic trip count (a ``while_loop``), which JAX can differentiate in
    forward mode only. The custom JVP below computes the Jacobian ``J`` of the outputs with
    respect to the (few) floating-point parameters of ``model`` and ``inlet`` by forward mode
    — one batched run of the loop with one tangent lane per parameter — and returns the
    tangent ``J·t``, which is linear in ``t`` and so can be transposed: ``jax.grad`` then gets
    ``Jᵀ·ct`` (cost: about ``1 + n_params`` forward runs, memory ``O(|outputs|·n_params)``
    instead of storing every time step). T, and so ``frac``/``dt``, is concrete and not
    differentiated.
    """
    dyn, static = eqx.partition((model, inlet), eqx.is_inexact_array)
    flat, unravel = jax.flatten_util.ravel_pytree(dyn)

    def march(
        theta: jax.Array, counts: jax.Array, frac: jax.Array, dt: jax.Array
    ) -> tuple[jax.Array, jax.Array, jax.Array]:
        m, i = eqx.combine(unravel(theta), static)
        return _march(m, i, counts, frac, dt, config)

    @jax.custom_jvp
    def run(
        theta: jax.Array, counts: jax.Array, frac: jax.Array, dt: jax.Array
    ) -> tuple[jax.Array, jax.Array, jax.Array]:
        return march(theta, counts, frac, dt)

    @run.defjvp
    def run_jvp(primals: tuple[jax.Array, ...], tangents: tuple[jax.Array, ...]) -> Any:
        theta, counts, frac, dt = primals
        t_theta = tangents[0]  # the time grid (counts, frac, dt) is concrete: not differentiated

        def lane(direction: jax.Array) -> Any:
            return jax.jvp(lambda x: march(x, counts, frac, dt), (theta,), (direction,))

        eye = jnp.eye(theta.shape[0], dtype=theta.dtype)
        out, jac = jax.vmap(lane, out_axes=(None, -1))(eye)
        return out, jax.tree_util.tree_map(lambda J: J @ t_theta, jac)

    return run(flat, counts, frac, dt)


def _march(
    model: Model,
    inlet: Inlet,
    counts: jax.Array,
    frac: jax.Array,
    dt: jax.Array,
    config: _Config,
) -> tuple[jax.Array, jax.Array, jax.Array]:
    n, n_p = config.n_grid, config.n_pressure
    dtype = dt.dtype
    h = 1.0 / n
    X_nodes = jnp.linspace(0.0, 1.0, n + 1, dtype=dtype)
    xf_grid = jnp.linspace(0.0, 1.0, n_p + 1, dtype=dtype)
    Xf_nodes = model.channel_coordinate(X_nodes)
    kphi = model.gain * _hat_average(model.layout, n, dtype)  # K Φ̄_i
    zdt = model.zeta * dt

    # Pressure: (I + θ r L) u^{n+1} = (I − (1−θ) r L) u^n + r e_1 [θ P_in^{n+1} + (1−θ) P_in^n].
    r = dt / (model.tau * (1.0 / n_p) ** 2)
    theta = 1.0 if config.scheme == "euler" else 0.5
    ones = jnp.ones(n_p, dtype)
    lower = jnp.concatenate([jnp.zeros(1, dtype), -ones[1:]]).at[-1].set(-2.0)
    upper = jnp.concatenate([-ones[:-1], jnp.zeros(1, dtype)])
    diag = 2.0 * ones

    def apply_L(u: jax.Array, p_in: jax.Array) -> jax.Array:  # L u, P_0 = the inlet value
        left = jnp.concatenate([p_in[None], u[:-1]])
        right = jnp.concatenate([u[1:], u[-2:-1]])  # ghost P_{n+1} = P_{n−1}
        return 2.0 * u - left - right

    dl, d, du = theta * r * lower, 1.0 + theta * r * diag, theta * r * upper

    # Small grids: a precomputed dense inverse (one fused mat-vec per step) is faster on CPU
    # than a tridiagonal solve call; large grids use lax.linalg.tridiagonal_solve.
    inverse = None
    if n_p <= DENSE_PRESSURE_MAX:
        matrix = jnp.diag(d) + jnp.diag(dl[1:], -1) + jnp.diag(du[:-1], 1)
        inverse = jnp.linalg.inv(matrix)

    def pressure_step(P: jax.Array, p_new: jax.Array) -> jax.Array:
        u, p_old = P[1:], P[0]
        rhs = u - (1.0 - theta) * r * apply_L(u, p_old)
        rhs = rhs.at[0].add(theta * r * p_new)
        if inverse is None:
            u_new = jax.lax.linalg.tridiagonal_solve(dl, d, du, rhs[:, None])[:, 0]
        else:
            u_new = inverse @ rhs
        return jnp.concatenate([p_new[None], u_new])

    def on_beam(P: jax.Array) -> jax.Array:
        return jnp.interp(Xf_nodes, xf_grid, P)

    homogeneous = config.boundary == "homogeneous"

    def accel(D: jax.Array, Pb: jax.Array) -> jax.Array:  # δ²M at nodes 1..N
        f = kphi * Pb
        ext = jnp.concatenate([D[1:2], D])  # D_{−1} = D_1
        m = (ext[2:] - 2.0 * ext[1:-1] + ext[:-2]) / h**2 + f[:-1]  # M_0..M_{N−1}
        m_end = f[-1] if homogeneous else jnp.zeros((), dtype)  # M_N
        m = jnp.concatenate([m, m_end[None], m[-1:]])  # ..., M_N, M_{N+1} = M_{N−1}
        return (m[2:] - 2.0 * m[1:-1] + m[:-2]) / h**2

    def step(_: object, state: State) -> State:
        D_old, D, _, P, k = state
        a = accel(D, on_beam(P))
        D_new = D.at[1:].set((2.0 * D[1:] - (1.0 - zdt) * D_old[1:] - dt**2 * a) / (1.0 + zdt))
        p_new = inlet_values(inlet, (k + 1) * dt).astype(dtype)
        P_new = pressure_step(P, p_new)
        return D, D_new, P, P_new, k + 1

    def block(_: object, state: State) -> State:
        for _ in range(UNROLL):
            state = step(0, state)
        return state

    p0 = jnp.asarray(inlet.initial_level, dtype)
    P0 = jnp.full(n_p + 1, p0, dtype)
    D0 = _double_sum(-kphi * on_beam(P0), h)  # discrete rest state (M = 0): D^{−1} = D^0
    state = (D0, D0, P0, P0, jnp.zeros((), jnp.int32))

    def output(
        state: State, item: tuple[jax.Array, jax.Array]
    ) -> tuple[State, tuple[jax.Array, jax.Array, jax.Array]]:
        count, s = item
        # blocks of UNROLL steps (less loop overhead), then the remainder
        state = jax.lax.fori_loop(0, count // UNROLL, block, state)
        state = jax.lax.fori_loop(0, count % UNROLL, step, state)
        D_old, D, P_old, P, _ = state
        Dk = (1.0 - s) * D_old + s * D
        Pk = (1.0 - s) * P_old + s * P
        return state, (Dk, Pk, on_beam(Pk))

    outs: tuple[jax.Array, jax.Array, jax.Array]
    _, outs = jax.lax.scan(output, state, (counts, frac))
    return outs
