"""Timoshenko basis and model: references in tests/README.md ("Timoshenko beam")."""

import jax
import jax.numpy as jnp
import mpmath as mp
import numpy as np
import pytest
import scipy.linalg as sl

import efn_jax as ej
from efn_jax._core._timoshenko import TimoshenkoBasis, timoshenko_frequencies

TABLE_I = (3.0e-4, 1.05e-3)  # r², s² of the paper's actuator (h/L = 0.06, G = E/3, k = 6/7)


def groups(h_over_L, nu=0.5):
    """``r² = (h/L)²/12`` and ``s² = r² E/(kG)`` for a rectangle, Cowper's k."""
    k = 10 * (1 + nu) / (12 + 11 * nu)
    r2 = h_over_L**2 / 12
    return r2, r2 * 2 * (1 + nu) / k


THICK = groups(0.15)  # ω_c = 285: the second spectrum starts at mode 9


# --------------------------------------------------------------------------------------------
# the frequency equation at high precision, written from the boundary conditions directly


def mp_determinant(omega, r2, s2):
    """det of the 4×4 clamped-free boundary matrix, in a basis that is analytic across ω_c.

    Columns (W, Θ): (cosh aX, A S(X)), (σ S(X), A cosh aX), (cos bX, −k_b sin bX),
    (sin bX, k_b cos bX) with S = sinh(aX)/a, A = σ + s²ω², k_b = (b² − s²ω²)/b; for σ < 0,
    cosh aX = cos a'X and S = sin(a'X)/a'. Rows W(0), Θ(0), Θ'(1), W'(1) − Θ(1).
    """
    w2 = mp.mpf(omega) ** 2
    R2, S2 = mp.mpf(r2), mp.mpf(s2)
    disc = mp.sqrt(w2 * w2 * (R2 - S2) ** 2 + 4 * w2)
    b2 = (w2 * (R2 + S2) + disc) / 2
    b = mp.sqrt(b2)
    sigma = (disc - w2 * (R2 + S2)) / 2
    A = sigma + S2 * w2
    kb = (b2 - S2 * w2) / b
    a = mp.sqrt(abs(sigma))
    if sigma >= 0:
        C = lambda x: mp.cosh(a * x)
        S = lambda x: mp.sinh(a * x) / a if a != 0 else x
    else:
        C = lambda x: mp.cos(a * x)
        S = lambda x: mp.sin(a * x) / a
    columns = [  # (W, W', Θ, Θ')
        (C, lambda x: sigma * S(x), lambda x: A * S(x), lambda x: A * C(x)),
        (
            lambda x: sigma * S(x),
            lambda x: sigma * C(x),
            lambda x: A * C(x),
            lambda x: A * sigma * S(x),
        ),
        (
            lambda x: mp.cos(b * x),
            lambda x: -b * mp.sin(b * x),
            lambda x: -kb * mp.sin(b * x),
            lambda x: -kb * b * mp.cos(b * x),
        ),
        (
            lambda x: mp.sin(b * x),
            lambda x: b * mp.cos(b * x),
            lambda x: kb * mp.cos(b * x),
            lambda x: -kb * b * mp.sin(b * x),
        ),
    ]
    M = mp.matrix(4, 4)
    for j, (W, dW, T, dT) in enumerate(columns):
        M[0, j], M[1, j], M[2, j], M[3, j] = W(0), T(0), dT(1), dW(1) - T(1)
    return mp.det(M)


def check_spectrum(n_modes, r2, s2):
    omega = timoshenko_frequencies(n_modes, r2, s2)
    critical = 1 / np.sqrt(r2 * s2)
    assert omega[0] < critical < omega[-1]  # both sides of the critical frequency
    with mp.workdps(40):
        for n in range(n_modes):
            root = mp.findroot(lambda w: mp_determinant(w, r2, s2), mp.mpf(omega[n]), tol=1e-35)
            assert abs(float((root - omega[n]) / root)) < 1e-10, n
        # No root missed: exactly one sign change between consecutive midpoints (split at ω_c,
        # where the basis of each side meets the other).
        edges = np.concatenate([[0.5 * omega[0]], 0.5 * (omega[1:] + omega[:-1])])
        for n in range(n_modes - 1):
            lo, hi = edges[n], edges[n + 1]
            pieces = [(lo, hi)] if not lo < critical < hi else [(lo, critical), (critical, hi)]
            changes = 0
            for p, q in pieces:
                grid = np.linspace(p, q, 33)[(0 if p == lo else 1) : (33 if q == hi else 32)]
                signs = [mp.sign(mp_determinant(x, r2, s2)) for x in grid]
                changes += sum(1 for u, v in zip(signs[:-1], signs[1:]) if u * v < 0)
            assert changes == 1, (n, changes)


def test_eigenvalues_against_mpmath_both_spectra():
    check_spectrum(16, *THICK)


@pytest.mark.slow
def test_eigenvalues_against_mpmath_table_i_fifty_modes():
    check_spectrum(50, *TABLE_I)


