"""The truncated model as a state-space system ``x' = A x + B u``, ``y = C x + D u``.

The modal equations of :mod:`efn_jax._model` (paper eqs. (24)–(27), truncated to N beam and M
pressure modes) are linear and time-invariant in the inlet pressure ``u = P̄(T)``:

    a_n'' + 2ζ a_n' + ω_n² a_n = −ω_n² q_n,     q_n = K (h_n u + Σ_m j_nm b_m),
    b_m' = −λ_m (b_m − c_m u),                   λ_m = β_m²/τ,

with the state ``x = (a, a', b)`` of size ``2N + M``. Every output at the points X is linear in
``(a, b, u)`` (:func:`efn_jax._system.assemble_outputs`):

    D_e = Ψ(X)(a + q),   D_p = −K (I₂[Φ](X) u − Σ_m d_m(X)(c_m u − b_m)),   D = D_e + D_p,
    P(X) = u + Σ_m (b_m − c_m u) sin(β_m X_f(X)),

so ``C`` has no velocity columns. This is the realisation a control designer hands to
``scipy.signal``, ``python-control`` or an LQR/H∞ tool; the library's own solvers evaluate the
same system through its poles and residues (:mod:`efn_jax._poles`), which is faster and exact
at any stiffness. ``A`` is block upper-triangular, so its eigenvalues are the model's poles:
``−λ_m`` and ``−ζ ± i sqrt(ω_n² − ζ²)``.
"""

from __future__ import annotations

from collections.abc import Iterable

import equinox as eqx
import jax
import jax.numpy as jnp
from jax.typing import ArrayLike

from .._core._model import Model
from ._poles import FIELDS, check_fields

__all__ = ["StateSpace", "state_space"]


class StateSpace(eqx.Module):
    """A model's state-space realisation (module docstring); build it with
    :func:`state_space`.

    Attributes:
        A: state matrix, shape ``(2N + M, 2N + M)``; state ``(a, a', b)``.
        B: input matrix, shape ``(2N + M, 1)`` (one input: the inlet pressure ``P̄``).
        C: output matrix, shape ``(O, 2N + M)``.
        D: feed-through, shape ``(O, 1)``.
        X: the output points, shape ``(P,)``.
        fields: the output fields (static); the rows of ``C`` and ``D`` are their blocks of P
            points, in this order.
        n_modes: N (static).
        n_pressure_modes: M (static).
    """

    A: jax.Array
    B: jax.Array
    C: jax.Array
    D: jax.Array
    X: jax.Array
    fields: tuple[str, ...] = eqx.field(static=True)
    n_modes: int = eqx.field(static=True)
    n_pressure_modes: int = eqx.field(static=True)

    def rows(self, field: str) -> slice:
        """The rows of ``C`` and ``D`` that hold ``field`` (one per output point)."""
        if field not in self.fields:
            raise ValueError(f"field {field!r} was not built; this system has {self.fields}")
        P = self.X.shape[0]
        start = self.fields.index(field) * P
        return slice(start, start + P)


def state_space(
    model: Model, X: ArrayLike = 1.0, fields: str | Iterable[str] = "deflection"
) -> StateSpace:
    """The model as ``x' = A x + B u``, ``y = C x + D u``, for control design and interop.

    Args:
        model: a :class:`~efn_jax.Model` (Euler–Bernoulli or Timoshenko basis).
        X: output points ``x/L`` in ``[0, 1]``, scalar or shape ``(P,)`` (default: the tip).
        fields: output fields, any of ``"deflection"``, ``"elastic"``, ``"quasi_static"``,
            ``"pressure"`` (default the deflection ``D = d/h``; ``"pressure"`` is ``P = p/E``
            in the channel at X).

    Returns:
        A :class:`StateSpace` with ``2N + M`` states, one input (the inlet pressure ``P̄``,
        dimensionless like the model's) and ``len(fields)·P`` outputs, in the model's time
        ``T = Ωt``. Works under ``jit``, ``vmap`` and ``grad`` (the matrices are JAX arrays).

    Example:
        >>> import numpy as np, efn_jax as ej
        >>> model = ej.Model(tau=1e-2, zeta=0.11, n_modes=4, n_pressure_modes=20)
        >>> ss = ej.state_space(model)
        >>> ss.A.shape, ss.B.shape, ss.C.shape, ss.D.shape
        ((28, 28), (28, 1), (1, 28), (1, 1))
        >>> A, B, C, D = (np.asarray(m) for m in (ss.A, ss.B, ss.C, ss.D))
        >>> round(float((D - C @ np.linalg.solve(A, B))[0, 0]), 6)  # the static tip, −K/2
        -0.5
    """
    from .._core._solution import prepare_points

    if not isinstance(model, Model):
        raise TypeError(f"state_space: model must be an efn_jax.Model, got {type(model).__name__}")
    fields = check_fields(fields, FIELDS)
    X = prepare_points(X)
    from .._core._resources import check_memory, check_prepare

    check_prepare(model, int(X.shape[0]), len(fields), what="state_space")
    # A is dense: (2N + M)² entries, which the pole–residue solvers never form.
    size = 2 * model.n_modes + model.n_pressure_modes
    check_memory(
        f"state_space with N={model.n_modes}, M={model.n_pressure_modes} (A is {size}×{size})",
        8 * size * size,
        "lower n_pressure_modes (or use ej.prepare, which needs no dense A)",
    )
    return _state_space(model, X, fields, model.needs_run_time_checks())


@eqx.filter_jit
def _state_space(
    model: Model, X: jax.Array, fields: tuple[str, ...], checks: bool = True
) -> StateSpace:
    if checks:
        model = model.checked()
    coupling, (psi, i2phi, d, sines) = model.coupling_and_outputs(X)
    K, zeta = model.gain, model.zeta
    omega2 = coupling.omega**2
    lam, c, h, j = coupling.lam, coupling.c, coupling.h, coupling.j
    N, M = j.shape
    dtype = omega2.dtype
    eye = jnp.eye(N, dtype=dtype)
    A = jnp.block(
        [
            [jnp.zeros((N, N), dtype), eye, jnp.zeros((N, M), dtype)],
            [-jnp.diag(omega2), -2.0 * zeta * eye, -(omega2 * K)[:, None] * j],
            [jnp.zeros((M, N), dtype), jnp.zeros((M, N), dtype), -jnp.diag(lam)],
        ]
    )
    B = jnp.concatenate([jnp.zeros(N, dtype), -omega2 * K * h, lam * c])[:, None]
    P = X.shape[0]
    no_velocity = jnp.zeros((P, N), dtype)
    blocks: dict[str, tuple[jax.Array, ...]] = {
        "elastic": (psi, K * psi @ j, K * psi @ h),
        "quasi_static": (jnp.zeros((P, N), dtype), -K * d, -K * (i2phi - d @ c)),
        "pressure": (jnp.zeros((P, N), dtype), sines, 1.0 - sines @ c),
    }
    elastic, quasi_static = blocks["elastic"], blocks["quasi_static"]
    blocks["deflection"] = tuple(e + q for e, q in zip(elastic, quasi_static, strict=True))
    C = jnp.concatenate(
        [
            jnp.concatenate([blocks[name][0], no_velocity, blocks[name][1]], axis=1)
            for name in fields
        ]
    )
    D = jnp.concatenate([blocks[name][2] for name in fields])[:, None]
    return StateSpace(A=A, B=B, C=C, D=D, X=X, fields=fields, n_modes=N, n_pressure_modes=int(M))
