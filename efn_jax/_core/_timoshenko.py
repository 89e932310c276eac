"""Clamped-free Timoshenko beam modes (shear deformation and rotary inertia).

Nondimensional Timoshenko beam (X = x/L, T = Ωt, D = d/h, rotation Θ = ψ L/h so that
``Θ = ∂D/∂X`` for a slender beam), with the EFN pressure acting as an eigen-curvature κ:

    ∂²D/∂T² + 2ζ ∂D/∂T = s⁻² ∂/∂X (∂D/∂X − Θ),
    r² (∂²Θ/∂T² + 2ζ ∂Θ/∂T) = ∂/∂X (∂Θ/∂X − κ) + s⁻² (∂D/∂X − Θ),

``r² = I/(AL²)`` (rotary inertia), ``s² = EI/(kGAL²)`` (shear flexibility), clamped
``D = Θ = 0`` at ``X = 0`` and free ``∂Θ/∂X = κ``, ``∂D/∂X = Θ`` at ``X = 1``
(bending moment ``M ∝ Θ' − κ`` and shear force ``Q ∝ D' − Θ`` vanish). The free modes
``(W_n, Θ_n)`` with frequencies ``ω_n`` solve

    s⁻² (W'' − Θ') + ω² W = 0,    Θ'' + s⁻² (W' − Θ) + r² ω² Θ = 0,

and are orthonormal under the mass inner product ``⟨u, v⟩ = ∫₀¹ (u_W v_W + r² u_Θ v_Θ) dX``.
The characteristic roots ``λ`` of ``e^{λX}`` satisfy ``λ⁴ + ω²(r² + s²)λ² − ω²(1 − r²s²ω²) = 0``
(S. M. Han, H. Benaroya, T. Wei, J. Sound Vib. 225(5), 1999): ``λ = ±i b`` with

    b² = [ω²(r² + s²) + sqrt(ω⁴(r² − s²)² + 4ω²)]/2,     and ``λ² = σ = ω²(1 − r²s²ω²)/b²``.

Below the critical frequency ``ω_c = 1/(rs)`` σ > 0 and the other pair is hyperbolic,
``λ = ±a``, ``a = √σ``; above it σ < 0 and it is a second trigonometric pair ``λ = ±i a'``,
``a' = √(−σ)`` (the second spectrum). A solution ``W = e^{λX}`` has ``Θ = (λ² + s²ω²)/λ e^{λX}``.

Frequency equation (derived in docs/timoshenko.md): with ``A = σ + s²ω²`` and
``B = b² − s²ω²``, the clamped-free boundary conditions on
``W = C₁ cosh aX + C₂ sinh aX + C₃ cos bX + C₄ sin bX`` have a non-trivial solution when

    G(ω) = 2A + ((A² + B²)/B) cosh a cos b + A sin b (a sinh a / b − b sinh a / a) = 0,

an even function of ``a`` and so analytic in σ on both sides of ``ω_c``
(``cosh a → cos a'``, ``a sinh a → −a' sin a'``, ``sinh a/a → sin a'/a'``). Its EB limit
``r, s → 0`` (``A = B = α²``, ``a = b = α``) is ``2α²(1 + cosh α cos α)``. Below ``ω_c`` we divide
it by ``cosh a``, which leaves no cancellation (the EB analogue is ``cos α + sech α``), bracket
its sign changes on a fine grid in ``b`` (which increases with ω) and bisect to the last bit.
The mode shapes are the null vector of the 4×4 boundary matrix in the
bounded basis ``e^{−a(1−X)}, e^{−aX}`` (or ``cos a'X, sin a'X``), ``cos bX, sin bX``, normalised
by composite Gauss–Legendre quadrature of the mass norm; the sign makes ``Θ_n'(0) > 0``, which is
the paper's sign of ``Ψ_n`` in the EB limit.

Everything here is computed once in numpy float64 for the static ``(n_modes, r², s²)`` and cached;
the mode shapes are then evaluated in JAX (any X, jit/vmap/grad in everything but r², s²).
"""

from __future__ import annotations

import functools
import math
from typing import Any, ClassVar

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
from jax.typing import ArrayLike, DTypeLike