def test_table_i_frequency_shifts():
    """EB → Timoshenko drops on Table I: 0.31 %, 2.1 %, 4.8 % (issue 13), to 1e-3 of the shift."""
    act = ej.Actuator.gamus2018()
    groups_act = act.beam_parameters()
    assert groups_act["rotary_inertia"] == pytest.approx(3.0e-4, rel=1e-6)
    assert groups_act["shear_flexibility"] == pytest.approx(1.05e-3, rel=1e-6)  # 3·3e-4·7/6
    alpha2 = np.asarray(ej.cantilever_eigenvalues(3)) ** 2
    shift = 1 - timoshenko_frequencies(3, *TABLE_I) / alpha2
    with mp.workdps(40):
        exact = [
            mp.findroot(lambda w: mp_determinant(w, *TABLE_I), mp.mpf(alpha2[n] * 0.97))
            for n in range(3)
        ]
    ref = 1 - np.array([float(x) for x in exact]) / alpha2
    np.testing.assert_allclose(shift, ref, rtol=1e-3)
    # The rounded values, to half a unit of their last digit.
    assert np.all(np.abs(100 * shift - [0.31, 2.1, 4.8]) <= [0.005, 0.05, 0.05])


@pytest.mark.slow
def test_euler_bernoulli_limit_first_order_in_r2_plus_s2():
    """ω_n/α_n² − 1 = c_n ε + O(ε²) for (r², s²) = ε·Table I.

    c_n = −(r² ∫Ψ_n'² + s² α_n⁻⁴ ∫Ψ_n‴²)/2: the Rayleigh quotient with rotary kinetic energy
    and shear compliance added to first order.
    """
    x, w = gauss(100, 20)
    P1 = np.asarray(ej.mode_shape(jnp.asarray(x), 5, 1))
    P3 = np.asarray(ej.mode_shape(jnp.asarray(x), 5, 3))
    alpha = np.asarray(ej.cantilever_eigenvalues(5))
    c = -0.5 * (TABLE_I[0] * (w @ P1**2) + TABLE_I[1] * (w @ P3**2) / alpha**4)
    ratio = []
    for scale in (1 / 8, 1 / 32, 1 / 128, 1 / 512):
        omega = timoshenko_frequencies(5, TABLE_I[0] * scale, TABLE_I[1] * scale)
        ratio.append((omega / alpha**2 - 1) / (scale * c))
    deviation = np.abs(np.array(ratio) - 1)
    assert deviation[-1].max() < 1e-3
    # The remainder is second order: it falls 4× per quartering of ε.
    np.testing.assert_allclose(deviation[:-1] / deviation[1:], 4.0, rtol=0.05)
    # r = s = 0 is the Euler–Bernoulli basis itself.
    X = jnp.linspace(0, 1, 11)
    basis = TimoshenkoBasis(8, 0.0, 0.0)
    eb = ej.EulerBernoulliBasis(8)
    np.testing.assert_allclose(basis.frequencies(), eb.frequencies(), rtol=1e-14)
    for k in range(4):
        np.testing.assert_allclose(
            basis.shape(X, k), eb.shape(X, k), atol=1e-11 * float(eb.eigenvalues()[-1]) ** k
        )


def gauss(n_panels=200, order=20):
    t, w = np.polynomial.legendre.leggauss(order)
    e = np.linspace(0, 1, n_panels + 1)
    h = 0.5 * np.diff(e)
    return (e[:-1, None] + h[:, None] * (t + 1)).ravel(), (h[:, None] * w).ravel()


@pytest.mark.parametrize("r2, s2", [TABLE_I, THICK, (0.0, 2e-3), (2e-3, 0.0)])
def test_orthonormal_and_solves_the_mode_equations(r2, s2):
    N = 30
    basis = TimoshenkoBasis(N, r2, s2)
    x, w = gauss()
    X = jnp.asarray(x)
    W, Th = np.asarray(basis.deflection(X)), np.asarray(basis.rotation(X))
    gram = (W * w[:, None]).T @ W + r2 * (Th * w[:, None]).T @ Th
    assert np.abs(gram - np.eye(N)).max() < 1e-10
    omega = np.asarray(basis.frequencies())
    w2 = omega**2
    scale = np.sqrt((w2 * (r2 + s2) + np.sqrt(w2 * w2 * (r2 - s2) ** 2 + 4 * w2)) / 2)  # b
    W1, W2 = np.asarray(basis.deflection(X, 1)), np.asarray(basis.deflection(X, 2))
    T1, T2 = np.asarray(basis.rotation(X, 1)), np.asarray(basis.rotation(X, 2))
    if s2 > 0:
        shear = (W1 - Th) / s2
        assert np.abs((W2 - T1) / s2 + omega**2 * W).max() < 1e-9 * (omega**2).max()
        assert np.abs(T2 + shear + r2 * omega**2 * Th).max() < 1e-9 * (omega**2).max()
    else:  # Rayleigh beam: Θ = W'
        assert np.abs(W1 - Th).max() < 1e-11 * scale.max()
    ends = jnp.array([0.0, 1.0])
    assert np.abs(np.asarray(basis.deflection(ends))[0]).max() < 1e-12
    assert np.abs(np.asarray(basis.rotation(ends))[0]).max() < 1e-11 * scale.max()
    assert np.abs(np.asarray(basis.rotation(ends, 1))[1]).max() < 1e-10 * (scale**2).max()
    Q = np.asarray(basis.deflection(ends, 1) - basis.rotation(ends))[1]
    assert np.abs(Q).max() < 1e-10 * scale.max()
    # The EB sign convention (Θ_n'(0) > 0) and the tip amplitude |W_n(1)| ≈ 2.
    assert np.all(np.asarray(basis.curvature(jnp.zeros(1)))[0] > 0)


