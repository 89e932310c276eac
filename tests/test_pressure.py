"""Tests of the channel pressure field (efn_jax._core._pressure).

The independent reference is mpmath's Talbot inversion (30 digits) of the exact Laplace-domain
solution ``P̂(X, p) = P̂_in(p) cosh(√p(1 − X))/cosh(√p)``, which uses neither the modal nor the
image series. Measured agreement is ~1e−14 or better; the asserted 1e−8 is the specification.
"""

import jax
import jax.numpy as jnp
import mpmath as mp
import numpy as np
import pytest

from efn_jax._core import _pressure as pr

TIMES = [1e-8, 1e-6, 1e-4, 1e-2, 1.0, 1e3]  # fluid times t = T/τ
X_REF = np.array([0.0, 1e-3, 0.1, 0.5, 0.9, 1.0])
TAU = 0.7  # a non-unit τ so that beam and fluid time differ


def _talbot(P_in_hat, X, t, dps=30):
    with mp.workdps(dps):

        def f(p):
            return P_in_hat(p) * mp.cosh(mp.sqrt(p) * (1 - X)) / mp.cosh(mp.sqrt(p))

        return float(mp.invertlaplace(f, t, method="talbot"))


def _sine_reference(X, t, omega, dps=20):
    """Exact steady state plus Talbot inversion of the (smooth, decaying) transient.

    Inverting ``ω/(p² + ω²)·F(p)`` directly is inaccurate at large ``ωt``; subtracting the
    Laplace transform of ``Im[e^{iωt}H]`` leaves a transform with removable poles at ``±iω``.
    """
    with mp.workdps(dps):
        X, w = mp.mpf(X), mp.mpf(omega)
        s = mp.sqrt(1j * w)
        H = mp.cosh(s * (1 - X)) / mp.cosh(s)

        def f(p):
            F = mp.cosh(mp.sqrt(p) * (1 - X)) / mp.cosh(mp.sqrt(p))
            return (w * (F - H.real) - p * H.imag) / (p * p + w * w)

        transient = mp.invertlaplace(f, t, method="talbot")
        return float(mp.im(mp.exp(1j * w * t) * H) + transient)


# ------------------------------------------------------------------ reference comparisons


@pytest.mark.parametrize("t", TIMES)
def test_step_against_laplace_reference(t):
    ref = np.array([_talbot(lambda p: 1 / p, x, t) for x in X_REF])
    got = np.asarray(pr.step_pressure(X_REF, t * TAU, TAU))
    assert np.max(np.abs(got - ref)) <= 1e-8
    got_r = np.asarray(pr.release_pressure(X_REF, t * TAU, TAU))
    assert np.max(np.abs(got_r - (1.0 - ref))) <= 1e-8


@pytest.mark.parametrize("ratio", [1e-3, 1.0, 1e3])  # δ/τ
@pytest.mark.parametrize("t", TIMES)
def test_smoothed_step_against_laplace_reference(t, ratio):
    a = 1.0 / ratio
    ref = np.array([_talbot(lambda p: a / (p * (p + a)), x, t) for x in X_REF])
    got = np.asarray(pr.smoothed_step_pressure(X_REF, t * TAU, TAU, ratio * TAU))
    assert np.max(np.abs(got - ref)) <= 1e-8


@pytest.mark.parametrize("omega", [1e-4, 1.0, 1e4])  # ντ
@pytest.mark.parametrize("t", TIMES)
def test_sine_against_laplace_reference(t, omega):
    X = np.array([0.0, 0.05, 0.5, 1.0])
    ref = np.array([_sine_reference(x, t, omega) for x in X[1:]])
    ref = np.concatenate([[np.sin(omega * t)], ref])  # P(0) = P_in exactly
    got = np.asarray(pr.sine_pressure(X, t * TAU, TAU, omega / TAU))
    assert np.max(np.abs(got - ref)) <= 1e-8


# ------------------------------------------------------------------ the two series agree


def test_step_series_overlap():
    X = jnp.linspace(0.0, 1.0, 41)[:, None]
    t = jnp.logspace(-3, 0, 31)[None, :]
    X, t = jnp.broadcast_arrays(X, t)
    modal = jax.jit(pr._step_modal)(X, t)
    images = jax.jit(pr._step_images, static_argnums=2)(X, t, 10)
    assert float(jnp.max(jnp.abs(modal - images))) <= 1e-12