from ._modes import BeamBasis, BeamTheory, EulerBernoulli, _check_count
from ._validate import static_float

__all__ = [
    "Timoshenko",
    "TimoshenkoBasis",
    "cowper_shear_coefficient",
    "timoshenko_critical_frequency",
    "timoshenko_frequencies",
]

#: The largest number of Timoshenko modes (the spectrum and shapes are computed eagerly).
MAX_MODES = 2000


def cowper_shear_coefficient(poisson_ratio: Any) -> Any:
    """Cowper's shear coefficient of a rectangular section, ``k = 10(1 + ν)/(12 + 11ν)``.

    G. R. Cowper, J. Appl. Mech. 33 (1966). ``ν = 0.5`` (an incompressible elastomer) gives
    ``k = 6/7 = 0.857``; ``ν = 0.3`` gives 0.850.

    Args:
        poisson_ratio: ``ν`` (dimensionless), in ``(−1, 0.5]``.
    """
    return 10.0 * (1.0 + poisson_ratio) / (12.0 + 11.0 * poisson_ratio)


def _check_group(name: str, value: object) -> float:
    if isinstance(value, bool) or not isinstance(value, int | float | np.integer | np.floating):
        raise TypeError(f"{name} must be a real number (static), got {value!r}")
    number = float(value)
    if not (math.isfinite(number) and 0.0 <= number <= 1.0):
        raise ValueError(f"{name} must be finite and in [0, 1], got {number!r}")
    return number


def timoshenko_critical_frequency(rotary_inertia: float, shear_flexibility: float) -> float:
    """``ω_c = 1/(r s)`` in units of ``Ω`` (``inf`` when ``r = 0`` or ``s = 0``).

    Above ``ω_c`` the hyperbolic pair of characteristic roots becomes trigonometric and the
    second spectrum appears.
    """
    r2 = _check_group("rotary_inertia", rotary_inertia)
    s2 = _check_group("shear_flexibility", shear_flexibility)
    product = r2 * s2
    return math.inf if product == 0.0 else 1.0 / math.sqrt(product)


def _omega2_from_b(b: np.ndarray, r2: float, s2: float) -> np.ndarray:
    """``ω²`` with ``λ = i b`` a characteristic root (the smaller root of a quadratic in ω²)."""
    b2 = b * b
    u = 1.0 + (r2 + s2) * b2
    disc = np.sqrt((r2 - s2) ** 2 * b2 * b2 + 2.0 * (r2 + s2) * b2 + 1.0)
    omega2: np.ndarray = 2.0 * b2 * b2 / (u + disc)
    return omega2


def _frequency_function(b: np.ndarray, r2: float, s2: float) -> np.ndarray:
    """``G(ω(b))`` (module docstring), divided by ``cosh a`` below the critical frequency."""
    w2 = _omega2_from_b(b, r2, s2)
    sigma = w2 * (1.0 - r2 * s2 * w2) / (b * b)
    A = sigma + s2 * w2
    B = b * b - s2 * w2
    below = sigma >= 0.0
    a = np.sqrt(np.abs(sigma))
    small = a < 1e-4
    a_safe = np.where(small, 1.0, a)
    # Below ω_c every term is divided by cosh a; above, a → i a' continues it analytically:
    # cosh a → cos a', a sinh a → −a' sin a', sinh(a)/a → sin(a')/a'.
    sech = np.where(below, 1.0 / np.cosh(np.minimum(a, 700.0)), 1.0)
    ch = np.where(below, 1.0, np.cos(a))
    a_sh = np.where(below, a * np.tanh(a), -a * np.sin(a))
    sinc = np.where(
        small, 1.0 + sigma / 6.0, np.where(below, np.tanh(a) / a_safe, np.sin(a) / a_safe)
    )
    value: np.ndarray = (
        2.0 * A * sech
        + (A * A + B * B) / B * ch * np.cos(b)
        + A * np.sin(b) * (a_sh / b - b * sinc)
    )
    return value


