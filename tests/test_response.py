"""Modal model, closed-form and first-order-hold responses, FRF: against independent references.

References (derivations in tests/README.md): the paper's printed closed form (25)–(27) for a
uniform layout, the inviscid limit (28) with the sign the derivation supports, a scipy
``solve_ivp`` integration of the untransformed modal system, linearity identities and the
steady state ``−K I₂[Φ]``.
"""

import logging

import equinox as eqx
import jax
import jax.numpy as jnp
import numpy as np
import pytest
from scipy.integrate import quad

import efn_jax as ej
from efn_jax._core._system import DiagonalSystem, assemble_outputs

TAUS = [1e-4, 1e-2, 1.0, 100.0]
T_GRID = np.linspace(0.0, 20.0, 201)


def _psi_numpy(n, x):
    """Ψ_n(x) (mode shapes are verified against mpmath in test_modes.py)."""
    return np.asarray(ej.mode_shape(np.asarray(x, float), n))[..., n - 1]


def _paper_step_response(tau, zeta, N, M, X, T):
    """Eqs. (24)–(27) as printed (uniform layout, Φ̄ = 1, C_Φ = 1, K = 1, P̄ = 1)."""
    alpha = np.asarray(ej.cantilever_eigenvalues(N))
    beta = (2 * np.arange(1, M + 1) - 1) * np.pi / 2
    tau_m = tau / beta**2
    # Composite Gauss–Legendre in numpy, independent of the library's layout quadrature.
    x, w = np.polynomial.legendre.leggauss(64)
    edges = np.linspace(0, 1, 65)
    nodes = (edges[:-1, None] + np.diff(edges)[:, None] * (x + 1) / 2).ravel()
    weights = (np.diff(edges)[:, None] * w / 2).ravel()
    psi = np.asarray(ej.mode_shape(nodes, N))
    G = 0.5 * (weights * nodes**2) @ psi
    J = (2 / beta**2) * (
        (weights[:, None] * psi).T @ (np.sin(np.outer(nodes, beta)) / beta - nodes[:, None])
    )
    wd = np.sqrt(alpha**4 - zeta**2)
    Tt = T[:, None, None]
    damp = np.exp(-zeta * Tt)
    cos, sin = np.cos(wd[None, :, None] * Tt), np.sin(wd[None, :, None] * Tt)
    a4 = alpha[None, :, None] ** 4
    tm = tau_m[None, None, :]
    series = (
        J[None]
        / (tm**2 * a4 - 2 * tm * zeta + 1)
        * (
            tm * a4 * damp * (tm * cos + (tm * zeta - 1) / wd[None, :, None] * sin)
            + (1 - 2 * tm * zeta) * np.exp(-Tt / tm)
        )
    )
    A = G[None] * (damp[..., 0] * (cos[..., 0] + zeta / wd * sin[..., 0])) + series.sum(-1)
    A[T == 0] = 0.0  # rest at T = 0 (the printed formula is the T → 0⁺ limit)
    Dp = -(
        X**2 / 2
        + np.sum(
            2 / beta**2 * (np.sin(beta * X) / beta - X) * np.exp(-T[:, None] / tau_m[None, :]), 1
        )
    )
    Dp[T == 0] = 0.0
    return A @ np.array([_psi_numpy(n, X) for n in range(1, N + 1)]) + Dp


def test_default_model_settles_at_minus_one_half():
    model = ej.Model(tau=1e-2, zeta=0.11, gain=1.0)
    np.testing.assert_allclose(float(model.static_deflection(1.0)), -0.5, rtol=1e-14)
    r = ej.response(model, ej.Step(1.0), jnp.array([0.0, 400.0]))
    assert float(r.tip[0]) == 0.0  # D(X, 0) = 0 exactly: rest state
    # e^{−ζT} = e^{−44}: the transient is gone to rounding.
    np.testing.assert_allclose(float(r.tip[1]), -0.5, atol=1e-12)