@pytest.mark.parametrize("a", [1e-3, 1.0, 1e3, 9.0 * np.pi**2 / 4.0])  # last: resonant a=β₂²
def test_smoothed_series_overlap(a):
    """Both series are valid on t ∈ [t_lo, 1]: images (10 pairs) up to t = 1; the modal series
    with its tail correction from t = 1e−3 if a ≤ 40, else once e^{−at} < e^{−40}."""
    X = jnp.linspace(0.0, 1.0, 41)[:, None]
    t_lo = 1e-3 if a <= 40.0 else 40.0 / a
    t = jnp.logspace(np.log10(t_lo), 0, 31)[None, :]
    X, t = jnp.broadcast_arrays(X, t)
    a = jnp.full_like(t, a)
    modal = jax.jit(pr._smoothed_modal)(X, t, a)
    images = jax.jit(pr._smoothed_images, static_argnums=3)(X, t, a, 10)
    assert float(jnp.max(jnp.abs(modal - images))) <= 1e-12


@pytest.mark.parametrize("omega", [1e-2, 10.0, 1e3])
def test_sine_series_overlap(omega):
    X = jnp.linspace(0.0, 1.0, 21)[:, None]
    t = jnp.logspace(-3, -1.3, 9)[None, :]
    X, t = jnp.broadcast_arrays(X, t)
    om = jnp.full_like(t, omega)
    diff = jax.jit(lambda X, t, om: pr._sine_modal(X, t, om) - pr._sine_images(X, t, om))(X, t, om)
    assert float(jnp.max(jnp.abs(diff))) <= 1e-12


# ------------------------------------------------------------------ boundary conditions, PDE

INLETS = {
    "step": (lambda X, T: pr.step_pressure(X, T, TAU), lambda T: 1.0),
    "release": (lambda X, T: pr.release_pressure(X, T, TAU), lambda T: 0.0),
    "smoothed": (
        lambda X, T: pr.smoothed_step_pressure(X, T, TAU, 0.3),
        lambda T: -np.expm1(-T / 0.3),
    ),
    "sine": (lambda X, T: pr.sine_pressure(X, T, TAU, 3.0), lambda T: np.sin(3.0 * T)),
}
T_BC = [1e-8 * TAU, 1e-4 * TAU, 1e-2 * TAU, 0.5 * TAU, 3.0 * TAU, 1e3 * TAU]


@pytest.mark.parametrize("name", INLETS)
def test_boundary_conditions(name):
    """P(0,T) = P_in(T) (exact by construction up to rounding) and ∂P/∂X_f(1,T) = 0 (each
    image pair / mode has zero slope at X_f = 1; autodiff rounding ~1e−13·max(1, 1/√t))."""
    P, P_in = INLETS[name]
    T = jnp.array(T_BC)
    inlet = np.asarray(P(jnp.zeros_like(T), T))
    assert np.max(np.abs(inlet - np.array([P_in(x) for x in T_BC]))) <= 1e-13
    one = jnp.ones_like(T)
    dPdX = jax.jit(lambda T: jax.jvp(lambda x: P(x, T), (one,), (one,))[1])(T)
    assert float(jnp.max(jnp.abs(dPdX))) <= 1e-10


def test_zero_before_start_and_step_values():
    X = jnp.asarray(X_REF)
    assert float(jnp.max(jnp.abs(pr.step_pressure(X[1:], 0.0, TAU)))) == 0.0
    assert float(jnp.max(jnp.abs(pr.step_pressure(X, -1.0, TAU)))) == 0.0
    assert float(jnp.max(jnp.abs(pr.smoothed_step_pressure(X, 0.0, TAU, 1.0)))) == 0.0
    assert float(jnp.max(jnp.abs(pr.sine_pressure(X, 0.0, TAU, 1.0)))) == 0.0
    assert float(pr.step_pressure(0.0, 1e-12, TAU)) == 1.0
    assert float(pr.step_pressure(0.0, 0.01 * TAU, TAU)) == 1.0  # image branch
    assert float(pr.step_pressure(0.0, 5.0 * TAU, TAU)) == 1.0  # modal branch


