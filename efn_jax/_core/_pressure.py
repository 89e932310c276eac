"""Pressure field in the sealed channel: modal series, image series and harmonic response.

All functions solve the channel diffusion problem (13) in beam time ``T``,

    ∂P/∂T = (1/τ) ∂²P/∂X_f²,   P(0, T) = P_in(T),   ∂P/∂X_f(1, T) = 0,   P(X_f, 0) = 0,

for ``0 ≤ X_f ≤ 1`` (eqs. (18)–(22)). Internally everything is written in the fluid time
``t = T/τ`` (the paper's ``T_f``), the fluid frequency ``ω = ντ`` and the inlet rate
``a = τ/δ``.

Two representations are combined, switched per element by ``t``:

* the **modal series** (19)–(22), ``P = P_in + Σ_m B_m sin(β_m X_f)``, ``β_m = (2m − 1)π/2``,
  which converges like ``e^{−β_m² t}`` and is used for ``t ≥ t*``;
* the **method of images**: the Dirichlet end ``X_f = 0`` is reflected oddly and the sealed end
  ``X_f = 1`` evenly, so the half-line solution with source distance ``c`` is summed over
  ``c = 2n + X_f`` (sign ``(−1)^n``) and ``c = 2n + 2 − X_f`` (sign ``(−1)^n``). Each term decays
  like ``e^{−c²/(4t)}``; it is used for ``t < t*``.

For ``t* ≤ 0.05`` both series are accurate to rounding with the term counts used here
(``e^{−β_65² t*} < e^{−80}`` for the modal tail, ``erfc(3/(2√t*)) < 1e−20`` for the image tail),
so the switch is invisible.

The exponential and sine inlets need ``erfc`` of complex argument in the image series. JAX has no
complex ``erfc``, so we use the Faddeeva function ``w(z) = e^{−z²} erfc(−iz)`` on the closed upper
half-plane, evaluated with Weideman's rational expansion (SIAM J. Numer. Anal. 31, 1497 (1994)),
``N = 40`` terms: measured against ``scipy.special.wofz`` its absolute error is ≤ 1.2e−15 on
``Im z ≥ 0``. Every image term is written as ``e^{−x²} w(·)`` with ``x = c/(2√t) ≥ 0`` (the
growing factors ``e^{±c√(iω)}``, ``e^{iωt}`` cancel analytically), so nothing overflows.
"""

from __future__ import annotations

import functools
from collections.abc import Callable

import jax
import jax.numpy as jnp
import numpy as np
from jax.scipy.special import erfc
from jax.typing import ArrayLike
from numpy import dtype as DType

from ._modes import pressure_wavenumbers
from ._validate import is_concrete

__all__ = [
    "harmonic_pressure",
    "harmonic_pressure_series",
    "release_pressure",
    "sine_pressure",
    "smoothed_step_pressure",
    "step_pressure",
]

#: Number of modal terms in every modal branch.
N_MODES = 64
#: Fluid-time switch ``t* = T/τ`` between the image series (below) and the modal series (above)
#: for the step and smoothed-step inlets.
T_SWITCH = 0.02
#: Image pairs for the step / smoothed step (two suffice for ``t ≤ 0.05``; four for margin).
N_IMAGES = 4
#: Image pairs for the smoothed step, whose image branch reaches t = 1 (erfc(6.5) < 1e−19).
N_IMAGES_SMOOTH = 8
#: Image pairs for the sine inlet (the oscillatory image factor ``e^{−c√(iω)}`` needs more).
N_IMAGES_SINE = 24
#: Terms of the Weideman expansion of the Faddeeva function.
_N_FADDEEVA = 40


# --------------------------------------------------------------------------------------------
# Helpers
# --------------------------------------------------------------------------------------------


@functools.lru_cache(maxsize=4)
def _weideman_coefficients(n: int) -> tuple[np.ndarray, float]:
    """Weideman's coefficients ``a_k`` and scale ``L`` (his MATLAB ``cef``), in float64."""
    m = 2 * n
    k = np.arange(-m + 1, m)
    L = np.sqrt(n / np.sqrt(2.0))
    t = L * np.tan(k * np.pi / (2 * m))
    f = np.concatenate([[0.0], np.exp(-(t**2)) * (L**2 + t**2)])
    a = np.real(np.fft.fft(np.fft.fftshift(f))) / (2 * m)
    return np.flipud(a[1 : n + 1]), float(L)