@pytest.mark.slow
def test_steady_state_is_minus_K_X2_over_2():
    X = np.linspace(0, 1, 7)
    model = ej.Model(tau=1.0, zeta=0.11, gain=2.5, n_modes=10)
    r = ej.response(model, ej.Step(0.2), jnp.array([0.0, 500.0]), X=X)
    np.testing.assert_allclose(r.deflection[1], -2.5 * 0.2 * X**2 / 2, atol=1e-12)
    np.testing.assert_allclose(r.deflection[0], 0.0, atol=0)
    np.testing.assert_allclose(r.pressure[1], 0.2, atol=1e-12)


@pytest.mark.slow
def test_coupling_matches_paper_projections():
    """g_n = G_n (24a) and −(2/β_m) j_nm = J_nm (24b) for the uniform layout."""
    N, M = 6, 40
    coupling = ej.Model(tau=1.0, zeta=0.1, n_modes=N, n_pressure_modes=M).coupling()
    G = [
        0.5 * quad(lambda x: _psi_numpy(n, x) * x**2, 0, 1, epsabs=1e-14)[0]
        for n in range(1, N + 1)
    ]
    np.testing.assert_allclose(coupling.g, G, atol=1e-12)
    beta = (2 * np.arange(1, M + 1) - 1) * np.pi / 2
    for n in [1, 3, 6]:
        for m in [1, 7, 40]:
            b = beta[m - 1]
            J = (
                2
                / b**2
                * quad(
                    lambda x: _psi_numpy(n, x) * (np.sin(b * x) / b - x),
                    0,
                    1,
                    epsabs=1e-14,
                    limit=200,
                )[0]
            )
            assert abs(-2 / b * float(coupling.j[n - 1, m - 1]) - J) < 1e-12


@pytest.mark.slow
@pytest.mark.parametrize("tau", TAUS)
def test_closed_form_reproduces_printed_equations_25_to_27(tau):
    N, M = 10, 200
    model = ej.Model(tau=tau, zeta=0.11, gain=1.0, n_modes=N, n_pressure_modes=M)
    ours = np.asarray(ej.response(model, ej.Step(1.0), T_GRID).tip)
    paper = _paper_step_response(tau, 0.11, N, M, 1.0, T_GRID)
    err = np.max(np.abs(ours - paper)) / 0.5
    print(f"tau={tau:g}: max |closed − (25)–(27)| / |D_steady| = {err:.2e}")
    assert err < 1e-10


@pytest.mark.slow
def test_inviscid_limit_28_holds_with_plus_sign():
    """(28) as printed has −ζ/ω_d; the derivation (and (25) at τ → 0) gives +ζ/ω_d."""
    N, zeta = 10, 0.11
    model = ej.Model(tau=1e-10, zeta=zeta, gain=1.0, n_modes=N, n_pressure_modes=200)
    ours = np.asarray(ej.response(model, ej.Step(1.0), T_GRID[1:]).tip)
    alpha = np.asarray(ej.cantilever_eigenvalues(N))
    wd = np.sqrt(alpha**4 - zeta**2)
    G = np.asarray(model.coupling().g)
    psi1 = np.array([_psi_numpy(n, 1.0) for n in range(1, N + 1)])
    T = T_GRID[1:, None]

    def eq28(sign):
        osc = np.exp(-zeta * T) * (np.cos(wd * T) + sign * zeta / wd * np.sin(wd * T))
        return -0.5 + (G * osc) @ psi1

    err_plus = np.max(np.abs(ours - eq28(+1))) / 0.5
    err_printed = np.max(np.abs(ours - eq28(-1))) / 0.5
    print(f"inviscid: vs (28) with +ζ/ω_d {err_plus:.1e}; vs (28) as printed {err_printed:.1e}")
    assert err_plus < 1e-8
    assert err_printed > 1e-3


