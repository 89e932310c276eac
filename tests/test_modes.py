"""Cantilever eigenvalues and mode shapes against mpmath, textbook values and identities."""

import functools

import jax
import jax.numpy as jnp
import mpmath as mp
import numpy as np
import pytest

import efn_jax as ej


@functools.cache
def _mp_alpha(n: int):
    # Same root bracketing as the library but in 400-digit arithmetic: sin δ = ±sech(α₀ + δ).
    with mp.workdps(400):
        alpha0 = (2 * n - 1) * mp.pi / 2
        sign = 1 if n % 2 else -1
        delta = mp.findroot(lambda d: mp.sin(d) - sign / mp.cosh(alpha0 + d), mp.mpf(0))
        return alpha0 + delta


def _mp_shape(n: int, x: float, k: int) -> float:
    """The printed form (15), differentiated k times, in 400-digit arithmetic (no cancellation)."""
    with mp.workdps(400):
        a = _mp_alpha(n)
        C = (mp.cos(a) + mp.cosh(a)) / (mp.sin(a) + mp.sinh(a))
        X = mp.mpf(x)
        f = [
            lambda z: mp.cosh(z) - mp.cos(z) + C * (mp.sin(z) - mp.sinh(z)),
            lambda z: mp.sinh(z) + mp.sin(z) + C * (mp.cos(z) - mp.cosh(z)),
            lambda z: mp.cosh(z) + mp.cos(z) + C * (-mp.sin(z) - mp.sinh(z)),
            lambda z: mp.sinh(z) - mp.sin(z) + C * (-mp.cos(z) - mp.cosh(z)),
        ][k]
        return float(a**k * f(a * X))


def test_first_eigenvalues_match_textbook():
    alpha = np.asarray(ej.cantilever_eigenvalues(4))
    # Textbook values are quoted to 10-11 significant digits.
    np.testing.assert_allclose(
        alpha, [1.8751040687, 4.6940911330, 7.8547574382, 10.995540735], rtol=0, atol=6e-10
    )


def test_eigenvalues_to_a_few_ulp_up_to_2000():
    alpha = np.asarray(ej.cantilever_eigenvalues(2000))
    for n in [1, 2, 3, 5, 10, 11, 12, 20, 50, 100, 500, 1000, 1999, 2000]:
        ulps = abs(alpha[n - 1] - float(_mp_alpha(n))) / np.spacing(alpha[n - 1])
        assert ulps <= 2, (n, ulps)
    # The roots really solve cosh α cos α + 1 = 0 (written as cos α + sech α = 0 to stay finite).
    residual = np.cos(alpha[:30]) + 1 / np.cosh(alpha[:30])
    assert np.max(np.abs(residual)) < 1e-14


@pytest.mark.parametrize("k", [0, 1, 2, 3])
def test_mode_shapes_against_mpmath(k):
    X = np.array([0.0, 0.05, 0.1, 0.25, 0.3, 0.5, 0.7, 0.9, 0.95, 0.999, 1.0])
    n_values = [1, 2, 3, 4, 5, 8, 12, 16, 25, 40, 64, 100, 150, 200]
    computed = np.asarray(ej.mode_shape(X, 200, derivative=k))
    alpha = np.asarray(ej.cantilever_eigenvalues(200))
    worst = 0.0
    for n in n_values:
        reference = np.array([_mp_shape(n, x, k) for x in X])
        # Derivatives scale as α^k; the rounding of the argument αX costs ~αX·ε in every term.
        worst = max(worst, np.max(np.abs(computed[:, n - 1] - reference)) / alpha[n - 1] ** k)
    print(f"max |Ψ^({k}) − mpmath| / α^{k} over n ≤ 200: {worst:.2e}")
    assert worst <= 1e-12