def _faddeeva_uhp(z: jax.Array) -> jax.Array:
    """Faddeeva ``w(z) = e^{−z²} erfc(−iz)`` for ``Im z ≥ 0`` (Weideman, N = 40).

    Absolute error ≤ 1.2e−15 (complex128) on the closed upper half-plane; the rational form
    ``(L + iz)/(L − iz)`` is singular only at ``z = −iL`` in the lower half-plane, so callers must
    (and do) pass ``Im z ≥ 0`` only.
    """
    a, L = _weideman_coefficients(_N_FADDEEVA)
    rdtype = np.finfo(z.dtype).dtype
    den = L - 1j * z
    Z = (L + 1j * z) / den
    # Horner as a scan: unrolling 40 complex multiply-adds makes second derivatives slow to
    # compile (≈9 s on CPU); the scan keeps the graph small.
    coefficients = jnp.asarray(a, rdtype)
    p, _ = jax.lax.scan(lambda p, c: (p * Z + c, None), jnp.zeros_like(Z), coefficients)
    w: jax.Array = 2.0 * p / (den * den) + (1.0 / np.sqrt(np.pi)) / den
    return w


def _float_dtype(*args: ArrayLike) -> DType:
    return jnp.result_type(float, *[jnp.asarray(a).dtype for a in args])


def _prepare(*args: ArrayLike) -> list[jax.Array]:
    """Convert to a common float dtype and broadcast explicitly (rank promotion may be 'raise')."""
    dtype = _float_dtype(*args)
    arrays = [jnp.asarray(a, dtype) for a in args]
    return jnp.broadcast_arrays(*arrays)


def _modes(X: jax.Array, n_modes: int) -> tuple[jax.Array, jax.Array]:
    """``β_m`` shaped ``(1,)*X.ndim + (M,)`` and ``sin(β_m X)`` shaped ``X.shape + (M,)``.

    Equivalent to ``_modes.pressure_mode``, but with β reshaped explicitly: that function's
    ``X[..., None] * β`` is an implicit rank promotion for ``X.ndim ≥ 1`` and raises under
    ``jax_numpy_rank_promotion="raise"``.
    """
    beta = pressure_wavenumbers(n_modes, dtype=X.dtype).reshape((1,) * X.ndim + (n_modes,))
    return beta, jnp.sin(X[..., None] * beta)


def _image_sum(kernel: Callable[[jax.Array], jax.Array], X: jax.Array, n_images: int) -> jax.Array:
    """``K(X) + Σ_n (−1)^n [K(2n + 2 − X) − K(2n + 2 + X)]`` with the images on a trailing axis.

    Each pair is differenced before summing, so at ``X = 0`` every pair is exactly 0 and the
    inlet value ``K(0)`` is reproduced exactly. ``kernel`` maps distances ``c`` (shape
    ``X.shape + (k,)``) to values of the same shape.
    """
    n = jnp.arange(n_images, dtype=X.dtype).reshape((1,) * X.ndim + (n_images,))
    sign = jnp.where(n % 2 == 0, 1.0, -1.0).astype(X.dtype)
    Xe = X[..., None]
    shape = (*X.shape, n_images)
    # One kernel call on all distances (a third of the graph, hence of the compile time).
    c = jnp.concatenate(
        [
            Xe,
            jnp.broadcast_to(2.0 * n + 2.0, shape) - Xe,
            jnp.broadcast_to(2.0 * n + 2.0, shape) + Xe,
        ],
        axis=-1,
    )
    K = kernel(c)
    pairs = K[..., 1 : n_images + 1] - K[..., n_images + 1 :]
    return K[..., 0] + jnp.sum(sign * pairs, axis=-1)


def _phi(z: jax.Array) -> jax.Array:
    """``(1 − e^{−z})/z`` for ``z ≥ 0``, 1 at 0, without 0/0 and with finite gradients."""
    small = z < 1e-6
    zs = jnp.where(small, 1.0, z)
    return jnp.where(small, 1.0 - z / 2.0 + z * z / 6.0, -jnp.expm1(-zs) / zs)