@eqx.filter_jit
def _coupling(model):
    # Model.coupling compiled as one program (op by op, each primitive compiles on its own).
    return model.coupling()


@eqx.filter_jit
def _deflection_of_states(model, a, b, u):
    """The library's projection of modal states ``(a, b)`` and inlet ``u`` on ``D(1)``."""
    system = DiagonalSystem.from_model(model)
    return assemble_outputs(system, model.output_operators(jnp.array([1.0])), a, b, u)[0]


def _numpy_system(model):
    """The (a, a', b) system ``x' = A x + B u`` assembled from the coupling in numpy."""
    c = _coupling(model)
    K, zeta = float(model.gain), float(model.zeta)
    om2 = np.asarray(c.omega) ** 2
    lam, cc, h, j = (np.asarray(v) for v in (c.lam, c.c, c.h, c.j))
    N, M = om2.size, lam.size
    A = np.zeros((2 * N + M, 2 * N + M))
    A[:N, N : 2 * N] = np.eye(N)
    A[N : 2 * N, :N] = -np.diag(om2)
    A[N : 2 * N, N : 2 * N] = -2 * zeta * np.eye(N)
    A[N : 2 * N, 2 * N :] = -om2[:, None] * K * j
    A[2 * N :, 2 * N :] = -np.diag(lam)
    B = np.concatenate([np.zeros(N), -om2 * K * h, lam * cc])

    return A, B, N, M


def _expm_reference(model, segments, T):
    """Exact (a, b) by scipy's matrix exponential of the augmented system.

    ``segments`` is a list of ``(t0, t1, u0, slope, decay)`` giving ``u = u0 + slope (t − t0)
    − e^{−(t − t0)/decay}·[decay is not None]`` on ``[t0, t1]``; the augmented state carries
    ``u``'s generators so that the propagation is exact.
    """
    from scipy.linalg import expm

    A, B, N, M = _numpy_system(model)
    n = A.shape[0]
    out = np.zeros((T.size, n))
    x = np.zeros(n)
    for t0, t1, u0, slope, decay in segments:
        # Augmented state (x, 1, t − t0, e^{−(t−t0)/δ}): u = u0·1 + slope·(t − t0) − w.
        Aa = np.zeros((n + 3, n + 3))
        Aa[:n, :n] = A
        Aa[:n, n] = B * u0
        Aa[:n, n + 1] = B * slope
        Aa[n + 1, n] = 1.0
        if decay is not None:
            Aa[:n, n + 2] = -B
            Aa[n + 2, n + 2] = -1.0 / decay
        x0 = np.concatenate([x, [1.0, 0.0, 1.0 if decay is not None else 0.0]])
        for i in np.flatnonzero((T >= t0) & (T <= t1)):
            out[i] = (expm(Aa * (T[i] - t0)) @ x0)[:n]
        x = (expm(Aa * (t1 - t0)) @ x0)[:n]
    return out[:, :N], out[:, 2 * N :]


@pytest.mark.slow
def test_closed_against_scipy_expm_for_a_chebyshev_layout():
    layout = ej.Chebyshev(jnp.array([0.3, 1.0, -0.4]))
    model = ej.Model(tau=0.5, zeta=0.11, gain=1.3, layout=layout, n_modes=6, n_pressure_modes=30)
    T = np.linspace(0, 10, 41)
    a_ref, b_ref = _expm_reference(model, [(0.0, 10.0, 1.0, 0.0, 0.7)], T)
    u = jnp.asarray(np.where(T > 0, 1 - np.exp(-T / 0.7), 0.0))
    D_ref = _deflection_of_states(model, jnp.asarray(a_ref), jnp.asarray(b_ref), u)
    ours = ej.response(model, ej.SmoothedStep(1.0, 0.7), T).deflection
    scale = abs(float(model.static_deflection(1.0)))
    err = float(jnp.max(jnp.abs(ours - D_ref))) / scale
    print(f"closed vs scipy expm of the untransformed system: {err:.1e} of the static tip")
    assert err < 1e-10