def test_shape_interface_and_errors():
    basis = TimoshenkoBasis(5, *TABLE_I)
    X = jnp.linspace(0, 1, 7)
    np.testing.assert_array_equal(basis.shape(X, 0), basis.deflection(X))
    np.testing.assert_array_equal(basis.shape(X, 2), basis.curvature(X))
    np.testing.assert_array_equal(basis.shape(X, 3), basis.rotation(X, 2))
    np.testing.assert_allclose(basis.eigenvalues() ** 2, basis.frequencies(), rtol=1e-15)
    assert basis.shape(jnp.zeros((2, 3))).shape == (2, 3, 5)
    with pytest.raises(ValueError, match="rotary_inertia"):
        TimoshenkoBasis(5, -1e-3, 1e-3)
    with pytest.raises(ValueError, match="n_modes"):
        TimoshenkoBasis(5000, *TABLE_I)
    with pytest.raises(ValueError, match="derivative"):
        basis.rotation(X, 4)
    with pytest.raises(ValueError, match="beam"):
        ej.Model(tau=1.0, zeta=0.1, beam="rayleigh")
    with pytest.raises(ValueError, match="needs beam='timoshenko'"):
        ej.Model(tau=1.0, zeta=0.1, rotary_inertia=1e-3)
    with pytest.raises(ValueError, match="poisson_ratio"):
        ej.Actuator.gamus2018(poisson_ratio=0.7)
    with pytest.raises(ValueError, match="shear_coefficient"):
        ej.Actuator.gamus2018(shear_coefficient=1.5)
    model = ej.Model(tau=1.0, zeta=0.1, beam="timoshenko", rotary_inertia=1e-3, n_modes=4)
    with pytest.raises(ValueError, match="fd"):
        ej.response(model, ej.Step(1.0), jnp.linspace(0, 1, 3), method="fd")


@pytest.mark.slow
def test_float32(float32):
    from efn_jax._core._timoshenko import _terms

    basis = TimoshenkoBasis(10, *TABLE_I)
    x = np.linspace(0, 1, 33)
    value = basis.curvature(jnp.asarray(x, dtype=jnp.float32))
    assert value.dtype == jnp.float32
    _, a, ap, b, _, cT = basis._data()  # float64 evaluation of the same closed form
    ref = np.sum(_terms(x[:, None], a, ap, b, 1, np) * cT, -1)
    # Rounding of the argument b·X costs ~b·ε₃₂ relative to the amplitude ~b² of Θ_n'.
    scale = b.max() ** 2
    assert np.abs(np.asarray(value) - ref).max() < 30 * b.max() * 6e-8 * scale / b.max()


# --------------------------------------------------------------------------------------------
# the model


def timoshenko_model(r2s2=TABLE_I, **kw):
    r2, s2 = r2s2
    kw = {"tau": 0.05, "zeta": 0.11, "n_modes": 12, "n_pressure_modes": 40, **kw}
    return ej.Model(beam="timoshenko", rotary_inertia=r2, shear_flexibility=s2, **kw)


@pytest.mark.slow
def test_steady_state_equals_euler_bernoulli():
    layout = ej.Chebyshev(jnp.array([0.6, -0.3, 0.2]))
    model = timoshenko_model(THICK, layout=layout, n_modes=8, n_pressure_modes=30)
    X = jnp.linspace(0, 1, 9)
    static = model.static_deflection(X)  # −K I₂[Φ]: the EB static shape
    settled = ej.response(model, ej.Step(1.0), jnp.array([400.0]), X).deflection[0]
    np.testing.assert_allclose(settled, static, atol=1e-12)
    # The mode-acceleration split is exact at rest: a_n = −K g_n.
    eb = ej.Model(tau=0.05, zeta=0.11, layout=layout, n_modes=8, n_pressure_modes=30)
    np.testing.assert_allclose(eb.static_deflection(X), static, rtol=1e-14)


# An independent reference: quadratic-Lagrange Timoshenko finite elements (reduced integration
# of the shear term), total deflection with the eigen-curvature as a moment load ∫κη', all FE
# modes integrated exactly in time; the channel pressure from its quarter-wave sine series.