def _check(name: str, value: ArrayLike, *, positive: bool, what: str) -> None:
    """Raise ``ValueError`` if a concrete ``value`` is not finite and > 0 (or ≥ 0)."""
    if not is_concrete(value):
        return  # traced inside someone else's jit: the caller is responsible
    v = np.asarray(value, dtype=np.float64)
    ok = np.isfinite(v) & ((v > 0) if positive else (v >= 0))
    if not np.all(ok):
        bad = v[~ok] if v.ndim else v
        raise ValueError(f"{name} must be {what}, got {name}={bad.ravel()[:4].tolist()}")


def _check_tau(tau: ArrayLike) -> None:
    _check("tau", tau, positive=True, what="finite and > 0 (range (0, inf))")


# --------------------------------------------------------------------------------------------
# Step inlet
# --------------------------------------------------------------------------------------------


def _step_modal(X: jax.Array, t: jax.Array, n_modes: int = N_MODES) -> jax.Array:
    """Modal series ``1 − Σ (2/β_m) e^{−β_m² t} sin(β_m X)`` (fluid time ``t``)."""
    beta, sines = _modes(X, n_modes)
    terms = (2.0 / beta) * jnp.exp(-(beta * beta) * t[..., None]) * sines
    return 1.0 - jnp.sum(terms, axis=-1)


def _step_images(X: jax.Array, t: jax.Array, n_images: int = N_IMAGES) -> jax.Array:
    """Image series, grouped so that ``P(0, t) = 1`` exactly:

    ``erfc(X/2√t) + Σ_n (−1)^n [erfc((2n+2−X)/2√t) − erfc((2n+2+X)/2√t)]``.
    """
    r = (0.5 / jnp.sqrt(t))[..., None]
    return _image_sum(lambda c: erfc(c * r), X, n_images)


@jax.jit
def _step_pressure(X_f: ArrayLike, T: ArrayLike, tau: ArrayLike) -> jax.Array:
    """Jitted core of :func:`step_pressure` (no input checks; ``tau`` may be traced)."""
    X, T, tau = _prepare(X_f, T, tau)
    t = T / tau
    use_images = t < T_SWITCH
    # Double where: each branch only ever sees arguments where it is finite and accurate.
    t_img = jnp.where(use_images & (t > 0), t, T_SWITCH)
    t_mod = jnp.where(use_images, T_SWITCH, t)
    P = jnp.where(use_images, _step_images(X, t_img), _step_modal(X, t_mod))
    return jnp.where(t > 0, P, jnp.zeros_like(P))


def step_pressure(X_f: ArrayLike, T: ArrayLike, tau: ArrayLike) -> jax.Array:
    """Channel pressure for a unit step inlet ``P_in(T) = H(T)``.

    Solves ``∂P/∂T = (1/τ) ∂²P/∂X_f²`` with ``P(0, T) = H(T)``, ``∂P/∂X_f(1, T) = 0``,
    ``P(X_f, 0) = 0`` (eqs. (13), (18)–(22)). With ``t = T/τ``:

    * ``t ≥ 0.02``: modal series ``P = 1 − Σ_{m=1}^{64} (2/β_m) e^{−β_m² t} sin(β_m X_f)``;
    * ``0 < t < 0.02``: image series
      ``P = Σ_n (−1)^n [erfc((2n + X_f)/2√t) + erfc((2n + 2 − X_f)/2√t)]`` (4 pairs);
    * ``t ≤ 0``: exactly 0.

    Accuracy: ≤ 1e−14 absolute in float64 for all ``t`` (measured against a 40-digit mpmath
    evaluation for ``t ∈ [1e−8, 1e3]``); ``P(0, T) = 1`` exactly for ``T > 0``. Gradients with
    respect to ``tau``, ``T`` and ``X_f`` are finite everywhere (both branches get safe inputs).

    Args:
        X_f: channel coordinate ``x_f/l`` in ``[0, 1]`` (dimensionless); broadcasts with ``T``.
        T: beam time ``Ωt`` (dimensionless).
        tau: ``τ = Ω t_f*``, ratio of fluid to beam time scale, finite and > 0 (broadcastable).

    Returns:
        ``P/P̄`` with the broadcast shape of the inputs.

    Raises:
        ValueError: if a concrete ``tau`` is not finite and positive.

    Example:
        >>> import jax.numpy as jnp, efn_jax as p
        >>> float(p.step_pressure(0.0, 1.0, 0.1))
        1.0
    """
    _check_tau(tau)
    pressure: jax.Array = _step_pressure(X_f, T, tau)
    return pressure