def test_printed_form_fails_where_ours_does_not():
    """Document why (15) is not evaluated as printed: it loses every digit by n ≈ 15."""
    X = np.linspace(0, 1, 11)
    alpha = float(ej.cantilever_eigenvalues(15)[-1])
    C = (np.cos(alpha) + np.cosh(alpha)) / (np.sin(alpha) + np.sinh(alpha))
    printed = np.cosh(alpha * X) - np.cos(alpha * X) + C * (np.sin(alpha * X) - np.sinh(alpha * X))
    reference = np.array([_mp_shape(15, x, 0) for x in X])
    ours = np.asarray(ej.mode_shape(X, 15))[:, -1]
    assert np.max(np.abs(printed - reference)) > 1e-3
    assert np.max(np.abs(ours - reference)) < 1e-13


def _gauss_legendre_unit(n_panels=128, order=16):
    t, w = np.polynomial.legendre.leggauss(order)
    edges = np.linspace(0, 1, n_panels + 1)
    h = np.diff(edges)[:, None]
    return (edges[:-1, None] + h * (t + 1) / 2).ravel(), (h * w / 2).ravel()


def test_gram_matrix_of_200_modes_is_identity():
    x, w = _gauss_legendre_unit()
    psi = np.asarray(ej.mode_shape(x, 200))
    gram = psi.T @ (w[:, None] * psi)
    err = np.max(np.abs(gram - np.eye(200)))
    print(f"Gram matrix of 200 modes: max |G − I| = {err:.2e}")
    assert err <= 1e-10


def test_curvatures_are_orthogonal_with_alpha4_norm():
    # ∫Ψ_n''Ψ_m'' = α_n⁴ δ_nm (two integrations by parts with the boundary conditions):
    # the identity behind Φ = Ψ_k'' isolating mode k.
    x, w = _gauss_legendre_unit()
    alpha = np.asarray(ej.cantilever_eigenvalues(50))
    curv = np.asarray(ej.mode_shape(x, 50, derivative=2)) / alpha**2
    gram = curv.T @ (w[:, None] * curv)
    assert np.max(np.abs(gram - np.eye(50))) <= 1e-10


def test_boundary_conditions_and_tip_value():
    alpha = np.asarray(ej.cantilever_eigenvalues(2000))
    ends = jnp.array([0.0, 1.0])
    values = [np.asarray(ej.mode_shape(ends, 2000, derivative=k)) / alpha**k for k in range(4)]
    assert np.max(np.abs(values[0][0])) <= 1e-10  # Ψ(0)
    assert np.max(np.abs(values[1][0])) <= 1e-10  # Ψ'(0)
    assert np.max(np.abs(values[2][1])) <= 1e-10  # Ψ''(1)
    assert np.max(np.abs(values[3][1])) <= 1e-10  # Ψ'''(1)
    np.testing.assert_allclose(np.abs(values[0][1]), 2.0, atol=1e-10)  # |Ψ(1)| = 2


def test_fourth_derivative_is_alpha4_times_shape():
    X = jnp.linspace(0, 1, 33)
    alpha = np.asarray(ej.cantilever_eigenvalues(100))
    psi = np.asarray(ej.mode_shape(X, 100))
    psi4 = np.asarray(ej.mode_shape(X, 100, derivative=4)) / alpha**4
    assert np.max(np.abs(psi4 - psi)) < 1e-12


@pytest.mark.slow
def test_derivative_matches_autodiff():
    dpsi = jax.vmap(jax.jacfwd(lambda x: ej.mode_shape(x, 30)))(jnp.linspace(0, 1, 9))
    np.testing.assert_allclose(
        dpsi, ej.mode_shape(jnp.linspace(0, 1, 9), 30, derivative=1), rtol=0, atol=1e-11
    )


@pytest.mark.slow
def test_float32_mode_shapes(float32):
    X = np.linspace(0, 1, 41).astype(np.float32)
    psi32 = np.asarray(ej.mode_shape(jnp.asarray(X), 200))
    assert psi32.dtype == np.float32 and np.all(np.isfinite(psi32))
    with jax.enable_x64(True):
        psi64 = np.asarray(ej.mode_shape(jnp.asarray(X, dtype=jnp.float64), 200))
    err = np.abs(psi32 - psi64)
    # The first modes are within 1e-5. For large n the float32 rounding of α and of the
    # argument αX (relative 6e-8) is amplified by α: the error bound is ~4 α ε₃₂.
    assert np.max(err[:, :20]) <= 1e-5
    alpha = np.asarray(ej.cantilever_eigenvalues(200, dtype=jnp.float32))
    assert np.all(err <= 4 * alpha * np.finfo(np.float32).eps + 1e-6)