def fe_model(n_el, r2, s2):
    n_nodes, he = 2 * n_el + 1, 1.0 / n_el

    def shape(xi):
        N = np.stack([xi * (xi - 1) / 2, 1 - xi * xi, xi * (xi + 1) / 2], -1)
        return N, np.stack([xi - 0.5, -2 * xi, xi + 0.5], -1) * 2 / he

    ndof = 2 * n_nodes
    M, K = np.zeros((ndof, ndof)), np.zeros((ndof, ndof))
    t4, w4 = np.polynomial.legendre.leggauss(4)
    t2, w2 = np.polynomial.legendre.leggauss(2)
    N4, dN4 = shape(t4)
    N2, dN2 = shape(t2)
    m_el = np.einsum("q,qi,qj->ij", w4 * he / 2, N4, N4)
    kb_el = np.einsum("q,qi,qj->ij", w4 * he / 2, dN4, dN4)
    B = np.concatenate([dN2, -N2], 1)  # shear strain D' − Θ
    ks_el = np.einsum("q,qi,qj->ij", w2 * he / 2, B, B) / s2
    for e in range(n_el):
        nodes = np.array([2 * e, 2 * e + 1, 2 * e + 2])
        iD, iT = 2 * nodes, 2 * nodes + 1
        M[np.ix_(iD, iD)] += m_el
        M[np.ix_(iT, iT)] += r2 * m_el
        K[np.ix_(iT, iT)] += kb_el
        idx = np.concatenate([iD, iT])
        K[np.ix_(idx, idx)] += ks_el
    free = np.arange(2, ndof)  # node 0 clamped
    t, w = np.polynomial.legendre.leggauss(12)
    _, dN = shape(t)
    x = (np.arange(n_el)[:, None] + (t[None, :] + 1) / 2) * he

    def load(kappa):  # ∫ κ η' dX on the rotation dofs, κ(x) of shape x.shape + (L,)
        contrib = np.einsum("q,qi,eql->eil", w * he / 2, dN, kappa(x))
        out = np.zeros((ndof, contrib.shape[-1]), dtype=contrib.dtype)
        for e in range(n_el):
            out[2 * np.array([2 * e, 2 * e + 1, 2 * e + 2]) + 1] += contrib[e]
        return out[free]

    omega2, V = sl.eigh(K[np.ix_(free, free)], M[np.ix_(free, free)])
    return omega2, V, load, ndof - 4  # tip D dof in the free numbering


def exp_response(p, nu, omega2, zeta, T):
    """y'' + 2ζy' + ω²y = p e^{−νT} from rest; p (modes, L), ν (L,) → (n_T, modes, L)."""
    wd = np.sqrt(omega2 - zeta**2)[:, None]
    Y = p / (nu**2 - 2 * zeta * nu + omega2[:, None])
    T = T[:, None, None]
    decay = np.exp(-zeta * T) * (np.cos(wd * T) + (zeta - nu) / wd * np.sin(wd * T))
    return Y * (np.exp(-nu * T) - decay)


def fe_tip(T, n_el, r2, s2, gain, tau, zeta, delta, n_p=100):
    """Tip for ``P_in = 1 − e^{−T/δ}``, Φ ≡ 1, X_f = X, from rest."""
    omega2, V, load, tip = fe_model(n_el, r2, s2)
    beta = (2 * np.arange(1, n_p + 1) - 1) * np.pi / 2
    c, lam, mu = 2 / beta, beta**2 / tau, 1.0 / delta
    G0 = V.T @ load(lambda x: -gain * np.ones((*x.shape, 1)))
    G = V.T @ load(lambda x: -gain * np.sin(beta * x[..., None]))
    # P = u + Σ (p_m − c_m u) sin β_m X with p_m' = −λ_m(p_m − c_m u), p_m(0) = 0:
    # p_m − c_m u = c_m μ/(λ_m − μ) (e^{−λ_m T} − e^{−μT}).
    y = exp_response(G0, np.zeros(1), omega2, zeta, T) - exp_response(
        G0, np.full(1, mu), omega2, zeta, T
    )
    coef = G * c * mu / (lam - mu)
    y_p = exp_response(coef, lam, omega2, zeta, T) - exp_response(
        coef, np.full(n_p, mu), omega2, zeta, T
    )
    return ((y[..., 0] + y_p.sum(-1)) @ V.T)[:, tip]


@pytest.mark.slow
@pytest.mark.parametrize("h_over_L", [0.06, 0.15])
def test_time_response_against_finite_elements(h_over_L):
    r2, s2 = groups(h_over_L)
    T = np.linspace(0, 20, 41)
    reference = fe_tip(T, 80, r2, s2, 1.0, 0.05, 0.11, 0.1)
    model = timoshenko_model((r2, s2))
    inlet = ej.SmoothedStep(1.0, 0.1)
    tip = np.asarray(ej.response(model, inlet, jnp.asarray(T)).tip)
    steady = 0.5
    assert np.abs(tip - reference).max() < 1e-4 * steady
    # The test can fail: the Euler–Bernoulli model misses by several per cent.
    eb = ej.Model(tau=0.05, zeta=0.11, n_modes=12, n_pressure_modes=40)
    eb_tip = np.asarray(ej.response(eb, inlet, jnp.asarray(T)).tip)
    assert np.abs(eb_tip - reference).max() > 1e-2 * steady


