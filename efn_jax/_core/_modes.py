"""Clamped-free Euler–Bernoulli modes and the sealed-channel pressure modes.

The beam modes solve ``Ψ'''' = α⁴ Ψ`` on ``0 ≤ X ≤ 1`` with ``Ψ(0) = Ψ'(0) = 0`` and
``Ψ''(1) = Ψ'''(1) = 0`` (paper eqs. (5), (15)); the eigenvalues are the roots of
``cosh α cos α + 1 = 0``. The pressure modes ``sin(β_m X_f)``, ``β_m = (2m − 1)π/2``, solve the
channel diffusion problem (13) with ``P(0) = 0`` and ``∂P/∂X_f(1) = 0`` (eqs. (18)–(20)).

The printed form (15), ``cosh αX − cos αX + C (sin αX − sinh αX)``, subtracts two numbers of
size ``e^α`` and loses every digit in float64 once ``α ≳ 36`` (``n ≈ 12``). We evaluate the
algebraically identical form

    Ψ(X) = R₁ e^{−α(1−X)} + R₂ e^{−αX} − cos αX + C sin αX,

    R₁ = (sin α − cos α − e^{−α}) / (1 + 2 e^{−α} sin α − e^{−2α}),   R₂ = (1 + C)/2,
    C  = (1 + 2 e^{−α} cos α + e^{−2α}) / (1 + 2 e^{−α} sin α − e^{−2α}),

in which every term is bounded by a small constant for every ``n`` and ``X``.
"""

from __future__ import annotations

import abc
import dataclasses
import functools
import math
from typing import Any, ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike, DTypeLike

from ._validate import check_final

__all__ = [
    "BeamBasis",
    "BeamTheory",
    "EulerBernoulli",
    "EulerBernoulliBasis",
    "cantilever_eigenvalues",
    "mode_shape",
    "pressure_mode",
    "pressure_mode_block",
    "pressure_mode_projection",
    "pressure_wavenumbers",
]

# Entries of one block of the projection's left factor (2²¹ float64 = 16 MiB): M = 5000 on
# 31 416 nodes would otherwise build ~0.4 GB per factor.
_BLOCK_ENTRIES = 2**21
# Up to this many pressure modes a table of sines is cheaper evaluated directly (measured on
# a 2-core CPU: equal at 100 modes, angle addition 2.3× faster at 1000).
_DIRECT_SINES = 128


@functools.lru_cache(maxsize=64)
def _eigenvalues_float64(n_modes: int) -> np.ndarray:
    """Roots of ``cosh α cos α + 1 = 0`` in float64 (numpy, cached).

    Writing ``α = α₀ + δ`` with ``α₀ = (2n − 1)π/2`` turns the equation into
    ``sin δ = (−1)^{n+1} / cosh(α₀ + δ)``; Newton on that form never evaluates ``cos`` of a
    large argument, so ``δ`` (which is ``≈ 2(−1)^{n+1} e^{−α₀}``) keeps full relative precision
    and ``α`` is correct to the rounding of ``α₀`` itself.
    """
    n = np.arange(1, n_modes + 1, dtype=np.float64)
    alpha0 = (2.0 * n - 1.0) * np.pi / 2.0
    sign = np.where(n % 2 == 1, 1.0, -1.0)
    delta = np.zeros_like(alpha0)
    for _ in range(60):
        alpha = alpha0 + delta
        # sech and sech·tanh written with e^{-α} so that nothing overflows for large n.
        e = np.exp(-alpha)
        sech = 2.0 * e / (1.0 + e * e)
        tanh = (1.0 - e * e) / (1.0 + e * e)
        g = np.sin(delta) - sign * sech
        dg = np.cos(delta) + sign * sech * tanh
        step = g / dg
        delta = delta - step
        if np.all(np.abs(step) <= 1e-17 * np.maximum(np.abs(delta), 1e-300)):
            break
    return alpha0 + delta


def _check_count(name: str, value: int, maximum: int = 100_000) -> int:
    if isinstance(value, bool) or not isinstance(value, int | np.integer):
        raise TypeError(f"{name} must be an integer, got {value!r}")
    if not 1 <= int(value) <= maximum:
        raise ValueError(f"{name} must be in [1, {maximum}], got {value}")
    return int(value)