@pytest.mark.slow
def test_lti_is_exact_for_piecewise_linear_samples():
    model = ej.Model(tau=0.3, zeta=0.11, gain=1.0, n_modes=6, n_pressure_modes=30)
    times = np.array([0.0, 0.5, 1.2, 2.0, 4.0, 6.0])
    values = np.array([0.0, 1.0, 0.4, 0.9, 0.9, 0.9])
    T = np.linspace(0, 6, 25)
    segments = [
        (a, b, ua, (ub - ua) / (b - a), None)
        for a, b, ua, ub in zip(times[:-1], times[1:], values[:-1], values[1:])
    ]
    a_ref, b_ref = _expm_reference(model, segments, T)
    u = jnp.asarray(np.interp(T, times, values))
    D_ref = _deflection_of_states(model, jnp.asarray(a_ref), jnp.asarray(b_ref), u)
    ours = ej.response(model, ej.Samples(times, values), T, method="lti")
    err = float(jnp.max(jnp.abs(ours.deflection - D_ref)))
    print(f"lti vs scipy expm for a sampled inlet: {err:.1e}")
    assert err < 1e-11


@pytest.mark.slow
def test_lti_equals_closed_for_a_step_and_release_is_steady_minus_step():
    model = ej.Model(tau=1e-2, zeta=0.11, gain=1.0, n_modes=10)
    T = jnp.linspace(0, 20, 401)
    closed = ej.response(model, ej.Step(1.0), T)
    lti = ej.response(model, ej.Step(1.0), T, method="lti")
    assert float(jnp.max(jnp.abs(closed.deflection - lti.deflection))) < 1e-12
    release = ej.response(model, ej.Release(1.0), T)
    steady = float(model.static_deflection(1.0))
    np.testing.assert_allclose(release.tip[1:], steady - closed.tip[1:], atol=1e-12)
    assert float(release.tip[0]) == pytest.approx(steady, abs=1e-14)


@pytest.mark.slow
@pytest.mark.parametrize("tau", TAUS)
def test_frf_peaks_at_alpha_squared(tau):
    zeta = 1e-3
    model = ej.Model(tau=tau, zeta=zeta, gain=1.0, n_modes=6, n_pressure_modes=200)
    alpha2 = np.asarray(ej.cantilever_eigenvalues(3)) ** 2
    for w in alpha2:
        nu = np.linspace(0.97 * w, 1.03 * w, 6001)
        mag = np.abs(np.asarray(ej.frf(model, nu).tip))
        peak = nu[np.argmax(mag)]
        # The peak of an acceleration-input resonance sits at ω(1 + O(ζ²)): within grid spacing.
        assert abs(peak - w) <= 2 * (nu[1] - nu[0]), (tau, w, peak)


@pytest.mark.slow
def test_frf_matches_stepped_sine_steady_state_and_static_limit():
    model = ej.Model(tau=0.3, zeta=0.11, gain=1.0, layout=ej.ModeIsolating(2), n_modes=8)
    for nu in [0.7, 3.3, 22.0]:
        T = jnp.linspace(300.0, 310.0, 101)  # e^{−ζT} = e^{−33} ≈ 5e-15: transient gone
        r = ej.response(model, ej.Sine(1.0, nu), T, X=jnp.array([0.5, 1.0]))
        H = ej.frf(model, nu, X=jnp.array([0.5, 1.0])).deflection[0]
        steady = jnp.imag(H[None, :] * jnp.exp(1j * nu * T)[:, None])
        assert float(jnp.max(jnp.abs(r.deflection - steady))) < 1e-10
    static = ej.frf(model, 0.0).tip[0]
    np.testing.assert_allclose(complex(static), float(model.static_deflection(1.0)), atol=1e-14)