@pytest.mark.slow
def test_ode_and_pde_solvers_with_timoshenko():
    model = timoshenko_model(THICK, n_modes=8, n_pressure_modes=40, tau=0.5)
    T = jnp.linspace(0, 5, 11)
    inlet = ej.SmoothedStep(1.0, 0.2)
    closed = np.asarray(ej.response(model, inlet, T).tip)
    ode = np.asarray(ej.response(model, inlet, T, method="ode", rtol=1e-9, atol=1e-11).tip)
    pde = np.asarray(ej.response(model, inlet, T, method="pde", n_grid=100).tip)
    assert np.abs(ode - closed).max() < 1e-6
    assert np.abs(pde - closed).max() < 5e-4  # second-order method of lines at n = 100


@pytest.mark.slow
def test_gradients_against_central_differences():
    layout = ej.Chebyshev(jnp.array([0.8, 0.2]))
    T = jnp.array([0.0, 1.5, 3.0])

    def tip(params):
        tau, zeta, gain, c0 = params
        model = timoshenko_model(
            THICK,
            tau=tau,
            zeta=zeta,
            gain=gain,
            layout=ej.Chebyshev(jnp.stack([c0, layout.coefficients[1]])),
            n_modes=6,
            n_pressure_modes=20,
        )
        return ej.response(model, ej.Step(1.0), T).tip[-1]

    x0 = jnp.array([0.3, 0.11, 1.2, 0.8])
    grad = np.asarray(jax.grad(tip)(x0))
    step = 1e-5
    fd = [
        (float(tip(x0.at[i].add(step))) - float(tip(x0.at[i].add(-step)))) / (2 * step)
        for i in range(4)
    ]
    np.testing.assert_allclose(grad, fd, rtol=1e-6, atol=1e-9)


@pytest.mark.slow
def test_from_actuator_and_isolation_leakage_of_psi2():
    """Φ = Ψ₂'' no longer isolates mode 2 on the Timoshenko beam (inviscid forcing K g_n)."""
    act = ej.Actuator.gamus2018()
    model = ej.Model.from_actuator(act, "water", beam="timoshenko", n_modes=10, n_pressure_modes=8)
    assert isinstance(model.beam, ej.Timoshenko)
    assert model.rotary_inertia == pytest.approx(3e-4, rel=1e-6)
    assert model.shear_flexibility == pytest.approx(1.05e-3, rel=1e-6)
    ratio = (
        np.asarray(model.basis.frequencies()[:3]) / np.asarray(ej.cantilever_eigenvalues(3)) ** 2
    )
    np.testing.assert_allclose(ratio, 1 - np.array([0.00312, 0.02115, 0.04796]), rtol=1e-5)
    # g_n ∝ ω_n⁻² ∫ Ψ₂'' Θ_n' dX by independent quadrature of the basis functions.
    x, w = gauss()
    phi = np.asarray(ej.mode_shape(jnp.asarray(x), 2, 2))[:, -1]
    omega = np.asarray(model.basis.frequencies())
    g = (w * phi) @ np.asarray(model.basis.curvature(jnp.asarray(x))) / omega**2
    leak = np.abs(np.delete(g, 1)).max() / abs(g[1])
    assert 1e-3 < leak < 1e-1
    eb = ej.EulerBernoulliBasis(10)
    g_eb = (w * phi) @ np.asarray(eb.curvature(jnp.asarray(x))) / np.asarray(eb.frequencies()) ** 2
    assert np.abs(np.delete(g_eb, 1)).max() / abs(g_eb[1]) < 1e-12


# --------------------------------------------------------------------------------------------
# audit of issue 13: every frequency-dependent path uses the model's own (Timoshenko) ω_n


def band_leakage_reference(g, omega, zeta, band, mode):
    """``L_k`` of the inviscid band objective by adaptive quadrature (tests/README.md).

    ``E_n = g_n² ∫_band ω_n⁴ / ((ω_n² − ν²)² + 4ζ²ν²) dν`` (scipy ``quad``, the resonance as a
    breakpoint), ``L_k = Σ_{n≠k} E_n / E_k``.
    """
    from scipy.integrate import quad

    lo, hi = band
    E = []
    for g_n, w in zip(g, omega):
        f = lambda nu, w=w: w**4 / ((w**2 - nu**2) ** 2 + 4 * zeta**2 * nu**2)
        points = [w] if lo < w < hi else None
        E.append(g_n**2 * quad(f, lo, hi, points=points, limit=400, epsabs=0, epsrel=1e-13)[0])
    E = np.asarray(E)
    k = mode - 1
    return (E.sum() - E[k]) / E[k]