def cantilever_eigenvalues(n_modes: int, dtype: DTypeLike | None = None) -> jax.Array:
    """Eigenvalues ``α_n`` of the clamped-free Euler–Bernoulli beam.

    The ``α_n`` are the positive roots of ``cosh α cos α + 1 = 0`` in increasing order; the
    nondimensional natural frequencies are ``ω_n = α_n²`` (in units of ``Ω``).

    Args:
        n_modes: number of eigenvalues, ``1 ≤ n_modes ≤ 100000``.
        dtype: floating dtype of the result (default: JAX's default float).

    Returns:
        Array of shape ``(n_modes,)``.

    Example:
        >>> import efn_jax
        >>> tuple(round(float(a), 8) for a in efn_jax.cantilever_eigenvalues(2))
        (1.87510407, 4.69409113)
    """
    n_modes = _check_count("n_modes", n_modes)
    return jnp.asarray(_eigenvalues_float64(n_modes), dtype=dtype or jnp.result_type(float))


def _shape_from_alpha(X: Any, alpha: Any, derivative: int, xp: Any = jnp) -> Any:
    """``Ψ^{(k)}(X)`` for eigenvalue(s) ``alpha``, broadcasting ``X[..., None]`` against alpha.

    ``xp``: the array namespace (``jax.numpy``, or ``numpy`` for the planner's float64 estimates).
    """
    e1 = xp.exp(-alpha)
    denominator = 1.0 + 2.0 * e1 * xp.sin(alpha) - e1 * e1
    C = (1.0 + 2.0 * e1 * xp.cos(alpha) + e1 * e1) / denominator
    R1 = (xp.sin(alpha) - xp.cos(alpha) - e1) / denominator
    R2 = 0.5 * (1.0 + C)
    phase = alpha * X
    shift = derivative * (xp.pi / 2.0)
    sign = 1.0 if derivative % 2 == 0 else -1.0
    value = (
        R1 * xp.exp(-(alpha - phase))
        + sign * R2 * xp.exp(-phase)
        - xp.cos(phase + shift)
        + C * xp.sin(phase + shift)
    )
    return value * alpha**derivative


def mode_shape(X: ArrayLike, n_modes: int, derivative: int = 0) -> jax.Array:
    """Clamped-free mode shapes ``Ψ_n(X)`` or their X-derivatives, for ``n = 1 … n_modes``.

    ``Ψ_n`` solves ``Ψ'''' = α_n⁴ Ψ`` with ``Ψ(0) = Ψ'(0) = Ψ''(1) = Ψ'''(1) = 0``, normalised
    so that ``∫₀¹ Ψ_n² dX = 1`` (then ``|Ψ_n(1)| = 2``), in the sign convention of the paper's
    eq. (15). Evaluated in an overflow-free form (module docstring) that keeps full precision for
    every ``n``.

    Args:
        X: beam coordinate ``x/L`` (dimensionless), any shape, values in ``[0, 1]``.
        n_modes: number of modes ``N`` (static).
        derivative: ``k ∈ {0, 1, 2, 3, 4}``, the order of the X-derivative.

    Returns:
        Array of shape ``X.shape + (N,)``; entry ``[..., n-1]`` is ``Ψ_n^{(k)}(X)``.

    Example:
        >>> import jax.numpy as jnp, efn_jax
        >>> efn_jax.mode_shape(jnp.array([1.0]), 3).shape
        (1, 3)
    """
    n_modes = _check_count("n_modes", n_modes)
    if derivative not in (0, 1, 2, 3, 4):
        raise ValueError(f"derivative must be one of 0, 1, 2, 3, 4, got {derivative!r}")
    X = jnp.asarray(X)
    if not jnp.issubdtype(X.dtype, jnp.floating):
        X = X.astype(jnp.result_type(float))
    alpha = cantilever_eigenvalues(n_modes, dtype=X.dtype).reshape((1,) * X.ndim + (n_modes,))
    shape: jax.Array = _shape_from_alpha(X[..., None], alpha, derivative)
    return shape


def pressure_wavenumbers(n_modes: int, dtype: DTypeLike | None = None) -> jax.Array:
    """Pressure-mode wavenumbers ``β_m = (2m − 1)π/2``, ``m = 1 … n_modes`` (eq. (20)).

    Args:
        n_modes: number of pressure modes ``M``.
        dtype: floating dtype (default: JAX's default float).

    Returns:
        Array of shape ``(M,)``.
    """
    n_modes = _check_count("n_modes", n_modes, maximum=10_000_000)
    m = np.arange(1, n_modes + 1, dtype=np.float64)
    return jnp.asarray((2.0 * m - 1.0) * np.pi / 2.0, dtype=dtype or jnp.result_type(float))


