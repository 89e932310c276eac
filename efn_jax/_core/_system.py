"""The model as a diagonal linear system, and output assembly shared by every modal solver.

State ``(a, a', b)`` (see :mod:`efn_jax._model`) with input ``u = P_in``:

    b_m' = −λ_m b_m + λ_m c_m u,
    a_n'' + 2ζ a_n' + ω_n² a_n = −ω_n² K (h_n u + Σ_m j_nm b_m).

It is diagonalised in closed form. The pressure coordinates ``y_m = b_m`` are already
eigen-coordinates (eigenvalue ``−λ_m``) once the beam is measured from the part they drive,
``r_n = a_n − Σ_m v_nm b_m`` with ``v_nm = −ω_n² K j_nm / (λ_m² − 2ζλ_m + ω_n²)``; then
``(r_n, s_n = r_n')`` is a free damped oscillator, diagonalised by ``ξ_n = (s_n − p⁻_n r_n)/(p⁺_n − p⁻_n)``
with poles ``p^±_n = −ζ ± i sqrt(ω_n² − ζ²)`` (its conjugate partner is ``ξ̄_n``). Every
coordinate obeys ``z' = μ z + β u``, which is integrated exactly:

* for ``u = Σ_k c_k e^{s_k T}``: ``z(T) = e^{μT} z(0) + β Σ_k c_k E₁(s_k, μ; T)`` with
  ``E₁(x, μ; T) = (e^{xT} − e^{μT})/(x − μ)`` (``closed``);
* for ``u`` linear on ``[T, T + Δ]``: ``z ← e^{μΔ} z + βΔ[u₀ φ₁(μΔ) + (u₁ − u₀) φ₂(μΔ)]``
  (``lti``, first-order hold).

Nothing in this is stiff: the fast pressure modes (``λ_m`` up to ``1e13`` for air) are just
exponentials that have decayed.
"""

from __future__ import annotations

import equinox as eqx
import jax
import jax.numpy as jnp
from jax.typing import ArrayLike

from ._model import Model

__all__ = ["DiagonalSystem", "assemble_outputs", "exp_divided_difference", "phi1", "phi2"]


def _series(z: jax.Array, coefficients: list[float]) -> jax.Array:
    result = jnp.zeros_like(z) + coefficients[-1]
    for c in coefficients[-2::-1]:
        result = result * z + c
    return result


def phi1(z: jax.Array) -> jax.Array:
    """``φ₁(z) = (e^z − 1)/z`` for real or complex z, accurate near 0 and for large ``|z|``.

    Each branch is evaluated at arguments where it is finite (the other branch's inputs are
    replaced by harmless values), so gradients are finite everywhere: a Taylor polynomial at
    ``|z| = 1e13`` would overflow and turn ``where``'s zero cotangent into NaN.
    """
    small = jnp.abs(z) < 0.1
    z_small = jnp.where(small, z, 0.0)
    z_large = jnp.where(small, 1.0, z)
    # Taylor series 1/(k+1)! to 11 terms: error < 0.1¹¹/12! ≈ 2e-20 on |z| < 0.1.
    taylor = _series(z_small, [1.0 / _factorial(k + 1) for k in range(11)])
    # Off the disc |z| < 0.1 the subtraction loses at most one digit.
    direct = jnp.expm1(z_large) if not jnp.iscomplexobj(z_large) else jnp.exp(z_large) - 1.0
    return jnp.where(small, taylor, direct / z_large)


def phi2(z: jax.Array) -> jax.Array:
    """``φ₂(z) = (e^z − 1 − z)/z²``, accurate near 0 and for large ``|z|`` (see :func:`phi1`)."""
    small = jnp.abs(z) < 0.1
    z_small = jnp.where(small, z, 0.0)
    z_large = jnp.where(small, 1.0, z)
    taylor = _series(z_small, [1.0 / _factorial(k + 2) for k in range(11)])
    # (φ₁(z) − 1)/z: no z² that overflows float32 for |z| > 1.8e19.
    expm1 = jnp.expm1(z_large) if not jnp.iscomplexobj(z_large) else jnp.exp(z_large) - 1.0
    direct = (expm1 / z_large - 1.0) / z_large
    return jnp.where(small, taylor, direct)


def _factorial(k: int) -> float:
    out = 1.0
    for i in range(2, k + 1):
        out *= i
    return out


def exp_divided_difference(x: jax.Array, mu: jax.Array, T: jax.Array) -> jax.Array:
    """``E₁(x, μ; T) = (e^{xT} − e^{μT})/(x − μ)``, stable as ``x → μ`` (→ ``T e^{μT}``).

    Both ``x`` and ``μ`` have non-positive real parts in every use, so nothing overflows.
    """
    w = (x - mu) * T
    small = jnp.abs(w) < 0.1
    diff = jnp.where(small, 1.0, x - mu)
    direct = (jnp.exp(x * T) - jnp.exp(mu * T)) / diff
    near = T * jnp.exp(mu * T) * phi1(jnp.where(small, w, 0.0))
    return jnp.where(small, near, direct)