@functools.lru_cache(maxsize=32)
def _roots_b(n_modes: int, r2: float, s2: float) -> np.ndarray:
    """The first ``n_modes`` roots of F in the variable b, to the last bit (bisection)."""
    step = 0.005
    start = 0.05
    found: list[np.ndarray] = []
    count = 0
    while count < n_modes:
        grid = start + step * np.arange(200_001)
        values = _frequency_function(grid, r2, s2)
        change = np.nonzero(np.sign(values[:-1]) * np.sign(values[1:]) <= 0)[0]
        change = change[values[change] != 0.0]  # an exact zero on the grid is bracketed next
        found.append(np.stack([grid[change], grid[change + 1]], axis=-1))
        count += len(change)
        start = grid[-1]
    brackets = np.concatenate(found)[:n_modes]
    lo, hi = brackets[:, 0].copy(), brackets[:, 1].copy()
    f_lo = _frequency_function(lo, r2, s2)
    for _ in range(80):
        mid = 0.5 * (lo + hi)
        f_mid = _frequency_function(mid, r2, s2)
        left = np.sign(f_mid) == np.sign(f_lo)
        lo = np.where(left, mid, lo)
        f_lo = np.where(left, f_mid, f_lo)
        hi = np.where(left, hi, mid)
        if np.all(hi - lo <= 2.0 * np.spacing(hi)):
            break
    roots: np.ndarray = 0.5 * (lo + hi)
    return roots


# Term order of the bounded basis: e^{−a(1−X)}, e^{−aX}, cos a'X, sin a'X, cos bX, sin bX.
def _terms(X: Any, a: Any, ap: Any, b: Any, derivative: int, xp: Any) -> Any:
    """Basis terms and their X-derivatives, shape ``X.shape + (N, 6)``."""
    k = derivative
    shift = k * (np.pi / 2.0)
    aX, apX, bX = a * X, ap * X, b * X
    return xp.stack(
        [
            a**k * xp.exp(aX - a),
            (-a) ** k * xp.exp(-aX),
            ap**k * xp.cos(apX + shift),
            ap**k * xp.sin(apX + shift),
            b**k * xp.cos(bX + shift),
            b**k * xp.sin(bX + shift),
        ],
        axis=-1,
    )


def _field_coefficients(
    a: np.ndarray, ap: np.ndarray, b: np.ndarray, A: np.ndarray, B: np.ndarray, below: np.ndarray
) -> tuple[np.ndarray, np.ndarray, np.ndarray]:
    """Rotation coefficients of each term for a unit deflection coefficient, shape ``(N, 6)``.

    ``W = e^{λX}`` carries ``Θ = (λ² + s²ω²)/λ e^{λX}``: ``k_a = A/a`` on ``e^{±aX}`` (sign ∓ on
    ``e^{−aX}``), ``cos cX → −k_c sin cX`` and ``sin cX → k_c cos cX`` with ``k_c = (c² − s²ω²)/c``
    (``k_{a'} = −A/a'``, ``k_b = B/b``). The rotation of term j is ``rot[j] ×`` the partner term.
    """
    ka = np.where(below, A / np.where(a > 0, a, 1.0), 0.0)
    kap = np.where(below, 0.0, -A / np.where(ap > 0, ap, 1.0))
    kb = B / b
    return ka, kap, kb


def _rotation_from_deflection(
    cW: np.ndarray, ka: np.ndarray, kap: np.ndarray, kb: np.ndarray
) -> np.ndarray:
    """Rotation coefficients in the same six terms from the deflection coefficients."""
    cT = np.zeros_like(cW)
    cT[:, 0] = ka * cW[:, 0]
    cT[:, 1] = -ka * cW[:, 1]
    cT[:, 3] = -kap * cW[:, 2]  # cos a'X → −k sin a'X
    cT[:, 2] = kap * cW[:, 3]  # sin a'X → k cos a'X
    cT[:, 5] = -kb * cW[:, 4]
    cT[:, 4] = kb * cW[:, 5]
    return cT


def _gauss_legendre(n_panels: int, order: int = 16) -> tuple[np.ndarray, np.ndarray]:
    t, w = np.polynomial.legendre.leggauss(order)
    edges = np.linspace(0.0, 1.0, n_panels + 1)
    half = 0.5 * np.diff(edges)
    nodes = (edges[:-1, None] + half[:, None] * (t[None, :] + 1.0)).ravel()
    weights = (half[:, None] * w[None, :]).ravel()
    return nodes, weights