def pressure_mode(X_f: ArrayLike, n_modes: int) -> jax.Array:
    """Pressure modes ``sin(β_m X_f)`` of the sealed channel (eq. (20)).

    Args:
        X_f: channel coordinate (dimensionless arc-length fraction), any shape, in ``[0, 1]``.
        n_modes: number of modes ``M``.

    Returns:
        Array of shape ``X_f.shape + (M,)``.
    """
    X_f = jnp.asarray(X_f)
    if not jnp.issubdtype(X_f.dtype, jnp.floating):
        X_f = X_f.astype(jnp.result_type(float))
    n_modes = _check_count("n_modes", n_modes, maximum=10_000_000)
    return pressure_mode_block(X_f, 0, n_modes)


def pressure_mode_block(X_f: jax.Array, first: ArrayLike, count: int) -> jax.Array:
    """``sin(β_m X_f)`` for ``m = first + 1 … first + count``, shape ``X_f.shape + (count,)``.

    Above ``_DIRECT_SINES`` modes, by angle addition rather than one sine per entry: with
    ``m − first − 1 = aB + b`` (``B = ⌈√count⌉``), ``β_m X_f = θ_a + bπX_f`` with
    ``θ_a = (first + aB + ½)πX_f``, and

        sin(θ_a + bπX_f) = sin θ_a cos(bπX_f) + cos θ_a sin(bπX_f),

    so a point costs ``2(A + B) ≈ 4√count`` transcendental calls instead of ``count`` (sines are
    the most expensive elementwise operation on CPU, ~20 ns each in float64). The sum is
    written as a contraction over the pair (a matrix product per point), which XLA evaluates
    from the materialised tables; as a broadcast expression its CPU fusion recomputed the
    tables for every entry and ran slower than direct sines. Each entry carries the rounding of
    two products of factors of modulus ≤ 1 — no worse than ``sin(β_m X_f)`` itself, whose
    argument is rounded to ``β_m X_f ε``. For the few points of the output operators
    :func:`pressure_mode_projection` folds the same identity into the quadrature instead.

    Args:
        X_f: channel coordinate, any shape.
        first: number of modes before the block (an integer, may be traced).
        count: modes in the block (static).
    """
    dtype = X_f.dtype
    x = (np.pi * X_f)[..., None]
    if count <= _DIRECT_SINES:
        beta = jnp.asarray(first, dtype) + jnp.arange(count, dtype=dtype) + 0.5
        return jnp.sin(x * beta.reshape((1,) * X_f.ndim + (count,)))
    inner = math.isqrt(max(count, 1) - 1) + 1
    outer = -(-count // inner)
    lead = (1,) * X_f.ndim
    starts = jnp.asarray(first, dtype) + inner * jnp.arange(outer, dtype=dtype) + 0.5
    theta = starts.reshape(lead + (outer,)) * x
    phase = jnp.arange(inner, dtype=dtype).reshape(lead + (inner,)) * x
    left = jnp.stack([jnp.sin(theta), jnp.cos(theta)], axis=-1)  # (..., A, 2)
    right = jnp.stack([jnp.cos(phase), jnp.sin(phase)], axis=-1)  # (..., B, 2)
    sines = jnp.einsum("...ak,...bk->...ab", left, right)
    return sines.reshape(X_f.shape + (outer * inner,))[..., :count]


def pressure_mode_projection(rows: jax.Array, X_f: jax.Array, count: int) -> jax.Array:
    """``Σ_q rows[r, q] sin(β_m X_f[q])`` for ``m = 1 … count``, shape ``(R, count)``.

    Integrals of weighted pressure modes at quadrature nodes — the coupling
    ``j_nm = ∫ Φ Ψ_n''/ω_n² sin(β_m X_f)`` and the output operators ``d_m(X_p)`` — all have this
    form. Rather than building the ``(n, count)`` table of sines and contracting it, the angle
    addition of :func:`pressure_mode_block` (``m − 1 = aB + b``, ``β_m X = θ_a + bπX``) is
    folded into the contraction:

        Σ_q rows[r,q] sin θ_aq cos(bπX_q) + Σ_q rows[r,q] cos θ_aq sin(bπX_q),

    for each row one real matrix product ``(A, 2n) × (2n, B)``, from ``2n(A + B) ≈ 4n√count``
    transcendental calls in all: ``R·n·count`` multiply–adds and ~√count/4 times fewer sines
    than the table. The rows are taken one at a time (``lax.map``) so that the sine table is a
    loop invariant, computed once: broadcast over the rows in one expression, XLA's CPU fusion
    recomputed it for every row and ran slower than ``count`` direct sines. The outer index is
    taken in blocks of at most ``_BLOCK_ENTRIES`` table entries.

    Args:
        rows: weights, shape ``(R, n)``.
        X_f: channel coordinate at the ``n`` nodes, shape ``(n,)``.
        count: number of pressure modes (static).
    """
    n_rows, n = rows.shape
    dtype = jnp.result_type(rows, X_f)
    inner = math.isqrt(max(count, 1) - 1) + 1
    outer = -(-count // inner)
    x = np.pi * X_f.astype(dtype)
    phase = x[:, None] * jnp.arange(inner, dtype=dtype)[None, :]  # (n, B)
    right = jnp.concatenate([jnp.cos(phase), jnp.sin(phase)], axis=0)  # (2n, B)
    doubled = jnp.concatenate([rows, rows], axis=1).astype(dtype)  # (R, 2n)
    outer_block = max(1, min(outer, _BLOCK_ENTRIES // (2 * n)))

    def group(outer_start: ArrayLike, n_a: int) -> jax.Array:
        theta = x[None, :] * (inner * (outer_start + jnp.arange(n_a, dtype=dtype)) + 0.5)[:, None]
        trig = jnp.concatenate([jnp.sin(theta), jnp.cos(theta)], axis=1)  # (a, 2n)
        per_row: jax.Array = jax.lax.map(lambda weights: (trig * weights[None, :]) @ right, doubled)
        return per_row.reshape(n_rows, n_a * inner)  # (R, a·B)

    if outer_block == outer:
        return group(0.0, outer)[:, :count]
    n_groups = -(-outer // outer_block)
    out = jax.lax.map(
        lambda g: group((g * outer_block).astype(dtype), outer_block), jnp.arange(n_groups)
    )  # (G, R, a·B); modes beyond count (the last group's padding) are dropped
    return jnp.moveaxis(out, 0, 1).reshape(n_rows, -1)[:, :count]


class BeamBasis(eqx.Module):
    """The interface of a beam's modal basis: frequencies and mode shapes.

    Solvers reach the beam only through this interface, so the Euler–Bernoulli and the
    Timoshenko bases are interchangeable. A mode is a pair ``(W_n, Θ_n)`` (deflection and
    bending rotation), orthonormal under ``∫₀¹ (W_m W_n + r² Θ_m Θ_n) dX`` and clamped-free;
    an eigen-curvature κ (the EFN pressure) drives mode n through ``∫ κ Θ_n' dX``, so the
    coupling kernel is the bending curvature ``Θ_n'`` (``Ψ_n''`` for a slender beam).

    ``shape(X, 0)`` is ``W_n`` and ``shape(X, k ≥ 1)`` is ``Θ_n^{(k−1)}`` (rotation, bending
    curvature, ...); for an Euler–Bernoulli beam ``Θ = W'`` and both readings agree.
    ``eigenvalues`` are ``√ω_n``, so that ``eigenvalues⁴ = ω_n²`` for every basis.
    """

    n_modes: eqx.AbstractVar[int]

    @abc.abstractmethod
    def frequencies(self, dtype: DTypeLike | None = None) -> jax.Array:
        """Natural frequencies ``ω_n`` in units of ``Ω``, shape ``(N,)``."""

    @abc.abstractmethod
    def deflection(self, X: ArrayLike, derivative: int = 0) -> jax.Array:
        """``W_n^{(k)}(X)``, shape ``X.shape + (N,)``."""

    @abc.abstractmethod
    def rotation(self, X: ArrayLike, derivative: int = 0) -> jax.Array:
        """``Θ_n^{(k)}(X)``, shape ``X.shape + (N,)``."""

    @property
    def mass_rotary_weight(self) -> float:
        """``r²``: the weight of ``Θ_mΘ_n`` in the mass inner product (0 for Euler–Bernoulli)."""
        return 0.0

    def eigenvalues(self, dtype: DTypeLike | None = None) -> jax.Array:
        """``√ω_n``, shape ``(N,)``."""
        return jnp.sqrt(self.frequencies(dtype))

    def shape(self, X: ArrayLike, derivative: int = 0) -> jax.Array:
        """``W_n(X)`` for ``derivative = 0``, else ``Θ_n^{(derivative − 1)}(X)``; ``X.shape + (N,)``."""
        if derivative == 0:
            return self.deflection(X)
        return self.rotation(X, derivative - 1)

    def curvature(self, X: ArrayLike) -> jax.Array:
        """Bending curvature ``Θ_n'(X)``, the kernel of the eigen-curvature coupling."""
        return self.rotation(X, 1)

    def static_projection(self, X: ArrayLike, dtype: DTypeLike | None = None) -> jax.Array:
        """``Θ_n'(X)/ω_n²``: the static solution's modal kernel, shape ``X.shape + (N,)``.

        The static shape under an eigen-curvature ``f`` is ``I₂[f]`` in either theory (no
        shear force acts), and its coordinate on mode n is ``⟨mode_n, I₂[f]⟩ = ∫₀¹ f Θ_n'/ω_n²
        dX`` (by parts, with the clamped-free conditions; ``Ψ_n''/α_n⁴`` for a slender beam):
        the coupling ``g_n``, ``j_nm`` and the pde's pressure map integrate it.
        """
        alpha = self.eigenvalues(dtype)
        return self.curvature(X) / alpha.reshape((1,) * jnp.ndim(X) + alpha.shape) ** 4


class EulerBernoulliBasis(BeamBasis):
    """The slender beam's modal basis: eigenvalues, frequencies and mode shapes.

    Solvers reach the beam only through the :class:`BeamBasis` interface (``frequencies``,
    ``shape``), so the Timoshenko basis (thick beams) replaces it without touching them.
    Orthonormal in ``L²(0, 1)`` and clamped-free; ``Θ_n = Ψ_n'``.

    Attributes:
        n_modes: number of beam modes ``N`` (static).
    """

    n_modes: int = eqx.field(static=True)

    def __check_init__(self) -> None:
        _check_count("n_modes", self.n_modes)

    def eigenvalues(self, dtype: DTypeLike | None = None) -> jax.Array:
        """``α_n``, shape ``(N,)``."""
        return cantilever_eigenvalues(self.n_modes, dtype=dtype)

    def frequencies(self, dtype: DTypeLike | None = None) -> jax.Array:
        """Natural frequencies ``ω_n = α_n²`` in units of ``Ω``, shape ``(N,)``."""
        return self.eigenvalues(dtype) ** 2

    def deflection(self, X: ArrayLike, derivative: int = 0) -> jax.Array:
        """``Ψ_n^{(k)}(X)``, ``k ∈ {0, …, 4}``, shape ``X.shape + (N,)``."""
        return mode_shape(X, self.n_modes, derivative)

    def rotation(self, X: ArrayLike, derivative: int = 0) -> jax.Array:
        """``Θ_n^{(k)} = Ψ_n^{(k+1)}``, ``k ∈ {0, …, 3}``, shape ``X.shape + (N,)``."""
        if derivative not in (0, 1, 2, 3):
            raise ValueError(f"derivative must be one of 0, 1, 2, 3, got {derivative!r}")
        return mode_shape(X, self.n_modes, derivative + 1)

    def shape(self, X: ArrayLike, derivative: int = 0) -> jax.Array:
        """``Ψ_n^{(k)}(X)``, shape ``X.shape + (N,)``."""
        return mode_shape(X, self.n_modes, derivative)


class BeamTheory(eqx.Module):
    """A beam theory: what a :class:`~efn_jax.Model` knows of its beam, at any mode count.

    A theory is static configuration (every field static, so it is hashable and compared by
    value): a Model holds it as its ``beam`` field and derives its modal basis at N modes from
    it (:meth:`basis`), through which the solvers reach frequencies, mode shapes, the coupling
    kernel and the static solution. The planner and the resource guards read the float64
    spectrum (:meth:`frequencies`, numpy, nothing compiled), the largest mode count and the
    simpler theories that approximate this one (:meth:`simpler`). Strings name a theory only
    at the edge (``Model(beam="timoshenko")``, a scene's ``[solver] beam``), where the
    registry of ``efn_jax/_core/_theories.py`` parses them.

    Concrete theories are final (equinox's abstract/final pattern): subclass
    :class:`BeamTheory`, declare its parameters as static fields
    (``eqx.field(static=True)``), define the class variables and the abstract methods, and
    register the class in ``efn_jax/_core/_theories.py``.

    Class variables:
        name: the theory's name in scenes and summaries (``"timoshenko"``).
        title: its name in sentences (``"Timoshenko"``).
        max_modes: the largest mode count its basis computes.
        fidelity: how much of the beam's physics it keeps (0: Euler–Bernoulli); a scene whose
            outputs were planned with different theories keeps the one of highest fidelity.
        rotation_is_slope: whether the mode rotation is the deflection's slope (no shear
            deformation), so that a deflection field alone gives the modal coordinates.
        symbols: the printed symbol of each parameter (``{"rotary_inertia": "r²"}``).
    """

    name: eqx.AbstractClassVar[str]
    title: eqx.AbstractClassVar[str]
    max_modes: eqx.AbstractClassVar[int]
    fidelity: eqx.AbstractClassVar[int]
    rotation_is_slope: eqx.AbstractClassVar[bool]
    symbols: ClassVar[dict[str, str]] = {}

    def __init_subclass__(cls, **kwargs: Any) -> None:
        super().__init_subclass__(**kwargs)
        check_final(cls, BeamTheory)

    @abc.abstractmethod
    def basis(self, n_modes: int) -> BeamBasis:
        """The modal basis of this theory at ``n_modes`` modes."""

    @abc.abstractmethod
    def frequencies(self, n_modes: int) -> np.ndarray:
        """Natural frequencies ``ω_n`` (units of Ω) of the first ``n_modes`` modes.

        numpy float64, computed without JAX (and cached): the planner and the resource guards
        read them before anything is compiled.
        """

    @classmethod
    @abc.abstractmethod
    def from_actuator(cls, actuator: Any) -> BeamTheory:
        """This theory of a physical :class:`~efn_jax.Actuator`'s beam (its section groups)."""

    @classmethod
    def check_parameter(cls, label: str, value: float) -> float:
        """``value`` of a parameter, checked against its range (``label`` names it)."""
        if not math.isfinite(value):
            raise ValueError(f"{label} must be finite, got {value!r}")
        return value

    @classmethod
    def parameter_names(cls) -> tuple[str, ...]:
        """The names of the theory's parameters (its fields)."""
        return tuple(field.name for field in dataclasses.fields(cls))

    def parameters(self) -> dict[str, float]:
        """The theory's parameters by name (empty for Euler–Bernoulli)."""
        return {name: getattr(self, name) for name in self.parameter_names()}

    def simpler(self) -> tuple[BeamTheory, ...]:
        """Cheaper theories that approximate this one, simplest first (the planner's ``auto``
        tries them in this order before this one)."""
        return ()

    def describe(self) -> dict[str, str | float]:
        """``{"beam": name, **parameters}``, for a summary (``summary.json``, design files)."""
        return {"beam": self.name, **self.parameters()}

    def parameter_text(self) -> str:
        """The parameters for a sentence, e.g. ``"r²=0.0003, s²=0.00105"`` (empty if none)."""
        return ", ".join(
            f"{self.symbols.get(name, name)}={value:.3g}"
            for name, value in self.parameters().items()
        )

    def __str__(self) -> str:
        return self.name


class EulerBernoulli(BeamTheory):
    """The slender (Euler–Bernoulli) beam: no shear deformation, no rotary inertia.

    Its modes solve ``Ψ'''' = α_n⁴ Ψ`` (:class:`EulerBernoulliBasis`), ``ω_n = α_n²``: the
    paper's theory and a :class:`~efn_jax.Model`'s default.

    Example:
        >>> import efn_jax as ej
        >>> theory = ej.EulerBernoulli()
        >>> theory.name, round(float(theory.frequencies(1)[0]), 6)
        ('euler-bernoulli', 3.516015)
    """

    name: ClassVar[str] = "euler-bernoulli"
    title: ClassVar[str] = "Euler–Bernoulli"
    max_modes: ClassVar[int] = 100_000
    fidelity: ClassVar[int] = 0
    rotation_is_slope: ClassVar[bool] = True

    def basis(self, n_modes: int) -> EulerBernoulliBasis:
        """:class:`EulerBernoulliBasis` of ``n_modes`` modes."""
        return EulerBernoulliBasis(n_modes)

    def frequencies(self, n_modes: int) -> np.ndarray:
        """``α_n²`` in float64 (numpy; the cached roots of ``cosh α cos α + 1 = 0``)."""
        alpha = _eigenvalues_float64(_check_count("n_modes", n_modes, self.max_modes))
        omega: np.ndarray = alpha**2
        return omega

    @classmethod
    def from_actuator(cls, actuator: Any) -> EulerBernoulli:
        """The slender beam needs nothing from the actuator."""
        return cls()