@pytest.mark.slow
def test_frf_modal_pressure_converges_to_exact_field():
    model = ej.Model(tau=1.0, zeta=0.11, gain=1.0, n_modes=10, n_pressure_modes=400)
    nu = jnp.geomspace(0.1, 300.0, 40)
    modal = ej.frf(model, nu).tip
    exact = ej.frf(model, nu, pressure="exact").tip
    err = float(jnp.max(jnp.abs(modal - exact)))
    print(f"FRF with 400 pressure modes vs exact harmonic pressure: {err:.1e}")
    assert err < 1e-7
    P_modal = ej.frf(model, nu, X=jnp.array([0.3, 1.0])).pressure
    P_exact = ej.pressure_frf(model, nu, X=jnp.array([0.3, 1.0]))
    assert float(jnp.max(jnp.abs(P_modal - P_exact))) < 1e-3  # the sine series itself: O(1/M)


@pytest.mark.slow
def test_mode_isolation_inviscid_and_its_degradation_with_tau(capsys):
    layout = ej.ModeIsolating(2)
    inviscid = ej.Model(tau=1e-12, zeta=0.11, layout=layout, n_modes=20)
    q = np.abs(np.asarray(ej.modal_excitation(inviscid, 0.0)[0]))
    others = np.delete(q, 1) / q[1]
    assert np.max(others) < 1e-12
    band = jnp.linspace(0.0, 1.2 * float(ej.cantilever_eigenvalues(3)[-1]) ** 2, 200)
    rows = []
    for tau in [1e-4, 1e-3, 1e-2, 1e-1, 1.0]:
        model = ej.Model(tau=tau, zeta=0.11, layout=layout, n_modes=20)
        q = np.abs(np.asarray(ej.modal_excitation(model, band)))
        leak = float(np.max(np.delete(q, 1, axis=1).max(1) / q[:, 1]))
        rows.append((tau, leak))
    print("mode-2 isolation by Psi_2'': tau, max_{n≠2} |q_n|/|q_2| over 0 ≤ ν ≤ 1.2 α_3²")
    for tau, leak in rows:
        print(f"  {tau:8.0e}  {leak:.2e}")
    leaks = [r[1] for r in rows]
    assert all(b > a for a, b in zip(leaks[:-1], leaks[1:]))  # degrades monotonically with τ
    assert leaks[0] < 1e-2 and leaks[-1] > 1e-1


def _fd_check(f, x0, h, rtol):
    g = np.asarray(jax.jacfwd(f)(x0)) if np.ndim(x0) else np.asarray(jax.grad(f)(x0))
    fd = (np.asarray(f(x0 + h)) - np.asarray(f(x0 - h))) / (2 * h)
    np.testing.assert_allclose(g, fd, rtol=rtol, atol=rtol * np.max(np.abs(fd)))


@pytest.mark.slow
def test_gradients_of_tip_deflection_match_finite_differences():
    T = jnp.array([0.5, 3.0, 10.0])

    def tip(tau=0.2, zeta=0.11, gain=1.0, c0=0.2):
        layout = ej.Chebyshev(jnp.stack([c0, jnp.asarray(1.0), jnp.asarray(-0.3)]))
        m = ej.Model(tau=tau, zeta=zeta, gain=gain, layout=layout, n_modes=8, n_pressure_modes=60)
        return ej.response(m, ej.SmoothedStep(1.0, 0.2), T).tip

    for name, x0 in [("tau", 0.2), ("zeta", 0.11), ("gain", 1.0), ("c0", 0.2)]:
        f = lambda x, name=name: tip(**{name: x})
        jac = np.asarray(jax.jacrev(f)(x0))
        h = 1e-5 * max(abs(x0), 1.0)
        fd = (np.asarray(f(x0 + h)) - np.asarray(f(x0 - h))) / (2 * h)
        np.testing.assert_allclose(jac, fd, rtol=1e-6, atol=1e-6 * np.max(np.abs(fd)))


