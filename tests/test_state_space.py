"""``ej.state_space``: the truncated model as (A, B, C, D), against independent references.

References (tests/README.md): the closed-form FRF (paper eqs. (30)–(31), ``ej.frf``) against
``C (iνI − A)⁻¹ B + D`` solved per frequency by scipy; the closed-form step response against
the matrix exponential ``x(T) = A⁻¹(e^{AT} − I) B`` (scipy ``expm``, a second method that
shares only the coupling integrals); the DC gain ``D − C A⁻¹ B`` against the static deflection
``−K I₂[Φ](X)`` (a quadrature of the layout alone); the eigenvalues of A against the analytic
poles ``−β_m²/τ`` and ``−ζ ± i sqrt(ω_n² − ζ²)``.
"""

import jax
import jax.numpy as jnp
import numpy as np
import pytest
import scipy.linalg

import efn_jax as ej

N, M = 4, 20  # a shared small size: every test compiles the same programs
X = jnp.array([0.3, 0.7, 1.0])
FIELDS = ("deflection", "elastic", "quasi_static", "pressure")


def _models():
    layout = ej.Chebyshev(jnp.array([1.0, -0.6, 0.3]))  # changes sign: the rule splits at roots
    return {
        "uniform": ej.Model(tau=1e-2, zeta=0.11, n_modes=N, n_pressure_modes=M),
        "chebyshev": ej.Model(
            tau=0.5, zeta=0.05, gain=2.0, layout=layout, n_modes=N, n_pressure_modes=M
        ),
        "timoshenko": ej.Model(
            tau=0.1,
            zeta=0.11,
            beam="timoshenko",
            rotary_inertia=3e-4,
            shear_flexibility=1e-3,
            n_modes=N,
            n_pressure_modes=M,
        ),
    }


@pytest.fixture(scope="module", params=["uniform", "chebyshev", "timoshenko"])
def case(request):
    model = _models()[request.param]
    ss = ej.state_space(model, X, fields=FIELDS)
    return model, ss, tuple(np.asarray(m, np.float64) for m in (ss.A, ss.B, ss.C, ss.D))


def test_shapes_and_rows(case):
    model, ss, (A, B, C, D) = case
    n = 2 * N + M
    assert A.shape == (n, n) and B.shape == (n, 1)
    assert C.shape == (4 * X.shape[0], n) and D.shape == (4 * X.shape[0], 1)
    assert ss.rows("pressure") == slice(9, 12)
    # the outputs do not read the velocities a'
    assert np.all(C[:, N : 2 * N] == 0.0)
    with pytest.raises(ValueError, match="field 'modal' was not built"):
        ss.rows("modal")


def test_frequency_response_equals_the_closed_form(case):
    # Closed form (30)–(31) against a dense complex solve per frequency. Both read the same
    # coupling, so they agree to rounding: the solve's conditioning is at most ~λ_M/ω_1 ≈ 1e6
    # (τ = 1e-2, M = 20), times ε; 1e-9 relative to the response's scale is ample.
    model, ss, (A, B, C, D) = case
    nu = np.linspace(0.0, 40.0, 41)
    reference = (
        np.array([C @ scipy.linalg.solve(1j * v * np.eye(A.shape[0]) - A, B)[:, 0] for v in nu])
        + D[:, 0]
    )
    closed = ej.frf(model, jnp.asarray(nu), X)
    for field in FIELDS:
        got = np.asarray(getattr(closed, field))
        want = reference[:, ss.rows(field)]
        scale = np.max(np.abs(want))
        assert np.max(np.abs(got - want)) <= 1e-9 * scale, field


def test_step_response_equals_the_matrix_exponential(case):
    # x(T) = A⁻¹(e^{AT} − I) B for a unit step from rest (x(0) = 0); expm by scaling and
    # squaring, a different route from the pole–residue sum. Its error grows with ‖A‖T
    # (λ_M = 400²/τ·... reaches 4e5 at τ = 1e-2), bounded here by 1e-8 of the static scale.
    model, ss, (A, B, C, D) = case
    T = np.array([0.05, 0.5, 2.0, 7.0])
    closed = ej.response(model, ej.Step(1.0), jnp.asarray(T), X, method="closed")
    for k, t in enumerate(T):
        x = np.linalg.solve(A, (scipy.linalg.expm(A * t) - np.eye(A.shape[0])) @ B)[:, 0]
        y = C @ x + D[:, 0]
        for field in FIELDS:
            got = np.asarray(getattr(closed, field))[k]
            want = y[ss.rows(field)]
            assert np.max(np.abs(got - want)) <= 1e-8 * max(1.0, np.max(np.abs(want))), field