@pytest.mark.slow
def test_band_leakage_uses_timoshenko_resonances():
    """Φ = Ψ₂'' on Table I: the band leakage with the Timoshenko ω_n (5.35e-4), not EB α_n²."""
    N, band, zeta = 6, (0.0, 91.0), 0.11
    model = timoshenko_model(
        TABLE_I, tau=1e-6, zeta=zeta, layout=ej.ModeIsolating(2), n_modes=N, n_pressure_modes=8
    )
    x, w = gauss()
    phi = np.asarray(ej.mode_shape(jnp.asarray(x), 2, 2))[:, -1]
    omega = timoshenko_frequencies(N, *TABLE_I)  # mpmath-checked above
    g = (w * phi) @ np.asarray(model.basis.curvature(jnp.asarray(x))) / omega**2
    reference = band_leakage_reference(g, omega, zeta, band, 2)
    got = ej.leakage(model, 2, band=band, inviscid=True)
    assert got == pytest.approx(reference, rel=1e-8)
    assert got == pytest.approx(5.349e-4, rel=1e-3)
    # The test can fail: the frequency rule graded at the EB α_n² (the old code) misses the
    # Timoshenko peaks and gives 4.35e-4.
    from efn_jax._design._objectives import frequency_rule, modal_energies

    alpha2 = np.asarray(ej.cantilever_eigenvalues(N)) ** 2
    E = np.asarray(modal_energies(model, *frequency_rule(alpha2, zeta, band), inviscid=True))
    assert (E.sum() - E[1]) / E[1] == pytest.approx(4.35e-4, rel=1e-2)
    # The band is checked against the model's own ω_N (Timoshenko ω_6 < EB α_6²).
    top = float(omega[-1])
    with pytest.raises(ValueError, match="highest mode"):
        ej.leakage(model, 2, band=(0.0, 0.5 * (top + alpha2[-1])), inviscid=True)


def test_frf_plot_resonance_lines_at_the_given_frequencies():
    """``plot_frf(..., resonances=ω)`` draws the lines at the model's ω_n, labelled ω_n."""
    import matplotlib

    matplotlib.use("Agg")
    from efn_jax._io import _plot

    omega = timoshenko_frequencies(3, *TABLE_I)
    nu = np.geomspace(1.0, 100.0, 20)
    fig = _plot.plot_frf(nu, {"x": np.ones(20)}, resonances=omega)
    ax = fig.axes[0]
    lines = [line.get_xdata()[0] for line in ax.lines if line.get_linestyle() == "--"]
    np.testing.assert_array_equal(lines, omega)
    assert [t.get_text() for t in ax.texts] == [r"$\omega_{1}$", r"$\omega_{2}$", r"$\omega_{3}$"]
    eb = _plot.plot_frf(nu, {"x": np.ones(20)})  # default: the EB α_n²
    eb_lines = [line.get_xdata()[0] for line in eb.axes[0].lines if line.get_linestyle() == "--"]
    np.testing.assert_allclose(eb_lines, np.asarray(ej.cantilever_eigenvalues(3)) ** 2)


def isolating_chebyshev(n_modes, r2s2=TABLE_I, mode=2):
    """Chebyshev coefficients (degree N − 1) with g_n = ω_n⁻²∫ΦΘ_n' = 0 for n ≤ N, n ≠ mode.

    The null vector of the (N − 1) × N matrix ``ω_n⁻² ∫ T_j(2X − 1) Θ_n' dX`` (by 4000-node
    Gauss–Legendre), normalised to ∫Φ² = 1 — design study 9's construction, written here.
    """
    x, w = gauss()
    V = np.polynomial.chebyshev.chebvander(2 * x - 1, n_modes - 1)
    basis = TimoshenkoBasis(n_modes, *r2s2)
    omega = timoshenko_frequencies(n_modes, *r2s2)
    A = (np.asarray(basis.curvature(jnp.asarray(x))) / omega**2).T @ (w[:, None] * V)
    c = np.linalg.svd(np.delete(A, mode - 1, axis=0))[2][-1]
    return c / np.sqrt(w @ (V @ c) ** 2)


@pytest.mark.slow
def test_verify_leakage_on_timoshenko_uses_the_mass_inner_product():
    """The time-domain leakage of a Timoshenko model agrees with the closed form.

    Ψ₂'' leaks ~1.4e-4 on Table I (bump, inviscid): time and closed form agree to 1e-2 (the
    Simpson/horizon/FOH budget of test_design's EB check). A layout with g_n = 0 (n ≠ 2, n ≤ N)
    is an exact isolator: the projection must give ~0 — the old L² projection on the EB Ψ_n
    reported 8.6e-5 for it (N = 6).
    """
    N = 4
    kw = {"tau": 1e-6, "n_modes": N, "n_pressure_modes": 16}
    psi2 = timoshenko_model(TABLE_I, layout=ej.ModeIsolating(2), **kw)
    out = ej.verify_leakage(psi2, 2, inviscid=True, horizon=30.0)
    assert 1e-5 < out["closed"] < 1e-3
    assert out["relative_difference"] < 1e-2, out
    exact = timoshenko_model(
        TABLE_I, layout=ej.Chebyshev(jnp.asarray(isolating_chebyshev(N))), **kw
    )
    out = ej.verify_leakage(exact, 2, inviscid=True, horizon=30.0)
    assert out["closed"] < 1e-20 and out["time"] < 1e-12, out


# --------------------------------------------------------------------------------------------
# solvers, FRF, excitation, parameters and fit on a Timoshenko model, each against a reference
# that does not go through the library's modal system