@pytest.mark.slow
def test_gradients_of_frf_match_finite_differences():
    nu = jnp.array([0.5, 3.5, 20.0])

    def frf(tau=0.2, zeta=0.11, c1=1.0):
        layout = ej.Chebyshev(jnp.stack([jnp.asarray(0.2), c1]))
        m = ej.Model(tau=tau, zeta=zeta, layout=layout, n_modes=8, n_pressure_modes=60)
        H = ej.frf(m, nu).tip
        return jnp.concatenate([jnp.real(H), jnp.imag(H)])

    for name, x0 in [("tau", 0.2), ("zeta", 0.11), ("c1", 1.0)]:
        f = lambda x, name=name: frf(**{name: x})
        jac = np.asarray(jax.jacrev(f)(x0))
        h = 1e-5
        fd = (np.asarray(f(x0 + h)) - np.asarray(f(x0 - h))) / (2 * h)
        np.testing.assert_allclose(jac, fd, rtol=1e-6, atol=1e-6 * np.max(np.abs(fd)))


@pytest.mark.slow
def test_second_call_does_not_recompile(caplog):
    nu = jnp.linspace(0, 30, 50)
    T = jnp.linspace(0, 5, 50)
    ej.frf(ej.Model(tau=0.1, zeta=0.1, n_modes=5, n_pressure_modes=20), nu).tip.block_until_ready()
    ej.response(ej.Model(tau=0.1, zeta=0.1, n_modes=5, n_pressure_modes=20), ej.Step(1.0), T)
    jax.config.update("jax_log_compiles", True)
    try:
        with caplog.at_level(logging.WARNING):
            m2 = ej.Model(tau=0.7, zeta=0.2, gain=3.0, n_modes=5, n_pressure_modes=20)
            ej.frf(m2, nu * 2).tip.block_until_ready()
            ej.response(m2, ej.Step(2.0), T * 3).tip.block_until_ready()
    finally:
        jax.config.update("jax_log_compiles", False)
    compiled = [
        r.getMessage()
        for r in caplog.records
        if "_frf" in r.getMessage() or "_closed" in r.getMessage()
    ]
    assert compiled == []


@pytest.mark.slow
@pytest.mark.parametrize("tau", [1e-8, 1e6])
def test_extreme_tau_is_finite_and_correct(tau):
    model = ej.Model(tau=tau, zeta=0.11, gain=1.0, n_modes=10)
    T = jnp.linspace(0, 20, 201)
    closed = ej.response(model, ej.Step(1.0), T)
    lti = ej.response(model, ej.Step(1.0), T, method="lti")
    assert bool(jnp.all(jnp.isfinite(closed.deflection)))
    assert float(jnp.max(jnp.abs(closed.deflection - lti.deflection))) < 1e-12
    if tau == 1e-8:
        invisc = ej.response(ej.Model(tau=1e-14, zeta=0.11, n_modes=10), ej.Step(1.0), T)
        assert float(jnp.max(jnp.abs(closed.tip - invisc.tip))) < 1e-6
    else:
        # τ = 1e6: at t = T/τ = 2e-5 the pressure is the semi-infinite erfc(X/2√t), so
        # D_p(1) = −∫(1 − X)P dX = −(2√(t/π) − t) + O(e^{−1/t}). The truncated pressure series
        # is accurate once T ≫ τ/β_M² = 2.5 (for M = 200).
        t = 20.0 / tau
        np.testing.assert_allclose(
            closed.quasi_static[-1, 0], -(2 * np.sqrt(t / np.pi) - t), rtol=1e-5
        )


@pytest.mark.slow
def test_zero_damping_and_long_horizon():
    model = ej.Model(tau=1e-2, zeta=0.0, gain=1.0, n_modes=10)
    T = jnp.linspace(0, 1e4, 2001)
    r = ej.response(model, ej.Step(1.0), T)
    assert bool(jnp.all(jnp.isfinite(r.deflection)))
    # Undamped: the oscillation about −1/2 neither grows nor decays; bounded by 2× the static.
    assert float(jnp.max(jnp.abs(r.tip))) < 1.0
    damped = ej.response(ej.Model(tau=1e-2, zeta=0.11, n_modes=10), ej.Step(1.0), T)
    np.testing.assert_allclose(damped.tip[-1], -0.5, atol=1e-12)