@functools.lru_cache(maxsize=32)
def _spectrum(n_modes: int, r2: float, s2: float) -> tuple[np.ndarray, ...]:
    """``(ω, a, a', b, cW, cΘ)`` of the first ``n_modes`` normalised modes (numpy float64)."""
    b = _roots_b(n_modes, r2, s2)
    w2 = _omega2_from_b(b, r2, s2)
    sigma = w2 * (1.0 - r2 * s2 * w2) / (b * b)
    below = sigma >= 0.0
    a = np.where(below, np.sqrt(np.abs(sigma)), 0.0)
    ap = np.where(below, 0.0, np.sqrt(np.abs(sigma)))
    A = sigma + s2 * w2
    B = b * b - s2 * w2
    ka, kap, kb = _field_coefficients(a, ap, b, A, B, below)
    # Boundary matrix on the four active terms: W(0), Θ(0), Θ'(1), W'(1) − Θ(1).
    active = np.where(below[:, None], [0, 1, 4, 5], [2, 3, 4, 5])  # (N, 4)
    N = n_modes
    columns = np.zeros((N, 4, 4))
    at0 = _terms(np.float64(0.0), a, ap, b, 0, np)
    at1 = _terms(np.float64(1.0), a, ap, b, 0, np)
    slope1 = _terms(np.float64(1.0), a, ap, b, 1, np)
    scale = np.maximum(b, 1.0)
    for c in range(4):
        cW = np.zeros((N, 6))
        cW[np.arange(N), active[:, c]] = 1.0
        cT = _rotation_from_deflection(cW, ka, kap, kb)
        W0 = np.sum(cW * at0, -1)
        T0 = np.sum(cT * at0, -1)
        dT1 = np.sum(cT * slope1, -1)
        Q1 = np.sum(cW * slope1, -1) - np.sum(cT * at1, -1)
        columns[:, :, c] = np.stack([W0, T0 / scale, dT1 / scale**2, Q1 / scale], axis=-1)
    _, _, vh = np.linalg.svd(columns)
    null = vh[:, -1, :]  # (N, 4)
    cW = np.zeros((N, 6))
    for c in range(4):
        cW[np.arange(N), active[:, c]] = null[:, c]
    cT = _rotation_from_deflection(cW, ka, kap, kb)
    # Mass norm by composite Gauss–Legendre (16 nodes per panel spanning ≤ 1.5 rad).
    norm2 = np.zeros(N)
    for start in range(0, N, 128):
        sl = slice(start, min(start + 128, N))
        panels = int(np.ceil(max(b[sl].max(), ap[sl].max(), 1.0) / 1.5)) + 8
        x, w = _gauss_legendre(panels)
        terms = _terms(x[:, None], a[sl], ap[sl], b[sl], 0, np)  # (Q, n, 6)
        W = np.sum(terms * cW[sl], -1)
        T = np.sum(terms * cT[sl], -1)
        norm2[sl] = w @ (W * W + r2 * T * T)
    curvature0 = np.sum(cT * _terms(np.float64(0.0), a, ap, b, 1, np), -1)
    factor = np.sign(np.where(curvature0 == 0.0, 1.0, curvature0)) / np.sqrt(norm2)
    return (
        np.sqrt(w2),
        a,
        ap,
        b,
        cW * factor[:, None],
        cT * factor[:, None],
    )


def timoshenko_frequencies(
    n_modes: int, rotary_inertia: float, shear_flexibility: float
) -> np.ndarray:
    """Natural frequencies ``ω_n`` (units of Ω) of the clamped-free Timoshenko beam.

    Both spectra, in increasing order (module docstring). ``r = s = 0`` gives the
    Euler–Bernoulli ``α_n²``.

    Args:
        n_modes: number of frequencies, ``1 ≤ n_modes ≤ 2000``.
        rotary_inertia: ``r² = I/(AL²)``, in ``[0, 1]`` (``h²/(12L²)`` for a rectangle).
        shear_flexibility: ``s² = EI/(kGAL²)``, in ``[0, 1]``.

    Returns:
        numpy float64 array of shape ``(n_modes,)``.

    Example:
        >>> import efn_jax
        >>> w = efn_jax.timoshenko_frequencies(3, 3.0e-4, 1.05e-3)
        >>> [round(float(x), 3) for x in w]  # doctest: +SKIP
        [3.505, 21.58, 57.09]
    """
    n_modes = _check_count("n_modes", n_modes, maximum=MAX_MODES)
    r2 = _check_group("rotary_inertia", rotary_inertia)
    s2 = _check_group("shear_flexibility", shear_flexibility)
    return _spectrum(n_modes, r2, s2)[0].copy()