def test_poisson_ratio_and_shear_coefficient_against_closed_formulas():
    """r² = (h/L)²/12 and s² = r²·E/(kG) = r²·2(1 + ν)/k, Cowper's k = 10(1 + ν)/(12 + 11ν)
    or the given k; ω₁ of the resulting model is the mpmath root of the frequency equation."""
    import dataclasses

    base = ej.Actuator.gamus2018()
    r2 = (float(base.h) / float(base.L)) ** 2 / 12
    for nu, k_given in ((0.3, None), (0.3, 0.7), (0.45, 0.9)):
        act = dataclasses.replace(base, poisson_ratio=nu, shear_coefficient=k_given)
        k = 10 * (1 + nu) / (12 + 11 * nu) if k_given is None else k_given
        groups_act = act.beam_parameters()
        assert groups_act["rotary_inertia"] == pytest.approx(r2, rel=1e-12)
        assert groups_act["shear_flexibility"] == pytest.approx(r2 * 2 * (1 + nu) / k, rel=1e-12)
    model = ej.Model.from_actuator(act, "water", beam="timoshenko", n_modes=2, n_pressure_modes=4)
    assert model.shear_flexibility == pytest.approx(r2 * 2 * 1.45 / 0.9, rel=1e-12)
    with mp.workdps(30):
        root = mp.findroot(
            lambda w: mp_determinant(w, model.rotary_inertia, model.shear_flexibility), 3.5
        )
    assert float(model.basis.frequencies()[0]) == pytest.approx(float(root), rel=1e-12)


def fe_frf_tip(nu, n_el, r2, s2, gain, tau, zeta):
    """Tip D/P̄ of the FE model under P_in = e^{iνT}, Φ ≡ 1, X_f = X, in steady state.

    The exact harmonic channel pressure P = cosh(σ(1 − X))/cosh σ, σ = √(iντ), loads the beam
    as the moment ∫κη' (κ = −KP); (K − ν²M + 2iζνM)u = f, mass-proportional damping.
    """
    omega2, V, load, tip = fe_model(n_el, r2, s2)
    out = []
    for v in nu:
        sig = np.sqrt(1j * v * tau)
        f = V.T @ load(lambda x: -gain * (np.cosh(sig * (1 - x)) / np.cosh(sig))[..., None])
        y = f[:, 0] / (omega2 - v**2 + 2j * zeta * v)
        out.append((V @ y)[tip])
    return np.asarray(out)


@pytest.mark.slow
def test_frf_against_finite_elements():
    """FRF of a thick beam (h/L = 0.15) against the FE model solved at each ν (exact pressure).

    FE self-convergence 80 → 160 elements is < 1e-7 relative at these ν. The library's modal
    truncation (mode-acceleration split) is ~(ν/ω_{N+1})² q_{N+1}/q_1 of the static tip: at
    ν = 70 it is 3e-3 of |D| with N = 12, 3e-4 with N = 24 and 1e-5 with N = 40 (both spectra,
    ω_c = 285), so N = 40 and a tolerance of 1e-4 of |D|.
    """
    nu = np.array([0.5, 3.0, 10.0, 30.0, 70.0])
    tau, zeta = 0.2, 0.11
    reference = fe_frf_tip(nu, 80, *THICK, 1.0, tau, zeta)
    model = timoshenko_model(THICK, tau=tau, zeta=zeta, n_modes=40)
    got = np.asarray(ej.frf(model, jnp.asarray(nu), pressure="exact").tip)
    np.testing.assert_allclose(got, reference, rtol=1e-4)
    # The test can fail: the EB model at ν = 10 (near its mode 2) is far off.
    eb = np.asarray(ej.frf(ej.Model(tau=tau, zeta=zeta, n_modes=12), jnp.asarray(nu)).tip)
    assert np.abs(eb / reference - 1).max() > 1e-2


@pytest.mark.slow
def test_lti_matches_closed_on_timoshenko():
    """First-order hold (lti) vs the closed form for a smoothed step on a thick beam.

    The hold interpolates the inlet linearly between steps: its error is O(h²) (observed
    4.6e-5 at h = 0.01 and 2.8e-6 at h = 0.0025, δ = 0.2; the EB model gives the same 4.9e-5 and
    3.1e-6), so: second order (ratio 16 ± 4 per halving twice) and < 1e-5 at h = 0.0025."""
    model = timoshenko_model(THICK, n_modes=6, n_pressure_modes=20, tau=0.3)
    T = jnp.linspace(0, 8, 17)
    inlet = ej.SmoothedStep(1.0, 0.2)
    closed = np.asarray(ej.response(model, inlet, T).tip)
    errors = [
        np.abs(np.asarray(ej.response(model, inlet, T, method="lti", max_step=h).tip) - closed)
        for h in (0.01, 0.0025)
    ]
    assert 12 < errors[0].max() / errors[1].max() < 20
    assert errors[1].max() < 1e-5