@jax.jit
def _release_pressure(X_f: ArrayLike, T: ArrayLike, tau: ArrayLike) -> jax.Array:
    """Jitted core of :func:`release_pressure`."""
    pressure: jax.Array = 1.0 - _step_pressure(X_f, T, tau)
    return pressure


def release_pressure(X_f: ArrayLike, T: ArrayLike, tau: ArrayLike) -> jax.Array:
    """Channel pressure after the inlet is released: ``P_in = 1`` for ``T < 0``, 0 after.

    The channel is in the steady state ``P ≡ 1`` before ``T = 0``; by linearity
    ``P = 1 − step_pressure(X_f, T, tau)`` (same method, switch and accuracy, ≤ 1e−14).

    Args:
        X_f: channel coordinate in ``[0, 1]``; broadcasts with ``T``.
        T: beam time (dimensionless).
        tau: fluid time scale ``τ > 0``.

    Returns:
        ``P/P̄``, broadcast shape; 1 for ``T ≤ 0``.

    Example:
        >>> import efn_jax as p
        >>> float(p.release_pressure(0.5, -1.0, 1.0))
        1.0
    """
    _check_tau(tau)
    pressure: jax.Array = _release_pressure(X_f, T, tau)
    return pressure


# --------------------------------------------------------------------------------------------
# Smoothed step 1 − e^{−T/δ}
# --------------------------------------------------------------------------------------------

# Σ_m 2 sin(β_m X)/β_m^{2k+1} = u_k(X), with −u_k'' = u_{k−1}, u_k(0) = u_k'(1) = 0, u_0 = 1.
_U_POLYS = (
    lambda X: X - X**2 / 2.0,
    lambda X: X / 3.0 - X**3 / 6.0 + X**4 / 24.0,
    lambda X: 2.0 * X / 15.0 - X**3 / 18.0 + X**5 / 120.0 - X**6 / 720.0,
)


def _smoothed_modal(X: jax.Array, t: jax.Array, a: jax.Array, n_modes: int = N_MODES) -> jax.Array:
    """Modal series for ``P_in = 1 − e^{−at}`` (fluid time), with a closed-form tail.

    ``B_m = −(2/β)·a·(e^{−at} − e^{−β²t})/(β² − a) = −(2/β)·a·t·e^{−min(a,β²)t}·φ(|β² − a| t)``,
    ``φ(z) = (1 − e^{−z})/z``: no 0/0 at the resonance ``a = β_m²``, no overflow.
    The modes ``m > 64`` contribute ``−(2/β) e^{−at} a/(β² − a)`` (their ``e^{−β²t}`` part is
    below ``e^{−800}`` for ``t ≥ t*``); expanding in ``a/β²`` and summing with the polynomials
    ``u_k`` gives the tail to ``O(a⁴ Σ_{m>64} β_m^{−9}) ≈ 3e−20 a⁴`` (times ``e^{−at}``). Without it
    the 64-term series would be wrong by up to ``8e−6·a·e^{−at}`` for a slow inlet.
    """
    beta, sines = _modes(X, n_modes)
    b2 = beta * beta
    tt, aa = t[..., None], a[..., None]
    lam_min = jnp.minimum(aa, b2)
    B = -(2.0 / beta) * aa * tt * jnp.exp(-lam_min * tt) * _phi(jnp.abs(b2 - aa) * tt)
    P = -jnp.expm1(-a * t) + jnp.sum(B * sines, axis=-1)
    # Tail: −e^{−at} Σ_k a^k [u_k(X) − Σ_{m≤M} 2 sin(β X)/β^{2k+1}]  (valid for a < β_{M+1}²).
    beta_next = (2 * n_modes + 1) * np.pi / 2.0
    converges = a < 0.25 * beta_next**2
    a_s = jnp.where(converges, a, 0.0)
    tail = jnp.zeros_like(P)
    for k in range(len(_U_POLYS), 0, -1):  # Horner in a
        partial = jnp.sum(2.0 * sines / beta ** (2 * k + 1), axis=-1)
        tail = a_s * (tail + _U_POLYS[k - 1](X) - partial)
    return P - jnp.exp(-a_s * t) * tail