def test_pressure_modes():
    beta = np.asarray(ej.pressure_wavenumbers(5))
    np.testing.assert_allclose(beta, (2 * np.arange(1, 6) - 1) * np.pi / 2, rtol=1e-15)
    s = np.asarray(ej.pressure_mode(jnp.array([0.0, 1.0]), 5))
    np.testing.assert_allclose(s[0], 0.0, atol=1e-15)  # P = 0 at the inlet (homogeneous part)
    np.testing.assert_allclose(np.abs(s[1]), 1.0, atol=1e-15)  # sealed end: slope cos β = 0


@pytest.mark.parametrize("bad", [0, -1, 2.5, True])
def test_bad_mode_counts(bad):
    with pytest.raises((ValueError, TypeError), match="n_modes"):
        ej.cantilever_eigenvalues(bad)


def test_bad_derivative():
    with pytest.raises(ValueError, match="derivative"):
        ej.mode_shape(0.5, 3, derivative=5)


def _mp_sines(X_f, n_modes: int) -> np.ndarray:
    """``sin((m − ½)π X)`` at 30 digits, the float64 X taken as exact."""
    with mp.workdps(30):
        return np.array(
            [
                [
                    float(mp.sin((m - mp.mpf(1) / 2) * mp.pi * mp.mpf(x)))
                    for m in range(1, n_modes + 1)
                ]
                for x in X_f
            ]
        )


@pytest.mark.parametrize("n_modes", [7, 300, pytest.param(5000, marks=pytest.mark.slow)])
def test_pressure_modes_by_angle_addition_against_mpmath(n_modes):
    # The float64 product β_m·X is itself rounded: |Δ(β_m X)| ≤ β_M X ε ≈ 8.7e-13 at M = 5000,
    # and the angle addition rounds a sum of two products of factors ≤ 1 (a few ε more); the
    # bound allows 6 such roundings of β_M·ε (1e-15 for M = 7).
    rng = np.random.default_rng(1)
    X_f = np.concatenate([[0.0, 1.0], rng.random(38)])
    reference = _mp_sines(X_f, n_modes)
    bound = 6 * (n_modes - 0.5) * np.pi * np.finfo(float).eps + 1e-15
    table = np.asarray(ej.pressure_mode(jnp.asarray(X_f), n_modes))
    assert np.max(np.abs(table - reference)) <= bound
    # the same sines folded into a weighted sum over the nodes (the coupling's j, the outputs' d)
    from efn_jax._core._modes import pressure_mode_projection

    rows = rng.standard_normal((3, X_f.size))
    projected = np.asarray(pressure_mode_projection(jnp.asarray(rows), jnp.asarray(X_f), n_modes))
    scale = np.abs(rows).sum(axis=1, keepdims=True)
    assert np.all(np.abs(projected - rows @ reference) <= scale * bound)


def test_pressure_mode_projection_in_blocks_equals_one_block(monkeypatch):
    # M = 5000 on the 31 416 nodes of its rule exceeds one block; force the blocked path on a
    # small case (3 outer indices per block, padding in the last) and compare with one block.
    from efn_jax._core import _modes

    rng = np.random.default_rng(2)
    X_f, rows = jnp.asarray(rng.random(50)), jnp.asarray(rng.standard_normal((4, 50)))
    whole = np.asarray(_modes.pressure_mode_projection(rows, X_f, 60))
    monkeypatch.setattr(_modes, "_BLOCK_ENTRIES", 3 * 2 * 50)
    blocked = np.asarray(_modes.pressure_mode_projection(rows, X_f, 60))
    np.testing.assert_allclose(blocked, whole, rtol=0, atol=1e-14)