@pytest.mark.slow
def test_float32_response(float32):
    model = ej.Model(tau=1e-2, zeta=0.11, gain=1.0, n_modes=10)
    T = jnp.linspace(0, 20, 101, dtype=jnp.float32)
    r = ej.response(model, ej.Step(1.0), T)
    assert r.deflection.dtype == jnp.float32 and bool(jnp.all(jnp.isfinite(r.deflection)))
    H = ej.frf(model, jnp.linspace(0, 50, 64, dtype=jnp.float32)).tip
    assert bool(jnp.all(jnp.isfinite(H)))
    with jax.enable_x64(True):
        ref = ej.response(
            ej.Model(tau=1e-2, zeta=0.11, n_modes=10), ej.Step(1.0), jnp.linspace(0, 20, 101)
        ).tip
    assert float(jnp.max(jnp.abs(r.tip - ref))) < 1e-4


@pytest.mark.parametrize(
    "kwargs, match",
    [
        (dict(tau=-1.0, zeta=0.1), "Model.tau.*-1.0"),
        (dict(tau=float("nan"), zeta=0.1), "Model.tau"),
        (dict(tau=1.0, zeta=1.0), "Model.zeta.*1.0"),
        (dict(tau=1.0, zeta=-0.1), "Model.zeta"),
        (dict(tau=1.0, zeta=0.1, gain=float("inf")), "Model.gain"),
        (dict(tau=1.0, zeta=0.1, n_modes=0), "n_modes"),
        (dict(tau=jnp.ones(2), zeta=0.1), "Model.tau.*shape"),
    ],
)
def test_bad_model_parameters(kwargs, match):
    with pytest.raises(ValueError, match=match):
        ej.Model(**kwargs)


def test_bad_response_arguments():
    model = ej.Model(tau=1.0, zeta=0.1, n_modes=4, n_pressure_modes=10)
    with pytest.raises(ValueError, match="T must be non-decreasing"):
        ej.response(model, ej.Step(), [0.0, 2.0, 1.0])
    with pytest.raises(ValueError, match="X must be finite and in"):
        ej.response(model, ej.Step(), [0.0, 1.0], X=1.5)
    with pytest.raises(ValueError, match="method must be one of"):
        ej.response(model, ej.Step(), [0.0, 1.0], method="rk4")
    with pytest.raises(ValueError, match="method='closed' needs"):
        ej.response(model, ej.Bump(1.0, 0.2), [0.0, 1.0])
    with pytest.raises(ValueError, match="nu must be finite"):
        ej.frf(model, [-1.0])
    with pytest.raises(ValueError, match="SmoothedStep.delta"):
        ej.SmoothedStep(1.0, 0.0)


@pytest.mark.slow
def test_model_from_table_one_actuator():
    act = ej.Actuator.gamus2018()
    paper = ej.Model.from_actuator(act, "water", tau_source="paper")
    table = ej.Model.from_actuator(act, "water")
    assert float(paper.tau) == pytest.approx(1e-2)
    assert float(table.tau) == pytest.approx(1.3457, rel=1e-3)
    # C_Φ = Φ̄ + L/l = 1: the channel coordinate is X itself, and the static tip is K Φ̄ P̄ / 2.
    np.testing.assert_allclose(
        paper.channel_coordinate(jnp.array([0.3, 1.0])), [0.3, 1.0], atol=1e-14
    )
    P = act.nondimensional_pressure(1e5)
    tip_m = -float(paper.static_deflection(1.0, P)) * act.h
    assert tip_m == pytest.approx(float(act.static_tip_deflection(1e5)), rel=1e-12)