def _smoothed_switch(a: jax.Array) -> jax.Array:
    """Fluid-time switch for ``1 − e^{−at}``: ``t* = clip(40/a, 0.02, 1)``.

    In the modal branch either ``e^{−at} < e^{−40}`` (fast inlet) or ``a ≤ 40``, where the
    three-term tail correction is good to ~1e−13; for ``a ≫ 40`` near ``t ~ 1/a`` the 64-mode
    tail cannot be corrected without cancellation, so the image series (valid to ``t = 1``
    with 8 pairs) is kept there instead.
    """
    return jnp.clip(40.0 / a, T_SWITCH, 1.0)


def _smoothed_images(
    X: jax.Array, t: jax.Array, a: jax.Array, n_images: int = N_IMAGES_SMOOTH
) -> jax.Array:
    """Image series for ``P_in = 1 − e^{−at}``.

    Duhamel's integral of one half-line image ``erfc(c/2√t)`` against ``a e^{−at}`` is
    ``I(c) = erfc(x) − e^{−at}·Re[e^{−ic√a} erfc(x − i√(at))]``, ``x = c/(2√t)``, which with
    ``erfc(z) = e^{−z²} w(iz)`` becomes ``I(c) = erfc(x) − e^{−x²} Re w(√(at) + ix)``:
    bounded, argument in the upper half-plane, and ``I(0) = 1 − e^{−at}`` (= P_in).
    """
    r = (0.5 / jnp.sqrt(t))[..., None]
    y = jnp.sqrt(a * t)[..., None]

    def I(c: jax.Array) -> jax.Array:  # noqa: E743 - the paper's notation
        x = c * r
        return erfc(x) - jnp.exp(-x * x) * jnp.real(_faddeeva_uhp(y + 1j * x))

    return _image_sum(I, X, n_images)


@jax.jit
def _smoothed_step_pressure(
    X_f: ArrayLike, T: ArrayLike, tau: ArrayLike, delta: ArrayLike
) -> jax.Array:
    """Jitted core of :func:`smoothed_step_pressure` (no input checks)."""
    X, T, tau, delta = _prepare(X_f, T, tau, delta)
    t = T / tau
    a = tau / delta
    t_star = _smoothed_switch(a)
    use_images = t < t_star
    t_img = jnp.where(use_images & (t > 0), t, t_star)
    t_mod = jnp.where(use_images, t_star, t)
    P = jnp.where(use_images, _smoothed_images(X, t_img, a), _smoothed_modal(X, t_mod, a))
    return jnp.where(t > 0, P, jnp.zeros_like(P))


def smoothed_step_pressure(
    X_f: ArrayLike, T: ArrayLike, tau: ArrayLike, delta: ArrayLike
) -> jax.Array:
    """Channel pressure for the smoothed step inlet ``P_in(T) = 1 − e^{−T/δ}`` (``T ≥ 0``).

    Solves (13) with ``P(0, T) = P_in(T)``, ``∂P/∂X_f(1, T) = 0``, ``P(X_f, 0) = 0``. With
    ``t = T/τ`` and ``a = τ/δ``:

    * ``t ≥ t* = clip(40δ/τ, 0.02, 1)``: modal series (22) in closed form,
      ``B_m = −(2/β_m) a (e^{−at} − e^{−β_m² t})/(β_m² − a)``, evaluated as
      ``−(2/β_m) a t e^{−min(a, β_m²) t} (1 − e^{−|β_m² − a| t})/(|β_m² − a| t)`` (no 0/0 at
      ``a = β_m²``), 64 modes plus the closed-form tail of modes ``m > 64``;
    * ``0 < t < t*``: image series of the Duhamel integral (8 pairs),
      ``I(c) = erfc(x) − e^{−x²} Re w(√(at) + ix)``, ``x = c/(2√t)``, ``w`` the Faddeeva function;
    * ``t ≤ 0``: exactly 0.

    Accuracy (float64, measured against mpmath, ``t ∈ [1e−8, 1e3]``,
    ``δ/τ ∈ {1e−3, 1, 1e3}``): ≤ 1e−13 absolute. ``δ → 0`` tends to :func:`step_pressure`.

    Args:
        X_f: channel coordinate in ``[0, 1]``; broadcasts with ``T``.
        T: beam time (dimensionless).
        tau: fluid time scale ``τ > 0``.
        delta: inlet rise time ``δ > 0`` in beam-time units.

    Returns:
        ``P/P̄``, broadcast shape.

    Raises:
        ValueError: if a concrete ``tau`` or ``delta`` is not finite and positive.

    Example:
        >>> import efn_jax as p
        >>> round(float(p.smoothed_step_pressure(0.0, 1.0, 1.0, 1.0)), 6)
        0.632121
    """
    _check_tau(tau)
    _check("delta", delta, positive=True, what="finite and > 0 (range (0, inf))")
    pressure: jax.Array = _smoothed_step_pressure(X_f, T, tau, delta)
    return pressure