def _denominator_forms(
    lam: jax.Array, zeta: jax.Array, omega2: jax.Array
) -> tuple[jax.Array, jax.Array, jax.Array, jax.Array]:
    """Functions of ``den = λ(λ − 2ζ) + ω²`` without overflow: ``1/den``, ``λ/den``, ``λ²/den``,
    ``λ(λ − 2ζ)/den``.

    For ``λ > 4`` they are written in ``1/λ`` so that ``λ²`` (``~1e35`` for τ = 1e-12) never
    has to be formed in float32; elsewhere the direct forms are used (``den > 0`` always, since
    ``ω > 1 > ζ``). Both branches are evaluated at safe arguments so that gradients stay finite.
    """
    large = lam > 4.0
    big = jnp.where(large, lam, 4.0)
    small = jnp.where(large, 1.0, lam)
    u = 1.0 - 2.0 * zeta / big + (omega2 / big) / big  # den/λ², in (0.5, ∞)
    den_small = small * (small - 2.0 * zeta) + omega2
    # 1/(λu)/λ, not 1/(λ²u): λ² overflows float32 beyond λ = 1.8e19 (M = 5000 at τ = 1e-12
    # reaches 2.5e20), and the cotangent of u, λ²·0 = inf·0, was NaN for every parameter.
    rate_large = 1.0 / (big * u)
    inverse = jnp.where(large, rate_large / big, 1.0 / den_small)
    rate = jnp.where(large, rate_large, small / den_small)
    square = jnp.where(large, 1.0 / u, small * small / den_small)
    # λ(λ − 2ζ)/den = 1 − ω²/den, written without that subtraction (it cancels for small λ).
    ratio = jnp.where(large, (1.0 - 2.0 * zeta / big) / u, small * (small - 2.0 * zeta) / den_small)
    return inverse, rate, square, ratio