class TimoshenkoBasis(BeamBasis):
    """Clamped-free Timoshenko modes ``(W_n, Θ_n)``: the thick-beam replacement of
    :class:`EulerBernoulliBasis` behind the same interface.

    ``frequencies`` are the ``ω_n`` of both spectra; ``eigenvalues`` are ``√ω_n`` (so that the
    solvers' ``α_n⁴ = ω_n²`` holds); ``shape(X, 0)`` is the deflection ``W_n`` and
    ``shape(X, k ≥ 1)`` the bending fields ``Θ_n^{(k−1)}`` — rotation, bending curvature
    ``Θ_n'`` (the moment kernel an eigen-curvature couples to), ... — which for a slender beam
    are ``W_n^{(k)}``. Orthonormal under ``∫(W_m W_n + r² Θ_m Θ_n) dX``.

    Attributes:
        n_modes: number of modes ``N`` (static, ≤ 2000).
        rotary_inertia: ``r² = I/(AL²)`` (static).
        shear_flexibility: ``s² = EI/(kGAL²)`` (static).

    Example:
        >>> import jax.numpy as jnp, efn_jax
        >>> basis = efn_jax.TimoshenkoBasis(4, 3.0e-4, 1.05e-3)
        >>> basis.shape(jnp.linspace(0, 1, 5), derivative=2).shape
        (5, 4)
    """

    n_modes: int = eqx.field(static=True)
    rotary_inertia: float = eqx.field(static=True, default=0.0)
    shear_flexibility: float = eqx.field(static=True, default=0.0)

    def __check_init__(self) -> None:
        _check_count("n_modes", self.n_modes, maximum=MAX_MODES)
        _check_group("rotary_inertia", self.rotary_inertia)
        _check_group("shear_flexibility", self.shear_flexibility)

    def _data(self) -> tuple[np.ndarray, ...]:
        return _spectrum(self.n_modes, float(self.rotary_inertia), float(self.shear_flexibility))

    @property
    def mass_rotary_weight(self) -> float:
        """``r²``, the weight of ``Θ_mΘ_n`` in the mass inner product."""
        return float(self.rotary_inertia)

    @property
    def critical_frequency(self) -> float:
        """``ω_c = 1/(rs)``: above it the modes belong to both spectra."""
        return timoshenko_critical_frequency(self.rotary_inertia, self.shear_flexibility)

    def frequencies(self, dtype: DTypeLike | None = None) -> jax.Array:
        """``ω_n`` in units of Ω, shape ``(N,)``."""
        return jnp.asarray(self._data()[0], dtype=dtype or jnp.result_type(float))

    def eigenvalues(self, dtype: DTypeLike | None = None) -> jax.Array:
        """``√ω_n`` (the EB ``α_n`` in the limit), shape ``(N,)``."""
        return jnp.asarray(np.sqrt(self._data()[0]), dtype=dtype or jnp.result_type(float))

    def _evaluate(self, X: ArrayLike, derivative: int, rotation: bool) -> jax.Array:
        X = jnp.asarray(X)
        if not jnp.issubdtype(X.dtype, jnp.floating):
            X = X.astype(jnp.result_type(float))
        _, a_np, ap_np, b_np, cW, cT = self._data()
        shape = (1,) * X.ndim + (self.n_modes,)
        a, ap, b = (jnp.asarray(v, dtype=X.dtype).reshape(shape) for v in (a_np, ap_np, b_np))
        terms = _terms(X[..., None], a, ap, b, derivative, jnp)
        coefficients = jnp.asarray(cT if rotation else cW, dtype=X.dtype).reshape(
            (1,) * X.ndim + (self.n_modes, 6)
        )
        out: jax.Array = jnp.sum(terms * coefficients, axis=-1)
        return out

    def deflection(self, X: ArrayLike, derivative: int = 0) -> jax.Array:
        """``W_n^{(k)}(X)``, ``k ∈ {0, …, 4}``, shape ``X.shape + (N,)``."""
        if derivative not in (0, 1, 2, 3, 4):
            raise ValueError(f"derivative must be one of 0, 1, 2, 3, 4, got {derivative!r}")
        return self._evaluate(X, derivative, rotation=False)

    def rotation(self, X: ArrayLike, derivative: int = 0) -> jax.Array:
        """``Θ_n^{(k)}(X)``, ``k ∈ {0, …, 3}``, shape ``X.shape + (N,)``."""
        if derivative not in (0, 1, 2, 3):
            raise ValueError(f"derivative must be one of 0, 1, 2, 3, got {derivative!r}")
        return self._evaluate(X, derivative, rotation=True)