@pytest.mark.slow
@pytest.mark.parametrize("name", ["step", "smoothed", "sine"])
def test_pde_residual(name):
    """∂P/∂T − (1/τ)∂²P/∂X² by autodiff at interior points, both sides of every switch. Each term
    is O(max(1, 1/t)); the residual is rounding amplified by differentiation (and the
    Faddeeva approximation, 1e−15), so it is bounded by 1e−9 relative to |∂P/∂T| + 1."""
    P, _ = INLETS[name]
    X, t = np.meshgrid([0.02, 0.3, 0.7], [1e-3, 1e-2, 0.05, 0.3, 2.0])
    X, T = jnp.asarray(X.ravel()), jnp.asarray(t.ravel() * TAU)
    one = jnp.ones_like(X)

    def residual_terms(X, T):  # forward mode: elementwise in X and T, so jvp = derivative
        P_T = jax.jvp(lambda s: P(X, s), (T,), (one,))[1]
        P_X = lambda x: jax.jvp(lambda y: P(y, T), (x,), (one,))[1]
        P_XX = jax.jvp(P_X, (X,), (one,))[1]
        return P_T, P_XX / TAU

    a, b = jax.jit(residual_terms)(X, T)
    assert float(jnp.max(jnp.abs(a - b) / (jnp.abs(a) + 1.0))) <= 1e-9


# ------------------------------------------------------------------ steady and harmonic fields


def test_step_steady_state():
    X = jnp.linspace(0.0, 1.0, 11)
    assert float(jnp.max(jnp.abs(pr.step_pressure(X, 50.0 * TAU, TAU) - 1.0))) <= 1e-15
    assert float(jnp.max(jnp.abs(pr.smoothed_step_pressure(X, 1e3, TAU, 1.0) - 1.0))) <= 1e-15


def test_harmonic_zero_frequency_and_small():
    X = jnp.linspace(0.0, 1.0, 11)
    np.testing.assert_array_equal(np.asarray(pr.harmonic_pressure(X, 0.0, TAU)), 1.0)
    # Taylor branch vs exact branch on either side of the ντ = 1e−6 switch.
    below = pr.harmonic_pressure(X, 0.999e-6 / TAU, TAU)
    above = pr.harmonic_pressure(X, 1.001e-6 / TAU, TAU)
    assert float(jnp.max(jnp.abs(below - above))) <= 1e-9  # dP/dω ~ 0.5, Δω = 2e−9
    g = jax.grad(lambda nu: jnp.real(pr._harmonic_pressure(0.5, nu, TAU)))(0.0)
    assert np.isfinite(float(g))


@pytest.mark.parametrize("omega", [1e-3, 1.0, 30.0])
def test_harmonic_vs_paper_series_29(omega):
    """(29) as printed converges to the exact field; truncation error ≈ ντ/(π³M²)."""
    X = jnp.linspace(0.0, 1.0, 11)
    M = 4000
    exact = pr.harmonic_pressure(X, omega / TAU, TAU)
    series = pr.harmonic_pressure_series(X, omega / TAU, TAU, M)
    assert float(jnp.max(jnp.abs(exact - series))) <= 2.0 * omega / (np.pi**3 * M**2) + 1e-13


def test_harmonic_against_mpmath():
    for omega in [1e-4, 1.0, 1e3]:
        for X in [0.0, 0.3, 1.0]:
            with mp.workdps(30):
                s = mp.sqrt(1j * mp.mpf(omega))
                ref = complex(mp.cosh(s * (1 - X)) / mp.cosh(s))
            assert abs(complex(pr.harmonic_pressure(X, omega / TAU, TAU)) - ref) <= 1e-14


def test_harmonic_no_overflow_high_frequency():
    X = jnp.linspace(0.0, 1.0, 101)
    for omega in [1e8, 1e12]:
        P = pr.harmonic_pressure(X, omega / TAU, TAU)
        assert bool(jnp.all(jnp.isfinite(P)))
        assert float(jnp.max(jnp.abs(P))) <= 1.0 + 1e-15
        s = np.sqrt(omega / 2.0) * (1 + 1j)
        layer = np.exp(-s * np.asarray(X))  # the boundary layer e^{−sX}; rest is < e^{−7000}
        assert np.max(np.abs(np.asarray(P) - layer)) <= 1e-15


def test_sine_long_time_limit():
    X = jnp.linspace(0.0, 1.0, 11)
    for nu in [0.1, 2.0, 50.0]:
        T = 1e3 * TAU + 0.123
        P = pr.sine_pressure(X, T, TAU, nu)
        steady = jnp.imag(jnp.exp(1j * nu * T) * pr.harmonic_pressure(X, nu, TAU))
        # the phase νT ≈ 3.5e4 is rounded differently in ω·t and ν·T: ~1e−16·νT
        assert float(jnp.max(jnp.abs(P - steady))) <= 1e-14 + 1e-15 * nu * T


# ------------------------------------------------------------------ float32, jit, gradients