# --------------------------------------------------------------------------------------------
# Harmonic response
# --------------------------------------------------------------------------------------------


def _harmonic(X: jax.Array, omega: jax.Array) -> jax.Array:
    """``cosh(s(1 − X))/cosh s``, ``s = √(iω)``, from decaying exponentials (``ω = ντ ≥ 0``)."""
    cdtype = jnp.result_type(X.dtype, jnp.complex64)
    small = omega < 1e-6
    om = jnp.where(small, 1.0, omega)
    r = jnp.sqrt(om / 2.0)
    s = (r + 1j * r).astype(cdtype)  # principal root of iω, Re s ≥ 0
    exact = (jnp.exp(-s * X) + jnp.exp(-s * (2.0 - X))) / (1.0 + jnp.exp(-2.0 * s))
    # |s|² < 1e−6: the field is analytic in s² = iω; Taylor to O(ω³) keeps ∂/∂ω finite at 0.
    z = (1j * omega).astype(cdtype)
    u = 1.0 - X
    taylor = 1.0 + z * (u * u - 1.0) / 2.0 + z * z * (u**4 / 24.0 - u * u / 4.0 + 5.0 / 24.0)
    return jnp.where(small, taylor, exact)


@jax.jit
def _harmonic_pressure(X_f: ArrayLike, nu: ArrayLike, tau: ArrayLike) -> jax.Array:
    """Jitted core of :func:`harmonic_pressure`."""
    X, nu, tau = _prepare(X_f, nu, tau)
    return _harmonic(X, nu * tau)


def harmonic_pressure(X_f: ArrayLike, nu: ArrayLike, tau: ArrayLike) -> jax.Array:
    """Exact steady harmonic pressure ``P/P̄`` for the inlet ``P̄ e^{iνT}`` (no modal truncation).

    ``P/P̄ = cosh(s(1 − X_f))/cosh s``, ``s = √(iντ)`` (principal root), the exact solution of
    ``iν P = (1/τ) P''``, ``P(0) = 1``, ``P'(1) = 0``. Evaluated as
    ``(e^{−sX_f} + e^{−s(2 − X_f)})/(1 + e^{−2s})``: every exponential decays, so it is finite
    and ``|P| ≤ 1`` for any ``ντ`` (tested to 1e8; at large ``ντ`` it is the boundary layer
    ``e^{−sX_f}``). For ``ντ < 1e−6`` a Taylor expansion in ``s²`` is used (error ``< 1e−17``),
    so the value is 1 at ``ν = 0`` and gradients there are finite.

    Args:
        X_f: channel coordinate in ``[0, 1]``; broadcasts with ``nu``.
        nu: excitation frequency ``ω/Ω`` (beam units), finite and ≥ 0.
        tau: fluid time scale ``τ > 0``.

    Returns:
        Complex array (complex128 for float64 inputs), broadcast shape.

    Example:
        >>> import efn_jax as p
        >>> complex(p.harmonic_pressure(0.5, 0.0, 1.0))
        (1+0j)
    """
    _check_tau(tau)
    _check("nu", nu, positive=False, what="finite and >= 0 (range [0, inf))")
    pressure: jax.Array = _harmonic_pressure(X_f, nu, tau)
    return pressure