@pytest.mark.slow
def test_modal_excitation_against_own_quadrature():
    """q_n(0) = K ω_n⁻² ∫ΦΘ_n' (own 4000-node Gauss–Legendre of a Chebyshev Φ, ω_n mpmath-checked)."""
    coefficients = np.array([0.7, -0.4, 0.25, 0.1])
    layout = ej.Chebyshev(jnp.asarray(coefficients))
    model = timoshenko_model(
        THICK, tau=1e-3, gain=1.3, layout=layout, n_modes=6, n_pressure_modes=8
    )
    x, w = gauss()
    phi = np.polynomial.chebyshev.chebval(2 * x - 1, coefficients)
    omega = timoshenko_frequencies(6, *THICK)
    reference = 1.3 * (w * phi) @ np.asarray(TimoshenkoBasis(6, *THICK).curvature(jnp.asarray(x)))
    reference = reference / omega**2
    got = np.asarray(ej.modal_excitation(model, 0.0))[0]
    np.testing.assert_allclose(got.real, reference, rtol=1e-10, atol=1e-13 * abs(reference).max())
    assert np.abs(got.imag).max() < 1e-14


@pytest.mark.slow
def test_fit_on_timoshenko_recovers_parameters_from_finite_element_data():
    """ζ, K, τ of a thick beam (h/L = 0.15) from FE data (independent of the modal model) plus
    1 % noise: each estimate within 3 standard errors and 2 % of the truth (tests/test_fit.py's
    criterion; the FE–modal difference, ~1e-6 of the tip, is far below the noise)."""
    from efn_jax._fit._fit import TimeSeries, fit

    truth = {"tau": 1.0, "zeta": 0.11, "gain": 1.0}
    T = np.linspace(0.0, 15.0, 300)
    clean = fe_tip(T, 80, *THICK, truth["gain"], truth["tau"], truth["zeta"], 0.1)
    data = TimeSeries(T, clean + 0.005 * np.random.default_rng(3).standard_normal(T.size))
    start = timoshenko_model(THICK, tau=1.5, zeta=0.15, gain=0.8, n_modes=12, n_pressure_modes=60)
    result = fit(data, start, ej.SmoothedStep(1.0, 0.1))
    assert result.converged
    for name, true in truth.items():
        est, se = result.estimates[name], result.stderr[name]
        assert abs(est - true) <= 3 * se and abs(est - true) <= 0.02 * true, (name, est, se)


@pytest.mark.slow
def test_design_study_9_isolates_mode_2_on_the_timoshenko_beam():
    """design/09_isolate_mode2_timoshenko.py, its core: the degree-9 Chebyshev layout designed
    for N = 10 has inviscid band leakage ≤ 1e-6 on the Table I Timoshenko model with N = 20
    (design/README.md: 2.3e-8), by the library and by the scipy-quad reference above."""
    import importlib.util
    from pathlib import Path

    path = Path(__file__).parents[1] / "design" / "09_isolate_mode2_timoshenko.py"
    spec = importlib.util.spec_from_file_location("study09", path)
    study = importlib.util.module_from_spec(spec)
    spec.loader.exec_module(study)
    coefficients = study.design_chebyshev(10)
    # The same null vector as this file's own construction (up to sign).
    mine = isolating_chebyshev(10)
    np.testing.assert_allclose(np.abs(coefficients), np.abs(mine), rtol=1e-8, atol=1e-12)
    N, band, zeta = 20, study.BAND, 0.11
    model = study.model_for(ej.Chebyshev(jnp.asarray(coefficients)), N)
    assert isinstance(model.beam, ej.Timoshenko) and model.rotary_inertia == TABLE_I[0]
    library = ej.leakage(model, 2, band=band, inviscid=True)
    x, w = gauss()
    phi = np.polynomial.chebyshev.chebval(2 * x - 1, coefficients)
    omega = timoshenko_frequencies(N, *TABLE_I)
    g = (w * phi) @ np.asarray(TimoshenkoBasis(N, *TABLE_I).curvature(jnp.asarray(x))) / omega**2
    reference = band_leakage_reference(g, omega, zeta, band, 2)
    assert reference <= 1e-6 and library <= 1e-6
    assert library == pytest.approx(reference, rel=1e-4)
    assert reference == pytest.approx(2.3e-8, rel=0.05)


def test_peak_at_bounds_the_timoshenko_resonances():
    """PeakAt evaluates the other resonances at the model's own ω_n (mpmath-checked Timoshenko
    frequencies), not at the EB α_n² — 2.1 % (4 peak half-widths ζ at mode 2) off on Table I."""
    model = timoshenko_model(TABLE_I, n_modes=4, n_pressure_modes=8)
    omega = timoshenko_frequencies(4, *TABLE_I)
    peak = ej.PeakAt(float(omega[1]), bound=0.1).check(model)
    np.testing.assert_allclose(peak._nu, [omega[1], omega[0], omega[2], omega[3]], rtol=1e-14)
    between = 0.5 * (omega[3] + float(ej.cantilever_eigenvalues(4)[-1]) ** 2)  # ω_4 < · < α_4²
    with pytest.raises(ValueError, match="highest resonance"):
        ej.PeakAt(between).check(model)
    with pytest.raises(ValueError, match="highest resonance"):
        ej.MatchMagnitude([1.0, between], [0.0, 0.0]).check(model)