def test_float32(float32):
    """float32 results are finite, float32, and within 1e−5 of float64 (float32 rounding of
    t, X_f and the O(1) sums gives ~1e−7; 1e−5 leaves margin for the switch and exp(−β²t))."""
    X = X_REF.astype(np.float32)  # same shapes as the float64 reference tests: cached compiles
    cases = {
        "step": lambda X, T: pr.step_pressure(X, T, TAU),
        "smoothed": lambda X, T: pr.smoothed_step_pressure(X, T, TAU, 0.3),
        "sine": lambda X, T: pr.sine_pressure(X, T, TAU, 3.0),
    }
    times = [1e-6, 1e-4, 1e-2, 0.1, 1.0, 1e3]
    results = {k: [np.asarray(f(X, t * TAU)) for t in times] for k, f in cases.items()}
    H32 = np.asarray(pr.harmonic_pressure(X, 5.0, TAU))
    for r in [*(r for rs in results.values() for r in rs), H32]:
        assert r.dtype in (np.float32, np.complex64) and np.all(np.isfinite(r))
    jax.config.update("jax_enable_x64", True)
    X64 = X.astype(np.float64)
    for k, f in cases.items():
        for t, r in zip(times, results[k], strict=True):
            assert np.max(np.abs(r - np.asarray(f(X64, t * TAU)))) <= 1e-5, (k, t)
    H64 = np.asarray(pr.harmonic_pressure(X64, 5.0, TAU))
    assert np.max(np.abs(H32 - H64)) <= 1e-5
    jax.config.update("jax_enable_x64", False)


@pytest.mark.parametrize(
    "f",
    [
        lambda X, T, tau: pr._step_pressure(X, T, tau),
        lambda X, T, tau: pr._smoothed_step_pressure(X, T, tau, 1e3 * TAU),
        lambda X, T, tau: pr._sine_pressure(X, T, tau, 2.0),
    ],
    ids=["step", "smoothed", "sine"],
)
@pytest.mark.slow
def test_gradient_tau(f):
    """∂P/∂τ by autodiff vs a central difference (relative step 1e−5, error O(h²) ~ 1e−10) at
    t = 1e−8, 1e−5 (points X = 2√t, inside the diffusion layer) and t = 1e3."""
    t = jnp.array([1e-8, 1e-5, 1e3])
    X, T = jnp.where(t < 1.0, 2.0 * jnp.sqrt(t), 0.3), t * TAU
    tau = jnp.full_like(t, TAU)
    g = np.asarray(jax.jit(jax.vmap(jax.grad(f, argnums=2)))(X, T, tau))
    h = 1e-5 * TAU
    fd = (np.asarray(f(X, T, tau + h)) - np.asarray(f(X, T, tau - h))) / (2 * h)
    assert np.all(np.isfinite(g))
    np.testing.assert_allclose(g, fd, rtol=1e-6, atol=1e-6)


def test_core_under_jit_with_traced_tau():
    f = jax.jit(lambda tau: pr._step_pressure(jnp.array([0.2, 0.8]), 0.5, tau))
    np.testing.assert_allclose(
        np.asarray(f(TAU)), np.asarray(pr.step_pressure([0.2, 0.8], 0.5, TAU))
    )
    # the public wrapper also works on tracers (it skips the value check)
    g = jax.jit(lambda tau: pr.step_pressure(0.5, 0.5, tau))
    assert np.isfinite(float(g(TAU)))


def test_broadcasting_shapes():
    X = jnp.linspace(0.0, 1.0, 5)[:, None]
    T = jnp.linspace(0.0, 2.0, 7)[None, :]
    assert pr.step_pressure(X, T, TAU).shape == (5, 7)
    # (the smoothed-step and sine wrappers share _prepare; their broadcast shapes are exercised
    # in the overlap tests, which call the cores on (41, 31) / (21, 9) grids)
    assert pr.harmonic_pressure(X, jnp.array([0.0, 1.0, 2.0])[None, :], TAU).shape == (5, 3)


@pytest.mark.parametrize(
    "call, name",
    [
        (lambda: pr.step_pressure(0.5, 1.0, 0.0), "tau"),
        (lambda: pr.release_pressure(0.5, 1.0, np.inf), "tau"),
        (lambda: pr.smoothed_step_pressure(0.5, 1.0, 1.0, -1.0), "delta"),
        (lambda: pr.sine_pressure(0.5, 1.0, 1.0, -2.0), "nu"),
        (lambda: pr.harmonic_pressure(0.5, np.nan, 1.0), "nu"),
    ],
)
def test_invalid_inputs(call, name):
    with pytest.raises(ValueError, match=name):
        call()