class Timoshenko(BeamTheory):
    """The thick (Timoshenko) beam: shear deformation and rotary inertia.

    Its modes ``(W_n, Θ_n)`` are :class:`TimoshenkoBasis` (module docstring); with
    ``r² = s² = 0`` they are the Euler–Bernoulli modes, which the planner tries first
    (:meth:`simpler`) when it chooses the beam theory of a scene.

    Attributes:
        rotary_inertia: ``r² = I/(AL²)`` (static; ``h²/(12L²)`` for a rectangle; Table I:
            3.0e-4), in ``[0, 1]``.
        shear_flexibility: ``s² = EI/(kGAL²)`` (static; Table I: 1.05e-3), in ``[0, 1]``.

    Example:
        >>> import efn_jax as ej
        >>> thick = ej.Timoshenko(rotary_inertia=3.0e-4, shear_flexibility=1.05e-3)
        >>> model = ej.Model(tau=1e-2, zeta=0.11, beam=thick, n_modes=4)
        >>> model.beam.name, model.basis.n_modes
        ('timoshenko', 4)
    """

    rotary_inertia: float = eqx.field(static=True, default=0.0, converter=static_float)
    shear_flexibility: float = eqx.field(static=True, default=0.0, converter=static_float)

    name: ClassVar[str] = "timoshenko"
    title: ClassVar[str] = "Timoshenko"
    max_modes: ClassVar[int] = MAX_MODES
    fidelity: ClassVar[int] = 1
    rotation_is_slope: ClassVar[bool] = False
    symbols: ClassVar[dict[str, str]] = {"rotary_inertia": "r²", "shear_flexibility": "s²"}

    def __check_init__(self) -> None:
        _check_group("Timoshenko.rotary_inertia", self.rotary_inertia)
        _check_group("Timoshenko.shear_flexibility", self.shear_flexibility)

    @classmethod
    def check_parameter(cls, label: str, value: float) -> float:
        """``r²`` and ``s²`` are finite and in ``[0, 1]``."""
        return _check_group(label, value)

    def basis(self, n_modes: int) -> TimoshenkoBasis:
        """:class:`TimoshenkoBasis` of ``n_modes`` modes with this beam's ``r²``, ``s²``."""
        return TimoshenkoBasis(n_modes, self.rotary_inertia, self.shear_flexibility)

    def frequencies(self, n_modes: int) -> np.ndarray:
        """:func:`timoshenko_frequencies` (numpy float64, cached)."""
        return timoshenko_frequencies(n_modes, self.rotary_inertia, self.shear_flexibility)

    @classmethod
    def from_actuator(cls, actuator: Any) -> Timoshenko:
        """``r²``, ``s²`` from :meth:`Actuator.beam_parameters` (Poisson ratio, shear coefficient)."""
        return cls(**actuator.beam_parameters())

    def simpler(self) -> tuple[BeamTheory, ...]:
        """The Euler–Bernoulli beam (``r², s² → 0``)."""
        return (EulerBernoulli(),)

    @property
    def critical_frequency(self) -> float:
        """``ω_c = 1/(rs)``: above it the modes belong to both spectra."""
        return timoshenko_critical_frequency(self.rotary_inertia, self.shear_flexibility)