def test_dc_gain_is_the_static_deflection(case):
    # D − C A⁻¹ B at ν = 0 against the static shape −K I₂[Φ](X): the pressure is uniform at
    # rest, so the elastic part vanishes and the deflection is the quasi-static one.
    model, ss, (A, B, C, D) = case
    dc = D[:, 0] - C @ np.linalg.solve(A, B)[:, 0]
    static = np.asarray(model.static_deflection(X))
    np.testing.assert_allclose(dc[ss.rows("deflection")], static, rtol=1e-10, atol=1e-13)
    np.testing.assert_allclose(dc[ss.rows("elastic")], 0.0, atol=1e-10)
    np.testing.assert_allclose(dc[ss.rows("pressure")], 1.0, rtol=1e-10)


def test_eigenvalues_are_the_model_poles(case):
    model, _, (A, _, _, _) = case
    omega = np.asarray(model.basis.frequencies(jnp.float64))
    zeta = float(model.zeta)
    beam = -zeta + 1j * np.sqrt(omega**2 - zeta**2)
    pressure = -(np.asarray(model.pressure_wavenumbers()) ** 2) / float(model.tau)

    def ordered(z):  # by imaginary part, then real (the beam poles share Re = −ζ to rounding)
        return z[np.lexsort((z.real, z.imag))]

    want = ordered(np.concatenate([beam, beam.conj(), pressure + 0j]))
    got = ordered(np.linalg.eigvals(A))
    # A is block upper-triangular: its eigenvalues are the diagonal blocks' (exact for the
    # pressure block; the 2×2 beam blocks' roots carry ~ε·ω²)
    np.testing.assert_allclose(got, want, rtol=1e-10)


def test_jit_vmap_grad():
    # the matrices are traceable: a batch over τ equals the loop, and the DC gain's derivative
    # in τ is zero (the static deflection does not depend on the fluid), to rounding.
    taus = jnp.array([1e-2, 0.1, 1.0])

    def tip_matrices(tau):
        ss = ej.state_space(ej.Model(tau=tau, zeta=0.11, n_modes=N, n_pressure_modes=M))
        return ss.A, ss.C

    batched = jax.jit(jax.vmap(tip_matrices))(taus)
    one = jax.jit(tip_matrices)
    for k, tau in enumerate(taus):
        single = one(tau)
        np.testing.assert_allclose(np.asarray(batched[0][k]), np.asarray(single[0]), rtol=1e-13)
        np.testing.assert_allclose(np.asarray(batched[1][k]), np.asarray(single[1]), atol=1e-15)

    def dc_tip(tau):
        ss = ej.state_space(ej.Model(tau=tau, zeta=0.11, n_modes=N, n_pressure_modes=M))
        return (ss.D - ss.C @ jnp.linalg.solve(ss.A, ss.B))[0, 0]

    value, slope = jax.value_and_grad(dc_tip)(0.1)
    assert abs(float(value) + 0.5) < 1e-12 and abs(float(slope)) < 1e-10


def test_float32(float32):
    model = ej.Model(tau=1e-2, zeta=0.11, n_modes=N, n_pressure_modes=M)
    ss = ej.state_space(model)
    assert ss.A.dtype == jnp.float32
    A, B, C, D = (np.asarray(m, np.float64) for m in (ss.A, ss.B, ss.C, ss.D))
    dc = D[0, 0] - (C @ np.linalg.solve(A, B))[0, 0]
    assert np.all(np.isfinite(A)) and abs(dc + 0.5) < 1e-5  # float32 rounding of the coupling


def test_bad_inputs():
    model = ej.Model(tau=1e-2, zeta=0.11, n_modes=N, n_pressure_modes=M)
    with pytest.raises(TypeError, match="state_space: model must be an efn_jax.Model, got str"):
        ej.state_space("model")
    with pytest.raises(ValueError, match="fields must be a non-empty subset of"):
        ej.state_space(model, fields="modal")
    with pytest.raises(ValueError, match=r"X must be finite and in \[0.0, 1.0\], got \[2.0\]"):
        ej.state_space(model, X=jnp.array([2.0]))
    big = ej.Model(tau=1e-2, zeta=0.11, n_modes=N, n_pressure_modes=100_000)
    with pytest.raises(ej.ResourceError, match="state_space"):
        ej.state_space(big)