def harmonic_pressure_series(
    X_f: ArrayLike, nu: ArrayLike, tau: ArrayLike, n_modes: int
) -> jax.Array:
    """The paper's modal series (29) for the steady harmonic pressure (a reference for testing).

    ``P/P̄ = 1 − Σ_{m=1}^{M} (2/β_m) (τ_m²ν² + iτ_mν)/(τ_m²ν² + 1) sin(β_m X_f)``,
    ``τ_m = τ/β_m²``, with ``e^{iνT}`` time dependence. This is (29) as printed (with
    ``C_Φ X = X_f``); it follows from the steady solution of (21),
    ``B_m = −(2/β_m) iντ_m/(1 + iντ_m)``, and converges to :func:`harmonic_pressure`:
    its terms fall like ``2ντ/β_m³`` for ``β_m² ≫ ντ``, so the truncation error is about
    ``ντ/(π³M²)`` once ``β_M² ≫ ντ`` (much slower for large ``ντ``).

    Args:
        X_f: channel coordinate in ``[0, 1]``; broadcasts with ``nu``.
        nu: excitation frequency ``ν ≥ 0``.
        tau: fluid time scale ``τ > 0``.
        n_modes: number of terms ``M`` (static).

    Returns:
        Complex array, broadcast shape.

    Example:
        >>> import efn_jax as p
        >>> abs(complex(p.harmonic_pressure_series(0.3, 1.0, 1.0, 2000)
        ...             - p.harmonic_pressure(0.3, 1.0, 1.0))) < 1e-3
        True
    """
    _check_tau(tau)
    _check("nu", nu, positive=False, what="finite and >= 0 (range [0, inf))")
    X, nu, tau = _prepare(X_f, nu, tau)
    beta, sines = _modes(X, n_modes)
    tn = (tau[..., None] / beta**2) * nu[..., None]
    factor = (tn * tn + 1j * tn) / (tn * tn + 1.0)
    return 1.0 - jnp.sum((2.0 / beta) * factor * sines, axis=-1)


# --------------------------------------------------------------------------------------------
# Sine inlet
# --------------------------------------------------------------------------------------------


def _sine_switch(omega: jax.Array) -> jax.Array:
    """Fluid-time switch for the sine: small enough that 24 image pairs cover the oscillatory
    images (``c ≲ t√(2ω) + 12√t``), large enough (≥ 2e−3) that 64 modes have decayed
    (``e^{−β_65² t} < e^{−80}``)."""
    return jnp.clip(20.0 / jnp.sqrt(2.0 * jnp.maximum(omega, 1e-300)), 2e-3, 0.05)


def _sine_modal(X: jax.Array, t: jax.Array, omega: jax.Array, n_modes: int = N_MODES) -> jax.Array:
    """Exact steady state plus modal transient for ``P_in = sin(ωt)``.

    ``P = Im[e^{iωt} H(X)] + Σ_m (2/β_m) ωβ_m²/(β_m⁴ + ω²) e^{−β_m² t} sin(β_m X)``; the transient
    starts from ``−Im H``, which satisfies the boundary conditions, so its coefficients decay
    like ``ω/β³`` (and like ``e^{−β² t}`` in time).
    """
    beta, sines = _modes(X, n_modes)
    b2 = beta * beta
    om = omega[..., None]
    C = (2.0 / beta) * om * b2 / (b2 * b2 + om * om)
    transient = jnp.sum(C * jnp.exp(-b2 * t[..., None]) * sines, axis=-1)
    steady = jnp.imag(jnp.exp(1j * omega * t) * _harmonic(X, omega))
    return steady + transient


def _sine_images(
    X: jax.Array, t: jax.Array, omega: jax.Array, n_images: int = N_IMAGES_SINE
) -> jax.Array:
    """Image series for ``P_in = sin(ωt) = Im e^{iωt}``.

    One half-line image at distance ``c`` responds to ``e^{iωt}H(t)`` with (Carslaw & Jaeger)
    ``G(c) = ½ e^{iωt}[e^{−cs} erfc(x − q) + e^{cs} erfc(x + q)]``, ``s = √(iω)``, ``q = s√t``,
    ``x = c/(2√t)``. With ``erfc(z) = e^{−z²} w(iz)`` the exponentials cancel:
    ``e^{iωt} e^{cs} erfc(x + q) = e^{−x²} w(i(x + q))``, and for ``Re(x − q) ≥ 0``
    ``e^{iωt} e^{−cs} erfc(x − q) = e^{−x²} w(i(x − q))``; otherwise ``erfc(z) = 2 − erfc(−z)``
    gives ``2 e^{iωt − cs} − e^{−x²} w(i(q − x))``. All ``w`` arguments lie in ``Im ≥ 0``.
    """
    r = (0.5 / jnp.sqrt(t))[..., None]
    rt = jnp.sqrt(omega / 2.0)[..., None]
    s = rt + 1j * rt
    q = s * jnp.sqrt(t)[..., None]
    phase = 1j * (omega * t)[..., None]

    def G(c: jax.Array) -> jax.Array:
        x = c * r
        g = jnp.exp(-x * x)
        d = x - q
        right = jnp.real(d) >= 0
        v = jnp.where(right, d, -d)  # keeps the Faddeeva argument in the upper half-plane
        k = c.shape[-1]
        w_both = _faddeeva_uhp(1j * jnp.concatenate([x + q, v], axis=-1))  # one call
        plus, wv = g * w_both[..., :k], g * w_both[..., k:]
        minus = jnp.where(right, wv, 2.0 * jnp.exp(phase - c * s) - wv)
        return 0.5 * (plus + minus)

    return jnp.imag(_image_sum(G, X, n_images))