class DiagonalSystem(eqx.Module):
    """Eigen-decomposition of the modal system of a :class:`Model` (module docstring).

    Attributes:
        gain: ``K``.
        omega, zeta: beam frequencies ``(N,)`` and damping.
        pole: ``p⁺_n``, shape ``(N,)`` complex.
        lam, c, h, j: pressure rates ``(M,)``, ``c_m``, ``h_n``, ``j_nm`` (from :class:`Coupling`).
        v: ``v_nm``, shape ``(N, M)``.
        r_in, s_in: inputs of the eliminated beam ``r = a − V b``, ``s = r'``, shape ``(N,)``.
        input_xi: input coefficient of ``ξ_n``, shape ``(N,)`` complex.
    """

    gain: jax.Array
    omega: jax.Array
    zeta: jax.Array
    pole: jax.Array
    lam: jax.Array
    c: jax.Array
    g: jax.Array
    h: jax.Array
    j: jax.Array
    v: jax.Array
    r_in: jax.Array
    s_in: jax.Array
    input_xi: jax.Array

    @classmethod
    def from_model(cls, model: Model) -> DiagonalSystem:
        coupling = model.coupling()
        omega, lam, K, zeta = coupling.omega, coupling.lam, model.gain, model.zeta
        damped = jnp.sqrt(omega**2 - zeta**2)
        pole = -zeta + 1j * damped
        # v = −ω²K j/den, den = λ(λ − 2ζ) + ω² > 0 (ζ < 1 < ω), and the products v λ, v λ²
        # the input needs, all without forming λ² (it overflows float32 beyond λ = 1.8e19).
        inverse, rate, square, _ = _denominator_forms(lam[None, :], zeta, (omega**2)[:, None])
        scale = -((omega**2)[:, None] * K) * coupling.j
        v = scale * inverse
        r_in = -(scale * rate) @ coupling.c
        s_in = -(omega**2) * K * coupling.h + (scale * square) @ coupling.c
        input_xi = (s_in - jnp.conj(pole) * r_in) / (2j * damped)
        return cls(
            gain=K,
            omega=omega,
            zeta=zeta,
            pole=pole,
            lam=lam,
            c=coupling.c,
            g=coupling.g,
            h=coupling.h,
            j=coupling.j,
            v=v,
            r_in=r_in,
            s_in=s_in,
            input_xi=input_xi,
        )

    def initial_state(self, level: ArrayLike) -> tuple[jax.Array, jax.Array]:
        """Eigen-coordinates ``(y, ξ)`` of the rest state under a steady inlet ``level``."""
        b = self.c * level
        a = -self.gain * self.g * level
        r = a - self.v @ b
        s = self.v @ (self.lam * b)  # a' = 0
        xi = (s - jnp.conj(self.pole) * r) / (2j * jnp.imag(self.pole))
        return b, xi

    def physical(self, y: jax.Array, xi: jax.Array) -> tuple[jax.Array, jax.Array]:
        """``(a, b)`` from eigen-coordinates (any leading batch shape)."""
        a = 2.0 * jnp.real(xi) + y @ self.v.T
        return a, y

    def closed(
        self, terms: tuple[jax.Array, jax.Array], level: ArrayLike, T: jax.Array
    ) -> tuple[jax.Array, jax.Array]:
        """Exact ``(a, b)`` at times T ``(n_T,)`` for ``u = Σ_k c_k e^{s_k T}`` (``T > 0``)."""
        coefficients, rates = terms
        # u is real: Re Σ c e^{sT} = Σ (c/2) e^{sT} + (c̄/2) e^{s̄T}, which keeps ξ's map linear.
        coefficients = jnp.concatenate([coefficients / 2, jnp.conj(coefficients) / 2])
        rates = jnp.concatenate([rates, jnp.conj(rates)])
        y0, xi0 = self.initial_state(level)
        Tc = T[:, None, None]
        mu_y = (-self.lam + 0j)[None, :, None]
        E_y = exp_divided_difference(rates[None, None, :], mu_y, Tc)  # (n_T, M, K)
        y = jnp.real(
            jnp.exp(mu_y[..., 0] * T[:, None]) * y0[None, :]
            + (self.lam * self.c)[None, :] * jnp.einsum("tmk,k->tm", E_y, coefficients)
        )
        mu_xi = self.pole[None, :, None]
        E_xi = exp_divided_difference(rates[None, None, :], mu_xi, Tc)  # (n_T, N, K)
        xi = jnp.exp(self.pole[None, :] * T[:, None]) * xi0[None, :] + self.input_xi[
            None, :
        ] * jnp.einsum("tnk,k->tn", E_xi, coefficients)
        return self.physical(y, xi)

    def hold(self, grid: jax.Array, u: jax.Array) -> tuple[jax.Array, jax.Array]:
        """Exact ``(a, b)`` on ``grid`` ``(G,)`` for ``u`` linear between grid points.

        ``u`` has shape ``(G,)``; ``u[0]`` continues the rest state, whose level must equal it.
        """
        y0, xi0 = self.initial_state(u[0])

        def step(
            carry: tuple[jax.Array, jax.Array], interval: tuple[jax.Array, jax.Array, jax.Array]
        ) -> tuple[tuple[jax.Array, jax.Array], tuple[jax.Array, jax.Array]]:
            y, xi = carry
            dt, u0, u1 = interval
            zy = -self.lam * dt
            y = jnp.exp(zy) * y + (self.lam * self.c) * dt * (u0 * phi1(zy) + (u1 - u0) * phi2(zy))
            zx = self.pole * dt
            xi = jnp.exp(zx) * xi + self.input_xi * dt * (u0 * phi1(zx) + (u1 - u0) * phi2(zx))
            return (y, xi), (y, xi)

        intervals = (grid[1:] - grid[:-1], u[:-1], u[1:])
        history: tuple[jax.Array, jax.Array]
        _, history = jax.lax.scan(step, (y0, xi0 + 0j), intervals)
        ys, xis = history
        ys = jnp.concatenate([y0[None], ys])
        xis = jnp.concatenate([xi0[None] + 0j, xis])
        return self.physical(ys, xis)


def assemble_outputs(
    system: DiagonalSystem,
    operators: tuple[jax.Array, jax.Array, jax.Array, jax.Array],
    a: jax.Array,
    b: jax.Array,
    u: jax.Array,
) -> tuple[jax.Array, jax.Array, jax.Array, jax.Array]:
    """Deflection, its parts and the pressure at the output points.

    Args:
        system: the model's :class:`DiagonalSystem`.
        operators: ``model.output_operators(X)``.
        a: total beam coordinates, shape ``(n_T, N)``.
        b: total pressure coordinates, shape ``(n_T, M)``.
        u: inlet pressure, shape ``(n_T,)``.

    Returns:
        ``(D, D_e, D_p, P)``, each of shape ``(n_T, P)``.
    """
    psi, i2phi, d, sines = operators
    K = system.gain
    q = K * (u[:, None] * system.h[None, :] + b @ system.j.T)
    quasi_static = -K * (u[:, None] * (i2phi - d @ system.c)[None, :] + b @ d.T)
    elastic = (a + q) @ psi.T
    pressure = u[:, None] + (b - u[:, None] * system.c[None, :]) @ sines.T
    return elastic + quasi_static, elastic, quasi_static, pressure