@jax.jit
def _sine_pressure(X_f: ArrayLike, T: ArrayLike, tau: ArrayLike, nu: ArrayLike) -> jax.Array:
    """Jitted core of :func:`sine_pressure` (no input checks)."""
    X, T, tau, nu = _prepare(X_f, T, tau, nu)
    t = T / tau
    omega_raw = nu * tau
    positive = omega_raw > 0
    omega = jnp.where(positive, omega_raw, 1.0)  # ν = 0 ⇒ P ≡ 0; keep sqrt(ω) differentiable
    t_star = _sine_switch(omega)
    use_images = t < t_star
    t_img = jnp.where(use_images & (t > 0), t, t_star)
    t_mod = jnp.where(use_images, t_star, t)
    P = jnp.where(use_images, _sine_images(X, t_img, omega), _sine_modal(X, t_mod, omega))
    return jnp.where((t > 0) & positive, P, jnp.zeros_like(P))


def sine_pressure(X_f: ArrayLike, T: ArrayLike, tau: ArrayLike, nu: ArrayLike) -> jax.Array:
    """Channel pressure for the inlet ``P_in(T) = sin(νT)`` switched on at ``T = 0``.

    Solves (13) with ``P(0, T) = sin(νT) H(T)``, ``∂P/∂X_f(1, T) = 0``, ``P(X_f, 0) = 0``. With
    ``t = T/τ``, ``ω = ντ`` and the switch ``t* = clip(20/√(2ω), 2e−3, 0.05)``:

    * ``t ≥ t*``: exact steady state ``Im[e^{iνT} H(X_f)]`` (``H`` = :func:`harmonic_pressure`)
      plus the modal transient ``Σ_{m≤64} (2/β_m) ωβ_m²/(β_m⁴ + ω²) e^{−β_m² t} sin(β_m X_f)``;
    * ``0 < t < t*``: image series of the Duhamel integral with the ``e^{iωt}`` kernel, written
      with the Faddeeva function ``w`` (Weideman's rational approximation, abs. error ≤ 1.2e−15),
      24 image pairs;
    * ``t ≤ 0`` or ``ν = 0``: exactly 0.

    Accuracy (float64, measured against mpmath quadrature of the Duhamel integral of the step
    response for ``t ∈ [1e−8, 1e3]``, ``ντ ∈ [1e−4, 1e4]``): ≤ 1e−12 absolute. The image branch
    needs ``t*√(2ω) + 12√t* < 48``, i.e. it stays valid to ``ντ ≈ 3e8``.

    Args:
        X_f: channel coordinate in ``[0, 1]``; broadcasts with ``T``.
        T: beam time (dimensionless).
        tau: fluid time scale ``τ > 0``.
        nu: inlet angular frequency in beam units, finite and ≥ 0.

    Returns:
        ``P/P̄``, broadcast shape.

    Raises:
        ValueError: if a concrete ``tau`` or ``nu`` is out of range.

    Example:
        >>> import efn_jax as p
        >>> import math
        >>> abs(float(p.sine_pressure(0.0, 0.5, 1.0, 2.0)) - math.sin(1.0)) < 1e-14
        True
    """
    _check_tau(tau)
    _check("nu", nu, positive=False, what="finite and >= 0 (range [0, inf))")
    pressure: jax.Array = _sine_pressure(X_f, T, tau, nu)
    return pressure
